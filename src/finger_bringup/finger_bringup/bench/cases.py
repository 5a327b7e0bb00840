"""Benchmark cases without middleware: the embedded runner (full stack against bare MuJoCo, per
component, cProfile) and the IK's fast path against its scipy path."""
from __future__ import annotations

import cProfile
import io
import math
import os
import pstats
import time

import mujoco
import numpy as np

from finger_core.kinematics import coupled_forward_kinematics
from hand_sim_node.simulator import ACTUATOR_NAMES, HOME_KEY
from ik_solver.solver import IKParams, IKSolver

from ..embedded import run_embedded
from ..loop import ControlStack, make_simulator
from ..scenario import load_scenario


def bench_embedded(scenario_name: str, duration: float, repeats: int, log=print) -> dict:
    sc = load_scenario(scenario_name, {'duration': duration})
    run_embedded(load_scenario(scenario_name, {'duration': 0.02}))  # imports, caches
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        ts = run_embedded(sc)
        times.append(time.perf_counter() - t)
    best = min(times)
    n = sc.steps
    # the whole stack, component by component (same calls as run_embedded)
    sim, stack = make_simulator(sc), ControlStack(sc)
    pc = time.perf_counter
    parts = dict(physics=0.0, state=0.0, impedance=0.0, ik=0.0, tendon=0.0)
    for k in range(n):
        a = pc()
        st = sim.state()
        b = pc()
        imp = stack.impedance.step(k, st.q, st.qd, st.wrench[:3])
        c = pc()
        res = stack.ik.solve(imp.xr)
        d = pc()
        cmd = stack.tendon.step(res.theta, st.q, stack.control_dt)
        e = pc()
        sim.set_spool_command(cmd)
        sim.step()
        f = pc()
        parts['state'] += b - a
        parts['impedance'] += c - b
        parts['ik'] += d - c
        parts['tendon'] += e - d
        parts['physics'] += f - e
    split = {k: round(v / n * 1e6, 1) for k, v in parts.items()}
    loop_us = sum(parts.values()) / n * 1e6
    # bare MuJoCo: the same model, the same spool commands, mj_step(nstep=substeps) only
    spool = np.asarray(ts['spool'])
    m, dd = sim.model, sim.data
    act = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ACTUATOR_NAMES]
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, HOME_KEY)
    substeps = sc.sim_config.physics.substeps
    bare = []
    for _ in range(repeats):
        mujoco.mj_resetDataKeyframe(m, dd, key)
        mujoco.mj_forward(m, dd)
        ctrl = dd.ctrl
        t = pc()
        for k in range(n):
            ctrl[act] = spool[k + 1]
            mujoco.mj_step(m, dd, nstep=substeps)
        bare.append(pc() - t)
    bare_us = min(bare) / n * 1e6
    # cProfile of one run: where the time goes
    prof = cProfile.Profile()
    prof.enable()
    run_embedded(sc)
    prof.disable()
    buf = io.StringIO()
    stats = pstats.Stats(prof, stream=buf)
    top = []
    for (fn, line, name), (cc, nc, tt, ct, _) in sorted(stats.stats.items(), key=lambda x: -x[1][2])[:14]:
        top.append({'function': f'{os.path.basename(fn)}:{line}({name})' if line else name,
                    'calls_per_step': round(nc / (n + 1), 2), 'self_us_per_step': round(tt / (n + 1) * 1e6, 2),
                    'cum_us_per_step': round(ct / (n + 1) * 1e6, 2)})
    us = best / (n + 1) * 1e6
    out = {'scenario': scenario_name, 'sim_seconds': duration, 'steps': n, 'substeps': substeps,
           'wall_s_best': round(best, 4), 'wall_s_all': [round(t, 4) for t in times],
           'real_time_factor': round(duration / best, 2), 'us_per_step': round(us, 1),
           'bare_mujoco_us_per_step': round(bare_us, 1),
           'cost_relative_to_bare': round(us / bare_us, 2), 'split_us_per_step': split,
           'loop_without_time_series_us': round(loop_us, 1),
           'loop_without_time_series_rtf': round(1e3 / loop_us, 2), 'profile_top': top}
    out['bare_mujoco_real_time_factor'] = round(1e3 / bare_us, 1)
    return out


# --------------------------------------------------------------------------------- 2. IK
def bench_ik(repeats: int, log=print) -> dict:
    ts = run_embedded(load_scenario('contact_10k', {}))
    traj = [np.array(x) for x in np.asarray(ts['xr'])]
    rng = np.random.default_rng(7)
    p = IKParams()
    rand = []
    while len(rand) < 300:
        th = rng.uniform(p.lower, p.upper)
        rand.append(coupled_forward_kinematics(th))

    def run(method, targets):
        best, res = math.inf, None
        for _ in range(repeats):
            s = IKSolver(IKParams(method=method))
            t = time.perf_counter()
            res = [s.solve(x) for x in targets]
            best = min(best, time.perf_counter() - t)
        return best / len(targets) * 1e6, res

    out = {}
    for name, targets in (('trajectory', traj), ('random', rand)):
        row = {'targets': len(targets)}
        sols = {}
        for method in ('newton', 'scipy'):
            us, res = run(method, targets)
            resid = np.array([r.residual for r in res])
            sols[method] = np.array([r.theta for r in res])
            row[method] = {'us_per_solve': round(us, 1), 'residual_max_m': float(resid.max()),
                           'residual_median_m': float(np.median(resid)),
                           'not_ok': int(sum(r.status.value != 'ok' for r in res))}
        row['speedup'] = round(row['scipy']['us_per_solve'] / row['newton']['us_per_solve'], 1)
        row['max_theta_difference_rad'] = float(np.abs(sols['newton'] - sols['scipy']).max())
        out[name] = row
    return out
