#!/usr/bin/env python3
"""PPO or SAC trained under one contact model, evaluated under rolling, hybrid and MuJoCo.

    PYTHONPATH=build/python /usr/bin/python3 scripts/contact_learned.py \
        --fizzy build/apps/fizzy --out runs/contact --seeds 1 2 --steps 6000000
    PYTHONPATH=build/python /usr/bin/python3 scripts/contact_learned.py --algo sac \
        --fizzy build/apps/fizzy --out runs/contact_sac --seeds 1 2 --steps 200000

The question of docs/dynamics.md §12.3: does a learner trained on the rolling model exploit
its idealization (it scores higher there than under MuJoCo), does the hybrid model
reproduce MuJoCo's drop, and does training under the hybrid model close the gap?

For every training contact model (`--train-contact`, default both) and seed it
  1. trains the `--algo` learner on `--design` by calling `fizzy train ... --contact C`
     under `nice -n 10` with `--threads 1` (skipped when OUT/<c>_s<seed>/summary.json exists:
     rerunning resumes a study):
       ppo (default): the docs/learning.md recipe (linear learning rate, 512-step rollouts,
         minibatch 512; `--steps` default 6M);
       sac: the paper's settings, as the reproduce pipeline trains SAC (no options, constant
         learning rate; `--steps` default 200k, the quick budget's);
  2. runs scripts/contact_compare.py on its policy: the same `--trials` trials (seed
     `--trial-seed`, Table I's trial set) under `--contact rolling`, `--contact hybrid` and
     `--backend mujoco`, with the paired statistics (exact McNemar, Wilcoxon, bootstrap) and
     Wilson intervals (skipped when OUT/cmp_<c>_s<seed>.json exists).
Then it prints one row per policy and simulator and the spread over seeds (mean, min, max
of the success rates and of the paired differences), and writes OUT/summary.json (with the
algorithm and `--constants`). One study folder holds one algorithm and one constant set
(`--constants`, passed to `fizzy train` and to every evaluation): a folder of another is refused.
Learned rows differ across CPUs (float32 BLAS kernels): compare spreads, not single runs.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SIMS = ("rolling", "hybrid", "mujoco")
PAIRS = ("rolling_vs_mujoco", "hybrid_vs_mujoco", "rolling_vs_hybrid")
DEFAULT_STEPS = {"ppo": 6_000_000, "sac": 200_000}


def train_command(a, contact, seed, run_dir, opts):
    """`fizzy train` for one policy: PPO with the docs/learning.md recipe, SAC as
    `fizzy reproduce` trains it (the paper's settings, a checkpoint every tenth of the run)."""
    cmd = ["nice", "-n", "10", a.fizzy, "train", "--algorithm", a.algo, "--env", "fizzy",
           "--design", a.design, "--steps", str(a.steps), "--seed", str(seed), "--threads", str(a.threads)]
    if a.algo == "ppo":
        cmd += ["--lr-schedule", "linear", "--options", opts, "--contact", contact, "--checkpoint-every", "1000000"]
    else:
        cmd += ["--contact", contact, "--checkpoint-every", str(max(1000, a.steps // 10))]
    if a.constants != "spec":  # the default's command stays word for word the published one
        cmd += ["--constants", a.constants]
    return cmd + ["--no-plot", "--out", run_dir]


def fail(msg):
    """Bad input: one message, exit 2 (nothing is written before the checks)."""
    print(f"contact_learned.py: {msg}", file=sys.stderr)
    sys.exit(2)


def run(cmd, log):
    print("+", " ".join(cmd), file=sys.stderr)
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        sys.exit(f"contact_learned.py: '{cmd[0]} {cmd[1]}' failed (exit {r.returncode}); see {log}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fizzy", default="build/apps/fizzy", help="the fizzy binary")
    ap.add_argument("--out", required=True, help="study folder (runs, comparisons, summary.json)")
    ap.add_argument("--train-contact", nargs="+", default=["rolling", "hybrid"], choices=["rolling", "hybrid"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--algo", default="ppo", choices=["ppo", "sac"], help="the learner (default ppo)")
    ap.add_argument("--steps", type=int, default=None, help="training steps (default: ppo 6M, sac 200k)")
    ap.add_argument("--design", default="original")
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--trial-seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="training and evaluation threads")
    ap.add_argument("--constants", default="spec",
                    help="motor constants of the preset design: spec (default), paper-calibrated or a JSON file;"
                         " the same for training and the three evaluations")
    a = ap.parse_args(argv)
    if a.steps is None:
        a.steps = DEFAULT_STEPS[a.algo]
    if a.steps < 1 or a.trials < 2:
        fail("--steps must be >= 1 and --trials >= 2")
    if not os.access(a.fizzy, os.X_OK):
        fail(f"--fizzy: '{a.fizzy}' is not an executable")
    # Run folders are named by contact model and seed only: a finished run of the other
    # algorithm is not reused as this one's (checked for all before anything runs).
    for c in a.train_contact:
        for s in a.seeds:
            run_dir = os.path.join(a.out, f"{c[:3]}_s{s}")
            if os.path.exists(os.path.join(run_dir, "summary.json")):
                with open(os.path.join(run_dir, "policy.json")) as f:
                    was = json.load(f)["algorithm"]
                if was != a.algo:
                    fail(f"--out: '{run_dir}' holds a {was} run, not --algo {a.algo}")
            # A comparison records its constants (a missing key: written before the option, spec).
            cmp = os.path.join(a.out, f"cmp_{c[:3]}_s{s}.json")
            if os.path.exists(cmp):
                with open(cmp) as f:
                    had = json.load(f).get("constants", "spec")
                if had != a.constants:
                    fail(f"--out: '{cmp}' was run with --constants {had}, not {a.constants}")
    os.makedirs(a.out, exist_ok=True)
    opts = os.path.join(a.out, "ppo_options.json")
    if a.algo == "ppo":
        with open(opts, "w") as f:
            json.dump({"n_steps": 512, "batch_size": 512}, f)

    rows = {}
    for c in a.train_contact:
        for s in a.seeds:
            name = f"{c[:3]}_s{s}"
            run_dir = os.path.join(a.out, name)
            if not os.path.exists(os.path.join(run_dir, "summary.json")):
                run(train_command(a, c, s, run_dir, opts), run_dir + ".log")
            cmp = os.path.join(a.out, f"cmp_{name}.json")
            if not os.path.exists(cmp):
                run(["nice", "-n", "10", sys.executable, os.path.join(HERE, "contact_compare.py"),
                     "--controller", os.path.join(run_dir, "policy.json"), "--design", a.design,
                     "--trials", str(a.trials), "--seed", str(a.trial_seed), "--threads", str(a.threads),
                     "--constants", a.constants, "--out", cmp], os.path.join(a.out, f"cmp_{name}.txt"))
            with open(cmp) as f:
                rows[name] = dict(json.load(f), train_contact=c, train_seed=s)
    summary = {"algorithm": a.algo, "design": a.design, "constants": a.constants, "steps": a.steps, "trials": a.trials, "trial_seed": a.trial_seed,
               "runs": rows, "spread": {}}
    print(f"{a.algo.upper()} on {a.design}, {a.steps} steps; {a.trials} trials (seed {a.trial_seed}) under each simulator")
    print(f"{'policy':10s} " + " ".join(f"{x:>22s}" for x in SIMS) + "   McNemar p: r-mj  h-mj  r-h")
    for name, r in rows.items():
        cells = []
        for x in SIMS:
            v = r["simulators"][x]
            lo, hi = v["success_ci95"]
            cells.append(f"{100 * v['success_rate']:5.1f} [{100 * lo:4.1f},{100 * hi:5.1f}] {v['median_time_s']:5.2f}")
        ps = "  ".join(f"{r['pairs'][p]['mcnemar_p']:.2g}" for p in PAIRS)
        print(f"{name:10s} " + " ".join(f"{c:>22s}" for c in cells) + "   " + ps)
    for c in a.train_contact:
        mine = [r for r in rows.values() if r["train_contact"] == c]
        sp = {}
        for x in SIMS:
            v = [r["simulators"][x]["success_rate"] for r in mine]
            sp[x] = {"mean": sum(v) / len(v), "min": min(v), "max": max(v)}
        for p in PAIRS:
            v = [r["pairs"][p]["success_diff"] for r in mine]
            sp[p] = {"mean": sum(v) / len(v), "min": min(v), "max": max(v)}
        summary["spread"][c] = sp
        print(f"trained {c} ({len(mine)} seeds): " + ", ".join(
            f"{x} {100 * sp[x]['mean']:.1f} % [{100 * sp[x]['min']:.1f}, {100 * sp[x]['max']:.1f}]" for x in SIMS)
            + "; " + ", ".join(f"{p} {100 * sp[p]['mean']:+.1f} pts" for p in PAIRS))
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    main()
