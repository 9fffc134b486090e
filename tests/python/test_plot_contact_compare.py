"""scripts/plot_contact_compare.py (the figure of docs/dynamics.md §12.3): comparison files
and contact_learned.py study folders, LABEL=PATH, the table of what was drawn, the McNemar
and bootstrap marks, the title, and bad input (exit 2, one line, no PNG). Synthetic
comparisons, nothing simulated (a few CPU-seconds)."""
import csv
import importlib.util
import io
import json
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO

SCRIPT = REPO / "scripts" / "plot_contact_compare.py"
SIMS = ("rolling", "hybrid", "mujoco")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TOL = 1e-12  # the table prints the inputs' floats back (repr round-trips them); marks sit at 100 x a rate
COLOURS = {"rolling": (31, 119, 180), "hybrid": (255, 127, 14)}  # tab:blue, tab:orange


def load_script():
    spec = importlib.util.spec_from_file_location("plot_contact_compare", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_comparison(path, rates, p=(0.5, 0.5), time_ci=((-1.0, 1.0), (-1.0, 1.0)), design="original",
                     trials=500, seed=0, base_time=5.0):
    """A contact_compare.py result: success rates (rolling, hybrid, mujoco), McNemar p and the
    median-time-difference interval of rolling and hybrid against MuJoCo; every number of a
    simulator differs from the others' (so a mixed-up column shows in the table)."""
    sims = {}
    for k, (x, r) in enumerate(zip(SIMS, rates)):
        sims[x] = {"success_rate": r, "success_ci95": [r - 0.03 - 0.001 * k, min(1.0, r + 0.02 + 0.001 * k)],
                   "median_time_s": base_time + 0.25 * k, "p05_time_s": 1.0 + 0.1 * k,
                   "p95_time_s": 15.0 + k, "mean_flight_s": 0.0, "mean_sliding_s": 0.0,
                   "flagged_or_left_rolling_rate": 0.5, "summary": {}}
    pairs = {}
    for (x, y), px, ci in zip((("rolling", "mujoco"), ("hybrid", "mujoco")), p, time_ci):
        pairs[f"{x}_vs_{y}"] = {"success_diff": sims[y]["success_rate"] - sims[x]["success_rate"],
                                "mcnemar_p": px, "median_time_diff_ci95": list(ci), "wilcoxon_p": 0.5}
    pairs["rolling_vs_hybrid"] = {"mcnemar_p": 0.9, "median_time_diff_ci95": [-1.0, 1.0]}
    path.write_text(json.dumps({"controller": "vmc", "design": design, "constants": "spec", "trials": trials,
                                "seed": seed, "simulators": sims, "pairs": pairs,
                                "agreement_with_mujoco": {}}))
    return {"simulators": sims, "pairs": pairs}


def write_study(folder, algorithm="sac"):
    """A contact_learned.py folder: comparisons written out of the study's order, with the
    runs, logs and text tables that sit beside them."""
    folder.mkdir()
    want = {}
    for name, rates in (("hyb_s1", (0.61, 0.62, 0.63)), ("rol_s2", (0.71, 0.72, 0.73)),
                        ("rol_s1", (0.81, 0.82, 0.83))):
        want[name] = write_comparison(folder / f"cmp_{name}.json", rates)
        (folder / f"cmp_{name}.txt").write_text("table\n")
        (folder / name).mkdir()
        (folder / name / "summary.json").write_text("{}")
    (folder / "summary.json").write_text(json.dumps({"algorithm": algorithm, "runs": {}}))
    return want


def run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and data[12:16] == b"IHDR", "not a PNG"
    return struct.unpack(">II", data[16:24])


def table(stdout):
    return list(csv.DictReader(io.StringIO(stdout)))


def test_files_and_study_folders_with_labels_are_drawn_and_tabled(tmp_path):
    want = write_study(tmp_path / "study")
    vmc = write_comparison(tmp_path / "vmc_original.json", (0.646, 0.640, 0.620))
    other = write_comparison(tmp_path / "ppo_run.json", (0.9, 0.88, 0.87))
    out = tmp_path / "fig.png"
    r = run(f"SAC={tmp_path / 'study'}", f"VMC={tmp_path / 'vmc_original.json'}", tmp_path / "ppo_run.json",
            "--out", out, "--table")
    assert r.returncode == 0, r.stderr
    rows = table(r.stdout)
    labels = list(dict.fromkeys(row["label"] for row in rows))
    # The study's order (rolling-trained first, then by seed), LABEL first (the algorithm
    # left out: the label names it); LABEL=PATH names a file's row, else the file's name does.
    assert labels == ["SAC: trained rolling, seed 1", "SAC: trained rolling, seed 2",
                      "SAC: trained hybrid, seed 1", "VMC", "ppo_run"]
    assert len(rows) == 3 * len(labels) and [row["simulator"] for row in rows[:3]] == list(SIMS)
    source = dict(zip(labels, [want["rol_s1"], want["rol_s2"], want["hyb_s1"], vmc, other]))
    for row in rows:
        s = source[row["label"]]["simulators"][row["simulator"]]
        assert row["design"] == "original" and row["trials"] == "500"
        for col, val in (("success_rate", s["success_rate"]), ("success_ci95_lo", s["success_ci95"][0]),
                         ("success_ci95_hi", s["success_ci95"][1]), ("median_time_s", s["median_time_s"]),
                         ("p05_time_s", s["p05_time_s"]), ("p95_time_s", s["p95_time_s"])):
            assert float(row[col]) == pytest.approx(val, rel=TOL), (row["label"], row["simulator"], col)
        if row["simulator"] != "mujoco":
            pair = source[row["label"]]["pairs"][f"{row['simulator']}_vs_mujoco"]
            assert float(row["mcnemar_p_vs_mujoco"]) == pytest.approx(pair["mcnemar_p"], rel=TOL)
        else:
            assert row["mcnemar_p_vs_mujoco"] == ""
    width, height = png_size(out)
    # 12 x (1.9 + 0.62 per row) inches at 120 dpi: five rows.
    assert width == 1440 and 560 <= height <= 620
    # Without a label the folder's name leads the rows, then the algorithm of summary.json.
    r = run(tmp_path / "study", "--out", out, "--table")
    assert r.returncode == 0, r.stderr
    assert table(r.stdout)[0]["label"] == "study: SAC trained rolling, seed 1"
    assert png_size(out)[1] < height  # three rows: shorter


def drawn(monkeypatch, tmp_path, *args):
    """Run main() in this process and keep its figure (the script closes it otherwise)."""
    plot = load_script()
    monkeypatch.setattr(plot.plt, "close", lambda *a, **k: None)
    plot.main([*map(str, args), "--out", str(tmp_path / "fig.png")])
    fig = plot.plt.gcf()
    monkeypatch.undo()
    return plot, fig


def marks(ax, text):
    """The (x, y, colour) of each annotation reading `text`, sorted by position."""
    return sorted((*t.xy, t.get_color()) for t in ax.texts if t.get_text() == text)


def same_marks(got, want):
    return len(got) == len(want) and all(
        g[:2] == pytest.approx(w[:2], abs=TOL) and g[2] == w[2] for g, w in zip(got, sorted(want)))


def test_mcnemar_and_bootstrap_marks_sit_beside_the_simulator_that_differs(tmp_path, monkeypatch):
    # Row 0: rolling differs from MuJoCo in success (p 0.01), hybrid in time (its interval
    # of median(MuJoCo) - median(hybrid) is above 0). Row 1: rolling's p exactly 0.05 and
    # its interval touching 0 (no marks), hybrid's p just below and its interval below 0.
    write_comparison(tmp_path / "a.json", (0.9, 0.8, 0.7), p=(0.01, 0.6), time_ci=((-1, 1), (0.2, 0.9)))
    write_comparison(tmp_path / "b.json", (0.5, 0.5, 0.5), p=(0.05, 0.049999), time_ci=((0.0, 1.0), (-2, -0.1)))
    plot, fig = drawn(monkeypatch, tmp_path, tmp_path / "a.json", tmp_path / "b.json")
    ax_s, ax_t = fig.axes
    # '*' at the upper end of the Wilson interval (%), in the simulator's colour, on its
    # row (rolling 0.24 above the row's centre, hybrid on it).
    assert same_marks(marks(ax_s, "*"), [(92.0, -0.24, "tab:blue"), (52.1, 1.0, "tab:orange")]), marks(ax_s, "*")
    # '†' at the end of the p05-p95 bar (hybrid's p95 is 16 s in both rows).
    assert same_marks(marks(ax_t, "†"), [(16.0, 0.0, "tab:orange"), (16.0, 1.0, "tab:orange")]), marks(ax_t, "†")
    plot.plt.close(fig)


def test_title_names_designs_and_trials_and_labels_carry_differing_designs(tmp_path, monkeypatch):
    for folder in ("proxy_s1", "proxy_s2"):
        (tmp_path / folder).mkdir()
    write_comparison(tmp_path / "a.json", (0.9, 0.8, 0.7), design=str(tmp_path / "proxy_s1" / "found_design.json"))
    write_comparison(tmp_path / "b.json", (0.9, 0.8, 0.7), design=str(tmp_path / "proxy_s2" / "found_design.json"),
                     trials=200)
    write_comparison(tmp_path / "c.json", (0.9, 0.8, 0.7), design="original")
    plot, fig = drawn(monkeypatch, tmp_path, tmp_path / "a.json", tmp_path / "b.json", "--title", "Session 12")
    title = fig._suptitle.get_text()
    assert title.startswith("Session 12\n")
    assert "designs found_design (proxy_s1), found_design (proxy_s2)" in title and "200-500 trials" in title
    ticks = [t.get_text() for t in fig.axes[0].get_yticklabels()]
    assert ticks == ["a\nfound_design (proxy_s1)", "b\nfound_design (proxy_s2)"]
    plot.plt.close(fig)
    plot, fig = drawn(monkeypatch, tmp_path, tmp_path / "c.json")
    assert "design original, 500 trials per simulator (seed 0)" in fig._suptitle.get_text()
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["c"]
    plot.plt.close(fig)


def bad_inputs(tmp_path):
    """(arguments, the message's telling part) for each bad input."""
    good = tmp_path / "good.json"
    write_comparison(good, (0.9, 0.8, 0.7))
    (tmp_path / "nosims.json").write_text(json.dumps({"algorithm": "sac", "runs": {}}))
    (tmp_path / "notjson.json").write_text("{\"simulators\": {")
    d = json.loads(good.read_text())
    del d["simulators"]["mujoco"]
    (tmp_path / "nomujoco.json").write_text(json.dumps(d))
    d = json.loads(good.read_text())
    del d["simulators"]["hybrid"]["p95_time_s"]
    (tmp_path / "nop95.json").write_text(json.dumps(d))
    d = json.loads(good.read_text())
    del d["pairs"]["rolling_vs_mujoco"]
    (tmp_path / "nopair.json").write_text(json.dumps(d))
    (tmp_path / "empty_study").mkdir()
    (tmp_path / "empty_study" / "summary.json").write_text("{}")
    return [
        ([], "no inputs"),
        ([good, tmp_path / "missing.json"], f"'{tmp_path / 'missing.json'}' does not exist"),
        ([tmp_path / "nosims.json"], f"'{tmp_path / 'nosims.json'}' has no \"simulators\""),
        ([tmp_path / "notjson.json"], f"'{tmp_path / 'notjson.json'}' is not JSON"),
        ([tmp_path / "nomujoco.json"], "\"simulators\" has no \"mujoco\""),
        ([tmp_path / "nop95.json"], "simulators.hybrid.p95_time_s is missing"),
        ([tmp_path / "nopair.json"], "pairs.rolling_vs_mujoco.mcnemar_p is missing"),
        ([tmp_path / "empty_study"], "is a folder without cmp_*.json files"),
        ([f"={good}"], "expected LABEL=PATH"),
        ([good, f"good={good}"], "are both labelled 'good'"),
    ]


def test_bad_input_exits_2_with_one_line_and_writes_no_png(tmp_path, monkeypatch, capsys):
    cases = bad_inputs(tmp_path)
    out = tmp_path / "fig.png"
    before = sorted(os.listdir(tmp_path))
    for args, message in cases:
        plot = load_script()
        with pytest.raises(SystemExit) as e:
            plot.main([*map(str, args), "--out", str(out)])
        err = capsys.readouterr()
        assert e.value.code == 2, args
        assert err.err.startswith("plot_contact_compare.py: ") and message in err.err, (args, err.err)
        assert err.err.count("\n") == 1 and err.out == ""
        # Nothing written: no PNG and no temporary file left beside it.
        assert sorted(os.listdir(tmp_path)) == before, args
    # The command as run, with a figure already there: left as it was.
    out.write_bytes(b"the previous figure")
    r = run(tmp_path / "good.json", tmp_path / "nosims.json", "--out", out)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == f"plot_contact_compare.py: '{tmp_path / 'nosims.json'}' has no \"simulators\": " \
                       "not a contact_compare.py result\n"
    assert out.read_bytes() == b"the previous figure"
    r = run(tmp_path / "good.json", "--out", tmp_path / "no_such_folder" / "fig.png")
    assert r.returncode == 2 and "--out: the folder of" in r.stderr


def test_the_png_is_a_figure_in_the_simulators_colours(tmp_path):
    import matplotlib.image
    write_comparison(tmp_path / "a.json", (0.9, 0.8, 0.7))
    out = tmp_path / "fig.png"
    r = run(tmp_path / "a.json", "--out", out)
    assert r.returncode == 0, r.stderr
    img = matplotlib.image.imread(str(out))  # decodes: a valid PNG
    assert img.shape[1] == 1440 and 290 <= img.shape[0] <= 330  # one row: 2.52 in
    rgb = np.round(255 * img[..., :3]).astype(int)

    def present(colour):
        return bool(np.any(np.all(rgb == colour, axis=-1)))

    for name, colour in COLOURS.items():
        assert present(colour), name
    assert present((0, 0, 0))  # MuJoCo's black
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask  # a plain new file's mode, not mkstemp's 0600


def test_a_failure_while_saving_leaves_no_half_written_png(tmp_path, monkeypatch):
    import matplotlib.figure
    write_comparison(tmp_path / "a.json", (0.9, 0.8, 0.7))
    out = tmp_path / "fig.png"
    out.write_bytes(b"the previous figure")

    def half_written(self, fname, **kw):
        with open(fname, "wb") as f:
            f.write(PNG_MAGIC)
        raise OSError(28, "No space left on device")

    plot = load_script()
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", half_written)
    with pytest.raises(OSError):
        plot.main([str(tmp_path / "a.json"), "--out", str(out)])
    assert out.read_bytes() == b"the previous figure"
    assert sorted(os.listdir(tmp_path)) == ["a.json", "fig.png"]
