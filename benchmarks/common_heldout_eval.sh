#!/bin/bash
# Issue 45, item 6: every policy judged on one held-out set. A suite draws demo i from stream i,
# so a file generated with 960 training demos holds 400 held-out demos (streams 960-1359) that no
# run with 960 or fewer training demos (of the same seed) trained on. Evaluates the given runs on
# them, with the demo shifted for the last, and both floors (track by features and by
# observation). Run from the repository root after the runs; about a minute on 2 cores.
#
#   benchmarks/common_heldout_eval.sh manip/grasp small runs/i45_grasp_fix3 runs/i45_grasp_demos240 runs/i45_grasp_demos960
#   benchmarks/common_heldout_eval.sh control/reacher paper runs/i45_reacher_fix1 runs/i45_reacher_demos240
set -euo pipefail
[ $# -ge 3 ] || { echo "usage: $0 SUITE PRESET RUN..." >&2; exit 2; }
suite=$1 preset=$2
shift 2
itorl=${ITORL:-build/tools/itorl}
name=$(echo "$suite" | tr / _)
demos=runs/common_${name}_960_400.h5
[ -f "$demos" ] || "$itorl" demos --suite "$suite" --preset "$preset" --set seed=1 \
  --set suite.train_demos_per_map=960 --set suite.new_demos_per_map=400 --out "$demos"
for run in "$@"; do
  "$itorl" eval --run "$run" --demos "$demos" --split new_demo --episodes 400 --threads 2 \
    --out "$run/eval_common400.json" | tail -2
done
last=${*: -1}
"$itorl" eval --run "$last" --demos "$demos" --split new_demo --episodes 400 --threads 2 \
  --demo-shift 1 --out "$last/eval_common400_shift.json" | tail -2
for match in features observation; do
  out=runs/track_${name}_common_$match
  rm -rf "$out"
  "$itorl" train --set suite.name="$suite" --set suite.preset="$preset" --set seed=1 --set threads=2 \
    --set method=track --set track.match=$match --set demos="$PWD/$demos" --set eval.episodes=400 \
    --run "$out" | tail -2
done
