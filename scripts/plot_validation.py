#!/usr/bin/python3
"""Figures of the MuJoCo cross-validation (docs/validation.md).

Reads the CSV files that `fizzy validate sweep` and `fizzy validate trajectories` write
into a folder and saves PNGs next to them:
  sweep.png        error vs speed of every MuJoCo setting, and the contact slip speed
  trajectories.png position / orientation / phi error vs horizon, unflagged cases
  flagged.png      the same where the analytic contact monitor fires, with hop height
  convergence.png  the analytic model's own tolerance/step sweep against the reference

Usage: /usr/bin/python3 scripts/plot_validation.py [FOLDER]   (default docs/validation)
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FLOOR = 1e-12  # log-scale floor for exact zeros


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fnum(s):
    try:
        x = float(s)
    except ValueError:
        return math.nan
    return x


def plot_sweep(folder):
    rows = read_csv(os.path.join(folder, "sweep.csv"))
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(15, 6.5))
    ax = axes[0]
    for v in variants:
        vr = [r for r in rows if r["variant"] == v]
        err = max(fnum(r["max_pos_err"]) for r in vr)
        rt = sum(fnum(r["realtime"]) for r in vr) / len(vr)
        style = dict(marker="*", s=220, color="red", zorder=5) if v == "chosen_defaults" else dict(
            marker="o", s=40, color="tab:blue" if v.startswith("cand") else "tab:gray")
        ax.scatter(rt, max(err, FLOOR), **style)
        ax.annotate(v, (rt, max(err, FLOOR)), fontsize=6, xytext=(3, 2), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("simulated s per wall s (mean over cases)")
    ax.set_ylabel("max position error vs exact model over all cases, m")
    ax.set_title("MuJoCo settings: accuracy vs speed (5 s cases, original)")
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[1]
    width = 0.8 / len(cases)
    for i, c in enumerate(cases):
        vals = [max(fnum(r["max_slip"]), FLOOR) for v in variants for r in rows
                if r["variant"] == v and r["case"] == c]
        ax.bar([k + i * width for k in range(len(variants))], vals, width, label=c)
    ax.set_xticks([k + 0.4 for k in range(len(variants))])
    ax.set_xticklabels(variants, rotation=75, fontsize=6, ha="right")
    ax.set_yscale("log")
    ax.set_ylabel("max contact-point slip speed, m/s")
    ax.set_title("slip of the soft contact (rolling demands zero)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "sweep.png"), dpi=110)
    plt.close(fig)


def by_case(rows):
    out = {}
    for r in rows:
        out.setdefault(r["case"], []).append(r)
    return out


def plot_errors(folder, rows, flagged, name, flags):
    cases = {c: rs for c, rs in by_case(rows).items() if (rs[0]["flagged_case"] == "1") == flagged}
    ncol = 4 if flagged else 3
    fig, axes = plt.subplots(1, ncol, figsize=(5 * ncol, 4.5))
    for c, rs in cases.items():
        t = [fnum(r["t"]) for r in rs]
        for ax, key in zip(axes, ["pos_err", "angle_err", "phi_err"]):
            line, = ax.plot(t, [max(fnum(r[key]), FLOOR) for r in rs], label=c)
            if flagged and flags.get(c) is not None:
                ax.axvline(flags[c], color=line.get_color(), ls=":", lw=1)
        if flagged:
            axes[3].plot(t, [fnum(r["mj_hop"]) * 1e3 for r in rs], label=c)
    titles = ["position error |dO_xy|, m", "orientation error (rotation angle), rad",
              "block angle error |dphi|, rad"]
    for ax, title in zip(axes, titles):
        ax.set_yscale("log")
        ax.set_xlabel("t, s")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    if flagged:
        axes[3].set_yscale("symlog", linthresh=0.01)
        axes[3].set_xlabel("t, s")
        axes[3].set_title("MuJoCo hop z_O - R, mm (dotted: analytic flag)", fontsize=10)
        axes[3].grid(True, alpha=0.3)
        axes[3].legend(fontsize=7)
    fig.suptitle(("flagged cases: MuJoCo vs exact model (dotted: first analytic lift-off / "
                  "friction flag)") if flagged else
                 "unflagged cases: MuJoCo (sweep-chosen settings) vs exact analytic model")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, name), dpi=110)
    plt.close(fig)


def plot_convergence(folder, mj_errors):
    rows = read_csv(os.path.join(folder, "convergence.csv"))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for c, rs in by_case(rows).items():
        ad = [r for r in rs if r["method"].startswith("adams")]
        rk = [r for r in rs if r["method"].startswith("rk4")]
        line, = axes[0].plot([fnum(r["rtol"]) for r in ad],
                             [max(fnum(r["max_pos_err"]), FLOOR) for r in ad], "o-", label=c)
        axes[1].plot([fnum(r["step"]) for r in rk],
                     [max(fnum(r["max_pos_err"]), FLOOR) for r in rk], "o-", label=c,
                     color=line.get_color())
        if c in mj_errors:
            for ax in axes:
                ax.axhline(mj_errors[c], color=line.get_color(), ls="--", lw=0.8)
    axes[0].set_xlabel("CVODE Adams rtol (atol = rtol/100)")
    axes[1].set_xlabel("RK4 step h, s (capped by the motor-pole limit)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel("max position error vs rtol 1e-11 reference, m")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("analytic model converges (dashed: MuJoCo's error at the chosen settings)")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "convergence.png"), dpi=110)
    plt.close(fig)


def main():
    folder = sys.argv[1] if len(sys.argv) > 1 else "docs/validation"
    if os.path.exists(os.path.join(folder, "sweep.csv")):
        plot_sweep(folder)
    if os.path.exists(os.path.join(folder, "trajectories.csv")):
        rows = read_csv(os.path.join(folder, "trajectories.csv"))
        flags, mj_errors = {}, {}
        summary = os.path.join(folder, "trajectories.json")
        if os.path.exists(summary):
            with open(summary) as f:
                for c in json.load(f)["cases"]:
                    flags[c["case"]] = c["analytic_first_flag_time_s"]
                    mj_errors[c["case"]] = c["max_position_error_m"]
        plot_errors(folder, rows, False, "trajectories.png", flags)
        plot_errors(folder, rows, True, "flagged.png", flags)
        plot_convergence(folder, mj_errors)


if __name__ == "__main__":
    main()
