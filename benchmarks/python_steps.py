"""Env steps per second from Python against the same env stepped from C++ (issue 49).

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python_steps.py [--rounds 5]

For each suite: one env stepped from Python (env.step in a Python loop, a reset after each
episode) against the same env stepping the same actions in a C++ loop (env._step_many); then
a vector env of --envs envs on --threads threads stepped from Python (vec.step) against
vec._step_many. Each round runs the pairs interleaved; the table gives the median and the best
of the rounds in env steps per second, and Python's share of C++'s median rate (1.0: no
overhead). Run it alone on the machine.
"""

import argparse
import statistics
import time

import numpy as np

import itorl


def single_python(env, actions):
    env.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - start


def single_cpp(env, actions):
    env.reset(seed=0)
    return env._step_many(actions)


def vec_python(vec, actions):
    vec.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        vec.step(a)
    return time.perf_counter() - start


def vec_cpp(vec, actions):
    vec.reset(seed=0)
    return vec._step_many(actions)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--steps", type=int, default=20000, help="single-env steps per round")
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--suites", default="maze/single/obs/coord,manip/grasp,control/reacher")
    args = p.parse_args()
    rng = np.random.default_rng(0)
    print(f"| suite | stepping | Python steps/s (median, best) | C++ steps/s (median, best) | Python / C++ |")
    print("|---|---|---|---|---|")
    for suite in args.suites.split(","):
        env = itorl.make(suite, preset="tiny")
        vec = itorl.make_vec(suite, args.envs, threads=args.threads, preset="tiny")
        A = env.action_space.shape[0]
        lo, hi = env.action_space.low, env.action_space.high
        single = rng.uniform(lo, hi, size=(args.steps, A)).astype(np.float32)
        batched = rng.uniform(lo, hi, size=(args.steps // args.envs, args.envs, A)).astype(np.float32)
        rates = {k: [] for k in ("sp", "sc", "vp", "vc")}
        for _ in range(args.rounds):
            rates["sp"].append(len(single) / single_python(env, single))
            rates["sc"].append(len(single) / single_cpp(env, single))
            rates["vp"].append(batched.shape[0] * args.envs / vec_python(vec, batched))
            rates["vc"].append(batched.shape[0] * args.envs / vec_cpp(vec, batched))
        for label, py_key, cpp_key in (
            ("one env", "sp", "sc"),
            (f"{args.envs} envs, {args.threads} threads", "vp", "vc"),
        ):
            py, cpp = rates[py_key], rates[cpp_key]
            print(
                f"| {suite} | {label} | {statistics.median(py):,.0f} ({max(py):,.0f}) | "
                f"{statistics.median(cpp):,.0f} ({max(cpp):,.0f}) | "
                f"{statistics.median(py) / statistics.median(cpp):.2f} |"
            )


if __name__ == "__main__":
    main()
