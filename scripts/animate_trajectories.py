#!/usr/bin/env -S /usr/bin/python3
"""A short top-view animation (GIF or MP4) of a few trials of `fizzy evaluate --trajectories`.

  animate_trajectories.py TRAJ.csv [TRAJ2.csv ...] --out anim.gif [--trials 4]
      [--geometry R,a,b,r ...] [--label TEXT ...] [--title TEXT] [--fps 12] [--speed 2]
      [--columns C] [--max-seconds T]

Several CSVs (e.g. VMC and PPO, or two bodies) become panels (C per row), each with its
own --geometry and --label (given once for all, or once per CSV). From above: the floor in
metres, each goal's success disc, the path so far, the shell's outline, the axle chord and
the block projected on the floor (SPEC §2: axle along e1 at b e2, block at
a e1 + (b + r cos phi) e2 + r sin phi e3, body -> world by q), and the shell's +e3 pole (a
filled dot on the upper half, hollow on the lower), so that rolling and the swinging block
both show. Trials are picked spread over the goals (the first trial of each goal in turn).
GIF through matplotlib's Pillow writer (python3-pil), MP4 through its ffmpeg writer
(Debian's ffmpeg). The file is written whole or not at all (temporary file, then rename).
Bad input: one line on stderr, exit 2.
"""
import argparse
import csv
import math
import os
import sys

NEEDED = ["trial", "goal", "success", "target_x", "target_y", "t", "x", "y", "qw", "qx", "qy", "qz", "phi"]
SUCCESS_RADIUS = 0.2  # m, SPEC §4


def fail(msg):
    print(f"animate_trajectories: {msg}", file=sys.stderr)
    sys.exit(2)


def load(path):
    try:
        f = open(path, newline="")
    except OSError as e:
        fail(f"cannot read '{path}': {e.strerror}")
    with f:
        reader = csv.DictReader(f)
        missing = [c for c in NEEDED if c not in (reader.fieldnames or [])]
        if missing:
            fail(f"'{path}' lacks columns {', '.join(missing)} (write it with fizzy evaluate --trajectories)")
        trials = {}
        for n, row in enumerate(reader, start=2):
            try:
                k = int(row["trial"])
                t = trials.setdefault(k, {"goal": int(row["goal"]), "success": row["success"] == "1",
                                          "target": (float(row["target_x"]), float(row["target_y"])),
                                          "rows": []})
                t["rows"].append([float(row[c]) for c in ("t", "x", "y", "qw", "qx", "qy", "qz", "phi")])
            except (TypeError, ValueError):
                fail(f"'{path}' line {n}: not a number where one belongs")
    if not trials:
        fail(f"'{path}' has no rows")
    return [trials[k] | {"index": k} for k in sorted(trials)]


def pick(trials, n):
    """n trials spread over the goals: the first unused trial of each goal in turn."""
    by_goal = {}
    for t in trials:
        by_goal.setdefault(t["goal"], []).append(t)
    out = []
    while len(out) < min(n, len(trials)):
        for g in sorted(by_goal):
            if by_goal[g] and len(out) < n:
                out.append(by_goal[g].pop(0))
    return out


def rotate(q, v):
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y - w * z) * v[1] + 2 * (x * z + w * y) * v[2],
        2 * (x * y + w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z - w * x) * v[2],
        2 * (x * z - w * y) * v[0] + 2 * (y * z + w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2],
    )


def at(rows, t):
    """Row in force at t (q and phi), with x, y interpolated linearly between rows."""
    lo, hi = 0, len(rows) - 1
    if t >= rows[hi][0]:
        return rows[hi], hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if rows[mid][0] <= t:
            lo = mid
        else:
            hi = mid
    a, b = rows[lo], rows[lo + 1]
    s = (t - a[0]) / (b[0] - a[0]) if b[0] > a[0] else 0.0
    return [t, a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])] + a[3:], lo


def parse_geometry(s):
    try:
        R, a, b, r = (float(v) for v in s.split(","))
    except ValueError:
        fail(f"--geometry '{s}': expected R,a,b,r in metres")
    if not (R > 0 and b < R and r > 0):
        fail(f"--geometry '{s}': needs R > 0, b < R, r > 0")
    return R, a, b, r


def per_panel(values, n, flag, default):
    if not values:
        return [default] * n
    if len(values) == 1:
        return values * n
    if len(values) != n:
        fail(f"{flag} is given {len(values)} times: give it once or once per CSV ({n})")
    return values


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--geometry", action="append", help="R,a,b,r of the design (m); default: original preset")
    ap.add_argument("--label", action="append")
    ap.add_argument("--title", default="")
    ap.add_argument("--fps", type=int, default=12)
    ap.add_argument("--speed", type=float, default=2.0, help="simulated seconds per wall second")
    ap.add_argument("--max-seconds", type=float, default=20.0, help="simulated time shown at most")
    ap.add_argument("--columns", type=int, default=0, help="panels per row (default: all in one row)")
    # Intermixed: `A.csv --label a --geometry .. B.csv --label b ...` (as reproduce passes them).
    args = ap.parse_intermixed_args()
    ext = os.path.splitext(args.out)[1].lower()
    if ext not in (".gif", ".mp4"):
        fail(f"--out '{args.out}': expected a .gif or .mp4 file")
    if not 1 <= args.trials <= 16 or not 1 <= args.fps <= 60 or not args.speed > 0 or args.columns < 0:
        fail("--trials must be in [1, 16], --fps in [1, 60], --speed > 0, --columns >= 0")
    folder = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(folder):
        fail(f"cannot write '{args.out}': folder does not exist")
    n = len(args.csv)
    geoms = [parse_geometry(g) for g in per_panel(args.geometry, n, "--geometry", "0.1,0.0136,0.0248,0.0316")]
    labels = per_panel(args.label, n, "--label", None)
    panels = []
    for path, geom, label in zip(args.csv, geoms, labels):
        # One panel under a title needs no label of its own.
        panels.append({"trials": pick(load(path), args.trials), "geom": geom,
                       "label": label or ("" if n == 1 and args.title else os.path.basename(path))})

    # matplotlib only now: bad input is refused without paying for its import.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    t_end = min(args.max_seconds, max(t["rows"][-1][0] for p in panels for t in p["trials"]))
    n_frames = max(2, int(math.ceil(t_end * args.fps / args.speed)) + 1)
    cols = args.columns if args.columns > 0 else n
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.4 * rows), dpi=80, squeeze=False)
    for ax in axes.flat[n:]:
        ax.axis("off")
    cmap = plt.get_cmap("tab10")
    artists = []
    # One scale for every panel, wide enough for what is shown (rows up to t_end, goals).
    lim = 0.5
    for p in panels:
        R = p["geom"][0]
        for t in p["trials"]:
            shown = [row for row in t["rows"] if row[0] <= t_end]
            xs = [row[1] for row in shown] + [t["target"][0]]
            ys = [row[2] for row in shown] + [t["target"][1]]
            lim = max(lim, max(map(abs, xs)) + 2 * R, max(map(abs, ys)) + 2 * R)
    lim = min(lim, 6.0)
    for ax, p in zip(axes.flat, panels):
        R, a, b, r = p["geom"]
        L = 2 * math.sqrt(R * R - b * b)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x / m")
        ax.set_ylabel("y / m")
        if p["label"]:
            ax.set_title(p["label"], fontsize=10)
        clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
        balls = []
        for i, t in enumerate(p["trials"]):
            c = cmap(t["goal"] % 10)
            gx, gy = t["target"]
            ax.add_patch(plt.Circle((gx, gy), SUCCESS_RADIUS, color=c, alpha=0.15))
            ax.plot(gx, gy, "*", color=c, ms=12, mec="k")
            path, = ax.plot([], [], color=c, lw=1.2)
            shell = plt.Circle((0, 0), R, fill=False, color=c, lw=1.5)
            ax.add_patch(shell)
            axle, = ax.plot([], [], color="0.35", lw=1.5)
            arm, = ax.plot([], [], color="0.35", lw=1.0)
            block, = ax.plot([], [], "s", color=c, mec="k", ms=5)
            pole, = ax.plot([], [], "o", color="k", ms=3.5)
            balls.append({"t": t, "path": path, "shell": shell, "axle": axle, "arm": arm,
                          "block": block, "pole": pole, "done": False})
        artists.append({"clock": clock, "balls": balls, "geom": (R, a, b, r, L)})

    def draw(frame):
        tau = min(t_end, frame * args.speed / args.fps)
        out = []
        for panel in artists:
            R, a, b, r, L = panel["geom"]
            panel["clock"].set_text(f"t = {tau:5.1f} s")
            out.append(panel["clock"])
            for ball in panel["balls"]:
                rows = ball["t"]["rows"]
                row, k = at(rows, tau)
                _, x, y, qw, qx, qy, qz, phi = row
                q = (qw, qx, qy, qz)
                ball["path"].set_data([v[1] for v in rows[:k + 1]] + [x], [v[2] for v in rows[:k + 1]] + [y])
                ball["shell"].center = (x, y)
                ends = [rotate(q, (s * L / 2, b, 0.0)) for s in (-1, 1)]
                ball["axle"].set_data([x + e[0] for e in ends], [y + e[1] for e in ends])
                d = rotate(q, (a, b, 0.0))
                pb = rotate(q, (a, b + r * math.cos(phi), r * math.sin(phi)))
                ball["arm"].set_data([x + d[0], x + pb[0]], [y + d[1], y + pb[1]])
                ball["block"].set_data([x + pb[0]], [y + pb[1]])
                e3 = rotate(q, (0.0, 0.0, R))
                ball["pole"].set_data([x + e3[0]], [y + e3[1]])
                ball["pole"].set_markerfacecolor("k" if e3[2] >= 0 else "none")
                finished = tau >= rows[-1][0]
                ball["shell"].set_linestyle("-" if not finished else (":" if not ball["t"]["success"] else "-"))
                out += [ball["path"], ball["shell"], ball["axle"], ball["arm"], ball["block"], ball["pole"]]
        return out

    if args.title:
        fig.suptitle(args.title, fontsize=11)
    fig.tight_layout()
    anim = animation.FuncAnimation(fig, draw, frames=n_frames, blit=False)
    if ext == ".gif":
        writer = animation.PillowWriter(fps=args.fps)
    else:
        if not animation.FFMpegWriter.isAvailable():
            fail("MP4 needs ffmpeg (Debian package ffmpeg; scripts/install-deps.sh)")
        writer = animation.FFMpegWriter(fps=args.fps, bitrate=1500, extra_args=["-pix_fmt", "yuv420p"])
    tmp = os.path.join(folder, "." + os.path.basename(args.out) + ".tmp" + ext)
    try:
        anim.save(tmp, writer=writer)
        os.replace(tmp, args.out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    print(f"wrote {args.out} ({n_frames} frames, {t_end:.1f} s at {args.speed:g}x)")


if __name__ == "__main__":
    main()
