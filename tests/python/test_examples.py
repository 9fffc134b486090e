"""The examples in examples/python run (small sizes) and say what they should."""
import os
import re
import subprocess
import sys

import pytest

from conftest import REPO

EX = REPO / "examples" / "python"


def run(script, *args, timeout=300):
    r = subprocess.run([sys.executable, str(EX / script), *map(str, args)], capture_output=True, text=True,
                       timeout=timeout, env=os.environ.copy())
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_random_policy():
    out = run("random_policy.py", "--episodes", 3, "--seed", 1)
    assert len(re.findall(r"^episode \d: return", out, re.M)) == 3
    assert "random policy:" in out


def test_vmc_evaluation(cli_json):
    out = run("vmc_evaluation.py", "--trials", 40, "--threads", 2)
    row = cli_json("evaluate", "--design", "optimized", "--trials", 40, "--json")
    assert f"success {100 * row['success_rate']:5.1f} %  time {row['median_time_s']:5.2f} s" in out
    assert "numpy goal feedback" in out


def test_design_search_improves_on_the_start():
    out = run("design_search.py", "--generations", 4, "--population", 12, "--trials", 6, "--final-trials", 40)
    best = [float(x) for x in re.findall(r"best\s+([\d.]+) s", out)]
    assert len(best) == 4 and all(0 < b <= 20.0 for b in best)
    import fizzy
    start = fizzy.vmc_proxy([fizzy.Design.preset("original")], trials=6, seed=1000)[0]
    assert best[0] < start  # generation 0's best beats the original body on the same trials
    rates = dict(re.findall(r"VMC on (\w+)\s*: success\s+([\d.]+) %", out))
    assert set(rates) == {"original", "found"}


@pytest.mark.slow
def test_pytorch_policy_gradient_learns(tmp_path):
    pytest.importorskip("torch")
    curve = tmp_path / "curve.png"
    out = run("pg_torch.py", "--iterations", 30, "--plot", curve, timeout=1800)
    assert curve.stat().st_size > 10000, out
    first = re.search(r"first \d+ iterations: return (-?[\d.]+), success ([\d.]+) %", out)
    last = re.search(r"last \d+ iterations: return (-?[\d.]+), success ([\d.]+) %", out)
    assert first and last, out
    assert float(last.group(1)) > float(first.group(1)) + 20.0, out
    assert float(last.group(2)) > float(first.group(2)) + 10.0, out
