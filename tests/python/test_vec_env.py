# The batched env: C++ threads, stacked arrays, and the same episodes as single envs.
import numpy as np
import pytest

import itorl


@pytest.mark.parametrize("suite", ["maze/single/obs/coord", "manip/grasp", "control/reacher"])
def test_batched_stepping_equals_single_stepping_bit_for_bit(suite):
    n, seed, steps = 4, 21, 60
    vec = itorl.make_vec(suite, n, threads=2, preset="tiny", seed=0)
    singles = [itorl.make(suite, preset="tiny", seed=0) for _ in range(n)]
    obs, info = vec.reset(seed=seed)
    for i, env in enumerate(singles):
        o, inf = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs[i], o)
        assert info["demo"][i] == inf["demo"]
    rng = np.random.default_rng(0)
    pending = [False] * n  # gymnasium's next-step autoreset
    resets = 0
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=vec.action_space.shape).astype(np.float32)
        obs, rewards, terminated, truncated, info = vec.step(actions)
        for i, env in enumerate(singles):
            if pending[i]:
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
                assert info["reset"][i]
                resets += 1
            else:
                o, r, te, tr, inf = env.step(actions[i])
                assert not info["reset"][i]
            np.testing.assert_array_equal(obs[i], o)
            assert rewards[i] == r and terminated[i] == te and truncated[i] == tr
            np.testing.assert_array_equal(info["features"][i], inf["features"])
            pending[i] = te or tr
    assert obs.dtype == np.float32 and rewards.dtype == np.float64
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert vec.observation_space.shape == (n, vec.single_observation_space.shape[0])


def test_the_thread_count_does_not_change_the_episodes():
    outs = []
    for threads in (1, 2):
        vec = itorl.make_vec("maze/single/obs/coord", 6, threads=threads, preset="tiny")
        obs, _ = vec.reset(seed=5)
        rng = np.random.default_rng(1)
        trace = [obs]
        for _ in range(40):
            obs, r, te, tr, _ = vec.step(rng.uniform(-1, 1, size=(6, 2)).astype(np.float32))
            trace += [obs, r[:, None], te[:, None], tr[:, None]]
        outs.append(np.concatenate([t.reshape(6, -1) for t in trace], axis=1))
    np.testing.assert_array_equal(outs[0], outs[1])


def test_wrong_actions_are_refused_naming_the_shape():
    vec = itorl.make_vec("maze/single/obs/coord", 3, preset="tiny")
    vec.reset(seed=0)
    with pytest.raises(itorl.Error, match="expected 3 rows"):
        vec.step(np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(itorl.Error, match=r"expected shape \(n, 2\)"):
        vec.step(np.zeros((3, 5), dtype=np.float32))


def test_a_bad_row_steps_no_env_and_the_others_go_on_as_if_it_never_came():
    a = itorl.make_vec("maze/single/obs/coord", 3, preset="tiny")
    b = itorl.make_vec("maze/single/obs/coord", 3, preset="tiny")
    a.reset(seed=0)
    b.reset(seed=0)
    actions = np.full((3, 2), 0.3, np.float32)
    bad = actions.copy()
    bad[1, 0] = np.nan
    with pytest.raises(itorl.Error, match="env 1: non-finite value.*no env stepped"):
        b.step(bad)
    np.testing.assert_array_equal(a.step(actions)[0], b.step(actions)[0])


def test_a_bad_place_in_reset_resets_no_env():
    vec = itorl.make_vec("maze/single/obs/coord", 3, preset="tiny")
    with pytest.raises(itorl.Error, match="env 1: .*past the"):
        vec.reset(options={"demo": [0, 10**6, 0]})
    with pytest.raises(itorl.Error, match="call reset"):
        vec.step(np.zeros((3, 2), np.float32))
