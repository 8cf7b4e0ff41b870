#!/usr/bin/env bash
# Report.*: `itorl report` on a tiny trained DAAC run and a tiny study (itorl suite).
#   page:    the run's page is self-contained, its ids unique, its table final.json
#            (check_report.py);
#   study:   the study's page: its table is table.csv with the paper's values, its table at
#            equal env steps table_steps.csv, both curves (minutes, env steps), every run's
#            page linked and written;
#   browser: headless Chromium loads both from disk; each screenshot is of the window's size
#            and not blank, and the DOM it built passes the same checks. Skipped (exit 77)
#            without Chromium (tools/setup.sh installs it with ITORL_WITH_BROWSER=1).
# usage: test_report.sh page|study|browser ITORL SOURCE_DIR
set -euo pipefail
mode=$1
itorl=$(realpath "$2")
src=$3
fail() { echo "test_report.sh: $*" >&2; exit 1; }
browser=""
if [ "$mode" = browser ]; then
  browser=$(command -v chromium || command -v chromium-browser || true)
  [ -n "$browser" ] || { echo "skipped: no chromium (ITORL_WITH_BROWSER=1 tools/setup.sh installs it)"; exit 77; }
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
check="/usr/bin/python3 $src/tests/report/check_report.py"
study() {  # a tiny study: DAAC and TRANS-BC on one task, one seed
  cat >"$tmp/study.json" <<JSON
{"name": "tiny", "out": "$tmp/study", "methods": ["daac", "trans_bc"],
 "tasks": ["maze/single/noobs/coord"], "seeds": [1], "parallel": 2,
 "config": {"suite": {"preset": "tiny"}, "threads": 1,
            "train": {"envs": 4, "warmup_steps": 40, "env_steps": 160, "eval_every": 80},
            "eval": {"episodes": 2, "envs": 2}, "sac": {"batch_size": 40}},
 "method_config": {
   "daac": {"actor": {"embed": 16, "heads": 2, "encoder_layers": 1, "cross_layers": 1},
            "critic": {"embed": 16, "heads": 2, "encoder_layers": 1, "cross_layers": 1}},
   "trans_bc": {"actor": {"embed": 16, "heads": 2, "encoder_layers": 1, "decoder_layers": 1}}}}
JSON
  "$itorl" suite "$tmp/study.json" >"$tmp/suite.log" 2>&1 || { cat "$tmp/suite.log"; fail "suite"; }
  "$itorl" report --study "$tmp/study" --episodes 1 >"$tmp/study_report.log" 2>&1 ||
    { cat "$tmp/study_report.log"; fail "report --study"; }
  tail -n 1 "$tmp/study_report.log"
}
if [ "$mode" = study ]; then
  study
  $check "$tmp/study/report.html" "$tmp/study" --study --svgs 2 --paper "$src/data/paper/tables.json"
  [ -f "$tmp/study/maze_single_noobs_coord/daac/seed1/report.html" ] || fail "no run page"
  if err=$("$itorl" report --study "$tmp/study/maze_single_noobs_coord" 2>&1); then
    fail "a folder without table.csv was reported"
  fi
  grep -q "error: .*table.csv" <<<"$err" || { echo "$err"; fail "no named error"; }
  echo "report study test passed"
  exit 0
fi
"$itorl" train --run "$tmp/run" --set suite.preset=tiny --set threads=1 --set train.envs=4 \
  --set train.warmup_steps=40 --set train.env_steps=240 --set train.eval_every=80 \
  --set eval.episodes=4 --set sac.batch_size=40 --set actor.embed=16 --set actor.heads=2 \
  --set actor.cross_layers=1 --set actor.encoder_layers=1 --set critic.embed=16 \
  --set critic.heads=2 --set critic.cross_layers=1 --set critic.encoder_layers=1 \
  >"$tmp/train.log" 2>&1 || { cat "$tmp/train.log"; fail "train"; }
"$itorl" report --run "$tmp/run" --episodes 2 >"$tmp/report.log" 2>&1 || { cat "$tmp/report.log"; fail "report"; }
cat "$tmp/report.log"
page=$tmp/run/report.html
[ -z "$(ls -A "$tmp/run" | grep '^\.report\.')" ] || fail "the report's scratch folder was left behind"
# success and losses, then two episodes with their attention maps: 6 pictures
if [ "$mode" = page ]; then
  $check "$page" "$tmp/run" --svgs 6
  # A committed run (a suite's keep_policy): policy/ kept, no checkpoints and no demos.h5. The
  # episodes are drawn from the kept policy on demos made again, checked against its digest.
  "$itorl" export --run "$tmp/run" --out "$tmp/run/policy" >"$tmp/export.log" 2>&1 ||
    { cat "$tmp/export.log"; fail "export"; }
  rm -rf "$tmp/run/checkpoints" "$tmp/run/demos.h5" "$page"
  "$itorl" report --run "$tmp/run" --episodes 2 >"$tmp/report2.log" 2>&1 ||
    { cat "$tmp/report2.log"; fail "report on a run with only its kept policy"; }
  grep -q "generating them again" "$tmp/report2.log" || { cat "$tmp/report2.log"; fail "demos not made again"; }
  grep -q "as the kept policy records" "$tmp/report2.log" || { cat "$tmp/report2.log"; fail "digest not checked"; }
  grep -q "kept policy (policy/) from" "$page" || fail "the episodes do not say they are the kept policy's"
  $check "$page" "$tmp/run" --svgs 6
  # Neither checkpoint nor policy: the page says so and has no episodes.
  rm -rf "$tmp/run/policy"
  "$itorl" report --run "$tmp/run" --episodes 2 >"$tmp/report3.log" 2>&1 ||
    { cat "$tmp/report3.log"; fail "report on a run with no networks"; }
  grep -q "no kept policy (policy/): no" "$page" || fail "no word on the missing policy"
  if grep -q "<h2>Episodes on" "$page"; then fail "episodes drawn without a policy"; fi
  # Bad input: a folder that is not a run.
  if err=$("$itorl" report --run "$tmp" 2>&1); then fail "a folder without config.json was reported"; fi
  grep -q "error: .*config.json" <<<"$err" || { echo "$err"; fail "no named error"; }
  echo "report page test passed"
  exit 0
fi
cd "$tmp"
shot() {  # PAGE NAME: a screenshot and the DOM of PAGE
  "$browser" --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1200,900 \
    --screenshot="$tmp/$2.png" "file://$1" >/dev/null 2>"$tmp/chromium.log" ||
    { cat "$tmp/chromium.log"; fail "chromium --screenshot $1"; }
  "$browser" --headless --no-sandbox --disable-gpu --dump-dom "file://$1" >"$tmp/$2.html" \
    2>>"$tmp/chromium.log" || { cat "$tmp/chromium.log"; fail "chromium --dump-dom $1"; }
  /usr/bin/python3 - "$tmp/$2.png" <<'PY'
import struct, sys, zlib
data = open(sys.argv[1], "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n", "the screenshot is not a PNG"
w, h = struct.unpack(">II", data[16:24])
assert (w, h) == (1200, 900), f"screenshot {w}x{h}, the window 1200x900"
# Non-blank: the decoded pixels are not all one colour.
at, raw = 8, b""
while at < len(data):
    n, kind = struct.unpack(">I4s", data[at:at + 8])
    if kind == b"IDAT":
        raw += data[at + 8:at + 8 + n]
    at += 12 + n
pixels = zlib.decompress(raw)
assert len(set(pixels[1:len(pixels):97])) > 8, "the screenshot is blank"
print(f"{sys.argv[1]}: {w}x{h}, not blank")
PY
}
shot "$page" run_dom
$check "$tmp/run_dom.html" "$tmp/run" --svgs 6
study
shot "$tmp/study/report.html" study_dom
$check "$tmp/study_dom.html" "$tmp/study" --study --svgs 2 --paper "$src/data/paper/tables.json"
echo "report browser test passed"
