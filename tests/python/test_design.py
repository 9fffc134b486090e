import json
import pickle

import numpy as np
import pytest

import fizzy


def test_presets_match_the_cli(cli_json, tmp_path):
    d = fizzy.Design.preset("original")
    row = cli_json("evaluate", "--design", "original", "--trials", 1, "--json")
    assert d.to_dict() == row["design"]
    o = fizzy.Design.preset("optimized")
    assert o.to_dict() == cli_json("evaluate", "--design", "optimized", "--trials", 1, "--json")["design"]
    assert d != o and d == fizzy.Design.preset("original")
    np.testing.assert_array_equal(d.params, [0.15, 0.027, 0.15, 0.0136, 0.0316, 0.0248])
    assert d.no_load_speed == 20.0 and d.shell_inertia == "solid"


def test_kwargs_file_dict_round_trip(tmp_path):
    d = fizzy.Design(R=0.1, m_s=0.15, m_a=0.027, m_b=0.15, a=0.0136, r=0.0316, b=0.0248, tau_max=0.2)
    assert d.no_load_speed is None  # explicit design: ideal source unless given
    p = tmp_path / "d.json"
    p.write_text(json.dumps(d.to_dict()))
    assert fizzy.Design.from_file(p) == d
    p.write_text(json.dumps({"design": d.to_dict(), "score": 1.0}))  # as fizzy optimize writes
    assert fizzy.Design.from_file(str(p)) == d
    assert fizzy.Design.from_dict(d.to_dict()) == d
    assert d.replace(m_b=0.2).m_b == 0.2 and d.replace(m_b=0.2) != d
    assert fizzy.Design.preset("original", m_b=0.2) == fizzy.Design.preset("original").replace(m_b=0.2)
    theta = np.array([0.06, 0.1, 0.25, 0.001, 0.045, 0.002])
    np.testing.assert_array_equal(d.with_params(theta).params, theta)


def test_print_hash_pickle():
    d = fizzy.Design.preset("original")
    text = repr(d)
    assert text.startswith("Design(R=0.1, m_s=0.15,") and "no_load_speed=20.0" in text
    assert str(d) == text
    assert hash(d) == hash(fizzy.Design.preset("original"))
    assert len({d, fizzy.Design.preset("original"), fizzy.Design.preset("optimized")}) == 2
    assert pickle.loads(pickle.dumps(d)) == d
    assert d != "original" and d != 3
    with pytest.raises(AttributeError):
        d.m_s = 1.0  # immutable: every Design is a validated one


@pytest.mark.parametrize("make, words", [
    (lambda: fizzy.Design.preset("original", b=0.2), ["b must be < R"]),
    (lambda: fizzy.Design.preset("original", m_s=-1.0), ["m_s must be > 0"]),
    (lambda: fizzy.Design.preset("original", r=0.09), ["block can leave the shell"]),
    (lambda: fizzy.Design.preset("original", m_a=float("nan")), ["design.m_a", "finite"]),
    (lambda: fizzy.Design.preset("original", mass=1.0), ["unknown field 'design.mass'"]),
    (lambda: fizzy.Design.preset("original", m_s="heavy"), ["design.m_s", "must be a number"]),
    (lambda: fizzy.Design.preset("huge"), ["unknown design preset 'huge'"]),
    (lambda: fizzy.Design(m_s=0.1), ["missing field 'design.R'"]),
    (lambda: fizzy.Design.preset("original").with_params([0.1, 0.1, 0.1, 0.0, 0.2, 0.0]), ["block can leave"]),
    (lambda: fizzy.Design.preset("original").with_params([1, 2]), ["6 numbers"]),
    (lambda: fizzy.Design.preset("original", shell_inertia="hollow"), ["shell_inertia"]),
])
def test_bad_designs_raise_value_error_naming_field_and_rule(make, words):
    with pytest.raises(ValueError) as e:
        make()
    for w in words:
        assert w in str(e.value), str(e.value)


def test_same_message_as_the_cli(run_cli, tmp_path):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps({"preset": "original", "b": 0.2}))
    r = run_cli("evaluate", "--design", p, "--trials", 1, check=False)
    assert r.returncode == 2
    with pytest.raises(ValueError) as e:
        fizzy.Design.from_file(p)
    assert str(e.value) in r.stderr
    with pytest.raises(ValueError, match="does not exist"):
        fizzy.Design.from_file(tmp_path / "missing.json")
