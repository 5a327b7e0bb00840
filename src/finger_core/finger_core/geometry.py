"""Finger geometry and naming shared by every package (Table 1, Eq. 3, Eq. 17 constants).

All lengths are in metres, angles in radians. The paper prints millimetres; the values
below are the paper's divided by 1000. ``L4`` is not printed in the paper: see
``docs/model.md`` for the choice.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError

#: Joint names, in the order of every joint-space array of the project (θ1..θ4).
JOINT_NAMES: tuple[str, ...] = ('j1_abduction', 'j2_mcp', 'j3_pip', 'j4_dip')
#: Tendon names, in the order of every tendon-space array (t1..t4, Fig. 2).
TENDON_NAMES: tuple[str, ...] = ('t1', 't2', 't3', 't4')
#: Name of the finger's base frame (O0 of Fig. 7), the frame of every Cartesian quantity.
BASE_FRAME = 'finger_base'


@dataclass(frozen=True)
class FingerGeometry:
    """D-H link lengths of Table 1 plus the distal length L4 (assumed), in metres."""

    L0: float = 0.021
    L1: float = 0.009
    L2: float = 0.045
    L3: float = 0.030
    L4: float = 0.020  # not printed in the paper; see docs/model.md

    def __post_init__(self):
        for name in ('L0', 'L1', 'L2', 'L3', 'L4'):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0.0:
                raise ConfigError(f'geometry.{name}', f'must be a finite length > 0 m, got {v!r}')


@dataclass(frozen=True)
class CouplingParams:
    """Constants of the coupled distal linkage of Eq. 17 (Fig. 8), metres and radians.

    ``branch`` selects the sign of θ4: Eq. 17 as printed is even in θ3 and gives
    θ4(-1.25) = +0.61 rad; with ``branch = -1`` (default) the distal joint flexes with the
    middle one, θ4 = -(π - ρ - β). See docs/model.md.
    """

    rho: float = 1.52
    rp: float = 0.004
    Lg: float = 0.027
    rt: float = 0.0062
    L3: float = 0.030
    branch: int = -1

    def __post_init__(self):
        for name in ('rho', 'rp', 'Lg', 'rt', 'L3'):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0.0:
                raise ConfigError(f'coupling.{name}', f'must be finite and > 0, got {v!r}')
        if self.branch not in (-1, 1):
            raise ConfigError('coupling.branch', f'must be -1 or +1, got {self.branch!r}')


@dataclass(frozen=True)
class TendonRadii:
    """Pulley radii r_ij of Eq. 3, metres: joint 1 (all tendons), joint 2, joint 3 (t3, t4)."""

    r1: float = 0.0055
    r2: float = 0.0052
    r3: float = 0.0050

    def __post_init__(self):
        for name in ('r1', 'r2', 'r3'):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0.0:
                raise ConfigError(f'tendons.{name}', f'must be a finite radius > 0 m, got {v!r}')


@dataclass(frozen=True)
class Finger:
    """Everything geometric about the finger, bundled."""

    geometry: FingerGeometry = field(default_factory=FingerGeometry)
    coupling: CouplingParams = field(default_factory=CouplingParams)
    radii: TendonRadii = field(default_factory=TendonRadii)
