#!/usr/bin/env bash
# Sets up, builds, and runs the main job. For now (no learning yet): generate the demos of a small
# demo-navigation suite with obstacles, summarise them, and draw a few, one of them with the
# obstacles of an execution episode and the demo's actions replayed into them.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
build=${ITORL_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"${ITORL_JOBS:-2}" --target itorl
itorl="$build/tools/itorl"
out=${ITORL_QUICKSTART_DIR:-runs/quickstart}
mkdir -p "$out"

"$itorl" demos --suite maze/single/obs/coord --preset small --out "$out/demos.h5"
"$itorl" info "$out/demos.h5" >/dev/null
for i in 0 1 2; do
  "$itorl" render --demos "$out/demos.h5" --index "$i" --out "$out/demo$i.png"
done
# An execution episode: obstacles drawn along demo 3 (the first episode seed that places some),
# and the demo's actions replayed into them in red.
for seed in $(seq 1 50); do
  line=$("$itorl" render --demos "$out/demos.h5" --index 3 --obstacles "$seed" --replay --out "$out/demo3_obstacles.png")
  case "$line" in *"(0 obstacles)"*) ;; *) echo "$line (episode seed $seed)"; break ;; esac
done
echo
echo "demos:    $out/demos.h5   (itorl info $out/demos.h5)"
echo "pictures: $out/demo0.png $out/demo1.png $out/demo2.png $out/demo3_obstacles.png"
