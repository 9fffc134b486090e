"""scripts/contact_compare.py: one controller on one trial set under rolling, hybrid and
MuJoCo. Its rows must be the harness's (fizzy.evaluate) under the same constants; a few
trials, seconds."""
import json
import subprocess
import sys

import fizzy
from conftest import REPO

SCRIPT = REPO / "scripts" / "contact_compare.py"


def test_each_column_is_the_harness_row_under_the_chosen_constants(tmp_path):
    out = tmp_path / "cal.json"
    r = subprocess.run([sys.executable, str(SCRIPT), "--controller", "vmc", "--design", "original", "--trials", "6",
                        "--seed", "3", "--constants", "paper-calibrated", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = json.loads(out.read_text())
    assert got["constants"] == "paper-calibrated"
    for name, kw in (("rolling", dict(contact="rolling")), ("hybrid", dict(contact="hybrid")),
                     ("mujoco", dict(backend="mujoco"))):
        want = fizzy.evaluate("vmc", "original", trials=6, seed=3, threads=1, constants="paper-calibrated", **kw)
        s = got["simulators"][name]
        assert s["summary"]["success_rate"] == want["success_rate"]
        assert s["summary"]["median_time_s"] == want["median_time_s"]
    # The constants matter on these trials: the SPEC set's hybrid column differs (so the
    # option is not silently dropped).
    spec = fizzy.evaluate("vmc", "original", trials=6, seed=3, threads=1, contact="hybrid")
    assert spec["mean_time_s"] != got["simulators"]["hybrid"]["summary"]["mean_time_s"]
