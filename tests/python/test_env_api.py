# Every registered suite keeps Gymnasium's env contract, checked here without Gymnasium.
import numpy as np
import pytest

import itorl
from conftest import SUITES


@pytest.fixture(scope="module", params=SUITES)
def env(request):
    return itorl.make(request.param, preset="tiny", seed=3, render_mode="rgb_array")


def test_spaces_have_gymnasiums_shape_dtype_and_bounds(env):
    obs_space, act_space = env.observation_space, env.action_space
    S = env.demos["spec"]["observation_dim"]
    assert obs_space.shape == (S,) and obs_space.dtype == np.float32
    assert act_space.dtype == np.float32 and len(act_space.shape) == 1
    assert np.all(np.isfinite(act_space.low)) and np.all(act_space.low < act_space.high)
    assert np.all(np.isinf(obs_space.low)) and np.all(np.isinf(obs_space.high))
    assert act_space.contains(act_space.sample())


def test_reset_returns_an_observation_in_the_space_and_the_demos_task(env):
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert info["split"] == "seen"
    demo = env.demo
    assert demo["index"] == info["demo"]
    assert demo["observations"].shape[1] == obs.shape[0]
    assert demo["actions"].shape == (demo["observations"].shape[0] - 1, env.action_space.shape[0])
    np.testing.assert_array_equal(info["task_param"], demo["task_param"])
    assert info["features"].shape == (len(env.feature_names),)


def test_the_same_seed_gives_the_same_episode_bit_for_bit(env):
    def episode(seed):
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(7)
        out = [obs]
        for _ in range(25):
            a = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
            obs, reward, terminated, truncated, _ = env.step(a)
            out.append(np.append(obs, [reward, terminated, truncated]))
            if terminated or truncated:
                break
        return info["demo"], np.concatenate(out)

    d1, e1 = episode(11)
    d2, e2 = episode(11)
    assert d1 == d2
    np.testing.assert_array_equal(e1, e2)


def test_an_episode_ends_once_with_one_flag_and_an_outcome(env):
    obs, _ = env.reset(seed=1)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        assert isinstance(reward, float) and np.isfinite(reward)
        assert isinstance(terminated, bool) and isinstance(truncated, bool)
        assert not (terminated and truncated)
        if terminated or truncated:
            break
        assert info["outcome"] == ""
        assert steps < 10000
    assert info["outcome"] in ("success", env.failure, "time_limit", "ended")
    assert info["success"] == (info["outcome"] == "success")
    assert info["failed"] == (info["outcome"] == env.failure)
    with pytest.raises(itorl.Error, match="ended"):
        env.step(env.action_space.sample())


def test_render_draws_an_rgb_array(env):
    env.reset(seed=0)
    picture = env.render()
    assert picture.dtype == np.uint8 and picture.ndim == 3 and picture.shape[2] == 3
    assert picture.shape[1] == 480
    assert picture.min() < 128 and picture.max() == 255  # something drawn on white


def test_render_without_a_render_mode_draws_nothing_as_gymnasiums_envs():
    env = itorl.make("maze/single/noobs/coord", preset="tiny")
    env.reset(seed=0)
    assert env.render() is None
    with pytest.raises(itorl.Error, match="render_width"):
        itorl.make("maze/single/noobs/coord", preset="tiny", render_mode="rgb_array", render_width=8)


def test_reset_options_choose_split_and_demo_and_bad_ones_say_which():
    env = itorl.make("maze/single/noobs/coord", preset="tiny")
    _, info = env.reset(options={"split": "new_demo", "demo": 1})
    assert info["split"] == "new_demo"
    assert env.demos["new_demo"][1]["index"] == info["demo"]
    with pytest.raises(itorl.Error, match="options.colour: unknown"):
        env.reset(options={"colour": 1})
    with pytest.raises(itorl.Error, match="new_map.*has no demos"):
        env.reset(options={"split": "new_map"})
    with pytest.raises(itorl.Error, match="past the"):
        env.reset(options={"demo": 10**6})
    with pytest.raises(itorl.Error, match="expected 2 values"):
        env.reset()
        env.step(np.zeros(3, dtype=np.float32))


def test_unknown_suite_and_key_are_itorl_errors_with_the_cli_message():
    with pytest.raises(itorl.Error, match="unknown suite 'maze/nowhere'"):
        itorl.make("maze/nowhere")
    with pytest.raises(itorl.Error, match="maze.view_lenght"):
        itorl.make("maze/single/obs/coord", preset="tiny", view_lenght=2)
    env = itorl.make("maze/single/obs/coord", preset="tiny", view_length=2.5)
    assert env.config["maze"]["view_length"] == 2.5


def test_numpy_values_are_taken_as_the_numbers_they_hold():
    env = itorl.make("maze/single/obs/coord", preset="tiny", seed=np.int64(4),
                     view_length=np.float32(2.5), suite={"train_demos_per_map": np.int64(3)})
    assert env.config["maze"]["view_length"] == 2.5
    assert env.config["seed"] == 4 and len(env.demos["train"]) == 3
    with pytest.raises(itorl.Error, match="maze.view_length.*not JSON-serialisable.*object"):
        itorl.make("maze/single/obs/coord", preset="tiny", view_length=object())


def test_options_that_do_not_fit_are_refused_before_anything_changes():
    def first_episode_after(env):
        obs, info = env.reset()
        return obs, info["demo"]

    a = itorl.make("maze/single/noobs/coord", preset="tiny")
    b = itorl.make("maze/single/noobs/coord", preset="tiny")
    a.reset(seed=1)
    b.reset(seed=1)
    for bad, says in [({"demo": 10**6}, "past the"), ({"start_noise": 1e39}, "start_noise"),
                      ({"start_noise": 101.0}, r"\[0, 100\]"), ({"demo": True}, "wrong type"),
                      ({"start_step": -1}, "start_step")]:
        with pytest.raises(itorl.Error, match=says):
            b.reset(seed=5, options=bad)  # the seed too is not taken
    obs_a, demo_a = first_episode_after(a)
    obs_b, demo_b = first_episode_after(b)
    assert demo_a == demo_b
    np.testing.assert_array_equal(obs_a, obs_b)


def test_a_drawn_demo_is_one_long_enough_for_the_start_step():
    env = itorl.make("maze/single/noobs/coord", preset="tiny")
    lengths = [len(d["actions"]) for d in env.demos["train"]]
    longest = max(lengths)
    assert min(lengths) < longest, "the tiny maze's demos should differ in length"
    for seed in range(8):
        _, info = env.reset(seed=seed, options={"start_step": longest})
        assert len(env.demo["actions"]) == longest
    with pytest.raises(itorl.Error, match="past the end of every demo"):
        env.reset(options={"start_step": longest + 1})


def test_keywords_do_not_override_makes_own_arguments():
    for keywords, key in [({"suite": {"name": "control/reacher"}}, "suite.name"),
                          ({"suite": {"preset": "paper"}}, "suite.preset"),
                          ({"suite.name": "control/reacher"}, "suite.name")]:
        with pytest.raises(itorl.Error, match=key + ": is an argument of make"):
            itorl.make("maze/single/noobs/coord", preset="tiny", **keywords)


def test_an_env_is_a_context_manager_and_its_demos_are_made_once():
    with itorl.make("maze/single/noobs/coord", preset="tiny") as env:
        assert env.demos is env.demos
    with itorl.make_vec("maze/single/noobs/coord", 2, preset="tiny") as vec:
        _, info = vec.reset(seed=0)
        assert info["outcome"] == ["", ""]


def test_box_contains_casts_as_gymnasiums():
    box = itorl.spaces.Box(-1.0, 1.0, (2,))
    assert box.contains([0.5, 0.5])  # a list is taken in the box's dtype
    assert not box.contains(np.array([0.5, 0.5], np.float64))  # float64 does not cast safely
    assert box.contains(np.array([0.5, 0.5], np.float32))
