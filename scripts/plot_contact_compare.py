#!/usr/bin/python3
"""Figure of three-simulator comparisons (docs/dynamics.md §12.3): each controller's success
rate and time to target under the rolling model, the hybrid model and MuJoCo.

    /usr/bin/python3 scripts/plot_contact_compare.py [LABEL=]PATH [...] --out FIG.png [--title T] [--table]

PATH is a scripts/contact_compare.py result (one JSON per controller; its row is labelled
LABEL, else the file's name) or a scripts/contact_learned.py study folder (one row per
cmp_<contact>_s<seed>.json in it, rolling-trained first, then by seed; labelled
"LABEL: SAC trained rolling, seed 1", LABEL defaulting to the folder's name; the algorithm
from its summary.json, left out when LABEL names it).

Left panel: success rate with its Wilson 95 % interval; '*' at the end of the rolling or
hybrid interval when McNemar's exact test against MuJoCo on the same trials gives p < 0.05.
Right panel: median time to target (failures count as the time limit, as in
contact_compare.py) with the p05-p95 range as a thin bar; '†' when the paired bootstrap
95 % interval of the median difference against MuJoCo excludes 0. --table prints what was
drawn as CSV on standard output.

Bad input (a missing or unreadable path, a JSON that is not a comparison, a folder without
comparisons, no inputs, two rows with one label): one message naming it, exit 2, and no PNG
(the figure is drawn to a temporary file beside --out and renamed). Agg backend.
"""
import argparse
import csv
import json
import math
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SIMS = ("rolling", "hybrid", "mujoco")
STYLE = {"rolling": dict(color="tab:blue", marker="o", label="rolling (analytic)"),
         "hybrid": dict(color="tab:orange", marker="s", label="hybrid (analytic)"),
         "mujoco": dict(color="black", marker="D", label="MuJoCo")}
# Rows of one controller: rolling above, MuJoCo below (the y axis runs downwards).
OFFSET = {"rolling": -0.24, "hybrid": 0.0, "mujoco": 0.24}
SIM_KEYS = ("success_rate", "median_time_s", "p05_time_s", "p95_time_s")
ALPHA = 0.05  # McNemar p below this is marked
STUDY_FILE = re.compile(r"cmp_(rol|hyb)_s(\d+)\.json$")
TRAINED = {"rol": "rolling", "hyb": "hybrid"}
DPI = 120
WIDTH_IN = 12.0


class InputError(Exception):
    """Bad input: reported as one line, exit 2."""


def number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def number_pair(v):
    return isinstance(v, list) and len(v) == 2 and all(number(x) for x in v)


def success_marked(s):
    """McNemar against MuJoCo below ALPHA (s: a rolling or hybrid entry of a row)."""
    return s["mcnemar_p"] < ALPHA


def time_marked(s):
    """The median difference's bootstrap interval against MuJoCo excludes 0."""
    lo, hi = s["time_diff_ci"]
    return lo > 0 or hi < 0


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        raise InputError(f"cannot read '{path}': {e.strerror}")
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"'{path}' is not JSON ({e})")


def comparison(path, label):
    """One row: the numbers of a contact_compare.py result, checked."""
    d = read_json(path)
    if not isinstance(d, dict) or not isinstance(d.get("simulators"), dict):
        raise InputError(f"'{path}' has no \"simulators\": not a contact_compare.py result")
    row = {"label": label, "path": path, "design": str(d.get("design", "?")), "trials": d.get("trials"),
           "seed": d.get("seed"), "constants": d.get("constants", "spec"), "sims": {}}
    if not isinstance(row["trials"], int) or isinstance(row["trials"], bool) or row["trials"] < 1:
        raise InputError(f"'{path}': \"trials\" is missing or not a positive integer")
    for x in SIMS:
        s = d["simulators"].get(x)
        if not isinstance(s, dict):
            raise InputError(f"'{path}': \"simulators\" has no \"{x}\"")
        for k in SIM_KEYS:
            if not number(s.get(k)):
                raise InputError(f"'{path}': simulators.{x}.{k} is missing or not a number")
        ci = s.get("success_ci95")
        if not number_pair(ci):
            raise InputError(f"'{path}': simulators.{x}.success_ci95 is not a pair of numbers")
        row["sims"][x] = dict({k: float(s[k]) for k in SIM_KEYS}, ci=[float(v) for v in ci])
    for x in ("rolling", "hybrid"):
        key = f"{x}_vs_mujoco"
        pair = d.get("pairs", {}).get(key) if isinstance(d.get("pairs"), dict) else None
        if not isinstance(pair, dict) or not number(pair.get("mcnemar_p")):
            raise InputError(f"'{path}': pairs.{key}.mcnemar_p is missing or not a number")
        ci = pair.get("median_time_diff_ci95")
        if not number_pair(ci):
            raise InputError(f"'{path}': pairs.{key}.median_time_diff_ci95 is not a pair of numbers")
        row["sims"][x]["mcnemar_p"] = float(pair["mcnemar_p"])
        row["sims"][x]["time_diff_ci"] = [float(v) for v in ci]
    return row


def study(folder, label):
    """The rows of a contact_learned.py study folder, in the study's order."""
    names = [n for n in os.listdir(folder) if n.startswith("cmp_") and n.endswith(".json")]
    if not names:
        raise InputError(f"'{folder}' is a folder without cmp_*.json files: not a contact_learned.py study")
    algo = ""
    if os.path.exists(os.path.join(folder, "summary.json")):
        s = read_json(os.path.join(folder, "summary.json"))
        algo = str(s.get("algorithm", "")).upper() + " " if isinstance(s, dict) else ""
    prefix = label or os.path.basename(os.path.normpath(folder))
    if algo.strip().lower() in prefix.lower():
        algo = ""  # SAC=FOLDER: "SAC: trained rolling, seed 1"

    def order(n):
        m = STUDY_FILE.match(n)
        return (0, list(TRAINED).index(m[1]), int(m[2]), n) if m else (1, 0, 0, n)

    rows = []
    for n in sorted(names, key=order):
        m = STUDY_FILE.match(n)
        name = f"{algo}trained {TRAINED[m[1]]}, seed {m[2]}" if m else n[len("cmp_"):-len(".json")]
        rows.append(comparison(os.path.join(folder, n), f"{prefix}: {name}"))
    return rows


def split_label(arg):
    """LABEL=PATH, or PATH (an existing path containing '=' is taken whole)."""
    if "=" in arg and not os.path.exists(arg):
        label, path = arg.split("=", 1)
        if not label or not path:
            raise InputError(f"'{arg}': expected LABEL=PATH with both parts non-empty")
        return label, path
    return None, arg


def read_inputs(args):
    if not args:
        raise InputError("no inputs: give contact_compare.py JSON files and/or contact_learned.py study folders")
    rows = []
    for arg in args:
        label, path = split_label(arg)
        if os.path.isdir(path):
            rows += study(path, label)
        elif os.path.exists(path):
            rows.append(comparison(path, label or os.path.splitext(os.path.basename(path))[0]))
        else:
            raise InputError(f"'{path}' does not exist")
    seen = {}
    for r in rows:
        if r["label"] in seen:
            raise InputError(f"'{seen[r['label']]}' and '{r['path']}' are both labelled '{r['label']}':"
                             " name them with LABEL=PATH")
        seen[r["label"]] = r["path"]
    return rows


def design_names(designs):
    """Short names: a preset as is, a design file by its stem; stems shared by different files
    get the nearest parent folder that tells them apart (…/proxy_s1_hybrid/stages/search/
    found_design.json -> 'found_design (proxy_s1_hybrid)')."""
    stem = {d: os.path.splitext(os.path.basename(d))[0] if ("/" in d or d.endswith(".json")) else d
            for d in designs}

    def folders(d):
        return os.path.normpath(d).split(os.sep)[:-1]

    out = {}
    for d in designs:
        out[d] = stem[d]
        # A relative and an absolute path to one file are one design.
        others = [folders(e) for e in designs if e != d and stem[e] == stem[d]
                  and not (e.endswith(os.sep + d) or d.endswith(os.sep + e))]
        if not others:
            continue
        mine = folders(d)
        for k in range(1, len(mine) + 1):
            if all(len(o) < k or o[-k] != mine[-k] for o in others):
                out[d] = f"{stem[d]} ({mine[-k]})"
                break
        else:
            out[d] = d
    return out


def listing(values, word):
    v = list(dict.fromkeys(values))
    return f"{word} {v[0]}" if len(v) == 1 else f"{word}s " + ", ".join(map(str, v))


def title_of(rows, names, head):
    designs = list(dict.fromkeys(names[r["design"]] for r in rows))
    part = [f"design {designs[0]}" if len(designs) == 1 else
            ("designs " + ", ".join(designs) if len(designs) <= 3 else f"{len(designs)} designs (in the labels)")]
    trials = sorted({r["trials"] for r in rows})
    part.append((f"{trials[0]}" if len(trials) == 1 else f"{trials[0]}-{trials[-1]}") + " trials per simulator")
    seeds = [r["seed"] for r in rows if r["seed"] is not None]
    if seeds:
        part[-1] += f" ({listing(seeds, 'seed')})"
    if any(r["constants"] != "spec" for r in rows):
        part.append("constants " + ", ".join(dict.fromkeys(r["constants"] for r in rows)))
    auto = "Rolling, hybrid and MuJoCo on the same trials: " + ", ".join(part)
    return f"{head}\n{auto}" if head else auto


def draw(rows, out, head):
    names = design_names(list(dict.fromkeys(r["design"] for r in rows)))
    several = len(set(names.values())) > 1
    n = len(rows)
    height = 1.9 + 0.62 * n
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(WIDTH_IN, height), sharey=True)
    for x in SIMS:
        st = STYLE[x]
        y = [i + OFFSET[x] for i in range(n)]
        rate = [100 * r["sims"][x]["success_rate"] for r in rows]
        lo = [100 * r["sims"][x]["ci"][0] for r in rows]
        hi = [100 * r["sims"][x]["ci"][1] for r in rows]
        ax_s.errorbar(rate, y, xerr=[[a - b for a, b in zip(rate, lo)], [b - a for a, b in zip(rate, hi)]],
                      fmt=st["marker"], color=st["color"], ms=5, capsize=2.5, lw=1.2, label=st["label"])
        med = [r["sims"][x]["median_time_s"] for r in rows]
        ax_t.hlines(y, [r["sims"][x]["p05_time_s"] for r in rows], [r["sims"][x]["p95_time_s"] for r in rows],
                    color=st["color"], lw=1.0, alpha=0.8)
        ax_t.plot(med, y, st["marker"], color=st["color"], ms=5, ls="none")
        if x == "mujoco":
            continue
        for i, r in enumerate(rows):
            s = r["sims"][x]
            if success_marked(s):
                ax_s.annotate("*", (hi[i], y[i]), xytext=(3, -1), textcoords="offset points", va="center",
                              ha="left", fontsize=13, fontweight="bold", color=st["color"])
            if time_marked(s):
                ax_t.annotate("†", (s["p95_time_s"], y[i]), xytext=(3, 0), textcoords="offset points",
                              va="center", ha="left", fontsize=10, fontweight="bold", color=st["color"])
    # The design under the label when the rows differ in it (unless the label names it).
    labels = [r["label"] + (f"\n{names[r['design']]}" if several and names[r["design"]] not in r["label"] else "")
              for r in rows]
    ax_s.set_yticks(range(n))
    ax_s.set_yticklabels(labels, fontsize=8)
    ax_s.set_ylim(n - 0.5, -0.5)
    lo_all = min(100 * r["sims"][x]["ci"][0] for r in rows for x in SIMS)
    hi_all = max(100 * r["sims"][x]["ci"][1] for r in rows for x in SIMS)
    ax_s.set_xlim(max(0.0, lo_all - 4), min(hi_all + 5, 106))
    ax_s.set_xlabel("success rate, % (Wilson 95 % interval)")
    ax_s.set_title("success (* McNemar p < 0.05 against MuJoCo)", fontsize=9)
    t_hi = max(r["sims"][x]["p95_time_s"] for r in rows for x in SIMS)
    ax_t.set_xlim(0, 1.08 * t_hi if t_hi > 0 else 1)
    ax_t.set_xlabel("time to target, s: median and p05-p95 (failures at the limit)")
    ax_t.set_title("time († median difference against MuJoCo: 95 % bootstrap interval excludes 0)", fontsize=9)
    for ax in (ax_s, ax_t):
        ax.grid(axis="x", alpha=0.3)
        for i in range(1, n):
            ax.axhline(i - 0.5, color="0.85", lw=0.6)
    # The title and the legend get fixed inches above the panels whatever the row count
    # (laid out before the title is set: tight_layout would make room for it a second time).
    title = title_of(rows, names, head)
    legend_in = 0.12 + 0.19 * (title.count("\n") + 1) + 0.14  # the legend's centre, inches from the top
    fig.tight_layout(rect=(0, 0, 1, 1 - (legend_in + 0.05) / height))
    fig.suptitle(title, fontsize=10, y=1 - 0.12 / height, va="top")
    fig.legend(*ax_s.get_legend_handles_labels(), loc="center", ncol=3, fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 1 - legend_in / height))

    # Beside --out and renamed when complete, as the other plot scripts do: no half-written PNG.
    tmp = out + ".tmp.png"
    try:
        fig.savefig(tmp, format="png", dpi=DPI)
        os.replace(tmp, out)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        plt.close(fig)


def write_table(rows, f):
    """What was drawn, one line per controller and simulator (floats as stored: repr)."""
    w = csv.writer(f, lineterminator="\n")
    w.writerow(["label", "design", "trials", "simulator", "success_rate", "success_ci95_lo", "success_ci95_hi",
                "median_time_s", "p05_time_s", "p95_time_s", "mcnemar_p_vs_mujoco", "success_marked",
                "median_time_diff_ci95_lo", "median_time_diff_ci95_hi", "time_marked"])
    for r in rows:
        for x in SIMS:
            s = r["sims"][x]
            vs = x != "mujoco"
            w.writerow([r["label"], r["design"], r["trials"], x, s["success_rate"], s["ci"][0], s["ci"][1],
                        s["median_time_s"], s["p05_time_s"], s["p95_time_s"],
                        s["mcnemar_p"] if vs else "", int(vs and success_marked(s)),
                        s["time_diff_ci"][0] if vs else "", s["time_diff_ci"][1] if vs else "",
                        int(vs and time_marked(s))])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("inputs", nargs="*", metavar="[LABEL=]PATH",
                    help="contact_compare.py JSON files and/or contact_learned.py study folders")
    ap.add_argument("--out", required=True, help="the PNG to write")
    ap.add_argument("--title", default="", help="a first title line (the designs and trials follow)")
    ap.add_argument("--table", action="store_true", help="print what was drawn as CSV on standard output")
    a = ap.parse_args(argv)
    try:
        if os.path.isdir(a.out):
            raise InputError(f"--out: '{a.out}' is a folder")
        if not os.path.isdir(os.path.dirname(os.path.abspath(a.out))):
            raise InputError(f"--out: the folder of '{a.out}' does not exist")
        rows = read_inputs(a.inputs)
    except InputError as e:
        print(f"plot_contact_compare.py: {e}", file=sys.stderr)
        sys.exit(2)
    draw(rows, a.out, a.title)
    if a.table:
        write_table(rows, sys.stdout)
    print(f"wrote {a.out} ({len(rows)} row{'s' if len(rows) != 1 else ''})", file=sys.stderr)


if __name__ == "__main__":
    main()
