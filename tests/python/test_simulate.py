import json

import numpy as np
import pytest

import fizzy
from conftest import REPO

CASE = REPO / "examples" / "driven_roll.json"


@pytest.mark.parametrize("args", [
    {},                                            # the CLI's defaults (CVODE Adams, 1e-8/1e-10)
    {"method": "rk4", "step": 0.005},
    {"method": "bdf", "rtol": 1e-6, "atol": 1e-9},
    {"contact": "hybrid"},                         # the hybrid model's mode, z, v columns
])
def test_trajectory_byte_for_byte_with_the_cli_csv(run_cli, tmp_path, args):
    out = tmp_path / "cli.csv"
    flags = []
    for k, v in args.items():
        flags += [f"--{k}", v]
    run_cli("simulate", "--case", CASE, "--output", out, *flags)
    r = fizzy.simulate(CASE, **args)
    assert tuple(k for k in r if k != "contact") == fizzy.SIMULATION_COLUMNS
    assert fizzy.to_csv(r).encode() == out.read_bytes()


def test_columns_and_contact_events():
    r = fizzy.simulate(CASE)
    assert set(fizzy.SIMULATION_COLUMNS) <= set(r)
    n = len(r["t"])
    assert n == 1001  # 10 s at 0.01 s, both ends
    for name in fizzy.SIMULATION_COLUMNS:
        dtype = np.dtype("U7") if name == "mode" else np.float64
        assert isinstance(r[name], np.ndarray) and r[name].dtype == dtype and r[name].shape == (n,)
    np.testing.assert_allclose(r["qw"] ** 2 + r["qx"] ** 2 + r["qy"] ** 2 + r["qz"] ** 2, 1.0, atol=1e-9)
    c = r["contact"]
    assert set(c) == {"lift_off", "lift_off_time", "min_normal", "friction_exceeded", "friction_time",
                      "max_friction_ratio", "time_rolling", "time_sliding", "time_flight", "impacts",
                      "painleve"}
    assert set(r["mode"]) == {"rolling"}
    assert isinstance(c["lift_off"], bool) and c["min_normal"] > 0


def test_dict_case_equals_file_case():
    case = json.loads(CASE.read_text())
    a, b = fizzy.simulate(case), fizzy.simulate(CASE)
    for k in fizzy.SIMULATION_COLUMNS:
        np.testing.assert_array_equal(a[k], b[k])
    # numpy numbers in the dict are fine
    case["duration"] = np.float64(1.0)
    case["state"]["position"] = np.array([0.5, 0.0])
    r = fizzy.simulate(case)
    assert r["x"][0] == 0.5 and len(r["t"]) == 101


@pytest.mark.parametrize("mutate, words", [
    (lambda c: c.pop("state"), "missing field 'state'"),
    (lambda c: c.update(colour="red"), "unknown field 'case.colour'"),
    (lambda c: c.update(duration=-1.0), "'duration' must be > 0"),
    (lambda c: c["design"].update(b=0.5), "non-physical design: b must be < R"),
    (lambda c: c["state"].update(quaternion=[0, 0, 0, 0]), "quaternion' must not be zero"),
    (lambda c: c.update(torque_profile=[[1.0, 0.5], [0.5, 0.0]]), "strictly greater"),
    (lambda c: c.update(dt_out=float("nan")), "'dt_out' must be finite"),
])
def test_bad_cases_raise_value_error(mutate, words):
    case = json.loads(CASE.read_text())
    mutate(case)
    with pytest.raises(ValueError) as e:
        fizzy.simulate(case)
    assert words in str(e.value)


def test_bad_options_and_objects():
    with pytest.raises(ValueError, match="method"):
        fizzy.simulate(CASE, method="euler")
    with pytest.raises(ValueError, match="backend"):
        fizzy.simulate(CASE, backend="bullet")
    with pytest.raises(ValueError):
        fizzy.simulate(CASE, rtol=-1.0)
    with pytest.raises(ValueError, match="does not exist"):
        fizzy.simulate("/nonexistent/case.json")
    with pytest.raises(TypeError, match="cannot use a value of type"):
        fizzy.simulate({"design": object()})
    with pytest.raises(TypeError):
        fizzy.simulate(42)
