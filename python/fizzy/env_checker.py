"""An environment checker written for this project's GoalEnv (gymnasium's own checker is
not in Debian, and it cannot check the task's identities): check_env(env) raises
AssertionError with a reason on the first violated property.

Checked: reset(seed) determinism and independence from earlier episodes; observations of
the declared shape and dtype inside observation_space; the types of every return value;
the info keys; truncation at the time limit; termination on arrival; the reward identity
sum r = gain (d_0 - d_T) - penalty T + bonus [success] (telescoping); actions outside the
action box clipped to it; bad actions rejected with ValueError.
"""

import numpy as np

INFO_KEYS = ("success", "distance", "time", "lift_off", "friction_exceeded")


def _check_obs(env, obs, where):
    assert isinstance(obs, np.ndarray), f"{where}: observation is {type(obs).__name__}, not ndarray"
    assert obs.dtype == np.float32, f"{where}: observation dtype {obs.dtype}, expected float32"
    assert obs.shape == env.observation_space.shape, f"{where}: observation shape {obs.shape}"
    assert np.all(np.isfinite(obs)), f"{where}: non-finite observation {obs}"
    assert env.observation_space.contains(obs), f"{where}: observation outside observation_space"


def _check_info(info, where):
    assert isinstance(info, dict), f"{where}: info is {type(info).__name__}, not dict"
    for k in INFO_KEYS:
        assert k in info, f"{where}: info lacks '{k}'"
    for k in ("success", "lift_off", "friction_exceeded"):
        assert isinstance(info[k], (bool, np.bool_)), f"{where}: info['{k}'] is not a bool"
    for k in ("distance", "time"):
        assert isinstance(info[k], float) and np.isfinite(info[k]), f"{where}: info['{k}'] not a finite float"


def _check_step(env, out, where):
    assert isinstance(out, tuple) and len(out) == 5, f"{where}: step() must return a 5-tuple"
    obs, reward, terminated, truncated, info = out
    _check_obs(env, obs, where)
    assert isinstance(reward, float) and np.isfinite(reward), f"{where}: reward {reward!r} not a finite float"
    assert isinstance(terminated, bool), f"{where}: terminated is {type(terminated).__name__}"
    assert isinstance(truncated, bool), f"{where}: truncated is {type(truncated).__name__}"
    assert not (terminated and truncated), f"{where}: terminated and truncated together"
    _check_info(info, where)
    return out


def run_episode(env, seed, policy):
    """(observations, rewards, last step tuple, initial info) of one episode with policy(env, obs)."""
    obs, info0 = env.reset(seed=seed)
    observations, rewards = [obs], []
    while True:
        out = env.step(policy(env, obs))
        obs, r, term, trunc, info = out
        observations.append(obs)
        rewards.append(r)
        if term or trunc:
            return observations, rewards, out, info0


def check_env(env, seed=7, gain=10.0, penalty=0.5, bonus=200.0, time_limit=20.0, dt=0.1):
    """Checks a GoalEnv (default task options unless given); returns a short report dict."""
    # Spaces
    assert env.observation_space.shape == (12,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (1,)
    assert np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)
    for _ in range(5):
        assert env.action_space.contains(env.action_space.sample()), "action_space.sample() outside the box"

    # Reset types and determinism: the same seed gives the same first observation, whatever
    # ran before; a different seed a different one.
    obs_a, info_a = env.reset(seed=seed)
    _check_obs(env, obs_a, "reset")
    _check_info(info_a, "reset")
    assert info_a["time"] == 0.0 and not info_a["success"]
    env.step(env.action_space.sample())
    env.reset(seed=seed + 1)
    obs_b, _ = env.reset(seed=seed)
    assert np.array_equal(obs_a, obs_b), "reset(seed) is not deterministic"
    obs_c, _ = env.reset(seed=seed + 1)
    assert not np.array_equal(obs_a, obs_c), "different seeds gave the same start"

    # The same seed and actions give the same episode, bit for bit.
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(40, 1)).astype(np.float32)
    runs = []
    for _ in range(2):
        env.reset(seed=seed)
        runs.append([_check_step(env, env.step(a), "step")[:4] for a in actions])
    for s1, s2 in zip(*runs):
        assert np.array_equal(s1[0], s2[0]) and s1[1:] == s2[1:], "same seed and actions, different episode"

    # Clipping: u = 5 and u = 1 (and -7 and -1) give identical steps.
    for big, edge in ((5.0, 1.0), (-7.0, -1.0)):
        env.reset(seed=seed)
        o1, r1, *_ = env.step(np.array([big], dtype=np.float32))
        env.reset(seed=seed)
        o2, r2, *_ = env.step(np.array([edge], dtype=np.float32))
        assert np.array_equal(o1, o2) and r1 == r2, f"action {big} not clipped to {edge}"

    # Bad actions raise ValueError and leave the env usable.
    env.reset(seed=seed)
    for bad in (np.array([np.nan]), np.array([np.inf]), np.zeros(2), np.zeros((3, 1))):
        try:
            env.step(bad)
        except ValueError:
            pass
        else:
            raise AssertionError(f"action {bad!r} was accepted")
    _check_step(env, env.step(np.zeros(1, dtype=np.float32)), "step after bad actions")

    # One truncated episode (zero command: the ball only coasts, so most seeds time out)
    # and one terminated one (VMC arrives on most seeds), searched over a few seeds.
    zero = lambda env, obs: np.zeros(1, dtype=np.float32)
    vmc = lambda env, obs: env.vmc_action()
    report = {}
    for name, policy in (("truncated", zero), ("terminated", vmc)):
        for s in range(seed, seed + 30):
            observations, rewards, last, info0 = run_episode(env, s, policy)
            _, _, term, trunc, info = last
            if (name == "truncated" and trunc) or (name == "terminated" and term):
                break
        else:
            raise AssertionError(f"no {name} episode in 30 seeds")
        for o in observations:
            _check_obs(env, o, name)
        ticks = len(rewards)
        if name == "truncated":
            assert abs(info["time"] - time_limit) < 1e-9, f"truncated at t = {info['time']}"
            assert ticks == round(time_limit / dt), f"truncated after {ticks} ticks"
            assert not info["success"]
        else:
            assert info["success"] and info["time"] <= time_limit
            assert info["distance"] <= 0.2 + 1e-6, f"terminated at distance {info['distance']}"
        # Telescoping: sum of rewards = gain (d_0 - d_T) - penalty T + bonus [success].
        expect = gain * (info0["distance"] - info["distance"]) - penalty * ticks + (bonus if info["success"] else 0.0)
        total = float(np.sum(rewards))
        assert abs(total - expect) <= 1e-9 * max(1.0, abs(expect)), f"return {total} != identity {expect}"
        # Stepping past the end is an error, not a silent new episode.
        try:
            env.step(np.zeros(1))
        except RuntimeError:
            pass
        else:
            raise AssertionError("step() after the end was accepted")
        report[name] = {"seed": s, "ticks": ticks, "return": total}
    return report
