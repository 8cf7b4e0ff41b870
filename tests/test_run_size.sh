#!/usr/bin/env bash
# RunSize.TinyTrainsInAboutAMinuteWithAnEtaWithin30PercentOfTheTruth: `itorl train --set
# suite.preset=tiny` (nothing else set: the preset's networks, data and budget) on the default
# suite finishes within 2 minutes, and every ETA it prints after the first 10 % of its steps
# is within 30 % of the time training actually took from there (ctest runs it alone:
# RUN_SERIAL, so the rate it measures is its own).
# usage: test_run_size.sh ITORL
set -euo pipefail
itorl=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "test_run_size.sh: $*" >&2; exit 1; }
now() { date +%s.%N; }

start=$(now)
# Each line of output stamped with the time it arrived (the progress lines come every 2 s).
status=0
"$itorl" train --run "$tmp/run" --set suite.preset=tiny 2>&1 |
  while IFS= read -r line; do printf '%s %s\n' "$(now)" "$line"; done >"$tmp/log" || status=$?
end=$(now)
[ "$status" -eq 0 ] || { cat "$tmp/log"; fail "train exited with $status"; }
[ -f "$tmp/run/final.json" ] || { cat "$tmp/log"; fail "no final.json"; }
total=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.0f", b - a }')
echo "tiny run: ${total} s in all"
[ "$total" -le 120 ] || { cat "$tmp/log"; fail "the tiny run took ${total} s (about a minute expected)"; }

# The progress lines: "<time> train  k/N steps  p%  r steps/s  ETA 1m05s ...", the last one
# (the finish line, "(m:ss)" at its end) marks the end of training.
awk '
  function seconds(eta,   m, s) {  # 1h02m, 3m05s, 41s
    if (eta ~ /h/) { split(eta, p, "h"); sub("m", "", p[2]); return p[1] * 3600 + p[2] * 60 }
    if (eta ~ /m/) { split(eta, p, "m"); sub("s", "", p[2]); return p[1] * 60 + p[2] }
    sub("s", "", eta); return eta + 0
  }
  $2 == "train" && $5 ~ /%$/ {
    n++; t[n] = $1; pct[n] = $5 + 0
    for (i = 7; i <= NF; i++) if ($i == "ETA") eta[n] = $(i + 1)
  }
  END {
    if (n < 3) { print "fewer than 3 progress lines"; exit 1 }
    done_at = t[n]; checked = 0; bad = 0
    for (i = 1; i < n; i++) {
      if (pct[i] < 10 || eta[i] == "?") continue
      truth = done_at - t[i]; guess = seconds(eta[i]); checked++
      err = (guess - truth) / truth
      printf "at %5.1f%%: ETA %6.1f s, took %6.1f s (%+.0f %%)\n", pct[i], guess, truth, 100 * err
      if (truth > 4 && (err > 0.3 || err < -0.3)) bad++
    }
    if (checked == 0) { print "no ETA after the first 10 %"; exit 1 }
    exit bad > 0
  }' "$tmp/log" || { cat "$tmp/log"; fail "an ETA was more than 30 % off"; }
