"""itorl from Python: imitator learning's envs, demo files, trained imitators and training.

    import itorl
    env = itorl.make("maze/single/noobs/coord", preset="small")
    obs, info = env.reset(seed=0)
    demo = env.demo                        # the demonstration of this episode's task
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    envs = itorl.make_vec("maze/single/noobs/coord", 16, threads=2, preset="small")
    imitator = itorl.Imitator("runs/daac")  # a run folder or an `itorl export` folder
    imitator.reset(demo)
    action = imitator.act(obs)

The envs, the stepping and the networks are C++ (itorl's own); Python sees NumPy arrays.
Errors are itorl.Error, with the message the command line would print.
"""

from . import spaces
from ._itorl import (
    Env,
    Error,
    Imitator,
    VecEnv,
    make,
    make_vec,
    read_demos,
    suites,
    train,
    write_demos,
)

__all__ = [
    "Env",
    "Error",
    "Imitator",
    "VecEnv",
    "make",
    "make_vec",
    "read_demos",
    "spaces",
    "suites",
    "train",
    "write_demos",
]
