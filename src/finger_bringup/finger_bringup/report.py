"""Report: every scenario x every force law, a markdown table of paper value, goal and
measured value per metric, with the plots (Figs. 10-12, 14, 15, 17, 19 style).

    python -m finger_bringup.report [--out runs/report] [--scenarios ...] [--controllers ...]
    python -m finger_bringup.report --bag bags/contact_10k --scenario contact_10k

The metrics are those of ``metrics.py``; which ones apply comes from the scenario file's
``metrics`` section (``kind``: free_space | contact | step | moving, and for a step
``t_step``). ``--bag`` builds the same metrics and plots from a recorded graph run.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from .metrics import scenario_metrics
from .scenario import Scenario, list_scenarios, load_scenario
from .timeseries import TimeSeries

CONTROLLERS = ('adaptive', 'classical', 'jung', 'seraji')

#: (metric key, label, paper value, goal, how to read the measured value)
ROWS = {
    'free_space': [
        ('max_joint_error_at_0.6s', 'max joint error at 0.6 s (rad)', 'lags, "satisfactory"', '< 0.01'),
        ('joint_error_at_0.5s', 'joint error θ1..θ3 at 0.5 s (rad)', '-', '-'),
    ],
    'contact': [
        ('first_contact_time', 'first contact (s)', '≈ 0.48', '≈ 0.48'),
        ('mean_error_norm', 'mean |Fd - Fe| (N)', '< 0.5', '< 0.5 (goal < 0.2)'),
        ('mean_abs_error', 'mean |Fd - Fe| per axis (N)', '-', '-'),
    ],
    'step': [
        ('overshoot_percent', 'overshoot x, y (% of Fd)', '≈ 70, 65', '≤ 70'),
        ('settling_time', 'settling to 5% (s)', '≈ 0.02', '≤ 0.02'),
        ('mean_error_norm', 'mean |Fd - Fe| before the step (N)', '< 0.5', '< 0.5'),
    ],
    'moving': [
        ('mean_error_norm', 'mean |Fd - Fe| (N)', '"little effect"', '< 0.5'),
        ('max_error_norm', 'max |Fd - Fe| (N)', '-', '-'),
    ],
}


def metrics_spec(scenario: Scenario) -> dict:
    spec = dict(scenario.raw.get('metrics') or {})
    spec.setdefault('kind', 'contact')
    return spec


def compute_metrics(scenario: Scenario, ts: TimeSeries) -> dict:
    spec = metrics_spec(scenario)
    kind = spec.pop('kind')
    out = scenario_metrics(kind, ts, **spec)
    out['kind'] = kind
    return out


def _fmt(v) -> str:
    if v is None:
        return 'none'
    if isinstance(v, (list, tuple)):
        return ', '.join(_fmt(x) for x in v if not (isinstance(x, float) and math.isnan(x)))
    if isinstance(v, float):
        if math.isinf(v):
            return 'not settled'
        return f'{v:.3g}' if abs(v) < 100 else f'{v:.0f}'
    return str(v)


# ---------------------------------------------------------------------------- plots
def plot_run(scenario: Scenario, ts: TimeSeries, out_dir: str) -> list[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    kind = metrics_spec(scenario)['kind']
    t = ts['t']
    paths = []
    if kind == 'free_space':
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        for j, ax in enumerate(axes):
            ax.plot(t, ts['theta_d'][:, j], 'k--', label=f'desired θ{j + 1}')
            ax.plot(t, ts['theta_e'][:, j], 'C0', label=f'actual θ{j + 1}')
            ax.set_ylabel('rad')
            ax.legend(loc='best')
            ax.grid(alpha=0.3)
        axes[-1].set_xlabel('time (s)')
        fig.suptitle(f'{scenario.name}: joint tracking (cf. Figs. 10-12)')
    else:
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        for a, ax in enumerate(axes):
            ax.plot(t, ts['fd'][:, a], 'k--', label=f'desired F{"xyz"[a]}')
            ax.plot(t, ts['fe'][:, a], 'C3', label=f'actual F{"xyz"[a]}')
            ax.set_ylabel('N')
            ax.legend(loc='best')
            ax.grid(alpha=0.3)
        axes[-1].set_xlabel('time (s)')
        fig.suptitle(f'{scenario.name}: force tracking')
    fig.tight_layout()
    path = os.path.join(out_dir, f'{scenario.name}.png')
    fig.savefig(path, dpi=90)
    plt.close(fig)
    paths.append(path)
    return paths


# ---------------------------------------------------------------------------- tables
def markdown_table(results: dict) -> str:
    """``results[scenario][controller] = metrics``."""
    lines = []
    for name, per in results.items():
        kind = next(iter(per.values()))['kind']
        ctrls = list(per)
        lines.append(f'### {name} ({kind})\n')
        lines.append('| metric | paper | goal | ' + ' | '.join(ctrls) + ' |')
        lines.append('| --- | --- | --- | ' + ' | '.join('---' for _ in ctrls) + ' |')
        for key, label, paper, goal in ROWS[kind]:
            lines.append(f'| {label} | {paper} | {goal} | ' +
                         ' | '.join(_fmt(per[c].get(key)) for c in ctrls) + ' |')
        lines.append('')
    return '\n'.join(lines)


def run_report(out_dir: str, scenarios=None, controllers=CONTROLLERS, plots: bool = True,
               progress: bool = True, log=print) -> dict:
    from .embedded import run_embedded, write_run
    results: dict = {}
    for name in scenarios or list_scenarios():
        results[name] = {}
        for ctrl in controllers:
            scenario = load_scenario(name, {'impedance_controller': {'controller': ctrl}})
            run_dir = os.path.join(out_dir, name, ctrl)
            os.makedirs(run_dir, exist_ok=True)
            snap = os.path.join(run_dir, 'snapshot.png') if plots and ctrl == controllers[0] else None
            ts = run_embedded(scenario, progress=progress, snapshot=snap)
            results[name][ctrl] = write_run(scenario, ts, run_dir, plots=plots)
            log(f'[report] {name} / {ctrl}: ' + json.dumps(
                {k: v for k, v in results[name][ctrl].items() if k != 'kind'}, default=float))
    md = markdown_table(results)
    with open(os.path.join(out_dir, 'report.md'), 'w', encoding='utf-8') as fh:
        fh.write('# Results\n\n' + md)
    with open(os.path.join(out_dir, 'results.json'), 'w', encoding='utf-8') as fh:
        json.dump(results, fh, indent=2, sort_keys=True, default=float)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='report', description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', default=os.path.join('runs', 'report'))
    ap.add_argument('--scenarios', nargs='*', default=None)
    ap.add_argument('--controllers', nargs='*', default=list(CONTROLLERS))
    ap.add_argument('--no-plots', action='store_true')
    ap.add_argument('--bag', default=None, help='build the report of one recorded graph run')
    ap.add_argument('--scenario', default=None, help='the scenario the bag was recorded with')
    ns = ap.parse_args(argv)
    if ns.bag:
        from .bag_series import timeseries_from_bag
        if not ns.scenario:
            ap.error('--bag needs --scenario')
        scenario = load_scenario(ns.scenario)
        ts = timeseries_from_bag(ns.bag, scenario)
        from .embedded import write_run
        m = write_run(scenario, ts, ns.out, plots=not ns.no_plots)
        print(json.dumps(m, indent=2, sort_keys=True, default=float))
        return 0
    results = run_report(ns.out, ns.scenarios, tuple(ns.controllers), plots=not ns.no_plots)
    print(markdown_table(results))
    return 0


if __name__ == '__main__':
    sys.exit(main())
