"""scripts/contact_fidelity.py: hybrid records matched to the rolling study by design, the
statistics on the matched designs, diverged trainings marked, other records refused."""
import json
import subprocess
import sys

import numpy as np

from conftest import REPO

SCRIPT = REPO / "scripts" / "contact_fidelity.py"


def design(k):
    return {"R": 0.1, "m_b": 0.1 + 0.01 * k, "mu": 1.0}


def summary(mean, success, modes=False):
    s = {"mean_time_s": mean, "success_rate": success}
    if modes:
        s["modes"] = {"sliding_time_share": 0.1, "painleve_rate": 0.05}
    return s


def write_rolling(root, n):
    designs = [{"label": f"d{k}", "group": "lhs", "design": design(k), "proxy": 10.0 + k,
                "vmc": summary(9.0 + k, 0.5), "ppo": {"score": 8.0 + k, "summary": summary(8.0 + k, 0.6)}}
               for k in range(n)]
    root.mkdir()
    (root / "result.json").write_text(json.dumps({"settings": {"seed": 1}, "designs": designs}))


def write_hybrid(root, rows, contact="hybrid"):
    (root / "designs").mkdir(parents=True)
    for i, (k, proxy, vmc, ppo, diverged) in enumerate(rows):
        v = {"job": {"kind": "vmc_row", "design": design(k), "proxy": {"contact": contact}},
             "result": {"proxy_score": proxy, "summary": summary(vmc, 0.4, modes=True)}}
        tr = {"contact": contact} if contact else {}
        p = {"job": {"kind": "ppo_design", "design": design(k), "training": tr},
             "result": ({"score": 20.0, "summary": None, "diverged": "environment 0 diverged"} if diverged else
                        {"score": ppo, "summary": summary(ppo, 0.7, modes=True)})}
        (root / "designs" / f"v{i}.json").write_text(json.dumps(v))
        (root / "designs" / f"p{i}.json").write_text(json.dumps(p))


def run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)


def ranks(x):
    return np.argsort(np.argsort(x)).astype(float)


def test_matched_designs_statistics_and_diverged(tmp_path):
    write_rolling(tmp_path / "r", 6)
    # Designs 1..5 under hybrid (0 not run); design 3's training diverged (scored 20 s).
    hyb = [(1, 12.0, 11.0, 9.5, False), (2, 11.0, 10.0, 7.0, False), (3, 15.0, 14.0, 0.0, True),
           (4, 13.0, 12.5, 10.0, False), (5, 14.0, 13.0, 12.0, False)]
    write_hybrid(tmp_path / "h", hyb)
    out = tmp_path / "c.json"
    r = run("--rolling", tmp_path / "r", "--hybrid", tmp_path / "h", "--out", out)
    assert r.returncode == 0, r.stderr
    c = json.loads(out.read_text())
    assert c["designs"] == ["d1", "d2", "d3", "d4", "d5"]
    proxy = [12.0, 11.0, 15.0, 13.0, 14.0]
    ppo = [9.5, 7.0, 20.0, 10.0, 12.0]
    rho = np.corrcoef(ranks(proxy), ranks(ppo))[0, 1]  # Spearman without ties, by hand
    assert abs(c["hybrid"]["spearman_proxy_ppo"]["estimate"] - rho) < 1e-12
    assert c["hybrid"]["proxy_best"] == "d2" and c["hybrid"]["ppo_best"] == "d2"
    assert c["hybrid"]["regret_s"] == 0.0
    # Rolling scores rise with k, so rolling and hybrid PPO agree as hybrid PPO's ranks do with k.
    rho_across = np.corrcoef(ranks([8.0 + k for k in range(1, 6)]), ranks(ppo))[0, 1]
    assert abs(c["across"]["ppo"]["estimate"] - rho_across) < 1e-12
    assert [row["hybrid"]["diverged"] for row in c["rows"]] == [False, False, True, False, False]
    assert c["hybrid_without_diverged"]["designs"] == 4
    assert "diverged" in r.stdout


def test_rolling_records_as_hybrid_are_refused(tmp_path):
    write_rolling(tmp_path / "r", 4)
    write_hybrid(tmp_path / "h", [(k, 1.0 + k, 1.0 + k, 1.0 + k, False) for k in range(4)], contact=None)
    r = run("--rolling", tmp_path / "r", "--hybrid", tmp_path / "h")
    assert r.returncode != 0
    assert "not a hybrid record" in r.stderr
    assert run("--rolling", tmp_path / "none", "--hybrid", tmp_path / "h").returncode != 0
