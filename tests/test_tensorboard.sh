#!/usr/bin/env bash
# TensorBoard.AKilledAndResumedRunsStreamReadsBackWholeAndEqualsItsMetrics: a tiny DAAC run is
# killed (SIGKILL, a failpoint) right after its third evaluation, one evaluation past its last
# checkpoint, then resumed to its end. An independent reader (tensorboard/check_run.py: Debian's
# protobuf and crc32c for Python) then checks every record's CRCs, that each evaluation's
# scalars are there once and equal metrics.csv, the config text, and the pictures.
# usage: test_tensorboard.sh ITORL SOURCE_DIR   (exit 77: skipped, the reader's packages absent)
set -euo pipefail
itorl=$1
src=$2
if ! /usr/bin/python3 -c "import google.protobuf, crc32c" 2>/dev/null || ! command -v protoc >/dev/null; then
  echo "skipped: the independent reader needs python3-protobuf, python3-crc32c and protobuf-compiler (tools/setup.sh installs them)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "test_tensorboard.sh: $*" >&2; exit 1; }
args=(--set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40
  --set train.env_steps=400 --set train.eval_every=80 --set train.checkpoint_every=160
  --set eval.episodes=4 --set sac.batch_size=40 --set actor.embed=16 --set actor.heads=2
  --set actor.cross_layers=1 --set actor.encoder_layers=1 --set critic.embed=16
  --set critic.heads=2 --set critic.cross_layers=1 --set critic.encoder_layers=1)
# Evaluations at 80, 160, 240; the checkpoint at 160; killed after 240's events.
status=0
ITORL_FAILPOINTS=trainer.kill_after_evaluation=3 "$itorl" train --run "$tmp/run" "${args[@]}" \
  >"$tmp/first.log" 2>&1 || status=$?
[ "$status" -eq 137 ] || { cat "$tmp/first.log"; fail "expected a SIGKILL (137), got $status"; }
"$itorl" train --run "$tmp/run" --resume >"$tmp/second.log" 2>&1 || { cat "$tmp/second.log"; fail "resume"; }
grep -q "record(s) written after the checkpoint dropped" "$tmp/second.log" ||
  { cat "$tmp/second.log"; fail "the resumed stream did not drop the evaluation after the checkpoint"; }
[ "$(ls "$tmp/run/tb" | grep -c tfevents)" -eq 1 ] || { ls -la "$tmp/run/tb"; fail "one event file expected"; }
[ -z "$(ls -A "$tmp/run/tb" | grep -v '^events.out.tfevents')" ] || { ls -la "$tmp/run/tb"; fail "a picture file left behind"; }
# Evaluations at 80, 160 (kept), 240 (again), 320, 400.
/usr/bin/python3 "$src/tests/tensorboard/check_run.py" "$tmp/run" --images 5 --attention
echo "tensorboard test passed"
