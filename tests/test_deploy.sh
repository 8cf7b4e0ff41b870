#!/usr/bin/env bash
# Deploy.BuildsAgainstTheInstalledPackageAndReproducesItorlEval: installs itorl into a temporary
# prefix, builds examples/deploy (itorl::Imitator) against it with find_package(itorl), trains a
# tiny DAAC run, and checks that the program's success on the run's seen demos is exactly
# `itorl eval`'s (eval.envs 1: both act on one row at a time); then runs it on demos of maps
# the run never saw, and on an exported policy.
# usage: test_deploy.sh SOURCE_DIR BUILD_DIR
source "$(dirname "$0")/plugin_support.sh"
plugin_setup "$1" "$2" deploy deploy
deploy=$plugin

"$itorl" train --run "$tmp/run" --set suite.preset=tiny --set threads=1 --set train.envs=4 \
  --set train.warmup_steps=40 --set train.env_steps=400 --set train.eval_every=0 \
  --set eval.episodes=100 --set eval.envs=1 --set sac.batch_size=40 --set actor.embed=16 \
  --set actor.heads=2 --set actor.cross_layers=1 --set actor.encoder_layers=1 \
  --set critic.embed=16 --set critic.heads=2 --set critic.cross_layers=1 \
  --set critic.encoder_layers=1 >"$tmp/train.log" 2>&1 || { cat "$tmp/train.log"; fail "train"; }

out=$("$deploy" "$tmp/run" "$tmp/run/demos.h5" --split seen 2>&1) || { echo "$out"; fail "deploy"; }
echo "$out"
mine=$(sed -n 's/.*success \([0-9.]*\), mean length \([0-9.]*\).*/\1 \2/p' <<<"$out")
# The program starts each episode at its demo's start: itorl eval likewise (the maze's
# evaluation default offsets the starts, eval.start_offset 0.1).
ev=$("$itorl" eval --run "$tmp/run" --split seen --start-offset 0 2>&1) || { echo "$ev"; fail "eval"; }
theirs=$(sed -n 's/.*seen *success \([0-9.]*\) .*mean length \([0-9.]*\)).*/\1 \2/p' <<<"$ev")
[ -n "$mine" ] && [ "$mine" = "$theirs" ] ||
  { echo "$ev"; fail "deploy gives '$mine', itorl eval '$theirs' (success, mean length)"; }

# Demos of maps it never saw (another seed), and the same policy exported.
"$itorl" demos --suite maze/single/noobs/coord --preset tiny --set seed=77 \
  --out "$tmp/unseen.h5" >/dev/null || fail "demos"
"$deploy" "$tmp/run" "$tmp/unseen.h5" --episodes 4 | grep -q "of 4 episodes reached" ||
  fail "deploy on unseen demos"
exported=$("$itorl" export --run "$tmp/run" --out "$tmp/policy") || fail "export"
# A maze DAAC policy is not Pusher's expert: the message offers that to a sac Pusher policy only.
grep -q "itorl::Imitator loads it" <<<"$exported" || { echo "$exported"; fail "export message"; }
if grep -q "pusher_expert" <<<"$exported"; then fail "export offers a maze policy as Pusher's expert"; fi
"$deploy" "$tmp/policy" "$tmp/unseen.h5" --episodes 4 | grep -q "of 4 episodes reached" ||
  fail "deploy of an exported policy"
# A demo file of another domain is refused with a named error.
"$itorl" demos --suite control/reacher --preset tiny --out "$tmp/arm.h5" >/dev/null || fail "demos"
if err=$("$deploy" "$tmp/run" "$tmp/arm.h5" 2>&1); then fail "another domain's demos accepted"; fi
grep -q "deploy: error: .*demo" <<<"$err" || { echo "$err"; fail "no named error"; }
# The Python package from the install (when the build has the module): the same imitator, from
# Python, on the run's first seen demo, and an env made as the README shows.
site="$tmp/prefix/lib/python3/dist-packages"
if [ -f "$site/itorl/__init__.py" ]; then
  py=$(PYTHONPATH="$site" /usr/bin/python3 -c "
import itorl, numpy as np
env = itorl.make('maze/single/noobs/coord', preset='small')
obs, info = env.reset(seed=0)
imitator = itorl.Imitator('$tmp/run')
demo = itorl.read_demos('$tmp/run/demos.h5')['train'][0]
imitator.reset(demo)
a = imitator.act(demo['observations'][0])
assert a.shape == (2,) and np.all(np.isfinite(a)), a
print('python from the install:', itorl.__file__)
" 2>&1) || { echo "$py"; fail "the installed Python package"; }
  grep -q "python from the install: $site/itorl/__init__.py" <<<"$py" || { echo "$py"; fail "not the installed package"; }
  echo "$py"
else
  echo "no Python package installed (the build has no Python module): its check skipped"
fi
echo "deploy test passed"
