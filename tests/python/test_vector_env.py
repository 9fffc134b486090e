import numpy as np
import pytest

import fizzy


def linear_policy(obs, w):
    return np.tanh(obs @ w)[:, None]


def rollout(venv, ticks, seed=0):
    w = np.random.default_rng(seed).normal(scale=0.3, size=12).astype(np.float32)
    obs, _ = venv.reset()
    trace = [obs]
    for _ in range(ticks):
        obs, rew, term, trunc, info = venv.step(linear_policy(obs, w))
        trace += [obs, rew, term, trunc, info["distance"], info["time"]]
    return trace


def test_shapes_types_and_spaces():
    venv = fizzy.VectorGoalEnv(8, seed=3)
    obs, info = venv.reset()
    assert obs.shape == (8, 12) and obs.dtype == np.float32
    assert venv.observation_space.shape == (8, 12) and venv.action_space.shape == (8, 1)
    assert venv.single_observation_space.shape == (12,) and venv.single_action_space.shape == (1,)
    obs, rew, term, trunc, info = venv.step(np.zeros((8, 1), dtype=np.float32))
    assert rew.shape == (8,) and rew.dtype == np.float64
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_
    for k in ("success", "distance", "time", "lift_off", "friction_exceeded"):
        assert info[k].shape == (8,)
    venv.step(np.zeros(8))  # (n,) accepted too
    assert venv.metadata["autoreset_mode"] in ("NextStep", getattr(venv.metadata["autoreset_mode"], "value", None)) \
        or str(venv.metadata["autoreset_mode"]).lower().endswith("next_step")


@pytest.mark.parametrize("threads", [2, 3, 5])
def test_identical_for_any_thread_count(threads):
    ref = rollout(fizzy.VectorGoalEnv(7, seed=9, threads=1), 260)
    got = rollout(fizzy.VectorGoalEnv(7, seed=9, threads=threads), 260)
    assert len(ref) == len(got)
    for a, b in zip(ref, got):
        assert np.array_equal(a, b)


def test_next_step_autoreset_and_episodes_equal_goal_env():
    """Env i's episodes are GoalEnv episodes from seeds Rng(trial_seeds(seed, n)[i]).next(),
    the C++ learners' vector env streams, with Gymnasium's next-step autoreset."""
    n, seed = 4, 2
    venv = fizzy.VectorGoalEnv(n, seed=seed, time_limit=3.0)  # short episodes: many ends
    obs, _ = venv.reset()
    streams = [fizzy.Rng(int(s)) for s in fizzy.trial_seeds(seed, n)]
    envs = [fizzy.GoalEnv(time_limit=3.0) for _ in range(n)]
    for i in range(n):
        o, _ = envs[i].reset(seed=streams[i].next())
        assert np.array_equal(o, obs[i])
    rng = np.random.default_rng(0)
    pending = np.zeros(n, dtype=bool)
    ends = 0
    for t in range(100):
        a = rng.uniform(-1.2, 1.2, size=(n, 1))
        obs, rew, term, trunc, info = venv.step(a)
        for i in range(n):
            if pending[i]:  # the reset step: action ignored, reward 0, no flags, new start
                o, _ = envs[i].reset(seed=streams[i].next())
                assert np.array_equal(o, obs[i]) and rew[i] == 0.0 and not term[i] and not trunc[i]
                assert info["time"][i] == 0.0
                pending[i] = False
                continue
            o, r, te, tr, inf = envs[i].step(a[i])
            assert np.array_equal(o, obs[i]) and r == rew[i] and te == term[i] and tr == trunc[i]
            assert inf["distance"] == info["distance"][i] and inf["success"] == info["success"][i]
            if te or tr:
                pending[i] = True
                ends += 1
    assert ends >= 4


def test_one_design_per_env_and_reseeding():
    """Env i of a mixed batch runs its own design on stream i: it equals env i of a batch
    made of that design only, and differs from the other designs' env i."""
    def obs_rows(venv, i, ticks=40):
        obs, _ = venv.reset(seed=5)
        rows = [obs[i].copy()]
        for t in range(ticks):
            obs, *_ = venv.step(np.full((venv.num_envs, 1), np.sin(0.3 * t)))
            rows.append(obs[i].copy())
        return np.array(rows)
    mixed = fizzy.VectorGoalEnv(3, design=[fizzy.Design.preset("original"), "optimized",
                                           fizzy.Design.preset("original", m_b=0.2)], seed=5)
    only_opt = fizzy.VectorGoalEnv(3, design="optimized", seed=5)
    only_orig = fizzy.VectorGoalEnv(3, design="original", seed=5)
    assert np.array_equal(obs_rows(mixed, 1), obs_rows(only_opt, 1))
    assert np.array_equal(obs_rows(mixed, 0), obs_rows(only_orig, 0))
    assert not np.array_equal(obs_rows(mixed, 2), obs_rows(only_orig, 2))
    # reset(seed) restarts the streams; reset() continues them
    v = fizzy.VectorGoalEnv(2, seed=1)
    o1, _ = v.reset()
    o2, _ = v.reset()
    o3, _ = v.reset(seed=1)
    assert np.array_equal(o1, o3) and not np.array_equal(o1, o2)


def test_hybrid_contact_equals_hybrid_goal_envs():
    """contact="hybrid" steps every env on the hybrid model: env i equals a hybrid GoalEnv
    on env i's seed stream, and differs from the rolling vector env once the ball slips or
    lifts off (full-range random commands on `original` do within a few seconds)."""
    n, seed = 3, 4
    hyb = fizzy.VectorGoalEnv(n, seed=seed, contact="hybrid")
    rol = fizzy.VectorGoalEnv(n, seed=seed, contact="rolling")
    obs_h, _ = hyb.reset()
    obs_r, _ = rol.reset()
    streams = [fizzy.Rng(int(s)) for s in fizzy.trial_seeds(seed, n)]
    envs = [fizzy.GoalEnv(contact="hybrid") for _ in range(n)]
    for i in range(n):
        o, _ = envs[i].reset(seed=streams[i].next())
        assert np.array_equal(o, obs_h[i])
    assert np.array_equal(obs_h, obs_r)  # same starts
    rng = np.random.default_rng(1)
    differs = False
    for t in range(60):
        a = rng.uniform(-1.0, 1.0, size=(n, 1))
        obs_h, rew_h, term_h, trunc_h, _ = hyb.step(a)
        obs_r, *_ = rol.step(a)
        differs = differs or not np.array_equal(obs_h, obs_r)
        for i in range(n):
            o, r, te, tr, _ = envs[i].step(a[i])
            assert np.array_equal(o, obs_h[i]) and r == rew_h[i]
            assert te == term_h[i] and tr == trunc_h[i]
        if term_h.any() or trunc_h.any():
            break
    assert differs
    with pytest.raises(ValueError, match="contact"):
        fizzy.VectorGoalEnv(2, contact="sticky")


def test_bad_input():
    with pytest.raises(ValueError, match="num_envs"):
        fizzy.VectorGoalEnv(0)
    with pytest.raises(ValueError, match="a list of 2 designs for 3 envs"):
        fizzy.VectorGoalEnv(3, design=["original", "optimized"])
    with pytest.raises(ValueError, match="non-physical"):
        fizzy.VectorGoalEnv(2, design=[fizzy.Design.preset("original"), {"preset": "original", "b": 0.3}])
    with pytest.raises(ValueError, match="unknown field 'task.dt'"):
        fizzy.VectorGoalEnv(2, dt=0.2)
    with pytest.raises(ValueError):
        fizzy.VectorGoalEnv(2, threads=-1)
    venv = fizzy.VectorGoalEnv(4)
    venv.reset()
    for bad, words in ((np.zeros((3, 1)), "shape"), (np.zeros((4, 2)), "shape"),
                       (np.full((4, 1), np.nan), "finite"), (np.zeros((2, 2, 1)), "shape"),
                       ("go", "")):
        with pytest.raises(ValueError, match=words):
            venv.step(bad)
    venv.step(np.zeros((4, 1)))  # still usable
    with pytest.raises(ValueError, match="reset option"):
        venv.reset(options={"target": (1, 1)})
