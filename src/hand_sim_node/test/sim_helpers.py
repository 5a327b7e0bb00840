"""Helpers shared by the simulator tests: a simulator from config sections, the Section 4.2
push as spool commands, and the contact force/penetration measures."""
import math

import numpy as np

from finger_core.tendons import tendon_matrix
from finger_core.profile import min_jerk_fraction as min_jerk
from hand_sim_node.sim_config import SimConfig
from hand_sim_node.simulator import FingerSimulator

R = tendon_matrix()
THETA_F = np.array([0.0, -0.17, -1.25])  # Section 4.2 final pose (θ1..θ3)


def make(**sections) -> FingerSimulator:
    return FingerSimulator(SimConfig.from_dict(sections))


def paper_push(sim, depth=0.0, t_push=0.5, push_time=0.3):
    """Spool command at time t: Eq. 18 of the min-jerk Section 4.2 trajectory, plus a further
    flexion of θ3 by ``depth`` rad (blended in with min-jerk from ``t_push``) that pushes the
    fingertip into the surface."""
    def command(t):
        th = THETA_F * min_jerk(t, 0.5)
        th[2] -= depth * min_jerk(t - t_push, push_time)
        return R.T @ th
    return command


def run(sim, command, steps):
    for _ in range(steps):
        sim.set_spool_command(command(sim.state().t))
        sim.step()
    return sim.state()


def radial(sim, s):
    """Normal force (N) and penetration (m) of the fingertip into the *undeformed* surface."""
    r = s.fingertip - sim.surface_axis
    r[2] = 0.0
    dist = np.linalg.norm(r)
    n_c = r / dist
    return float(s.wrench_true[:3] @ n_c), sim.cylinder_radius + sim.pad_radius - dist


def along_normal(sim, s):
    """Force along n̂ (N) and penetration along n̂ (m) of the fingertip into the undeformed
    surface: n̂ is the axis of the surface's spring, so this pair measures its stiffness."""
    n = sim.contact_normal
    t = np.array([n[1], -n[0], 0.0])
    r = s.fingertip - sim.surface_axis
    u = float(r @ t)
    height = math.sqrt((sim.cylinder_radius + sim.pad_radius) ** 2 - u * u)
    return float(s.wrench_true[:3] @ n), height - float(r @ n)
