"""Command watchdog of the simulator (ROS-free): when tendon commands stop arriving for
longer than a timeout of sim time, ramp the spools to a safe hold at pretension; resume
when commands return.

The safe hold is ``s = Rᵀ θ[:3]`` for the joint angles θ at the moment the watchdog trips
(see docs/architecture.md: tendon stretch δ = f_pre/k + s - Rᵀθ[:3], so this command leaves
every tendon at exactly its pretension in that pose): the finger stops pulling and holds that
pose compliantly, through the tendons' stiffness, so nothing is driven into a limit and the
finger does not drift away while its controllers are down. (Re-targeting the hold to the
current θ every step would leave every tendon at pretension whatever the pose, i.e. no
restoring force at all: the finger drifted to a joint limit during a controller restart.)
The ramp is rate-limited so the spools never jump.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from finger_core.validation import check_fields
from finger_core.tendons import tendon_displacement, tendon_matrix


@dataclass(frozen=True)
class WatchdogParams:
    timeout: float = field(default=0.020, metadata={
        'description': 'sim seconds without a tendon command before the spools ramp to the safe hold',
        'range': (0.001, 10.0)})
    ramp_rate: float = field(default=0.05, metadata={
        'description': 'spool speed limit (m/s) while ramping to the safe hold', 'range': (1e-6, 10.0)})

    def __post_init__(self):
        check_fields(self, 'watchdog')


class CommandWatchdog:
    """``update(t, q, command)`` -> the spool command (4,) m to apply for the next period.

    ``command`` is the newest valid command received since the last call, or None. While
    commands are fresh it is passed through; ``timeout`` s (sim time) after the last one the
    output ramps from the last applied command toward ``Rᵀ θ[:3]`` of the θ at that moment
    (``hold``, (4,) m, fixed until commands return) at ``ramp_rate``.
    ``events`` collects ('tripped', t) / ('resumed', t) transitions for reporting.
    """

    def __init__(self, params: WatchdogParams, R: np.ndarray | None = None):
        self.params = params
        self.R = tendon_matrix() if R is None else R
        self.last_command_time: float | None = None
        self.applied: np.ndarray | None = None
        self.tripped = False
        self.events: list[tuple[str, float]] = []
        self._t_prev: float | None = None
        self.hold: np.ndarray | None = None

    def update(self, t: float, q, command=None) -> np.ndarray:
        dt = 0.0 if self._t_prev is None else max(0.0, t - self._t_prev)
        self._t_prev = t
        if command is not None:
            self.last_command_time = t
            if self.tripped:
                self.tripped = False
                self.events.append(('resumed', t))
            self.applied = np.asarray(command, dtype=float).copy()
            return self.applied
        if self.last_command_time is None:
            self.last_command_time = t
        if self.applied is None:
            self.applied = tendon_displacement(self.R, np.asarray(q, dtype=float)[:3])
        if t - self.last_command_time > self.params.timeout:
            if not self.tripped:
                self.tripped = True
                self.events.append(('tripped', t))
                self.hold = tendon_displacement(self.R, np.asarray(q, dtype=float)[:3])
            step = self.params.ramp_rate * dt
            self.applied = self.applied + np.clip(self.hold - self.applied, -step, step)
        return self.applied
