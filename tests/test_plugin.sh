#!/usr/bin/env bash
# Plugin.BuildsAgainstTheInstalledPackageLoadsAndTrains: installs itorl into a temporary prefix,
# builds examples/mean_pool_plugin against it with find_package(itorl), trains the plugin's
# architecture for a few updates with the installed itorl, then evaluates the run (which must
# find the plugin from the run's own config.json).
# usage: test_plugin.sh SOURCE_DIR BUILD_DIR
source "$(dirname "$0")/plugin_support.sh"
plugin_setup "$1" "$2" mean_pool_plugin libmean_pool.so

out=$("$itorl" train --plugin "$plugin" --run "$tmp/run" --set suite.preset=tiny \
  --set actor.arch=mean_pool --set critic.arch=mean_pool --set actor.hidden=32 \
  --set train.env_steps=400 --set train.warmup_steps=200 --set train.eval_every=0 \
  --set sac.batch_size=32 --set eval.episodes=2 2>&1) || { echo "$out"; fail "train"; }
grep -q "mean_pool actor [0-9]* parameters" <<<"$out" || { echo "$out"; fail "no parameter line"; }
grep -q "finished at 400 env steps" <<<"$out" || { echo "$out"; fail "did not finish"; }
grep -q "libmean_pool.so" "$tmp/run/config.json" || fail "plugin not recorded in config.json"
grep -q '"hidden": 32' "$tmp/run/config.json" || fail "plugin options not in config.json"
# At preset tiny the plugin's registered tiny size fills what was not set (the critic's embed).
python3 -c 'import json, sys
c = json.load(open(sys.argv[1]))
sys.exit(0 if c["critic"]["embed"] == 16 and c["actor"]["embed"] == 16 else 1)' \
  "$tmp/run/config.json" || fail "the plugin's tiny size was not applied"

# A run of a plugin architecture evaluates from another directory with no --plugin.
(cd "$tmp" && "$itorl" eval --run "$tmp/run" --episodes 2 >/dev/null) || fail "eval of the plugin run"

# An option the plugin does not have is refused, naming the nearest key.
if err=$("$itorl" train --plugin "$plugin" --run "$tmp/bad" --set actor.arch=mean_pool \
  --set critic.arch=mean_pool --set actor.hiden=3 2>&1); then fail "unknown key accepted"; fi
grep -q "actor.hidden" <<<"$err" || { echo "$err"; fail "no nearest-key hint"; }
echo "plugin test passed"
