# The Python module's tests (pytest). ctest runs them with PYTHONPATH=<build>/python; by hand:
#   PYTHONPATH=build/python /usr/bin/python3 -m pytest -q tests/python
import os

import pytest

import itorl

# Every suite at its smallest preset: the built-in domains' "tiny".
SUITES = itorl.suites()


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """One tiny DAAC run on the maze trained through itorl.train, with the evaluations it showed."""
    run = str(tmp_path_factory.mktemp("runs") / "daac")
    seen = []
    result = itorl.train(TINY_TRAINING, run, callback=lambda e: seen.append(e))
    return run, result, seen


TINY_TRAINING = {
    "suite.name": "maze/single/obs/coord",
    "suite.preset": "tiny",
    "threads": 1,
    "train": {"envs": 4, "warmup_steps": 40, "env_steps": 160, "eval_every": 80,
              "checkpoint_every": 0},
    "eval": {"episodes": 3, "envs": 3},
    "actor": {"embed": 16, "heads": 2, "encoder_layers": 1, "cross_layers": 1, "feed_forward": 16},
    "critic": {"embed": 16, "heads": 2, "encoder_layers": 1, "cross_layers": 1,
               "feed_forward": 16, "hidden": 16},
    "sac.batch_size": 40,
    "replay.min_per_demo": 64,
}
