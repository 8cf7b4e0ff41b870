#!/usr/bin/env bash
# benchmarks/bad_inputs.sh [BUILD_DIR]: runs itorl on bad inputs and faults, one case per line,
# and prints a Markdown table: the case, the exit code, and the message it gave (the first
# `itorl: error:` line). Every case must exit 1 with one such line; the script exits 1 if one
# does not. benchmarks/RESULTS.md ("Reliability") is its output.
set -uo pipefail
BUILD=${1:-build}
ITORL=$(realpath "$BUILD/tools/itorl")
work=$(mktemp -d "${TMPDIR:-/tmp}/itorl_bad_inputs.XXXXXX")
trap 'umount "$work/full" 2>/dev/null; rm -rf "$work"' EXIT
cd "$work"

tiny=(--set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40
  --set train.eval_every=80 --set eval.episodes=2 --set eval.envs=2 --set sac.batch_size=40
  --set actor.embed=16 --set actor.heads=2 --set actor.cross_layers=1 --set actor.encoder_layers=1
  --set critic.embed=16 --set critic.heads=2 --set critic.cross_layers=1
  --set critic.encoder_layers=1)

# A good run and demo file to break copies of.
"$ITORL" train --run good "${tiny[@]}" --set train.env_steps=80 >/dev/null 2>&1 ||
  { echo "bad_inputs: the good run failed" >&2; exit 2; }
"$ITORL" demos --suite maze/single/noobs/coord --preset tiny --out good.h5 >/dev/null 2>&1

failures=0
n=0
echo "| # | case | exit | message |"
echo "|---|---|---|---|"
case_() {  # case_ "description" command...
  local what=$1
  shift
  n=$((n + 1))
  local out code
  out=$("$@" 2>&1)
  code=$?
  local line
  line=$(printf '%s\n' "$out" | grep -m1 '^itorl: error:' | sed "s#$work/##g; s#$ITORL#itorl#g")
  local lines
  lines=$(printf '%s\n' "$out" | grep -c '^itorl: error:')
  if [ "$code" -ne 1 ] || [ "$lines" -ne 1 ] || printf '%s' "$out" | grep -q -e 'terminate called' -e 'Aborted' -e 'internal error'; then
    failures=$((failures + 1))
    line="**NOT AS PROMISED** ${line:-$(printf '%s' "$out" | tail -1)}"
  fi
  printf '| %d | %s | %d | `%s` |\n' "$n" "$what" "$code" "${line//|/\\|}"
}

cp -r good locked
printf '{"train": {"env_steps": 10,}}' >malformed.json
printf 'this is not HDF5' >text.h5
head -c 20000 good.h5 >truncated.h5
cp -r good truncated_ckpt && truncate -s 5000 truncated_ckpt/checkpoints/latest.pt
cp -r good flipped_ckpt && printf '\xff' | dd of=flipped_ckpt/checkpoints/latest.pt bs=1 seek=3000 conv=notrunc 2>/dev/null
cp -r good no_ckpt && rm no_ckpt/checkpoints/latest.pt
mkdir -p nonempty && touch nonempty/mine
printf '{"name": "s", "methods": ["daac"], "tasks": ["maze/single/noobs/coord"], "seeds": [-1]}' >bad_seeds.json
printf '{"name": "s", "methods": ["daac"], "tasks": ["maze/nowhere"], "seeds": [1]}' >bad_task.json

case_ "config file: malformed JSON" "$ITORL" train --config malformed.json --run r1
case_ "config: unknown key" "$ITORL" train --run r2 --set train.env_step=10
case_ "config: wrong type" "$ITORL" train --run r3 --set train.envs=four
case_ "config: negative step count" "$ITORL" train --run r4 --set train.env_steps=-5
case_ "config: NaN" "$ITORL" train --run r5 --set sac.gamma=nan
case_ "config: huge batch" "$ITORL" train --run r6 --set sac.batch_size=1e300
case_ "config: probability above 1" "$ITORL" train --run r7 --set replay.demo_fraction=1.5
case_ "config: zero threads" "$ITORL" train --run r8 --set threads=0
case_ "config: domain value out of its range" "$ITORL" train --run r9 --set maze.view_length=1e300
case_ "config: unknown method" "$ITORL" train --run r10 --set method=dcrl2
case_ "config: unknown suite" "$ITORL" train --run r11 --set suite.name=maze/nowhere
case_ "config: unknown preset" "$ITORL" train --run r12 --set suite.preset=huge
case_ "config: unknown architecture" "$ITORL" train --run r13 --set actor.arch=lstm
case_ "config: another architecture's key" "$ITORL" train --run r14 --set method=cbmrl --set actor.decoder_layers=2
case_ "config: a GRU of 0 layers (crashed torch before)" "$ITORL" train --run r15 --set method=cbmrl --set actor.layers=0
case_ "config: dropout 1" "$ITORL" train --run r16 --set actor.dropout=1
case_ "--set without =" "$ITORL" train --run r17 --set train.env_steps
case_ "--ranks 0" "$ITORL" train --run r18 --ranks 0
case_ "eval --episodes 0" "$ITORL" eval --run good --episodes 0
case_ "demos: missing file" "$ITORL" train --run r19 --set demos=nothing.h5 --set suite.preset=tiny
case_ "demos: not HDF5" "$ITORL" info text.h5
case_ "demos: truncated" "$ITORL" info truncated.h5
case_ "demos: output is a folder" "$ITORL" demos --suite maze/single/noobs/coord --preset tiny --out good
case_ "render: unknown picture format" "$ITORL" render --demos good.h5 --index 0 --out a.jpg
case_ "render: demo index out of range" "$ITORL" render --demos good.h5 --index 99 --out a.png
case_ "eval: not a run folder" "$ITORL" eval --run nowhere
case_ "train: a run with a checkpoint, no --resume" "$ITORL" train --run good "${tiny[@]}"
case_ "resume: no checkpoint" "$ITORL" train --run no_ckpt --resume
case_ "resume: truncated checkpoint" "$ITORL" train --run truncated_ckpt --resume
case_ "resume: a flipped byte in the checkpoint" "$ITORL" train --run flipped_ckpt --resume
case_ "resume: another architecture's size" "$ITORL" train --run good --resume --set actor.embed=32
case_ "run folder under a file" "$ITORL" train --run good.h5/run "${tiny[@]}"
case_ "export: into a non-empty folder" "$ITORL" export --run good --out nonempty
case_ "suite: negative seed" "$ITORL" suite bad_seeds.json
case_ "suite: unknown task" "$ITORL" suite bad_task.json
case_ "unknown command" "$ITORL" trian
flock locked/.train.lock sleep 30 &
holder=$!
sleep 0.5
case_ "a second train on a run folder in use" "$ITORL" train --run locked --resume --set train.env_steps=160
kill $holder 2>/dev/null
case_ "a checkpoint past the file-size limit (ulimit -f)" bash -c "ulimit -f 60; exec $ITORL train --run good --resume --set train.env_steps=160"
if mkdir -p full && mount -t tmpfs -o size=200k tmpfs full 2>/dev/null; then
  case_ "a full disk (a 200 kB tmpfs)" "$ITORL" train --run full/run "${tiny[@]}" --set train.env_steps=400
fi
python3 -c "print('{\"seed\": ' + '[' * 100000 + ']' * 100000 + '}')" > nested.json
case_ "config file: 100 000 nested brackets" "$ITORL" train --config nested.json --run nested
case_ "ITORL_FAILPOINTS that does not parse" env ITORL_FAILPOINTS=collector.nan_rewrd=3 "$ITORL" train --run fp "${tiny[@]}"
case_ "a NaN reward from the env (failpoint)" env ITORL_FAILPOINTS=collector.nan_reward=100 "$ITORL" train --run nan1 "${tiny[@]}" --set train.env_steps=400
case_ "a NaN loss (failpoint)" env ITORL_FAILPOINTS=replay.nan_reward=25 "$ITORL" train --run nan2 "${tiny[@]}" --set train.env_steps=400 --set train.checkpoint_every=80
left=$(find "$work" -name '*.tmp.*' | wc -l)
echo
echo "$n cases, $failures not as promised; temporary files left anywhere: $left"
[ "$failures" -eq 0 ] && [ "$left" -eq 0 ]
