import numpy as np
import pytest

import fizzy
from fizzy.env_checker import check_env


def test_env_checker_original():
    report = check_env(fizzy.GoalEnv(design="original"))
    assert report["terminated"]["ticks"] < report["truncated"]["ticks"]


def test_env_checker_other_task_options():
    # the identities hold with other task constants (and the checker is told them)
    env = fizzy.GoalEnv(design="optimized", progress_gain=3.0, time_penalty=0.1, arrival_bonus=50.0,
                        time_limit=12.0)
    check_env(env, gain=3.0, penalty=0.1, bonus=50.0, time_limit=12.0)


def test_spaces_and_help():
    env = fizzy.GoalEnv()
    assert env.observation_space.shape == (12,) and env.observation_space.dtype == np.float32
    a = env.action_space
    assert a.shape == (1,) and a.dtype == np.float32 and a.low[0] == -1 and a.high[0] == 1
    assert a.contains(a.sample()) and not a.contains(np.array([1.5], dtype=np.float32))
    assert not a.contains(np.zeros(2, dtype=np.float32))
    if fizzy.HAVE_GYMNASIUM:
        import gymnasium
        assert isinstance(env, gymnasium.Env)
        assert isinstance(a, gymnasium.spaces.Box)
    doc = fizzy.GoalEnv.__doc__
    for words in ("accelerometer", "gyroscope", "quaternion", "goal vector", "Reward", "telescopes",
                  "terminated", "truncated"):
        assert words in doc


def test_same_episode_as_the_cpp_task():
    """VMC through GoalEnv, trial by trial from the C++ trial seeds, gives the same rows as
    fizzy.evaluate (the C++ harness): same starts, targets, dynamics and arrival times."""
    n, seed = 12, 4
    c = fizzy.evaluate("vmc", trials=n, seed=seed, threads=1, return_trials=True)
    env = fizzy.GoalEnv()
    for i, s in enumerate(fizzy.trial_seeds(seed, n)):
        _, info0 = env.reset(seed=int(s))
        ret = 0.0
        while True:
            _, r, term, trunc, info = env.step(env.vmc_action())
            ret += r
            if term or trunc:
                break
        t = c["trial_results"][i]
        assert tuple(info0["target"]) == t["target"]
        assert info["success"] == t["success"]
        assert (info["time"] if info["success"] else 20.0) == t["time"]
        assert info["distance"] == t["final_distance"]
        assert ret == pytest.approx(t["episode_return"], rel=0, abs=1e-9)
        assert info["lift_off"] == t["lift_off"] and info["friction_exceeded"] == t["friction_exceeded"]


def test_unseeded_resets_follow_the_seeded_stream():
    a, b = fizzy.GoalEnv(), fizzy.GoalEnv()
    a.reset(seed=11)
    b.reset(seed=11)
    for _ in range(3):
        oa, ia = a.reset()
        ob, ib = b.reset()
        assert np.array_equal(oa, ob) and ia["episode_seed"] == ib["episode_seed"]
    s = fizzy.Rng(11)
    c = fizzy.GoalEnv()
    c.reset(seed=11)
    assert c.reset()[1]["episode_seed"] == s.next()


def test_fixed_target_option():
    env = fizzy.GoalEnv()
    obs, info = env.reset(seed=1, options={"target": (1.5, -0.5)})
    assert tuple(info["target"]) == (1.5, -0.5)
    np.testing.assert_allclose(obs[10:], [1.5 - env.state[0], -0.5 - env.state[1]], rtol=1e-6)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=1, options={"goal": (1, 1)})
    with pytest.raises(ValueError, match="target"):
        env.reset(seed=1, options={"target": (np.nan, 1)})


def test_bad_input():
    with pytest.raises(ValueError, match="unknown field 'task.speed'"):
        fizzy.GoalEnv(speed=3)
    with pytest.raises(ValueError, match="time_limit"):
        fizzy.GoalEnv(time_limit=-1.0)
    with pytest.raises(ValueError, match="neither a preset"):
        fizzy.GoalEnv(design="tiny")
    with pytest.raises(ValueError, match="backend"):
        fizzy.GoalEnv(backend="bullet")
    with pytest.raises(TypeError):
        fizzy.GoalEnv(design=3.5)
    env = fizzy.GoalEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step([0.0])
    with pytest.raises(TypeError):
        env.reset(seed=1.5)
    with pytest.raises(ValueError):
        env.reset(seed=-1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step([[0.1, 0.2]])
    with pytest.raises(ValueError, match="finite"):
        env.step([np.nan])
    with pytest.raises(ValueError):
        env.step("left")
    env.step([0.0])  # still usable


def test_mujoco_backend_runs_the_same_task():
    env = fizzy.GoalEnv(backend="mujoco")
    obs, info = env.reset(seed=3)
    ref = fizzy.GoalEnv()
    obs_ref, info_ref = ref.reset(seed=3)
    assert np.array_equal(info["target"], info_ref["target"])
    for _ in range(10):
        obs, r, term, trunc, info = env.step(env.vmc_action())
    assert obs.dtype == np.float32 and np.all(np.isfinite(obs))
