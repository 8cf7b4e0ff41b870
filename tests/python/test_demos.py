# Demo files as NumPy arrays, through itorl's own reader and writer.
import math

import numpy as np
import pytest

import itorl


def test_a_demo_file_round_trips(tmp_path):
    env = itorl.make("manip/grasp", preset="tiny")
    demos = env.demos
    path = str(tmp_path / "demos.h5")
    itorl.write_demos(path, demos["spec"], demos)
    back = itorl.read_demos(path)
    assert back["spec"]["suite"] == "manip/grasp"
    assert set(back) == set(demos)
    for split in ("train", "new_demo"):
        assert len(back[split]) == len(demos[split])
        for a, b in zip(demos[split], back[split]):
            assert a["index"] == b["index"] and a["map_seed"] == b["map_seed"]
            for key in ("observations", "actions", "features", "rewards", "terminations",
                        "truncations", "task_param", "env_states"):
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    # and a file written from Python trains and evaluates as one of itorl's: its env rebuilds
    again = itorl.make("manip/grasp", preset="tiny", demos=path)
    again.reset(seed=0, options={"split": "new_demo"})


def test_demos_recorded_elsewhere_can_be_brought_as_a_list(tmp_path):
    env = itorl.make("maze/single/noobs/coord", preset="tiny")
    spec = env.demos["spec"]
    T = 5
    demo = {
        "split": "train",
        "observations": np.zeros((T + 1, spec["observation_dim"]), np.float32),
        "actions": np.zeros((T, spec["action_dim"]), np.float32),
        "features": np.zeros((T + 1, spec["feature_dim"]), np.float32),
        "task_param": np.zeros(spec["task_param_dim"], np.float32),
        "start": [0.5, 0.5],
        "goal": [1.5, 0.5],
    }
    path = str(tmp_path / "mine.h5")
    itorl.write_demos(path, spec, [demo])
    back = itorl.read_demos(path)
    assert len(back["train"]) == 1 and back["train"][0]["actions"].shape == (T, 2)
    assert back["train"][0]["rewards"].tolist() == [0.0] * T


def test_bad_demos_are_refused_naming_the_file_and_field_and_nothing_is_written(tmp_path):
    env = itorl.make("maze/single/noobs/coord", preset="tiny")
    demos = env.demos
    bad = dict(demos["train"][0])
    bad["actions"] = bad["actions"].copy()
    bad["actions"][0, 0] = math.nan
    path = tmp_path / "bad.h5"
    with pytest.raises(itorl.Error, match=str(path)) as e:
        itorl.write_demos(str(path), demos["spec"], [bad])
    assert "actions" in str(e.value)
    assert not path.exists()
    wide = dict(demos["train"][0])
    wide["observations"] = np.zeros((3, 99), np.float32)
    with pytest.raises(itorl.Error, match="observation"):
        itorl.write_demos(str(path), demos["spec"], [wide])
    with pytest.raises(itorl.Error, match="nothing.h5"):
        itorl.read_demos(str(tmp_path / "nothing.h5"))
    # Flags are bools (or 0 and 1): 2 was written and then refused by the reader, 0.5 read False.
    T = len(demos["train"][0]["actions"])
    for flags, says in [(np.full(T, 2), "expected 0 or 1, got 2"),
                        (np.full(T, 0.5), "bools")]:
        flagged = dict(demos["train"][0])
        flagged["terminations"] = flags
        with pytest.raises(itorl.Error, match=says):
            itorl.write_demos(str(path), demos["spec"], [flagged])
        assert not path.exists()
