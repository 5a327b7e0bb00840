"""Configuration of the MuJoCo finger simulator: frozen dataclasses that validate themselves.

Sections (every value SI; defaults and their physical justification in docs/model.md):

* ``model_file``: the MJCF scene to load ('' = the packaged ``models/scene.xml``); checked
  when the configuration is built (exists, compiles, is the finger of finger_core with the
  environment the simulator drives), so a bad file is refused before anything starts.
* ``physics``: control period, physics sub-steps per period, integrator, gravity.
* ``tendons``: tendon stiffness and damping, pretension, lead-screw pitch (Eq. 4), tension
  capacity, spool travel and rate limits.
* ``environment``: contact stiffness, damping and friction of the cylinder, its placement
  (where the fingertip first touches it, and the contact normal) and its prescribed motion
  (static, a step along the normal, or a constant velocity along its axis).
* ``sensor``: fingertip force-sensor model (seeded Gaussian noise, bias, first-order low-pass).

``SimConfig.from_dict(d, source)`` builds the tree from a plain mapping (e.g. a YAML section),
refusing unknown keys and wrong types with a ``ConfigError`` that names the dotted key.
Every leaf is a float, int, str or fixed-length tuple so the node can declare each one as a
ROS parameter (``environment.stiffness``, ...).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from finger_core.config import dataclass_from_dict, load_yaml
from finger_core.errors import ConfigError
from finger_core.kinematics import coupled_forward_kinematics
from finger_core.profile import min_jerk_fraction
from finger_core.validation import check_fields

#: MuJoCo integrators accepted by ``physics.integrator`` (names as in MJCF).
INTEGRATORS = ('Euler', 'RK4', 'implicit', 'implicitfast')
#: Environment motions accepted by ``environment.motion.kind``.
MOTION_KINDS = ('static', 'step', 'velocity')

#: Section 4.2 trajectory the default placement derives from (see ``tip_on_min_jerk``).
PAPER_THETA_FINAL = (0.0, -0.17, -1.25)
PAPER_TRAJECTORY_DURATION = 0.5
PAPER_CONTACT_TIME = 0.48


def tip_on_min_jerk(t: float, theta_final=PAPER_THETA_FINAL,
                    duration: float = PAPER_TRAJECTORY_DURATION) -> np.ndarray:
    """Fingertip position (3,) m in finger_base at time t (s) of the Section 4.2 trajectory.

    The trajectory is the minimum-jerk joint motion from θ = 0 to ``theta_final`` (3,) rad
    (θ1..θ3, θ4 coupled by Eq. 17) over ``duration`` s; the position is Eq. 12
    (``finger_core.kinematics.coupled_forward_kinematics``). ``environment.placement`` is
    this point at t = 0.48 s: the surface is placed so that the desired free-space
    trajectory first touches it at 0.48 s.
    """
    th = np.asarray(theta_final, dtype=float) * min_jerk_fraction(t, duration)
    return coupled_forward_kinematics(th)


#: ``tip_on_min_jerk(PAPER_CONTACT_TIME)`` as it was computed before the profile became one
#: function (finger_core.profile): the former copy's Horner form gave s(0.96) one ulp lower,
#: y 1.1e-16 m further out. Kept as the literal so that every scenario's time series stays
#: bit-identical; test_sim_config checks it against tip_on_min_jerk to 1e-15 m.
_DEFAULT_TIP = (0.055187928677549736, 0.07001035638616548, 0.0)


@dataclass(frozen=True)
class PhysicsConfig:
    """Time stepping. ``timestep = control_dt / substeps`` is MuJoCo's ``opt.timestep``."""

    control_dt: float = field(default=0.001, metadata={
        'description': 'control period (s): one step() of the simulator', 'range': (1e-5, 0.1)})
    substeps: int = field(default=4, metadata={
        'description': 'MuJoCo physics steps per control period', 'range': (1, 1000)})
    integrator: str = field(default='implicitfast', metadata={
        'description': "MuJoCo integrator: 'Euler', 'RK4', 'implicit' or 'implicitfast'",
        'choices': INTEGRATORS})
    gravity: tuple = field(default=(0.0, 0.0, -9.81), metadata={
        'description': 'gravity (3,) m/s^2 in finger_base (= the MuJoCo world frame)'})

    def __post_init__(self):
        check_fields(self, 'physics')

    @property
    def timestep(self) -> float:
        """MuJoCo physics timestep (s)."""
        return self.control_dt / self.substeps


@dataclass(frozen=True)
class TendonConfig:
    """Elastic tendons between the joint routing (R, Eq. 3) and the lead-screw spools (Eq. 4).

    Tension f = clip(k δ + c δ̇, 0, max_tension) with stretch δ = f_pre/k + s - Rᵀθ[:3]
    (docs/architecture.md). The pretension vector is the null-space pretension of R scaled
    so its smallest entry is ``pretension`` (equal tensions for the paper's R).
    """

    stiffness: float = field(default=1.0e5, metadata={
        'description': 'tendon stiffness k (N/m): 1 mm UHMWPE braid, EA = 30 kN, 0.30 m long',
        'range': (1.0, 1e12)})
    damping: float = field(default=30.0, metadata={
        'description': 'tendon viscous damping c (N s/m) on the stretch rate', 'range': (0.0, 1e9)})
    pretension: float = field(default=60.0, metadata={
        'description': 'pretension (N) from the null space of R, smallest tendon', 'range': (1e-6, 1e6)})
    screw_pitch: float = field(default=0.001, metadata={
        'description': 'lead-screw pitch d (m) of Eq. 4 (motor torque d f / 2 pi)', 'range': (1e-6, 0.1)})
    max_tension: float = field(default=250.0, metadata={
        'description': 'tension capacity (N): the drive saturates here and over-tension is flagged',
        'range': (1e-6, 1e7)})
    spool_travel: float = field(default=0.025, metadata={
        'description': 'spool carriage travel limit |s| (m); commands are clamped to it',
        'range': (1e-6, 1.0)})
    spool_rate_limit: float = field(default=0.25, metadata={
        'description': 'spool speed limit (m/s) of the drives: a command is clamped to this rate '
                       'per control step (1 mm lead screw at 15,000 rpm)',
        'range': (1e-6, 1e6)})
    slack_threshold: float = field(default=0.01, metadata={
        'description': 'a tendon whose tension is below this (N) is reported slack',
        'range': (0.0, 1e6)})

    def __post_init__(self):
        check_fields(self, 'tendons')
        if self.max_tension <= self.pretension:
            raise ConfigError('tendons.max_tension',
                              f'must exceed the pretension {self.pretension} N, got {self.max_tension!r}')


@dataclass(frozen=True)
class PlacementConfig:
    """Where the cylinder is: the fingertip-site position at first touch and the contact normal.

    The cylinder's axis (along finger_base z) passes through
    ``tip_at_contact - (cylinder radius + pad radius) n̂``; n̂ = normal/|normal| points out of
    the surface toward the fingertip (the environment pushes the fingertip along +n̂).
    Default: the Section 4.2 trajectory at t = 0.48 s (``tip_on_min_jerk``) and n = Fd.
    """

    tip_at_contact: tuple = field(default=_DEFAULT_TIP, metadata={
        'description': 'fingertip site position (3,) m in finger_base when it first touches the surface'})
    normal: tuple = field(default=(-3.0, 6.0, 0.0), metadata={
        'description': 'contact normal (3,), out of the surface, normalized; z must be 0'})

    def __post_init__(self):
        check_fields(self, 'environment.placement')
        n = np.asarray(self.normal, dtype=float)
        norm = float(np.linalg.norm(n))
        if not norm > 1e-9:
            raise ConfigError('environment.placement.normal', f'must be non-zero, got {self.normal!r}')
        if abs(n[2]) > 1e-12 * norm:
            raise ConfigError('environment.placement.normal',
                              f'must be perpendicular to the cylinder axis (z = 0), got {self.normal!r}')

    @property
    def unit_normal(self) -> np.ndarray:
        """n̂ (3,), unit contact normal in finger_base."""
        n = np.asarray(self.normal, dtype=float)
        return n / np.linalg.norm(n)


@dataclass(frozen=True)
class StepMotion:
    """The surface moves ``distance`` m along +n̂ (toward the finger) in a linear ramp of
    ``duration`` s starting at ``time`` s (Section 4.4: 0.5 mm in 5 ms at 0.65 s)."""

    time: float = field(default=0.65, metadata={'description': 'step start (s)', 'range': (0.0, 1e6)})
    distance: float = field(default=0.0005, metadata={
        'description': 'step distance (m) along +n (toward the finger)', 'range': (-0.05, 0.05)})
    duration: float = field(default=0.005, metadata={
        'description': 'step ramp duration (s)', 'range': (1e-6, 10.0)})

    def __post_init__(self):
        check_fields(self, 'environment.motion.step')


@dataclass(frozen=True)
class VelocityMotion:
    """The surface slides along its axis (finger_base z) at ``velocity`` m/s from ``start_time``.

    The friction force on the fingertip points along the surface velocity: the paper's
    Fz = -1.88 N means the surface moves toward -z, hence the default -0.025 m/s.
    """

    velocity: float = field(default=-0.025, metadata={
        'description': 'surface velocity (m/s) along finger_base z', 'range': (-1.0, 1.0)})
    start_time: float = field(default=0.0, metadata={
        'description': 'time (s) the sliding starts', 'range': (0.0, 1e6)})

    def __post_init__(self):
        check_fields(self, 'environment.motion.velocity')


@dataclass(frozen=True)
class MotionConfig:
    """Prescribed motion of the surface: ``kind`` selects which sub-section applies."""

    kind: str = field(default='static', metadata={
        'description': "'static', 'step' (along the normal) or 'velocity' (along the axis)",
        'choices': MOTION_KINDS})
    step: StepMotion = field(default_factory=StepMotion)
    velocity: VelocityMotion = field(default_factory=VelocityMotion)

    def __post_init__(self):
        check_fields(self, 'environment.motion')

    def offsets(self, t: float) -> tuple[float, float]:
        """Prescribed surface displacement at time t (s): (along +n̂, along +z), metres."""
        if self.kind == 'step':
            s = self.step
            x = min(max((t - s.time) / s.duration, 0.0), 1.0)
            return s.distance * x, 0.0
        if self.kind == 'velocity':
            v = self.velocity
            return 0.0, v.velocity * max(t - v.start_time, 0.0)
        return 0.0, 0.0


@dataclass(frozen=True)
class EnvironmentConfig:
    """The cylinder: a rigid surface on a spring along the contact normal (docs/model.md)."""

    stiffness: float = field(default=10000.0, metadata={
        'description': 'contact stiffness (N/m) along the normal (10,000 or 80,000 in the paper)',
        'range': (1e-3, 1e15)})
    damping: float = field(default=5.0, metadata={
        'description': 'contact damping (N s/m) along the normal', 'range': (0.0, 1e9)})
    friction: float = field(default=0.28, metadata={
        'description': 'Coulomb friction coefficient mu between fingertip and surface', 'range': (0.0, 10.0)})
    mass: float = field(default=0.01, metadata={
        'description': 'moving mass (kg) of the spring-mounted surface', 'range': (1e-6, 100.0)})
    placement: PlacementConfig = field(default_factory=PlacementConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)

    def __post_init__(self):
        check_fields(self, 'environment')


@dataclass(frozen=True)
class SensorConfig:
    """Fingertip force sensor: wrench = lowpass(true + bias + noise), noise-free value kept.

    Noise and bias apply to the force (3,) N; the torque (3,) N·m is only low-pass filtered.
    """

    noise_std: tuple = field(default=(0.0, 0.0, 0.0), metadata={
        'description': 'force noise standard deviation (3,) N, Gaussian, per control step',
        'range': (0.0, None)})
    bias: tuple = field(default=(0.0, 0.0, 0.0), metadata={
        'description': 'force bias (3,) N'})
    lowpass_cutoff: float = field(default=0.0, metadata={
        'description': 'first-order low-pass cutoff (Hz); 0 = no filter', 'range': (0.0, 1e6)})
    seed: int = field(default=0, metadata={
        'description': 'seed of the noise generator (numpy default_rng)', 'range': (0, 2**31 - 1)})

    def __post_init__(self):
        check_fields(self, 'sensor')


def check_model_file(path: str) -> str:
    """Validate ``model_file``: the absolute path of a readable MJCF scene that MuJoCo
    compiles and that holds the finger and environment the simulator needs; or ConfigError
    (key ``model_file``, the reason naming the file). Returns the absolute path."""
    full = os.path.abspath(os.path.expanduser(path))
    if not os.path.exists(full):
        raise ConfigError('model_file', f'MJCF file not found: {full}')
    if not os.path.isfile(full):
        raise ConfigError('model_file', f'not a file: {full}')
    try:
        with open(full, 'rb'):
            pass
    except OSError as exc:
        raise ConfigError('model_file', f'MJCF file cannot be read ({exc.strerror}): {full}') from None
    from .model import verify_model_file  # lazily: mujoco only when a model file is given
    try:
        verify_model_file(full)
    except ConfigError as exc:
        raise ConfigError('model_file', f'{exc.source or full}: {exc.key}: {exc.reason}') from None
    return full


@dataclass(frozen=True)
class SimConfig:
    """Everything the simulator needs; ``SimConfig()`` is the paper's 10,000 N/m static case."""

    model_file: str = field(default='', metadata={
        'description': "MJCF scene to simulate ('' = the packaged models/scene.xml): it must hold "
                       "the finger of finger.xml and the environment of scene.xml (names, Eq. 12/3/17; "
                       'docs/model.md); an absolute path or relative to the working directory',
        'read_only': True})
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    tendons: TendonConfig = field(default_factory=TendonConfig)
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)

    def __post_init__(self):
        check_fields(self)
        if self.model_file:
            object.__setattr__(self, 'model_file', check_model_file(self.model_file))

    @classmethod
    def from_dict(cls, d, source: str | None = None) -> 'SimConfig':
        """Build from a nested mapping; unknown keys and wrong types raise ConfigError(key, ..., source)."""
        return dataclass_from_dict(cls, d, prefix='', source=source)

    @classmethod
    def from_yaml(cls, path, section: str | None = None) -> 'SimConfig':
        """Build from a YAML file (optionally one top-level ``section`` of it)."""
        data = load_yaml(path)
        if section is not None:
            if section not in data:
                raise ConfigError(section, 'section missing', str(path))
            data = data[section]
        return cls.from_dict(data, source=str(path))
