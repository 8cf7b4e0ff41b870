# A short training from Python, and the imitator it leaves acting as the actor inside itorl.
import os

import numpy as np
import pytest

import itorl
from conftest import TINY_TRAINING


def test_a_short_training_runs_and_shows_each_evaluation(tiny_run):
    run, result, seen = tiny_run
    assert result["finished"] and result["env_steps"] >= 160
    assert [e["env_steps"] for e in seen] == [80, 160]
    assert seen[-1] == result["evaluation"]
    assert 0.0 <= result["evaluation"]["seen"]["success"] <= 1.0
    assert os.path.exists(os.path.join(run, "final.json"))


def test_the_imitator_acts_as_the_actor_inside_itorl(tiny_run):
    run, _, _ = tiny_run
    demos = itorl.read_demos(os.path.join(run, "demos.h5"))
    imitator = itorl.Imitator(run)
    assert imitator.suite == "maze/single/obs/coord" and imitator.env_steps >= 160
    demo = demos["new_demo"][0]
    imitator.reset(demo)
    obs = demo["observations"]
    inside = itorl._itorl._actor_actions(run, demo, obs)
    batch = imitator.act(obs)
    assert batch.shape == (obs.shape[0], imitator.action_dim)
    np.testing.assert_allclose(batch, inside, atol=1e-5)
    for t in range(0, obs.shape[0], 3):
        np.testing.assert_allclose(imitator.act(obs[t]), inside[t], atol=1e-5)
    # One demo per row.
    rows = [demos["train"][k] for k in range(3)]
    imitator.reset(rows)
    firsts = np.stack([d["observations"][0] for d in rows])
    each = imitator.act(firsts)
    for k, d in enumerate(rows):
        np.testing.assert_allclose(each[k], itorl._itorl._actor_actions(run, d, firsts[k:k + 1])[0],
                                   atol=1e-5)
    with pytest.raises(itorl.Error, match="observation"):
        imitator.act(np.zeros((3, 4), np.float32))


def test_the_imitator_drives_a_python_env_on_a_new_demo(tiny_run):
    run, _, _ = tiny_run
    env = itorl.make("maze/single/obs/coord", demos=os.path.join(run, "demos.h5"))
    imitator = itorl.Imitator(run)
    obs, info = env.reset(seed=0, options={"split": "new_demo"})
    imitator.reset(env.demo)
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(imitator.act(obs))
    assert info["outcome"] in ("success", "dead", "time_limit")


def test_a_callback_that_says_false_ends_the_run_there(tmp_path):
    run = str(tmp_path / "stopped")
    result = itorl.train(TINY_TRAINING, run, callback=lambda e: False)
    assert result["finished"] and result["env_steps"] < 160
    assert os.path.exists(os.path.join(run, "final.json"))


def test_an_error_in_the_callback_is_raised_after_the_run_checkpointed(tmp_path):
    run = str(tmp_path / "raised")

    def broken(evaluation):
        raise ValueError("my callback broke")

    with pytest.raises(ValueError, match="my callback broke"):
        itorl.train(TINY_TRAINING, run, callback=broken)
    # Stopped as Ctrl-C stops it: a checkpoint, and not finished (a study would count it done).
    assert os.path.exists(os.path.join(run, "checkpoints", "latest.pt"))
    assert not os.path.exists(os.path.join(run, "final.json"))
    # An answer with no truth value is the callback's error too; the run resumes from it.
    with pytest.raises(ValueError, match="truth value"):
        itorl.train(None, run, resume=True, callback=lambda e: np.array([1, 2]))
    result = itorl.train(None, run, resume=True)
    assert result["finished"]


def test_train_refuses_none_an_empty_path_and_a_paper_size_run_nobody_asked_for(tmp_path):
    run = tmp_path / "never"
    with pytest.raises(itorl.Error, match="None is for resume=True"):
        itorl.train(None, str(run))
    with pytest.raises(itorl.Error, match="empty path"):
        itorl.train("", str(run))
    with pytest.raises(itorl.Error, match="neither a config file nor suite.preset") as e:
        itorl.train({"suite.name": "maze/single/obs/coord"}, str(run))
    assert "'suite.preset': 'tiny'" in str(e.value)
    assert not run.exists()


def test_the_imitator_refuses_a_demo_whose_arrays_disagree(tiny_run):
    run, _, _ = tiny_run
    imitator = itorl.Imitator(run)
    demo = dict(itorl.read_demos(os.path.join(run, "demos.h5"))["train"][0])
    short = dict(demo, observations=demo["observations"][:1])  # read past its end before
    with pytest.raises(itorl.Error, match="observations: 1 rows for"):
        imitator.reset(short)
    with pytest.raises(itorl.Error, match="task_param"):
        imitator.reset(dict(demo, task_param=np.zeros(7, np.float32)))


def test_a_bad_config_is_an_itorl_error_before_anything_is_written(tmp_path):
    run = tmp_path / "never"
    with pytest.raises(itorl.Error, match="sac.gama"):
        itorl.train({**TINY_TRAINING, "sac.gama": 0.5}, str(run))
    assert not run.exists()


def test_ctrl_c_checkpoints_raises_keyboard_interrupt_and_the_run_resumes(tmp_path):
    import signal
    import subprocess
    import sys
    import textwrap

    run = str(tmp_path / "interrupted")
    config = {**TINY_TRAINING, "train": {**TINY_TRAINING["train"], "env_steps": 10**7}}
    script = textwrap.dedent(f"""
        import sys, itorl
        def shown(evaluation):
            print("evaluated", evaluation["env_steps"], flush=True)
        try:
            itorl.train({config!r}, {run!r}, callback=shown)
        except KeyboardInterrupt:
            print("KeyboardInterrupt", flush=True)
            sys.exit(3)
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, env=os.environ.copy())
    seen = []
    for line in child.stdout:
        seen.append(line)
        if line.startswith("evaluated"):
            child.send_signal(signal.SIGINT)
            break
    rest, _ = child.communicate(timeout=120)
    out = "".join(seen) + rest
    assert child.returncode == 3, out
    assert "KeyboardInterrupt" in out
    assert os.path.exists(os.path.join(run, "checkpoints", "latest.pt")), out
    assert not os.path.exists(os.path.join(run, "final.json"))
    # It goes on from its checkpoint and, told to stop at its next evaluation, finishes.
    result = itorl.train(None, run, resume=True, callback=lambda e: False)
    assert result["finished"] and result["env_steps"] > 80


def test_sigterm_checkpoints_and_then_ends_the_process_as_it_would_have(tmp_path):
    import signal
    import subprocess
    import sys
    import textwrap

    run = str(tmp_path / "terminated")
    config = {**TINY_TRAINING, "train": {**TINY_TRAINING["train"], "env_steps": 10**7}}
    script = textwrap.dedent(f"""
        import itorl
        itorl.train({config!r}, {run!r},
                    callback=lambda e: print("evaluated", e["env_steps"], flush=True))
        print("returned", flush=True)
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, env=os.environ.copy())
    for line in child.stdout:
        if line.startswith("evaluated"):
            child.send_signal(signal.SIGTERM)
            break
    rest, _ = child.communicate(timeout=120)
    assert child.returncode == -signal.SIGTERM, rest
    assert "returned" not in rest
    assert os.path.exists(os.path.join(run, "checkpoints", "latest.pt")), rest
    assert not os.path.exists(os.path.join(run, "final.json"))
