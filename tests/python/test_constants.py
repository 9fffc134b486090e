"""The unpublished constants from Python (`constants=`, the twin of `--constants`,
controllers/constants.hpp, docs/calibration.md): the same presets, the same rules (a
preset design takes the motor, explicit fields and VMC options win), and the same rows as
the command line."""
import json

import numpy as np
import pytest

import fizzy

SPEC = {"tau_max": 0.2, "no_load_speed": 20.0, "K": 30.0, "epsilon": 0.5, "carrot": 1.0}


def test_presets_files_and_dicts(tmp_path):
    assert fizzy.model_constants() == SPEC
    assert fizzy.model_constants("spec") == SPEC
    cal = fizzy.model_constants("paper-calibrated")
    assert set(cal) == set(SPEC) and cal != SPEC
    assert 0 < cal["epsilon"] < 1
    # A file of some of the five (the others SPEC), a calibration.json's "constants", a dict.
    f = tmp_path / "c.json"
    f.write_text(json.dumps({"K": 12.5}))
    assert fizzy.model_constants(f) == {**SPEC, "K": 12.5}
    g = tmp_path / "calibration.json"
    g.write_text(json.dumps({"format": "fizzy-calibration-result", "constants": cal}))
    assert fizzy.model_constants(str(g)) == cal
    assert fizzy.model_constants({"tau_max": 0.1}) == {**SPEC, "tau_max": 0.1}


def test_bad_constants_name_the_problem():
    with pytest.raises(ValueError, match="neither a preset .spec, paper-calibrated. nor a file"):
        fizzy.model_constants("nope")
    with pytest.raises(ValueError, match="unknown field 'constants.gain'"):
        fizzy.model_constants({"gain": 1.0})
    with pytest.raises(ValueError, match="epsilon"):
        fizzy.evaluate("vmc", trials=2, constants={"epsilon": 1.5})
    with pytest.raises(TypeError, match="constants must be"):
        fizzy.GoalEnv(constants=3)


def test_designs_take_the_motor_unless_they_set_it(tmp_path):
    cal = fizzy.model_constants("paper-calibrated")
    d = fizzy.as_design("optimized", "paper-calibrated")
    assert d.tau_max == cal["tau_max"] and d.no_load_speed == cal["no_load_speed"]
    assert d.params.tolist() == fizzy.Design.preset("optimized").params.tolist()
    # a "preset" object's own motor field wins; a complete design and a Design are as written
    own = fizzy.as_design({"preset": "original", "tau_max": 0.3}, "paper-calibrated")
    assert own.tau_max == 0.3 and own.no_load_speed == cal["no_load_speed"]
    full = fizzy.Design.preset("original").to_dict()
    f = tmp_path / "d.json"
    f.write_text(json.dumps(full))
    assert fizzy.as_design(str(f), "paper-calibrated") == fizzy.Design.preset("original")
    assert fizzy.as_design(fizzy.Design.preset("original"), "paper-calibrated").tau_max == 0.2


def test_evaluate_records_the_constants_and_equals_the_cli(cli_json, tmp_path):
    f = tmp_path / "c.json"
    f.write_text(json.dumps({"K": 50.0, "tau_max": 0.15}))
    for arg in ("paper-calibrated", str(f)):
        cli = cli_json("evaluate", "--controller", "vmc", "--trials", 12, "--seed", 3, "--constants", arg, "--json")
        py = fizzy.evaluate("vmc", trials=12, seed=3, constants=arg)
        assert py == cli
        assert py["constants"] == fizzy.model_constants(arg)
    spec = fizzy.evaluate("vmc", trials=12, seed=3)
    assert spec["constants"] == SPEC
    # Explicit VMC options win over the constants' gains: K given, the rest the preset's.
    cal = fizzy.model_constants("paper-calibrated")
    a = fizzy.evaluate("vmc", trials=12, seed=3, constants="paper-calibrated", K=30.0)
    b = fizzy.evaluate("vmc", trials=12, seed=3, constants={**cal, "K": 30.0})
    assert {k: v for k, v in a.items() if k != "constants"} == {k: v for k, v in b.items() if k != "constants"}


def test_goal_env_under_the_constants_is_evaluate_s_task():
    """GoalEnv(constants=...) steps the body and VMC of evaluate(constants=...), trial by trial."""
    n, seed = 6, 2
    row = fizzy.evaluate("vmc", trials=n, seed=seed, threads=1, return_trials=True, constants="paper-calibrated")
    env = fizzy.GoalEnv(constants="paper-calibrated")
    assert env.constants == fizzy.model_constants("paper-calibrated")
    assert env.design.tau_max == env.constants["tau_max"]
    for i, s in enumerate(fizzy.trial_seeds(seed, n)):
        env.reset(seed=int(s))
        while True:
            _, _, term, trunc, info = env.step(env.vmc_action())
            if term or trunc:
                break
        t = row["trial_results"][i]
        assert info["success"] == t["success"] and info["distance"] == t["final_distance"]
    # VMC's gains are the constants' unless given: K=... overrides only K.
    env.reset(seed=5)
    cal = env.constants
    assert env.vmc_action()[0] == env.vmc_action(K=cal["K"], epsilon=cal["epsilon"], carrot=cal["carrot"])[0]
    assert fizzy.GoalEnv().design != env.design


def test_vmc_options_under_is_the_cli_rule():
    # The C++ rule (ModelConstants::vmc): a given keyword wins, the rest from the constants.
    cal = fizzy.model_constants("paper-calibrated")
    o = fizzy.vmc_options_under("paper-calibrated", {"K": 5.0, "stiffen": False})
    assert o == {"K": 5.0, "epsilon": cal["epsilon"], "carrot": cal["carrot"], "stiffen": False}
    assert fizzy.vmc_options_under(cal, {})["K"] == cal["K"]
    with pytest.raises(ValueError, match="epsilon"):
        fizzy.vmc_options_under("spec", {"epsilon": 1.5})


def test_vector_env_and_proxy_take_the_constants():
    cal = fizzy.model_constants("paper-calibrated")
    venv = fizzy.VectorGoalEnv(3, design=["original", "optimized", "original"], constants="paper-calibrated")
    assert all(d.tau_max == cal["tau_max"] for d in venv.designs)
    # vmc_proxy(constants=...) is the proxy on the preset's motor with the preset's gains.
    a = fizzy.vmc_proxy(["original"], trials=6, seed=1, constants="paper-calibrated")
    b = fizzy.vmc_proxy([fizzy.as_design("original", cal)], trials=6, seed=1,
                        K=cal["K"], epsilon=cal["epsilon"], carrot=cal["carrot"])
    assert np.array_equal(a, b)
    assert not np.array_equal(a, fizzy.vmc_proxy(["original"], trials=6, seed=1))
