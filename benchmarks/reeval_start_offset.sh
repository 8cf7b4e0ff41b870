#!/bin/bash
# Issue 46: the committed maze runs again under the public reference's evaluation protocol (every
# episode starts U(±0.1) per axis from its demo's start, eval.start_offset 0.1), from the policy
# each keeps (policy/) and its demos made again from its config. Writes RUN/eval_offset0.1.json
# beside the run's own final.json (offset 0), and, for each study task, both floors at the same
# protocol into STUDY/<task>/track{,_observation}_offset0.1/. Seconds to a minute per run;
# evaluations are deterministic, so this may run beside a build.
#
#   benchmarks/reeval_start_offset.sh benchmarks/results/heldout_combined benchmarks/results/ablations_small
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 STUDY_FOLDER..." >&2; exit 2; }
itorl=${ITORL:-build/tools/itorl}
offset=${OFFSET:-0.1}
for study in "$@"; do
  for policy in $(find "$study" -path '*/policy/policy.json' | sort); do
    run=$(dirname "$(dirname "$policy")")
    case "$run" in */maze_*) ;; *) continue ;; esac
    out="$run/eval_offset$offset.json"
    if [ -f "$out" ]; then echo "kept $out"; continue; fi
    echo "== $run"
    "$itorl" eval --run "$run" --start-offset "$offset" --threads 2 --out "$out" | tail -4
  done
  # The floors, per task, on the demos of that task's first kept run (its config and seed).
  for task_dir in "$study"/maze_*; do
    [ -d "$task_dir" ] || continue
    first=$(find "$task_dir" -path '*/policy/policy.json' | sort | head -1)
    [ -n "$first" ] || continue
    run=$(dirname "$(dirname "$first")")
    # `itorl eval` above made the run's demos again into its demos.h5.
    read -r suite preset episodes seed < <(python3 -c "import json,sys; c=json.load(open(sys.argv[1])); \
print(c['suite']['name'], c['suite']['preset'], c['eval']['episodes'], c['seed'])" "$run/config.json")
    demos=$(realpath "$run/demos.h5")
    for match in features observation; do
      name=track$([ $match = observation ] && echo _observation || true)_offset$offset
      dest="$task_dir/$name"
      if [ -f "$dest/final.json" ]; then echo "kept $dest"; continue; fi
      rm -rf "$dest"
      "$itorl" train --set method=track --set track.match=$match --set suite.name="$suite" \
        --set suite.preset="$preset" --set demos="$demos" --set seed="$seed" --set eval.episodes="$episodes" \
        --set eval.start_offset="$offset" --set threads=2 --run "$dest" | tail -4
      rm -f "$dest/demos.h5"
    done
  done
done
