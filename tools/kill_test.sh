#!/usr/bin/env bash
# tools/kill_test.sh [N] [BUILD_DIR] [SEED]: SIGKILLs a training at N random moments and checks
# that nothing is lost.
#
# A tiny maze training (330 N env steps, at least 2000) checkpoints every 16 env steps (every fourth iteration,
# so that many kills land inside a checkpoint write). Each sitting is started (resumed from its
# checkpoint, or anew if it was killed before the first one), SIGKILLed at a random moment
# 0.5-2.5 s later (it may be loading, resuming or training). After N kills the run is finished without interruption. Checked:
#   - every sitting starts: it dies only by our SIGKILL, never by an error of its own;
#   - env steps never go backwards: each resume starts at or after the previous one;
#   - no temporary file survives (each start removes what the kill left);
#   - metrics.csv (time columns aside) and the final evaluation equal an uninterrupted run's
#     byte for byte (one thread: a resumed run continues exactly).
# Prints one line per kill and a summary; exits 1 on the first violation.
set -euo pipefail

N=${1:-30}
BUILD=${2:-build}
SEED=${3:-1}
ITORL=$(realpath "$BUILD/tools/itorl")
[ -x "$ITORL" ] || { echo "kill_test: no $ITORL (build first)" >&2; exit 2; }
RANDOM=$SEED

work=$(mktemp -d "${TMPDIR:-/tmp}/itorl_kill_test.XXXXXX")
trap 'rm -rf "$work"' EXIT
# About 330 env steps per sitting (a sitting trains for a second or two): enough to outlast N.
STEPS=$((N * 330 > 2000 ? N * 330 : 2000))
common=(--set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40
  --set train.env_steps=$STEPS --set train.eval_every=1000 --set train.checkpoint_every=16
  --set eval.episodes=4 --set eval.envs=2 --set sac.batch_size=40
  --set actor.embed=16 --set actor.heads=2 --set actor.cross_layers=1 --set actor.encoder_layers=1
  --set critic.embed=16 --set critic.heads=2 --set critic.cross_layers=1
  --set critic.encoder_layers=1)

fail() {
  echo "kill_test: FAILED: $*" >&2
  exit 1
}

echo "kill_test: the uninterrupted reference run ($STEPS env steps)"
t0=$(date +%s.%N)
"$ITORL" train --run "$work/reference" "${common[@]}" >"$work/reference.log" 2>&1 ||
  fail "the reference run: $(tail -3 "$work/reference.log")"
t1=$(date +%s.%N)
echo "kill_test: reference done in $(awk "BEGIN { printf \"%.1f\", $t1 - $t0 }") s"

run="$work/killed"
last_start=0
kills=0
in_checkpoint=0
removed=0
for i in $(seq 1 "$N"); do
  log="$work/sitting_$i.log"
  resuming=0
  if [ -f "$run/checkpoints/latest.pt" ]; then
    resuming=1
    "$ITORL" train --run "$run" --resume >"$log" 2>&1 &
  else
    "$ITORL" train --run "$run" "${common[@]}" >"$log" 2>&1 &
  fi
  pid=$!
  # A random moment 0.5-2.5 s after the start: loading, resuming or training (a sitting needs
  # about a second before its first step).
  sleep "$((RANDOM % 2)).$(printf '%03d' $((RANDOM % 1000)))"
  sleep 0.5
  if kill -0 "$pid" 2>/dev/null; then
    # A kill inside a checkpoint write leaves its temporary file: count them.
    ls "$run/checkpoints" 2>/dev/null | grep -q '\.tmp\.' && in_checkpoint=$((in_checkpoint + 1))
    kill -KILL "$pid"
    kills=$((kills + 1))
  fi
  code=0
  wait "$pid" || code=$?
  if [ "$code" -ne 137 ] && [ "$code" -ne 0 ]; then
    fail "sitting $i exited with $code: $(tail -3 "$log")"
  fi
  # Where it resumed (a sitting killed while loading never said: "-").
  start=$(sed -n 's/.*resumed at \([0-9]*\) env steps.*/\1/p' "$log" | head -1)
  if [ "$resuming" -eq 0 ] && grep -q '^demos:' "$log"; then start=0; fi
  if [ -n "$start" ]; then
    [ "$start" -ge "$last_start" ] || fail "sitting $i resumed at $start, before $last_start"
    last_start=$start
  else
    start="-"
  fi
  n=$(sed -n 's/.*removed \([0-9]*\) temporary file.*/\1/p' "$log" | head -1)
  removed=$((removed + ${n:-0}))
  echo "kill $i: started at $start env steps, exit $code"
  [ -f "$run/final.json" ] && break  # it finished before the kill
done

if [ ! -f "$run/final.json" ]; then
  # As every sitting: resume if a checkpoint exists (on a loaded machine every kill may come
  # before the first one), else start afresh.
  if [ -f "$run/checkpoints/latest.pt" ]; then
    last=(train --run "$run" --resume)
  else
    last=(train --run "$run" "${common[@]}")
  fi
  "$ITORL" "${last[@]}" >"$work/last.log" 2>&1 ||
    fail "the last sitting: $(tail -3 "$work/last.log")"
  n=$(sed -n 's/.*removed \([0-9]*\) temporary file.*/\1/p' "$work/last.log" | head -1)
  removed=$((removed + ${n:-0}))
fi
left=$(find "$run" -name '*.tmp.*' | wc -l)
[ "$left" -eq 0 ] || fail "$left temporary file(s) left: $(find "$run" -name '*.tmp.*')"
# metrics.csv without the columns that measure time: the same rows, the same numbers.
comparable() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) keep[i] = ($i !~ /_per_s$/ && $i != "elapsed_s") }
           { out = ""; for (i = 1; i <= NF; i++) if (keep[i]) out = out $i ","; print out }' "$1"
}
comparable "$work/reference/metrics.csv" >"$work/reference.metrics"
comparable "$run/metrics.csv" >"$work/killed.metrics"
cmp -s "$work/reference.metrics" "$work/killed.metrics" ||
  fail "metrics.csv differs from the uninterrupted run's (time columns aside):
$(diff "$work/reference.metrics" "$work/killed.metrics" | head -10)"
cmp -s "$work/reference/eval/$STEPS.json" "$run/eval/$STEPS.json" ||
  fail "the final evaluation differs from the uninterrupted run's:
$(cat "$work/reference/eval/$STEPS.json")
$(cat "$run/eval/$STEPS.json")"
echo "kill_test: PASSED: $kills SIGKILLs ($in_checkpoint during a checkpoint write), every" \
  "sitting resumed, $removed orphaned temporary file(s) removed, metrics.csv and the final" \
  "evaluation equal the uninterrupted run's"
