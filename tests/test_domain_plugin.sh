#!/usr/bin/env bash
# Plugin.DomainBuildsAgainstTheInstalledPackageChecksTrainsAndRenders: installs itorl into a
# temporary prefix, builds examples/point_reach_plugin (a whole domain) against it with
# find_package(itorl), and with the installed itorl: lists it, passes the conformance check,
# generates its demos, trains DAAC on it for a few hundred steps (its actions reach the bounds
# [-2, 2]), evaluates and renders the run, all without a line of the framework changed.
# usage: test_domain_plugin.sh SOURCE_DIR BUILD_DIR
source "$(dirname "$0")/plugin_support.sh"
plugin_setup "$1" "$2" point_reach_plugin libpoint_reach.so

out=$("$itorl" demos --list --plugin "$plugin") || fail "demos --list"
grep -q "point_reach/single" <<<"$out" || { echo "$out"; fail "suite not listed"; }
grep -q "maze/multi/obs/coord" <<<"$out" || { echo "$out"; fail "built-in suites not listed"; }

out=$("$itorl" check --plugin "$plugin" --suite point_reach/single --picture "$tmp/check" 2>&1) ||
  { echo "$out"; fail "conformance check"; }
grep -q "point_reach/single *ok" <<<"$out" || { echo "$out"; fail "check did not pass"; }
[ -s "$tmp/check/point_reach_single.png" ] || fail "no conformance picture"

"$itorl" demos --plugin "$plugin" --suite point_reach/single --preset tiny --out "$tmp/d.h5" \
  >/dev/null || fail "demos"
"$itorl" render --plugin "$plugin" --demos "$tmp/d.h5" --index 0 --replay --out "$tmp/demo.png" \
  >/dev/null || fail "render --demos"
[ -s "$tmp/demo.png" ] || fail "no demo picture"

out=$("$itorl" train --plugin "$plugin" --run "$tmp/run" --set suite.name=point_reach/single \
  --set suite.preset=tiny --set actor.embed=16 --set actor.heads=2 --set actor.encoder_layers=1 \
  --set actor.cross_layers=1 --set actor.feed_forward=16 --set critic.embed=16 \
  --set critic.heads=2 --set critic.encoder_layers=1 --set critic.cross_layers=1 \
  --set critic.feed_forward=16 --set train.envs=4 --set train.env_steps=400 \
  --set train.warmup_steps=200 --set train.eval_every=0 --set sac.batch_size=32 \
  --set replay.min_per_demo=16 --set eval.episodes=4 2>&1) || { echo "$out"; fail "train"; }
grep -q "on point_reach/single" <<<"$out" || { echo "$out"; fail "no parameter line"; }
grep -q "finished at 400 env steps" <<<"$out" || { echo "$out"; fail "did not finish"; }
grep -q "libpoint_reach.so" "$tmp/run/config.json" || fail "plugin not recorded in config.json"
grep -q '"max_force": 2.0' "$tmp/run/config.json" || fail "the domain's section not in config.json"

# A run of a plugin domain evaluates and renders from another folder with no --plugin.
(cd "$tmp" && "$itorl" eval --run "$tmp/run" --episodes 2 >/dev/null) || fail "eval of the run"
(cd "$tmp" && "$itorl" render --run "$tmp/run" --split new_demo --demo 0 --out "$tmp/agent.png" \
  >/dev/null) || fail "render --run"
[ -s "$tmp/agent.png" ] || fail "no agent picture"

# The domain's section is checked like any other: an unknown key names the nearest one.
if err=$("$itorl" demos --plugin "$plugin" --suite point_reach/single --out "$tmp/x.h5" \
  --set point_reach.max_forse=3 2>&1); then fail "unknown key accepted"; fi
grep -q "point_reach.max_force" <<<"$err" || { echo "$err"; fail "no nearest-key hint"; }
echo "domain plugin test passed"
