#!/usr/bin/env -S /usr/bin/python3
"""VMC parameter sweep on one design (docs/vmc.md): K x epsilon x carrot grid, each cell
a `fizzy evaluate --json` run on the same trial set (common random numbers). Writes a CSV
and a figure (success rate and mean time to target per cell).

  scripts/vmc_sweep.py --fizzy build/apps/fizzy --design original --trials 300 --out docs/figures/vmc_sweep
"""
import argparse
import csv
import itertools
import json
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fizzy", default="build/apps/fizzy")
    ap.add_argument("--design", default="original")
    ap.add_argument("--trials", type=int, default=300)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--K", default="3,10,30,100,300,1000")
    ap.add_argument("--eps", default="0.05,0.1,0.2,0.5")
    ap.add_argument("--carrot", default="0.3,1,3")
    ap.add_argument("--out", required=True, help="prefix: writes PREFIX.csv and PREFIX.png")
    a = ap.parse_args()
    Ks = [float(v) for v in a.K.split(",")]
    Es = [float(v) for v in a.eps.split(",")]
    Cs = [float(v) for v in a.carrot.split(",")]
    rows = []
    grid = list(itertools.product(Cs, Es, Ks))
    for i, (c, e, k) in enumerate(grid):
        cmd = [a.fizzy, "evaluate", "--design", a.design, "--trials", str(a.trials), "--seed", str(a.seed),
               "--vmc-k", str(k), "--vmc-eps", str(e), "--vmc-carrot", str(c), "--json"]
        out = subprocess.run(cmd, capture_output=True, text=True)
        if out.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed: {out.stderr}")
        j = json.loads(out.stdout)
        rows.append({"K": k, "epsilon": e, "carrot": c, "success_rate": j["success_rate"],
                     "median_time_s": j["median_time_s"], "mean_time_s": j["mean_time_s"],
                     "contact_flag_rate": j["contact_flag_rate"]})
        print(f"[{i + 1}/{len(grid)}] K={k:g} eps={e:g} carrot={c:g}: success {j['success_rate']:.3f} "
              f"mean {j['mean_time_s']:.2f} s", file=sys.stderr)
    with open(a.out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    fig, axes = plt.subplots(2, len(Cs), figsize=(4.3 * len(Cs), 7.5), squeeze=False)
    for ci, c in enumerate(Cs):
        for ri, (key, label, cmap) in enumerate([("success_rate", "success rate", "viridis"),
                                                 ("mean_time_s", "mean time to target / s", "viridis_r")]):
            M = np.array([[next(r[key] for r in rows if r["K"] == k and r["epsilon"] == e and r["carrot"] == c)
                           for k in Ks] for e in Es])
            ax = axes[ri][ci]
            im = ax.imshow(M, cmap=cmap, aspect="auto", origin="lower")
            for (yi, xi), v in np.ndenumerate(M):
                ax.text(xi, yi, f"{v:.2f}" if key == "success_rate" else f"{v:.1f}", ha="center", va="center",
                        fontsize=8, color="w")
            ax.set_xticks(range(len(Ks)), [f"{k:g}" for k in Ks])
            ax.set_yticks(range(len(Es)), [f"{e:g}" for e in Es])
            ax.set_xlabel("K")
            ax.set_ylabel("epsilon")
            ax.set_title(f"{label}, carrot {c:g} m")
            fig.colorbar(im, ax=ax)
    fig.suptitle(f"VMC sweep on '{a.design}' ({a.trials} trials per cell, seed {a.seed})")
    fig.tight_layout()
    fig.savefig(a.out + ".png", dpi=100)
    best = min(rows, key=lambda r: r["mean_time_s"])
    print(json.dumps({"best_by_mean_time": best}))


if __name__ == "__main__":
    main()
