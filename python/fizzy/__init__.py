"""fizzy: the Fizzy co-design toolkit from Python (docs/python.md).

The same C++ core as the `fizzy` command (pybind11 bindings, no second implementation):

    import fizzy
    d = fizzy.Design.preset("original")                  # validated as the CLI validates
    traj = fizzy.simulate("examples/driven_roll.json")   # dict of numpy arrays (CSV columns)
    env = fizzy.GoalEnv(design=d)                        # Gymnasium API
    venv = fizzy.VectorGoalEnv(64, design=d, seed=0)     # batched, C++ threads
    row = fizzy.evaluate("vmc", design=d, trials=500)    # = `fizzy evaluate --json`
    scores = fizzy.vmc_proxy([d, fizzy.Design.preset("optimized")])   # design-search score

Errors in the input (a non-physical design, a bad case, unknown options, wrong shapes,
NaN actions) raise ValueError (TypeError for wrong kinds of objects) with the message the
command line prints.
"""

import os as _os

import numpy as _np

from . import _fizzy
from ._fizzy import DESIGN_LOWER, DESIGN_PARAM_NAMES, DESIGN_UPPER, TASK_CONTACT, Design, Policy, Rng
from .envs import OBSERVATION_NAMES, GoalEnv, VectorGoalEnv, as_design, model_constants, vmc_options_under
from .spaces import HAVE_GYMNASIUM, Box

__all__ = [
    "Design", "Policy", "Rng", "GoalEnv", "VectorGoalEnv", "Box", "simulate", "to_csv",
    "evaluate", "vmc_proxy", "trial_seeds", "load_policy", "as_design", "model_constants", "scripts_dir",
    "SIMULATION_COLUMNS", "OBSERVATION_NAMES", "DESIGN_PARAM_NAMES", "DESIGN_LOWER",
    "DESIGN_UPPER", "HAVE_GYMNASIUM", "TASK_CONTACT",
]

#: Column names of `fizzy simulate`'s CSV, in order (the keys of simulate()'s arrays).
SIMULATION_COLUMNS = tuple(_fizzy.simulation_csv_header().split(","))


def simulate(case, rtol=1e-8, atol=1e-10, method="adams", backend="analytic", step=0.01,
             contact=None):
    """Simulates one case, as `fizzy simulate --case FILE` does.

    case: a dict in the SPEC §7 case form ({"design", "state", "torque_profile",
    "duration", "dt_out"}) or the path of such a JSON file. method: "adams" or "bdf"
    (CVODE, with rtol/atol) or "rk4" (fixed step `step`, s). backend: "analytic" or
    "mujoco" (the reference simulator; its own settings, docs/validation.md). contact:
    "hybrid" (rolls, slides and flies, docs/dynamics.md §12) or "rolling" (the reduced
    model), as `--contact`; None: the task's default, TASK_CONTACT ("hybrid"). Analytic
    backend only: with backend="mujoco" an explicit "hybrid" is refused.

    Returns a dict with one numpy array per CSV column of `fizzy simulate` (same names:
    t, x, y, qw, qx, qy, qz, phi, wx, wy, wz, phidot, energy, normal_force,
    friction_ratio, mode, z, vx, vy, vz; see SIMULATION_COLUMNS), float64 except "mode"
    (strings rolling, sliding, flight), and "contact": a dict of the contact events
    (lift_off, lift_off_time, min_normal, friction_exceeded, friction_time,
    max_friction_ratio; times are NaN when the event never happened; with hybrid contact
    also time_rolling, time_sliding, time_flight in s, impacts, painleve). to_csv(result)
    writes the CLI's CSV byte for byte.
    """
    return _fizzy.simulate(case, rtol=rtol, atol=atol, method=method, step=step, backend=backend,
                           contact=contact)


def _csv_number(v):
    return "%.12g" % v  # C++ iostream precision 12, default float format


def to_csv(result):
    """The CSV text of `fizzy simulate` for a simulate() result (same bytes as the CLI:
    12 significant digits, a non-finite friction_ratio written as inf)."""
    cols = [_np.asarray(result[name]) for name in SIMULATION_COLUMNS]
    lines = [",".join(SIMULATION_COLUMNS)]

    def field(name, v):
        if name == "mode":
            return str(v)
        if name == "friction_ratio" and not _np.isfinite(v):
            return "inf"
        return _csv_number(v)

    for i in range(len(cols[0])):
        lines.append(",".join(field(n, c[i]) for n, c in zip(SIMULATION_COLUMNS, cols)))
    return "\n".join(lines) + "\n"


def evaluate(controller="vmc", design="original", trials=500, seed=0, threads=0, backend="analytic",
             *, goals=0, goal_radius=2.0, method="rk4", step=0.01, task=None, return_trials=False,
             contact=None, constants="spec", **vmc_options):
    """A Table I row: the controller on `trials` random trials, as `fizzy evaluate --json`.

    controller: "vmc" (options K, epsilon, carrot, stiffen as keyword arguments), a policy
    file or training folder written by `fizzy train`, or a Python callable mapping a batch
    of observations (n, 12) float32 to n actions (shape (n,) or (n, 1)); the callable is
    called once per tick with the trials still running and must be a pure function of the
    observations. design: a Design, preset name or file. goals > 0: fixed goals on a circle
    of goal_radius (Figures 2 and 5), `trials` per goal. method/step: the rollout
    integrator (rk4, 0.01 s). contact: "hybrid" or "rolling" (`--contact`; None: the task's
    default, TASK_CONTACT = "hybrid"; analytic backend only). task: a dict
    of task options. threads: 0 = all cores; the numbers never depend on it. constants:
    `--constants` ("spec", "paper-calibrated", a JSON file or a dict): a preset design takes
    their motor, VMC their K, epsilon and carrot unless given as keywords.

    Returns the dict `fizzy evaluate --json` prints (trials, success_rate, median_time_s,
    p05_time_s, p95_time_s, mean_time_s, mean_return, contact_flag_rate, lift_off_rate,
    friction_rate, controller, design, seed, backend, contact, constants), with identical
    numbers for the same arguments; with return_trials=True also "trial_results", one dict
    per trial.
    """
    c = model_constants(constants)
    d = as_design(design, c)
    return _fizzy.evaluate(controller, d, int(trials), int(seed), int(threads), backend, int(goals),
                           float(goal_radius), method, float(step), dict(task or {}), vmc_options,
                           bool(return_trials), contact=contact, constants=c)


def vmc_proxy(designs, trials=20, seed=0, threads=0, *, base="original", constants="spec", **vmc_options):
    """The design-search score (paper eq. 5, SPEC §6): the mean VMC time to target in s
    (lower is better) over `trials` random trials drawn from `seed`, the same trial set for
    every design (common random numbers), as `fizzy optimize` scores a generation.

    designs: a list of Designs (or preset names / files), or an array (n, 6) of the six
    parameters (m_s, m_a, m_b, a, r, b; see DESIGN_LOWER/UPPER for the paper's bounds)
    completed with `base`; a non-physical row scores the time limit (20 s) instead of
    raising, as in the search. Returns a float64 array of n scores. Drive it from any
    optimizer (examples/python/design_search.py). constants: as `fizzy optimize
    --constants` (the motor of preset designs and base, VMC's K, epsilon, carrot unless
    given as keywords).
    """
    c = model_constants(constants)
    vmc_options = vmc_options_under(c, vmc_options)
    b = as_design(base, c)
    if isinstance(designs, _np.ndarray) or (isinstance(designs, (list, tuple)) and designs
                                            and not isinstance(designs[0], (Design, str, _os.PathLike, dict))):
        return _fizzy.vmc_proxy_params(b, _np.asarray(designs, dtype=_np.float64), int(trials), int(seed),
                                       int(threads), vmc_options)
    return _fizzy.vmc_proxy([as_design(x, c) for x in designs], int(trials), int(seed), int(threads), vmc_options)


def trial_seeds(seed, n):
    """Episode seeds of trials 0..n-1 of `fizzy evaluate --seed seed` (random targets):
    GoalEnv.reset(seed=trial_seeds(s, n)[i]) starts that trial's episode."""
    return _fizzy.trial_seeds(int(seed), int(n))


def load_policy(path):
    """A policy written by `fizzy train` (file or training folder). policy(obs) maps a batch
    (n, 12) to deterministic actions (n, 1) as `fizzy evaluate --controller PATH` does."""
    return Policy.load(path)


def _policy_call(self, obs):
    o = _np.asarray(obs, dtype=_np.float64)
    return self.actions(o.reshape(1, -1) if o.ndim == 1 else o)


Policy.__call__ = _policy_call


def scripts_dir():
    """The folder of the figure scripts found at run time ($FIZZY_SCRIPTS_DIR, else
    share/fizzy/scripts beside the module), or '' if none."""
    return _fizzy.scripts_dir()
