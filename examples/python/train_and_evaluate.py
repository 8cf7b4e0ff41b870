"""Train an imitator from Python, hand it demos it never saw, and plot how it did.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/train_and_evaluate.py [RUN_DIR]

1. itorl.train: DAAC on the coordinate maze at preset tiny (about a minute on one core), its
   callback printing each evaluation as it comes.
2. A new demo file: the same suite's demos made from another seed, written with
   itorl.write_demos (a file recorded elsewhere is written the same way).
3. itorl.Imitator on each of those demos, one episode each in a batched env (itorl.make_vec):
   the imitator gets each env's demo and acts for all envs in one call.
4. A plot of the success per demo against its length (matplotlib, if it is installed).
"""

import os
import sys

import numpy as np

import itorl

SUITE = "maze/single/obs/coord"
run = sys.argv[1] if len(sys.argv) > 1 else "runs/python_example"

# 1. Train (or finish an earlier sitting of) the run.
config = {"suite.name": SUITE, "suite.preset": "tiny", "threads": 1}
resume = os.path.exists(os.path.join(run, "checkpoints", "latest.pt"))
result = itorl.train(
    None if resume else config,
    run,
    callback=lambda e: print(f"  evaluation at {e['env_steps']} env steps: "
                             f"seen {e['seen']['success']:.2f}, new_demo {e['new_demo']['success']:.2f}"),
    resume=resume,
)
print(f"{run}: finished={result['finished']} at {result['env_steps']} env steps")

# 2. Demos of tasks the run never trained on: the suite's demos from another seed.
new = itorl.make(SUITE, preset="tiny", seed=99).demos
demo_file = os.path.join(run, "other_seed_demos.h5")
itorl.write_demos(demo_file, new["spec"], new)
demos = itorl.read_demos(demo_file)["train"]
print(f"{demo_file}: {len(demos)} demos")

# 3. One episode per demo, all envs at once: env i on demo i, the imitator handed each env's
#    demo and acting for every env in one call.
vec = itorl.make_vec(SUITE, len(demos), threads=2, demos=demo_file)
observations, _ = vec.reset(seed=0, options={"demo": list(range(len(demos)))})
imitator = itorl.Imitator(run)
imitator.reset([vec.demo(i) for i in range(len(demos))])
done = np.zeros(len(demos), bool)
outcome = [""] * len(demos)
while not done.all():
    observations, _, terminated, truncated, info = vec.step(imitator.act(observations))
    for i in np.flatnonzero((terminated | truncated) & ~done):
        done[i], outcome[i] = True, vec.outcome(i)
success = np.array([o == "success" for o in outcome])
lengths = np.array([d["actions"].shape[0] for d in demos])
print(f"new demos: success {success.mean():.2f} over {len(success)} episodes "
      f"({', '.join(f'{o}: {outcome.count(o)}' for o in sorted(set(outcome)))})")

# 4. A picture, if matplotlib is there.
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot")
else:
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.scatter(lengths, success + np.random.default_rng(0).uniform(-0.05, 0.05, len(success)))
    ax.set_xlabel("demo length T")
    ax.set_ylabel("success (jittered)")
    ax.set_title(f"{SUITE}: the imitator on demos of another seed")
    out = os.path.join(run, "new_demos.png")
    fig.tight_layout()
    fig.savefig(out)
    print(f"wrote {out}")
