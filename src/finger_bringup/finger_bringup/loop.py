"""The four cores wired together for one process (the embedded runner), ROS-free.

``ControlStack.step`` is exactly what the three controller nodes compute, in the same order
and with the same objects (``ImpedanceStage``, ``IKSolver``, ``TendonPositionController``),
so a lockstep graph run reproduces an embedded run to the bit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hand_sim_node.simulator import FingerSimulator
from ik_solver.solver import IKSolver
from impedance_controller.stage import ImpedanceOutput, ImpedanceStage
from tendon_controller.position_control import TendonPositionController

from .scenario import Scenario

#: |Fe| above which a step counts as "in contact" for the metrics (N), in every runner.
CONTACT_FORCE = 0.1


@dataclass
class StepOutput:
    imp: ImpedanceOutput
    theta_r: np.ndarray
    ik_status: str
    cmd: np.ndarray


class ControlStack:
    """impedance_controller -> ik_solver -> tendon_controller for one state."""

    def __init__(self, scenario: Scenario):
        cfg = scenario.config
        self.control_dt = scenario.control_dt
        self.impedance = ImpedanceStage(cfg['impedance_controller']['ImpedanceNodeParams'], self.control_dt)
        self.ik = IKSolver(cfg['ik_solver']['IKParams'])
        self.tendon = TendonPositionController(cfg['tendon_controller']['TendonControllerParams'])

    def step(self, k: int, q, qd, fe) -> StepOutput:
        imp = self.impedance.step(k, q, qd, fe)
        res = self.ik.solve(imp.xr)
        cmd = self.tendon.step(res.theta, q, self.control_dt)
        return StepOutput(imp, res.theta, res.status.value, cmd)


def make_simulator(scenario: Scenario) -> FingerSimulator:
    return FingerSimulator(scenario.sim_config)
