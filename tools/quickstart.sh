#!/usr/bin/env bash
# Sets up, builds, and runs the main job: generate a small single-map demo-navigation suite,
# train DAAC on it for a bounded time (15 minutes on one core by default: the config's threads 1,
# one process), evaluate on seen and new demos, draw the agent on six demos it never saw (a grid
# of the evaluation's episodes) and one with its attention map, plot the curves.
#   ITORL_QUICKSTART_MINUTES=3 tools/quickstart.sh    # a shorter run
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
build=${ITORL_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"${ITORL_JOBS:-2}" --target itorl
itorl="$build/tools/itorl"
run=${ITORL_QUICKSTART_RUN:-runs/quickstart}
minutes=${ITORL_QUICKSTART_MINUTES:-15}

# An earlier quickstart run is continued for as long again (its time budget lifted, this sitting
# bounded); remove the folder (or set ITORL_QUICKSTART_RUN) to start over. A new run's budget is
# the minutes given: it ends with a final evaluation.
if [ -f "$run/checkpoints/latest.pt" ]; then
  "$itorl" train --run "$run" --resume --minutes "$minutes" --set train.max_minutes=0
else
  "$itorl" train --config benchmarks/configs/quickstart.json --run "$run" \
    --set train.max_minutes="$minutes"
fi
"$itorl" eval --run "$run"
"$itorl" plot --run "$run"   # creates $run/plots/
# Six of the evaluation's episodes on demos the agent never saw, spread evenly over them, each
# with its outcome (the headline picture: it shows the success rate); one of them with its
# attention map; and six on the demos it trained on.
"$itorl" render --run "$run" --split new_demo --grid 6 --out "$run/plots/new_demo_grid.png"
"$itorl" render --run "$run" --split new_demo --demo 0 --out "$run/plots/new_demo0.png" --attention "$run/plots/new_demo0_attention.png"
"$itorl" render --run "$run" --split seen --grid 6 --out "$run/plots/seen_grid.png"
echo
echo "run folder: $run (config.json, metrics.csv, eval/, checkpoints/)"
echo "pictures:   $run/plots/ (new_demo_grid.png, success.png, losses.png, new_demo0.png, new_demo0_attention.png, seen_grid.png)"
