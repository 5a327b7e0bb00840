"""Graph runner: what ``ros2 launch`` would do, for machines without launch.

Starts every node of ``graph_spec.GRAPH`` as its own process through its installed
executable (``<prefix>/lib/<pkg>/<exe>``, where ``ros2 run`` looks) with the scenario's
parameters (``--ros-args --params-file``), waits until every node is on the ROS graph,
supervises them, and stops all of them cleanly (SIGINT, then SIGTERM/SIGKILL after a grace
period) on Ctrl-C or when the simulator reports the end of the scenario. Exit status: 0 on a
normal end, 1 if a node died or did not come up (naming which), 2 for a bad configuration
(before anything starts), 130 on Ctrl-C.

    python -m finger_bringup.graph contact_10k [--record bags/run1] [--mode realtime]
    python -m finger_bringup.graph contact_10k --mode realtime --real-time-factor 0.25
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

from finger_core.errors import ConfigError

from .graph_spec import GRAPH, RECORDER, NodeSpec, scenario_overrides, startup_parameters
from .scenario import Scenario, load_scenario


def _die_with_parent():
    """In the child: receive SIGTERM if the runner dies (even by SIGKILL), so no node outlives it."""
    try:
        import ctypes
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def executable_path(spec: NodeSpec) -> str:
    from ament_index_python.packages import get_package_prefix
    return os.path.join(get_package_prefix(spec.package), 'lib', spec.package, spec.executable)


@dataclass
class Proc:
    spec: NodeSpec
    popen: subprocess.Popen
    log_path: str
    argv: list = field(default_factory=list)

    def tail(self, n: int = 15) -> str:
        try:
            with open(self.log_path, 'rb') as fh:
                lines = fh.read().decode(errors='replace').splitlines()
            return '\n'.join(lines[-n:])
        except OSError:
            return ''


class GraphError(RuntimeError):
    pass


class GraphRunner:
    """Start, watch and stop the node processes of one scenario run."""

    def __init__(self, scenario: Scenario, run_dir: str, record: str | None = None,
                 extra_params: dict[str, list[str]] | None = None, env: dict | None = None,
                 start_timeout: float = 60.0, log=print, nodes: tuple[str, ...] | None = None,
                 max_restarts: int = 0):
        self.scenario = scenario
        self.run_dir = run_dir
        self.record = record
        self.extra_params = extra_params or {}
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.env['PYTHONUNBUFFERED'] = '1'
        self.start_timeout = start_timeout
        self.procs: list[Proc] = []
        #: the subset of the graph this runner starts (the rest runs elsewhere, e.g. on
        #: another host with --discovery subnet)
        self.nodes = tuple(s.name for s in GRAPH) if nodes is None else tuple(nodes)
        self.max_restarts = max_restarts
        self.restarts: dict[str, int] = {}
        self.log = log
        self._stopping = False

    # ------------------------------------------------------------------ start
    def _argv(self, spec: NodeSpec, params_file: str | None) -> list[str]:
        argv = [executable_path(spec), '--ros-args', '-r', f'__node:={spec.name}']
        if params_file:
            argv += ['--params-file', params_file]
        for name, value in startup_parameters(bool(self.record)).get(spec.name, {}).items():
            value = '[' + ','.join(value) + ']' if isinstance(value, list) else value
            argv += ['-p', f'{name}:={value}']
        for p in self.extra_params.get(spec.name, []):
            argv += ['-p', p]
        return argv

    def _spawn(self, spec: NodeSpec, argv: list[str]) -> Proc:
        log_path = os.path.join(self.run_dir, f'{spec.name}.log')
        fh = open(log_path, 'wb')
        popen = subprocess.Popen(argv, env=self.env, stdout=fh, stderr=subprocess.STDOUT,
                                 start_new_session=True, preexec_fn=_die_with_parent)
        fh.close()
        proc = Proc(spec, popen, log_path, argv)
        self.procs.append(proc)
        return proc

    def start(self):
        os.makedirs(self.run_dir, exist_ok=True)
        files = self.scenario.write_params_files(os.path.join(self.run_dir, 'params'))
        if self.record:
            from .graph_spec import node_defaults_file
            argv = self._argv(RECORDER, node_defaults_file(RECORDER.name)) + \
                ['-p', f'output:={os.path.abspath(self.record)}']
            self._spawn(RECORDER, argv)
        # sinks first, the simulator last: it starts stepping once its peers are matched
        self._files = files
        for spec in reversed(GRAPH):
            if spec.name in self.nodes:
                self._spawn(spec, self._argv(spec, files[spec.name]))
        self.wait_until_up()

    def node_names(self) -> set[str]:
        """Names of the nodes on the ROS graph, seen by a short-lived probe node."""
        return set(self._probe.get_node_names())

    def wait_until_up(self):
        import rclpy
        from rclpy.context import Context
        ctx = Context()
        # the probe looks on the nodes' domain (self.env), not on this process's own
        rclpy.init(context=ctx, domain_id=int(self.env.get('ROS_DOMAIN_ID') or 0))
        try:
            self._probe = rclpy.create_node('graph_runner_probe', context=ctx)
            want = {p.spec.name for p in self.procs}
            deadline = time.monotonic() + self.start_timeout
            while True:
                dead = self.dead()
                if [p.spec.name for p in dead] == ['hand_sim_node'] and dead[0].popen.returncode == 0:
                    return  # a very short scenario already finished
                if dead:
                    raise GraphError(self._death_report(dead))
                missing = want - self.node_names()
                if not missing:
                    self.log('[graph] all nodes up: ' + ', '.join(
                        f'{p.spec.name} (pid {p.popen.pid})' for p in self.procs))
                    return
                if time.monotonic() > deadline:
                    raise GraphError(f'nodes not up after {self.start_timeout} s: {sorted(missing)}')
                time.sleep(0.05)
        finally:
            if getattr(self, '_probe', None) is not None:
                self._probe.destroy_node()
                self._probe = None
            rclpy.try_shutdown(context=ctx)

    # ------------------------------------------------------------------ supervise
    def dead(self) -> list[Proc]:
        return [p for p in self.procs if p.popen.poll() is not None]

    def _death_report(self, dead: list[Proc]) -> str:
        parts = []
        for p in dead:
            rc = p.popen.returncode
            how = f'killed by signal {-rc}' if rc < 0 else f'exited with status {rc}'
            parts.append(f'node {p.spec.name} {how}; last lines of {p.log_path}:\n{p.tail()}')
        return '\n'.join(parts)

    def _restart(self, proc: Proc) -> bool:
        """Start a crashed controller node again (bounded retries); False if none are left."""
        n = self.restarts.get(proc.spec.name, 0)
        if proc.spec.name == 'hand_sim_node' or n >= self.max_restarts:
            return False
        self.restarts[proc.spec.name] = n + 1
        self.log(f'[graph] {self._death_report([proc])}\n[graph] restarting {proc.spec.name} '
                 f'({n + 1} of {self.max_restarts})')
        self.procs.remove(proc)
        new = self._spawn(proc.spec, proc.argv)
        self.log(f'[graph] {proc.spec.name} restarted (pid {new.popen.pid})')
        return True

    def supervise(self, poll: float = 0.05) -> int:
        """Block until the scenario ends (0) or a node dies for good (1). Crashed controller
        nodes are restarted up to ``max_restarts`` times each (realtime mode)."""
        sim = next((p for p in self.procs if p.spec.name == 'hand_sim_node'), None)
        while True:
            dead = self.dead()
            if sim is not None and sim in dead and sim.popen.returncode == 0 and len(dead) == 1:
                self.log(f'[graph] scenario finished ({self.scenario.name})')
                return 0
            if dead:
                if all(p is not sim and p.popen.returncode != 0 for p in dead) and \
                        all(self._restart(p) for p in dead):
                    continue
                self.log(f'[graph] ERROR: {self._death_report(dead)}')
                return 1
            time.sleep(poll)

    def stop(self, grace: float = 10.0) -> dict[str, int]:
        """SIGINT the nodes, then the recorder (so it has every message); escalate if needed."""
        self._stopping = True
        nodes = [p for p in self.procs if p.spec is not RECORDER]
        recorder = [p for p in self.procs if p.spec is RECORDER]
        for group in (nodes, recorder):
            for p in group:
                if p.popen.poll() is None:
                    p.popen.send_signal(signal.SIGINT)
            deadline = time.monotonic() + grace
            for p in group:
                try:
                    p.popen.wait(max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    self.log(f'[graph] {p.spec.name} did not stop after SIGINT; terminating')
                    p.popen.terminate()
                    try:
                        p.popen.wait(3.0)
                    except subprocess.TimeoutExpired:
                        os.killpg(p.popen.pid, signal.SIGKILL)
                        p.popen.wait()
        return {p.spec.name: p.popen.returncode for p in self.procs}


def run_graph(scenario: Scenario, run_dir: str, record: str | None = None, log=print, **kw) -> int:
    runner = GraphRunner(scenario, run_dir, record=record, log=log, **kw)
    interrupted = False

    def on_signal(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, on_signal)
    try:
        runner.start()
        code = runner.supervise()
    except KeyboardInterrupt:
        interrupted = True
        code = 130
    except GraphError as exc:
        log(f'[graph] ERROR: {exc}')
        code = 1
    finally:
        codes = runner.stop()
        signal.signal(signal.SIGTERM, old)
    bad = {n: c for n, c in codes.items() if c not in (0, None, -signal.SIGINT)}
    if code == 0 and bad:
        log(f'[graph] ERROR: nodes exited abnormally: {bad}')
        code = 1
    if interrupted:
        log('[graph] interrupted: all nodes stopped')
    return code


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='graph', description=__doc__.split('\n\n')[0])
    ap.add_argument('scenario', help='scenario name (config/scenarios/<name>.yaml) or path')
    ap.add_argument('--run-dir', default=None, help='where logs and parameter files go')
    ap.add_argument('--record', default=None, help='record a rosbag2 MCAP bag into this directory')
    ap.add_argument('--mode', choices=('lockstep', 'realtime'), default=None)
    ap.add_argument('--delay', type=int, default=None, help='lockstep delay D (>= 1)')
    ap.add_argument('--duration', type=float, default=None, help='sim seconds (overrides the scenario)')
    ap.add_argument('--real-time-factor', type=float, default=None, metavar='X',
                    help='realtime mode: sim seconds per wall second (hand_sim_node real_time_factor, '
                         'default 1.0 = 1 kHz; 0.25 paces the loop at one step per 4 ms of wall time; '
                         'sim time, stamps and the watchdog timeout are unchanged)')
    ap.add_argument('--nodes', default=None,
                    help='comma-separated subset of the graph to start here (the rest runs on another host)')
    ap.add_argument('--discovery', choices=('localhost', 'subnet'), default=None,
                    help='DDS discovery range of the nodes: localhost (default, this host only) or '
                         'subnet (opt-in: nodes on several hosts of the local network)')
    ap.add_argument('--max-restarts', type=int, default=None,
                    help='restarts of a crashed controller node (default 3 in realtime mode, 0 in lockstep)')
    ap.add_argument('-p', '--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                    help='extra parameter for one node, e.g. hand_sim_node:stall_timeout:=5.0')
    ns = ap.parse_args(argv)
    overrides = scenario_overrides(mode=ns.mode, delay=ns.delay, duration=ns.duration,
                                   real_time_factor=ns.real_time_factor)
    try:
        scenario = load_scenario(ns.scenario, overrides)
    except ConfigError as exc:
        print(f'[graph] invalid configuration: {exc}', file=sys.stderr)
        return 2
    extra: dict[str, list[str]] = {}
    for item in ns.param:
        node, sep, rest = item.partition(':')
        if not sep or ':=' not in rest or node not in {s.name for s in GRAPH} | {RECORDER.name}:
            print(f'[graph] bad --param {item!r}: expected NODE:NAME:=VALUE', file=sys.stderr)
            return 2
        extra.setdefault(node, []).append(rest)
    nodes = None
    if ns.nodes:
        nodes = tuple(n.strip() for n in ns.nodes.split(',') if n.strip())
        unknown = sorted(set(nodes) - {s.name for s in GRAPH})
        if unknown:
            print(f'[graph] unknown node(s) in --nodes: {unknown}', file=sys.stderr)
            return 2
    env = dict(os.environ)
    if ns.discovery:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = ns.discovery.upper()
    mode = scenario.config['hand_sim_node']['SimNodeParams'].mode
    restarts = ns.max_restarts if ns.max_restarts is not None else (3 if mode == 'realtime' else 0)
    run_dir = ns.run_dir or tempfile.mkdtemp(prefix=f'graph_{scenario.name}_')
    rtf = scenario.config['hand_sim_node']['SimNodeParams'].real_time_factor
    print(f'[graph] scenario {scenario.name}: {scenario.duration} s, {mode}'
          + (f' at real-time factor {rtf}' if mode == 'realtime' else '') + f', logs in {run_dir}',
          flush=True)
    return run_graph(scenario, run_dir, record=ns.record, extra_params=extra, env=env,
                     log=lambda m: print(m, flush=True), nodes=nodes, max_restarts=restarts)


if __name__ == '__main__':
    sys.exit(main())
