"""scripts/contact_learned.py: the `fizzy train` command of each algorithm, the study's
summary.json, and no reuse of another algorithm's run. A stand-in `fizzy` records its
arguments and writes a finished run; the comparisons are written beforehand, so nothing is
trained or simulated (seconds)."""
import json
import os
import shutil
import subprocess
import sys

from conftest import REPO

SCRIPT = REPO / "scripts" / "contact_learned.py"

FAKE_FIZZY = f"""#!{sys.executable}
import json, os, sys
args = sys.argv[1:]
out = args[args.index("--out") + 1]
os.makedirs(out, exist_ok=True)
with open(os.path.join(out, "argv.json"), "w") as f:
    json.dump(args, f)
with open(os.path.join(out, "policy.json"), "w") as f:
    json.dump({{"algorithm": args[args.index("--algorithm") + 1]}}, f)
with open(os.path.join(out, "summary.json"), "w") as f:
    f.write("{{}}")
"""


def fake_fizzy(tmp_path):
    exe = tmp_path / "fizzy"
    exe.write_text(FAKE_FIZZY)
    exe.chmod(0o755)
    return exe


def write_comparison(path, rates):
    """A contact_compare.py result with the given success rates (rolling, hybrid, mujoco)."""
    sims = {x: {"success_rate": r, "success_ci95": [r - 0.01, r + 0.01], "median_time_s": 5.0}
            for x, r in zip(("rolling", "hybrid", "mujoco"), rates)}
    pairs = {f"{x}_vs_{y}": {"success_diff": sims[y]["success_rate"] - sims[x]["success_rate"], "mcnemar_p": 0.5}
             for x, y in (("rolling", "mujoco"), ("hybrid", "mujoco"), ("rolling", "hybrid"))}
    path.write_text(json.dumps({"simulators": sims, "pairs": pairs}))


def study(tmp_path, out, *flags):
    out.mkdir(exist_ok=True)
    write_comparison(out / "cmp_rol_s1.json", (0.9, 0.8, 0.7))
    write_comparison(out / "cmp_rol_s2.json", (0.7, 0.6, 0.5))
    return subprocess.run([sys.executable, str(SCRIPT), "--fizzy", str(fake_fizzy(tmp_path)), "--out", str(out),
                           "--train-contact", "rolling", "--seeds", "1", "2", *flags],
                          capture_output=True, text=True)


def test_ppo_is_the_default_and_its_command_is_unchanged(tmp_path):
    out = tmp_path / "ppo"
    r = study(tmp_path, out)
    assert r.returncode == 0, r.stderr
    argv = json.loads((out / "rol_s1" / "argv.json").read_text())
    # The command of docs/dynamics.md §12.3's PPO rows, word for word.
    assert argv == ["train", "--algorithm", "ppo", "--env", "fizzy", "--design", "original", "--steps", "6000000",
                    "--seed", "1", "--threads", "1", "--lr-schedule", "linear", "--options",
                    str(out / "ppo_options.json"), "--contact", "rolling", "--checkpoint-every", "1000000",
                    "--no-plot", "--out", str(out / "rol_s1")]
    assert json.loads((out / "ppo_options.json").read_text()) == {"n_steps": 512, "batch_size": 512}
    s = json.loads((out / "summary.json").read_text())
    assert s["algorithm"] == "ppo" and s["steps"] == 6_000_000
    assert s["spread"]["rolling"]["mujoco"] == {"mean": 0.6, "min": 0.5, "max": 0.7}
    assert "PPO on original" in r.stdout


def test_sac_trains_as_the_reproduce_pipeline_does(tmp_path):
    out = tmp_path / "sac"
    r = study(tmp_path, out, "--algo", "sac", "--design", "optimized")
    assert r.returncode == 0, r.stderr
    argv = json.loads((out / "rol_s2" / "argv.json").read_text())
    assert argv == ["train", "--algorithm", "sac", "--env", "fizzy", "--design", "optimized", "--steps", "200000",
                    "--seed", "2", "--threads", "1", "--contact", "rolling", "--checkpoint-every", "20000",
                    "--no-plot", "--out", str(out / "rol_s2")]
    assert not (out / "ppo_options.json").exists()
    s = json.loads((out / "summary.json").read_text())
    assert s["algorithm"] == "sac" and s["steps"] == 200_000 and s["design"] == "optimized"
    assert abs(s["spread"]["rolling"]["rolling_vs_mujoco"]["mean"] + 0.2) < 1e-12
    assert "SAC on optimized" in r.stdout


def test_a_finished_run_of_the_other_algorithm_is_refused(tmp_path):
    out = tmp_path / "mixed"
    assert study(tmp_path, out).returncode == 0
    os.remove(out / "summary.json")
    # Seed 1's PPO run is gone, seed 2's is finished: refused before seed 1 is trained.
    shutil.rmtree(out / "rol_s1")
    r = study(tmp_path, out, "--algo", "sac")
    assert r.returncode == 2
    assert "rol_s2' holds a ppo run, not --algo sac" in r.stderr
    assert not (out / "rol_s1").exists() and not (out / "summary.json").exists()


def test_constants_reach_training_and_every_evaluation(tmp_path):
    out = tmp_path / "cal"
    out.mkdir()
    # Seed 1 is compared already (under the same constants); seed 2's comparison is what
    # the script runs: a stand-in contact_compare.py cannot be swapped in, so check the
    # command it would run through the training stand-in and the summary.
    for name in ("cmp_rol_s1.json", "cmp_rol_s2.json"):
        write_comparison(out / name, (0.9, 0.8, 0.7))
        d = json.loads((out / name).read_text())
        (out / name).write_text(json.dumps(dict(d, constants="paper-calibrated")))
    r = subprocess.run([sys.executable, str(SCRIPT), "--fizzy", str(fake_fizzy(tmp_path)), "--out", str(out),
                        "--train-contact", "rolling", "--seeds", "1", "2", "--algo", "sac",
                        "--constants", "paper-calibrated"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    argv = json.loads((out / "rol_s1" / "argv.json").read_text())
    assert argv[-5:] == ["--constants", "paper-calibrated", "--no-plot", "--out", str(out / "rol_s1")]
    assert json.loads((out / "summary.json").read_text())["constants"] == "paper-calibrated"


def test_a_comparison_under_other_constants_is_refused(tmp_path):
    out = tmp_path / "mixed_constants"
    assert study(tmp_path, out).returncode == 0  # comparisons without the key: spec
    os.remove(out / "summary.json")
    r = study(tmp_path, out, "--constants", "paper-calibrated")
    assert r.returncode == 2
    assert "cmp_rol_s1.json' was run with --constants spec, not paper-calibrated" in r.stderr
    assert not (out / "summary.json").exists()
