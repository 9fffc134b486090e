"""The goal-reaching task (SPEC §4, paper §II-D) with Gymnasium's API, one env or a batch.

Both classes run the C++ GoalTask of `fizzy evaluate` and `fizzy train`: the same start
distribution, dynamics (RK4, 0.01 s, contact monitor), observation and reward.
"""

import numbers
import os

import numpy as np

from . import _fizzy
from .spaces import HAVE_GYMNASIUM, Box

if HAVE_GYMNASIUM:  # pragma: no cover - depends on the machine
    import gymnasium

    _EnvBase = gymnasium.Env
    _VectorEnvBase = gymnasium.vector.VectorEnv
    try:
        _NEXT_STEP = gymnasium.vector.AutoresetMode.NEXT_STEP
    except AttributeError:  # gymnasium 1.0 has next-step autoreset only
        _NEXT_STEP = "NextStep"
else:
    _EnvBase = object
    _VectorEnvBase = object
    _NEXT_STEP = "NextStep"

OBS_DIM = 12
OBSERVATION_NAMES = ("accel_x", "accel_y", "accel_z", "gyro_x", "gyro_y", "gyro_z",
                     "quat_w", "quat_x", "quat_y", "quat_z", "goal_dx", "goal_dy")


def model_constants(constants="spec"):
    """The five constants the paper did not publish (docs/calibration.md) as a dict
    {tau_max, no_load_speed, K, epsilon, carrot}, from what `--constants` takes: "spec"
    (the SPEC set), "paper-calibrated" (the fit to the paper's VMC rows), a JSON file (the
    five numbers or a calibration.json), or a dict of any of them (the others SPEC)."""
    return _fizzy.model_constants(constants)


def as_design(design, constants="spec"):
    """A Design from a Design, a preset name ('original', 'optimized'), a JSON file path or
    a design dict, as `--design` under `--constants` reads it: a preset (or a "preset"
    object) takes the constants' motor (tau_max, no_load_speed) unless it overrides them; a
    complete design, and a Design object, keep their own."""
    if isinstance(design, _fizzy.Design):
        return design
    if isinstance(design, (str, os.PathLike)):
        name = os.fspath(design)
        if name in ("original", "optimized") or os.path.exists(name):
            return _fizzy.load_design(name, constants)
        raise ValueError(f"design: '{name}' is neither a preset (original, optimized) nor a file")
    if isinstance(design, dict):
        return _fizzy.load_design(design, constants)
    raise TypeError(f"design must be a fizzy.Design, a preset name or a file path, not {type(design).__name__}")


def vmc_options_under(constants, vmc_options):
    """VMC's keyword options with K, epsilon and carrot from `constants` unless given (an
    explicit option wins, as --vmc-* flags win over --constants): the C++ rule,
    ModelConstants::vmc, so the CLI and Python cannot drift apart."""
    return _fizzy.vmc_options_under(constants, dict(vmc_options))


def _check_seed(seed, what="seed"):
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral):
        raise TypeError(f"{what} must be an int, got {type(seed).__name__}")
    if not 0 <= int(seed) < 2**64:
        raise ValueError(f"{what} must be in [0, 2^64), got {seed}")
    return int(seed)


_SPACE_DOC = """
    Observation (float32, shape (12,), unbounded Box), what the ball's IMU and the goal give:
        [0:3]   accelerometer, m/s^2, IMU frame (specific force: gravity included)
        [3:6]   gyroscope, rad/s, IMU frame
        [6:10]  IMU orientation quaternion (w, x, y, z), IMU -> world
        [10:12] goal vector target - O, m, world frame (x, y)
    Action (shape (1,), Box [-1, 1]): the motor command u, held for one 0.1 s tick; values
    outside [-1, 1] are clipped (as the C++ task does); NaN or inf raise ValueError.

    Reward per tick (SPEC §4):   r = 10 (d_t - d_{t+1}) - 0.5 + 200 [arrived]
    with d the horizontal distance from the ball's centre O to the target, so an episode's
    return telescopes to 10 (d_0 - d_T) - 0.5 T + 200 [success] (T ticks).

    terminated: the ball reached the target (d <= 0.2 m, found by root finding inside the
    tick); truncated: the 20 s limit without arrival. Start: a random orientation, motor
    angle and speeds (then projected onto the rolling constraint), target uniform in the
    annulus 0.5-3 m. Task options (control_dt, time_limit, success_radius, target_min,
    target_max, start_speed_std, start_rate_std, progress_gain, time_penalty,
    arrival_bonus) are keyword arguments; unknown names raise ValueError.

    info: success (bool), distance (m), time (episode time, s; the arrival time on
    success), lift_off and friction_exceeded (the contact monitor fired during the episode:
    the rolling model stops being physical there).
"""


class GoalEnv(_EnvBase):
    __doc__ = """Fizzy's goal-reaching task as a Gymnasium environment.

    env = fizzy.GoalEnv(design="original")        # or a fizzy.Design, or a JSON file
    obs, info = env.reset(seed=3)
    obs, reward, terminated, truncated, info = env.step([0.5])

    Seeds: reset(seed=s) starts exactly the C++ episode GoalTask::reset(s) (the same start
    and target as trial s of the C++ harness); later reset() calls without a seed draw
    their episode seeds from a stream seeded with s (from the OS when never seeded).
    fizzy.trial_seeds(seed, n) gives the seeds of `fizzy evaluate --seed seed`'s trials.
    reset(options={"target": (x, y)}) fixes the target (paper Figures 2 and 5).

    backend: "analytic" (the reduced model, RK4) or "mujoco" (the reference simulator).
    contact: "hybrid" or "rolling" (the analytic contact model, `--contact`; None: the
    task's default, fizzy.TASK_CONTACT = "hybrid"; with backend="mujoco" an explicit
    "hybrid" is refused, MuJoCo's contact being its own).
    constants: the unpublished constants (`--constants`): "spec", "paper-calibrated", a
    JSON file or a dict; a preset design takes their motor, vmc_action() their K, epsilon
    and carrot (see as_design, model_constants). self.constants holds the five values.
    """ + _SPACE_DOC

    metadata = {"render_modes": []}

    def __init__(self, design="original", backend="analytic", render_mode=None, contact=None,
                 constants="spec", **task_options):
        if render_mode is not None:
            raise ValueError("GoalEnv has no render modes (use the viewer or the figure scripts)")
        self.render_mode = None
        self.constants = model_constants(constants)
        self.design = as_design(design, self.constants)
        self.backend = backend
        self.contact = _fizzy.TASK_CONTACT if contact is None else contact  # the analytic model's
        self._core = _fizzy.GoalEnvCore(self.design, task_options, backend, contact)
        self.observation_space = Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._stream = None
        self._started = False
        self.episode_seed = None

    def reset(self, *, seed=None, options=None):
        """Starts an episode; returns (observation, info). info adds episode_seed and target."""
        if HAVE_GYMNASIUM:
            super().reset(seed=seed)
        target = None
        if options is not None:
            unknown = set(options) - {"target"}
            if unknown:
                raise ValueError(f"unknown reset option(s) {sorted(unknown)} (allowed: target)")
            if "target" in options:
                t = np.asarray(options["target"], dtype=np.float64)
                if t.shape != (2,) or not np.all(np.isfinite(t)):
                    raise ValueError("options['target'] must be 2 finite numbers (x, y) in m")
                target = (float(t[0]), float(t[1]))
        if seed is not None:
            episode_seed = _check_seed(seed)
            self._stream = _fizzy.Rng(episode_seed)
        else:
            if self._stream is None:
                self._stream = _fizzy.Rng(int(np.random.SeedSequence().generate_state(1, np.uint64)[0]))
            episode_seed = self._stream.next()
        obs = self._core.reset(episode_seed, target)
        self._started = True
        self.episode_seed = episode_seed
        info = self._core.info()
        info["episode_seed"] = episode_seed
        info["target"] = np.array(self._core.target())
        return obs, info

    def step(self, action):
        """One 0.1 s tick with command u = action[0]; returns (obs, reward, terminated,
        truncated, info). Raises RuntimeError before reset() or after the episode ended."""
        if not self._started:
            raise RuntimeError("step() before reset(): call reset() first")
        a = np.asarray(action, dtype=np.float64)
        if a.shape not in ((1,), (), (1, 1)):
            raise ValueError(f"action must have shape (1,), got {a.shape}")
        return self._core.step(float(a.reshape(-1)[0]))

    def vmc_action(self, **vmc_options):
        """The command Virtual Model Control would give now, as an action of shape (1,) in
        float64 (exactly the C++ controller's command). VMC reads the true state, not the
        observation; options K, epsilon, carrot, stiffen (K, epsilon, carrot default to the
        env's constants)."""
        return np.array([self._core.vmc_action(vmc_options_under(self.constants, vmc_options))],
                        dtype=np.float64)

    @property
    def state(self):
        """The reduced state (x, y, qw, qx, qy, qz, phi, wx, wy, wz, phidot), float64."""
        return self._core.state()

    @property
    def target(self):
        return np.array(self._core.target())

    def render(self):
        return None

    def close(self):
        pass


class VectorGoalEnv(_VectorEnvBase):
    __doc__ = """num_envs goal tasks stepped together by C++ threads (the GIL released), with
    Gymnasium 1.x vector semantics: batched numpy arrays in and out and next-step autoreset
    (the step that ends an episode returns its final observation; that env's next step()
    ignores its action and returns the first observation of a new episode with reward 0,
    terminated and truncated False).

    venv = fizzy.VectorGoalEnv(64, design="original", seed=0)
    obs, info = venv.reset()                       # obs (64, 12) float32
    obs, rewards, terminated, truncated, info = venv.step(actions)   # actions (64, 1)

    design: one for all envs, or a list of num_envs designs (Design objects, preset names,
    files) - e.g. a population being scored. Episode seeds: env i draws its episodes from
    the stream derive_seed(seed, i), exactly as the C++ learners' vector env (`fizzy
    train`), so results do not depend on `threads` (0: all cores). reset(seed=s) restarts
    every stream from s; reset() continues them. info holds arrays (one entry per env) of
    success, distance, time, lift_off, friction_exceeded. Task options as for GoalEnv;
    contact: "hybrid" or "rolling" (the analytic contact model, `--contact`; None: the
    task's default, fizzy.TASK_CONTACT = "hybrid"); constants:
    as for GoalEnv (the motor of preset designs, as `fizzy train --constants`).
    """ + _SPACE_DOC

    metadata = {"autoreset_mode": _NEXT_STEP}

    def __init__(self, num_envs, design="original", seed=0, threads=0, contact=None, constants="spec",
                 **task_options):
        if isinstance(num_envs, bool) or not isinstance(num_envs, numbers.Integral) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.constants = model_constants(constants)
        if isinstance(design, (list, tuple)):
            if len(design) != self.num_envs:
                raise ValueError(f"design: a list of {len(design)} designs for {self.num_envs} envs")
            self.designs = [as_design(d, self.constants) for d in design]
        else:
            self.designs = [as_design(design, self.constants)] * self.num_envs
        self._seed = _check_seed(seed)
        if isinstance(threads, bool) or not isinstance(threads, numbers.Integral):
            raise TypeError("threads must be an int")
        self.contact = _fizzy.TASK_CONTACT if contact is None else contact
        self._core = _fizzy.VectorEnvCore(self.designs, task_options, self._seed, int(threads), contact)
        self.single_observation_space = Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        self.single_action_space = Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = Box(-np.inf, np.inf, shape=(self.num_envs, OBS_DIM), dtype=np.float32)
        self.action_space = Box(-1.0, 1.0, shape=(self.num_envs, 1), dtype=np.float32)
        self.render_mode = None
        self.closed = False

    @property
    def threads(self):
        """Threads that step the envs (the calling one included)."""
        return self._core.threads

    def reset(self, *, seed=None, options=None):
        """Starts a fresh episode in every env; returns (obs (num_envs, 12), info)."""
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)} (VectorGoalEnv takes none)")
        if seed is not None:
            seed = _check_seed(seed)
        return self._core.reset(seed)

    def step(self, actions):
        """actions (num_envs, 1) or (num_envs,); returns (obs, rewards, terminated,
        truncated, info) as numpy arrays with num_envs rows."""
        return self._core.step(actions)

    def render(self):
        return None

    def close(self, **kwargs):
        self.closed = True
