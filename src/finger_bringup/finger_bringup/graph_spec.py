"""The graph's description, in one place: which nodes run, from which package and executable,
and which section of a scenario file configures each. The graph runner and
``launch/finger_graph.launch.py`` (for full ROS 2 installs) are both built from this list."""
from __future__ import annotations

import argparse
import os
from dataclasses import dataclass


@dataclass(frozen=True)
class NodeSpec:
    name: str        # ROS node name, also the scenario section and config/<name>.yaml
    package: str
    executable: str


#: The control loop, in data-flow order (simulator first).
GRAPH: tuple[NodeSpec, ...] = (
    NodeSpec('hand_sim_node', 'hand_sim_node', 'hand_sim_node'),
    NodeSpec('impedance_controller', 'impedance_controller', 'impedance_controller'),
    NodeSpec('ik_solver', 'ik_solver', 'ik_solver'),
    NodeSpec('tendon_controller', 'tendon_controller', 'tendon_controller'),
)
#: Optional recorder (on by default in the demo).
RECORDER = NodeSpec('recorder', 'finger_bringup', 'recorder')
#: The recorder's exit status when the disk is full (ENOSPC/EDQUOT; ``recorder.EXIT_DISK_FULL``):
#: the graph runner does not restart it then, and the run goes on unrecorded (README, "The
#: recorder is an observer").
RECORDER_DISK_FULL_STATUS = 3

#: Sections of a scenario file that are not node parameters.
SCENARIO_KEYS = ('name', 'description', 'duration', 'lockstep_delay', 'paper', 'metrics', 'plant')


def startup_parameters(record: bool) -> dict[str, dict]:
    """Parameters the graph adds to each node's scenario parameters (runner and launch file):
    the simulator starts lockstep once every subscriber of /joint_states is matched
    (impedance_controller, tendon_controller and the recorder) and every controller announced
    on /loop_ready that its loop topics are matched. Only the graph's tendon_controller may
    publish /tendon_commands (issue 14: another publisher fails the run)."""
    return {'hand_sim_node': {'expected_state_subscribers': 2 + (1 if record else 0),
                              'wait_for_nodes': [s.name for s in GRAPH[1:]],
                              'command_publisher': 'tendon_controller'}}


def scenario_overrides(mode: str | None = None, delay: int | None = None, duration: float | None = None,
                       real_time_factor: float | None = None) -> dict:
    """Scenario overrides of the command-line flags (runner) and launch arguments (launch
    file), in one place so both start the nodes with the same parameters; None = keep the
    scenario's value."""
    out: dict = {}
    if delay is not None:
        out['lockstep_delay'] = delay
    if duration is not None:
        out['duration'] = duration
    if mode is not None:
        out.setdefault('hand_sim_node', {})['mode'] = mode
    if real_time_factor is not None:
        out.setdefault('hand_sim_node', {})['real_time_factor'] = float(real_time_factor)
    return out


def scenario_parser(prog: str, doc: str) -> argparse.ArgumentParser:
    """Command line of a tool that runs one scenario (``graph``, ``embedded``): its first
    positional argument, the scenario; ``doc``: the tool's module docstring (its first
    paragraph is the description)."""
    ap = argparse.ArgumentParser(prog=prog, description=doc.split('\n\n')[0])
    ap.add_argument('scenario', help='scenario name (config/scenarios/<name>.yaml) or path')
    return ap


def project_root() -> str:
    """The repository root: $TENDON_FINGER_ROOT (set by env.sh) or found from this file."""
    root = os.environ.get('TENDON_FINGER_ROOT')
    if root and os.path.isdir(os.path.join(root, 'config')):
        return root
    here = os.path.dirname(os.path.realpath(__file__))
    for _ in range(6):
        if os.path.isdir(os.path.join(here, 'config', 'scenarios')):
            return here
        here = os.path.dirname(here)
    raise FileNotFoundError('cannot find the project root (config/); source env.sh')


def config_dir() -> str:
    return os.path.join(project_root(), 'config')


def node_defaults_file(name: str) -> str:
    return os.path.join(config_dir(), f'{name}.yaml')
