"""scripts/compare_runs.py: the refactor check finds changed values and only those."""
import json
import subprocess
import sys

from conftest import REPO

SCRIPT = REPO / "scripts" / "compare_runs.py"


def run(a, b, *flags):
    return subprocess.run([sys.executable, str(SCRIPT), str(a), str(b), *flags],
                          capture_output=True, text=True)


def write_tree(root, result, csv_text, figure=b"png"):
    (root / "stages" / "s").mkdir(parents=True)
    (root / "stages" / "s" / "result.json").write_text(json.dumps(result))
    (root / "stages" / "s" / "history.csv").write_text(csv_text)
    (root / "fig.png").write_bytes(figure)


def test_timings_paths_and_figures_do_not_count(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    write_tree(a, {"best": 1.25, "wall_s": 3.0, "out": str(a / "stages"), "rows": [1, 2]},
               "gen,best,wall_s\n1,0.5,1.0\n")
    write_tree(b, {"best": 1.25, "wall_s": 9.0, "out": str(b / "stages"), "rows": [1, 2]},
               "gen,best,wall_s\n1,0.5,7.0\n", figure=b"other png")
    r = run(a, b)
    assert r.returncode == 0, r.stdout
    assert "fig.png: bytes differ" in r.stdout


def test_a_changed_number_fails_and_is_named(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    write_tree(a, {"table": {"vmc": [0.646, 14.27]}}, "gen,best\n1,0.5\n2,0.4\n")
    write_tree(b, {"table": {"vmc": [0.646, 14.28]}}, "gen,best\n1,0.5\n2,0.41\n")
    r = run(a, b)
    assert r.returncode == 1
    assert ".table.vmc[1]: 14.27 -> 14.28" in r.stdout
    assert "row 2 best: 0.4 -> 0.41" in r.stdout


def test_added_fields_and_columns_are_format_changes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    write_tree(a, {"best": 1.0}, "gen,best\n1,0.5\n")
    write_tree(b, {"best": 1.0, "contact": "rolling"}, "gen,best,mode\n1,0.5,rolling\n")
    assert run(a, b).returncode == 1
    r = run(a, b, "--allow-format")
    assert r.returncode == 0, r.stdout
    assert ".contact added" in r.stdout and "columns added ['mode']" in r.stdout
    # A file that vanished is a difference, format flag or not.
    (b / "stages" / "s" / "history.csv").unlink()
    assert run(a, b, "--allow-format").returncode == 1


def test_bad_input_exits_2(tmp_path):
    a = tmp_path / "a"
    write_tree(a, {"best": 1.0}, "gen\n1\n")
    assert run(a, tmp_path / "missing").returncode == 2
    b = tmp_path / "b"
    write_tree(b, {"best": 1.0}, "gen\n1\n")
    (b / "stages" / "s" / "result.json").write_text("{not json")
    r = run(a, b)
    assert r.returncode == 2 and "result.json" in r.stderr
