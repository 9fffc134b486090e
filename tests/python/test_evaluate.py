import numpy as np
import pytest

import fizzy


@pytest.mark.parametrize("py_kwargs, cli_flags", [
    ({}, []),
    ({"design": "optimized", "seed": 3, "threads": 2}, ["--design", "optimized", "--seed", 3, "--threads", 2]),
    ({"K": 20.0, "epsilon": 0.3, "carrot": 0.8}, ["--vmc-k", 20, "--vmc-eps", 0.3, "--vmc-carrot", 0.8]),
    ({"stiffen": False, "goals": 4, "goal_radius": 1.5}, ["--no-stiffen", "--goals", 4, "--goal-radius", 1.5]),
    ({"method": "rk4", "step": 0.005}, ["--method", "rk4", "--step", 0.005]),
    ({"constants": "paper-calibrated"}, ["--constants", "paper-calibrated"]),
    ({"constants": "paper-calibrated", "design": "optimized", "K": 20.0},
     ["--constants", "paper-calibrated", "--design", "optimized", "--vmc-k", 20]),
])
def test_vmc_rows_equal_the_cli(cli_json, py_kwargs, cli_flags):
    trials = 30
    cli = cli_json("evaluate", "--controller", "vmc", "--trials", trials, "--json", *cli_flags)
    py = fizzy.evaluate("vmc", trials=trials, **py_kwargs)
    assert_same_row(py, cli)


def assert_same_row(py, cli):
    """Both paths report the same row (trials, rates, quantiles, mean time and return,
    contact flags) and the same record of what ran (controller, design, seed, backend,
    contact, constants): the same keys, every value identical. A key one side adds must be
    added to the other (the Python dict is documented as the CLI's)."""
    assert set(py) == set(cli), f"only in Python: {sorted(set(py) - set(cli))}, only in the CLI: {sorted(set(cli) - set(py))}"
    for key in cli:
        assert py[key] == cli[key], key
    for key in ("success_rate", "median_time_s", "p05_time_s", "p95_time_s", "controller", "design", "seed",
                "backend", "contact", "constants"):
        assert key in cli, key


def test_policy_file_rows_equal_the_cli(cli_json, fizzy_policy):
    cli = cli_json("evaluate", "--controller", fizzy_policy, "--trials", 20, "--seed", 2, "--json")
    assert_same_row(fizzy.evaluate(str(fizzy_policy), trials=20, seed=2), cli)
    assert_same_row(fizzy.evaluate(fizzy_policy, trials=20, seed=2), cli)  # a pathlib.Path too
    p = fizzy.load_policy(fizzy_policy)
    assert p.algorithm == "ppo" and p.obs_dim == 12 and p.act_dim == 1
    a = p(np.zeros((3, 12)))
    assert a.shape == (3, 1) and np.all(np.abs(a) <= 1)


def test_callable_controller_equals_the_env_loop():
    """A Python callable runs the trials in lockstep batches; each trial equals the same
    function applied through GoalEnv from the trial's seed."""
    w = np.linspace(-0.4, 0.4, 12)

    def policy(obs):
        # accumulated column by column: each row's value does not depend on the batch size
        # (a BLAS matmul may round differently for a batch of 1 and of 10)
        acc = np.full(len(obs), 0.3)
        for k in range(12):
            acc = acc + w[k] * obs[:, k].astype(np.float64)
        return np.tanh(acc)

    n, seed = 10, 6
    row = fizzy.evaluate(policy, trials=n, seed=seed, threads=2, return_trials=True)
    assert row["controller"] == "python" and row["trials"] == n
    env = fizzy.GoalEnv()
    for i, s in enumerate(fizzy.trial_seeds(seed, n)):
        obs, _ = env.reset(seed=int(s))
        ret = 0.0
        while True:
            obs, r, term, trunc, info = env.step(policy(obs[None, :]))
            ret += r
            if term or trunc:
                break
        t = row["trial_results"][i]
        assert t["success"] == info["success"] and t["final_distance"] == info["distance"]
        assert t["episode_return"] == pytest.approx(ret, rel=0, abs=1e-9)
    assert row == {**fizzy.evaluate(policy, trials=n, seed=seed, threads=1, return_trials=True)}


def test_callable_errors_propagate_cleanly():
    def wrong_shape(obs):
        return np.zeros(len(obs) + 1)

    def raises(obs):
        raise KeyError("inside the policy")

    with pytest.raises(ValueError, match="controller's output must have shape"):
        fizzy.evaluate(wrong_shape, trials=3)
    with pytest.raises(KeyError, match="inside the policy"):
        fizzy.evaluate(raises, trials=3)
    with pytest.raises(ValueError, match="finite"):
        fizzy.evaluate(lambda o: np.full(len(o), np.nan), trials=3)


def test_bad_arguments():
    with pytest.raises(ValueError, match="neither 'vmc'"):
        fizzy.evaluate("ppo", trials=3)
    with pytest.raises(ValueError, match="unknown field 'vmc.gain'"):
        fizzy.evaluate("vmc", trials=3, gain=2.0)
    with pytest.raises(ValueError, match="epsilon"):
        fizzy.evaluate("vmc", trials=3, epsilon=2.0)
    with pytest.raises(ValueError, match="trials"):
        fizzy.evaluate("vmc", trials=0)
    with pytest.raises(ValueError, match="backend"):
        fizzy.evaluate("vmc", trials=3, backend="ode")
    with pytest.raises(ValueError, match="unknown field 'task.limit'"):
        fizzy.evaluate("vmc", trials=3, task={"limit": 3})
    with pytest.raises(ValueError, match="apply to controller='vmc' only"):
        fizzy.evaluate(lambda o: np.zeros(len(o)), trials=3, K=3.0)


def test_vmc_proxy():
    orig, opt = fizzy.Design.preset("original"), fizzy.Design.preset("optimized")
    s = fizzy.vmc_proxy([orig, opt], trials=10, seed=1)
    assert s.shape == (2,) and s.dtype == np.float64
    assert s[1] < s[0] <= 20.0  # the optimized body arrives sooner
    # rows of parameters completed with the base; a non-physical row scores the limit
    rows = np.array([orig.params, opt.params, [0.1, 0.1, 0.1, 0.0, 0.2, 0.0]])
    by_rows = fizzy.vmc_proxy(rows, trials=10, seed=1, threads=1)
    assert by_rows[0] == s[0] and by_rows[2] == 20.0
    # opt's row on the original base (same motor) is the optimized preset
    assert by_rows[1] == s[1]
    assert np.array_equal(fizzy.vmc_proxy(rows, trials=10, seed=1, threads=2), by_rows)
    # the mean VMC time over the same trials as evaluate's (failures count the limit)
    row = fizzy.evaluate("vmc", design=orig, trials=10, seed=1, return_trials=True)
    assert s[0] == pytest.approx(row["mean_time_s"], abs=0.2)  # proxy: contact monitor off
    with pytest.raises(ValueError, match=r"shape \(n, 6\)"):
        fizzy.vmc_proxy(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="n_trials"):
        fizzy.vmc_proxy([orig], trials=0)


def test_the_default_contact_model_is_the_tasks_hybrid_one():
    """contact=None (the default) is fizzy.TASK_CONTACT, the hybrid model, as the CLI's
    default; contact="rolling" is the reduced model's row; MuJoCo runs without contact= and
    refuses an explicit "hybrid" (its contact is its own)."""
    assert fizzy.TASK_CONTACT == "hybrid"
    dflt = fizzy.evaluate("vmc", trials=20, seed=0, threads=1)
    hyb = fizzy.evaluate("vmc", trials=20, seed=0, threads=1, contact="hybrid")
    rol = fizzy.evaluate("vmc", trials=20, seed=0, threads=1, contact="rolling")
    assert dflt["contact"] == "hybrid" and dflt == hyb
    assert rol["contact"] == "rolling"
    assert fizzy.GoalEnv().contact == "hybrid"
    assert fizzy.VectorGoalEnv(2).contact == "hybrid"
    mj = fizzy.evaluate("vmc", trials=2, seed=0, threads=1, backend="mujoco")
    assert mj["trials"] == 2
    with pytest.raises(ValueError, match="analytic backend only"):
        fizzy.evaluate("vmc", trials=2, seed=0, backend="mujoco", contact="hybrid")
