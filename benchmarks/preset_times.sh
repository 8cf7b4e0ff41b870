#!/usr/bin/env bash
# How long `itorl train --set suite.preset=P` takes with nothing else set (the preset's data,
# networks and budget), on every built-in suite or the ones given: wall time in all (demos,
# training, evaluations), env steps, updates and the final evaluation. Run it alone on the
# machine: the times are what the presets promise ("tiny": about a minute on one core).
# usage: benchmarks/preset_times.sh [--preset P] [--itorl BIN] [SUITE...]
set -euo pipefail
preset=tiny
itorl=build/tools/itorl
while [ $# -gt 0 ]; do
  case $1 in
    --preset) preset=$2; shift 2 ;;
    --itorl) itorl=$2; shift 2 ;;
    *) break ;;
  esac
done
suites=("$@")
if [ ${#suites[@]} -eq 0 ]; then
  # Every registered suite: the "  <name>  <description>" lines of `itorl demos --list`.
  mapfile -t suites < <("$itorl" demos --list | awk '$1 ~ /^[a-z_]+\/[a-z_\/]+$/ { print $1 }')
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '| suite | preset | wall s | env steps | updates | final evaluation |\n'
printf '|---|---|---|---|---|---|\n'
for suite in "${suites[@]}"; do
  run="$tmp/${suite//\//_}"
  start=$(date +%s.%N)
  if ! "$itorl" train --run "$run" --set suite.name="$suite" --set suite.preset="$preset" \
    >"$run.log" 2>&1; then
    echo "| $suite | $preset | failed (its log's end below) | | | |"
    tail -5 "$run.log"
    continue
  fi
  end=$(date +%s.%N)
  wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.0f", b - a }')
  # The last metrics row's env steps and updates; final.json's success per split.
  read -r steps updates < <(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    { s = $c["env_steps"]; u = $c["updates"] } END { print s, u }' "$run/metrics.csv")
  final=$(python3 -c 'import json, sys
f = json.load(open(sys.argv[1]))
print(", ".join("%s %.2f" % (k, v["success"]) for k, v in f.items()
                if isinstance(v, dict) and "success" in v))' "$run/final.json" || echo "?")
  echo "| $suite | $preset | $wall | $steps | $updates | $final |"
done
