"""Report: every scenario x every controller variant, a markdown table of paper value, goal and
measured value per metric, with the plots (Figs. 10-12, 14, 15, 17, 19 style).

    python -m finger_bringup.report [--out runs/report] [--scenarios ...] [--controllers ...]
                                    [--set impedance_controller.adaptive.alpha1=700 ...]
    python -m finger_bringup.report --bag bags/contact_10k --scenario contact_10k

A *controller variant* is a file ``config/controllers/<variant>.yaml``: an override of the
``impedance_controller`` section (and optionally ``tendon_controller`` / ``ik_solver``) of
every scenario, e.g. ``adaptive_paper`` (the paper's printed gains) or ``adaptive`` (tuned, the
default of ``config/impedance_controller.yaml``). A bare law name (``adaptive``, ``classical``,
``jung``, ``seraji``) without a file selects that law with the defaults of the config.

The metrics are those of ``metrics.py``; which ones apply comes from the scenario file's
``metrics`` section (``kind``: free_space | contact | step | moving, and for a step
``t_step``). ``--bag`` builds the same metrics and plots from a recorded graph run.
``--set section.key=value`` (repeatable; the value is YAML) overrides one parameter of every
run on top of the variant, e.g. for the gain sweeps quoted in docs/deviations.md.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys

import numpy as np

from finger_core.config import load_yaml
from finger_core.errors import ConfigError, FingerError

from .graph_spec import config_dir
from .metrics import fingertip_stiffness, scenario_metrics
from .scenario import Scenario, deep_merge, list_scenarios, load_scenario
from .timeseries import TimeSeries

#: the report's column order; further files in config/controllers/ follow alphabetically
CONTROLLERS = ('adaptive', 'adaptive_paper', 'classical', 'jung', 'seraji')
#: force laws of impedance_controller (a variant name without a file may be one of these)
LAWS = ('adaptive', 'classical', 'jung', 'seraji')
#: the paper's order of the experiments (Sections 4.2-4.4); other scenarios follow alphabetically
PAPER_ORDER = ('free_space', 'contact_10k', 'contact_80k', 'surface_step', 'moving_surface')
#: sections a variant file may override (never the plant: hand_sim_node)
VARIANT_SECTIONS = ('impedance_controller', 'tendon_controller', 'ik_solver')


def _lt(bound):
    return lambda v, m: v is not None and not _nan(v) and v < bound


def _le(bound):
    return lambda v, m: v is not None and not _nan(v) and v <= bound


def _overshoot_le(bound):
    """Overshoot goal; not applicable (None) when the force had not converged before the step
    (mean error before it >= 0.5 N): a force still below Fd does not overshoot."""
    def check(v, m):
        pre = m.get('mean_error_norm')
        if pre is None or _nan(pre) or pre >= 0.5:
            return None
        return v is not None and all(x <= bound for x in v if not _nan(x))
    return check


def _nan(v) -> bool:
    return isinstance(v, float) and math.isnan(v)


#: kind -> rows (metric key, label, paper value, goal, goal check or None); a check takes
#: (value, metrics of the run) and returns True (met), False (missed) or None (not applicable)
ROWS = {
    'free_space': [
        ('max_joint_error_at_0.6s', 'max joint error θ1..θ3 at 0.6 s (rad)',
         'lags at first, "satisfactory"', '< 0.01', _lt(0.01)),
        ('joint_error_at_0.5s', 'joint error θ1..θ3 at 0.5 s (rad)', '-', '-', None),
        ('joint_error_final', 'joint error θ1..θ3 at the end (rad)', '-', '-', None),
    ],
    'contact': [
        ('fingertip_stiffness_n', 'finger stiffness along n (N/m)', '-', '-', None),
        ('loop_stiffness_n', 'finger in series with the surface (N/m)', '-', '-', None),
        ('first_contact_time', 'first contact (s)', '≈ 0.48', '≈ 0.48', None),
        ('mean_error_norm', 'mean \\|Fd - Fe\\| (N)', '< 0.5', '< 0.5 (goal < 0.2)', _lt(0.5)),
        ('mean_abs_error', 'mean \\|Fd - Fe\\| per axis x, y, z (N)', '-', '-', None),
        ('max_error_norm', 'max \\|Fd - Fe\\| (N)', '-', '-', None),
    ],
    'step': [
        ('fingertip_stiffness_n', 'finger stiffness along n (N/m)', '-', '-', None),
        ('loop_stiffness_n', 'finger in series with the surface (N/m)', '-', '-', None),
        ('overshoot_percent', 'overshoot beyond Fd, x, y (% of \\|Fd_a\\|)', '≈ 70, 65', '≤ 70',
         _overshoot_le(70.0)),
        ('peak_deviation_percent', 'peak \\|Fe - Fd\\| after the step, x, y (% of \\|Fd_a\\|)', '-', '-',
         None),
        ('settling_time', 'settling to 5 % of \\|Fd_a\\| (s)', '≈ 0.02', '≤ 0.02', _le(0.02)),
        ('mean_error_norm', 'mean \\|Fd - Fe\\| before the step (N)', '< 0.5', '< 0.5', _lt(0.5)),
    ],
    'moving': [
        ('fingertip_stiffness_n', 'finger stiffness along n (N/m)', '-', '-', None),
        ('loop_stiffness_n', 'finger in series with the surface (N/m)', '-', '-', None),
        ('mean_error_norm', 'mean \\|Fd - Fe\\| (N)', '"little effect"', '< 0.5', _lt(0.5)),
        ('max_error_norm', 'max \\|Fd - Fe\\| (N)', '-', '-', None),
    ],
}


# ---------------------------------------------------------------------------- variants
def variants_dir() -> str:
    return os.path.join(config_dir(), 'controllers')


def list_variants() -> list[str]:
    """Every ``config/controllers/*.yaml``, in ``CONTROLLERS`` order, then alphabetically."""
    d = variants_dir()
    names = sorted(f[:-5] for f in os.listdir(d) if f.endswith('.yaml')) if os.path.isdir(d) else []
    return [c for c in CONTROLLERS if c in names] + [n for n in names if n not in CONTROLLERS]


def variant_overrides(name: str) -> dict:
    """The scenario overrides of variant ``name`` (ConfigError naming the file and key)."""
    path = os.path.join(variants_dir(), f'{name}.yaml')
    if not os.path.isfile(path):
        if name in LAWS:
            return {'impedance_controller': {'controller': name}}
        raise ConfigError('<file>', f'no controller variant {name!r} (known: '
                          f'{", ".join(list_variants() or LAWS)})', path)
    data = load_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError('<file>', 'a variant file must be a mapping', path)
    unknown = sorted(set(data) - set(VARIANT_SECTIONS) - {'description'})
    if unknown:
        raise ConfigError(unknown[0], 'unknown section of a controller variant (allowed: '
                          f'description, {", ".join(VARIANT_SECTIONS)})', path)
    return {k: v for k, v in data.items() if k in VARIANT_SECTIONS}


def variant_description(name: str) -> str:
    path = os.path.join(variants_dir(), f'{name}.yaml')
    if not os.path.isfile(path):
        return f'{name} with the defaults of config/impedance_controller.yaml'
    return str((load_yaml(path) or {}).get('description', name))


def load_variant_scenario(scenario: str, variant: str, extra: dict | None = None) -> Scenario:
    """Scenario ``scenario`` with variant ``variant`` and then ``extra`` overrides applied."""
    return load_scenario(scenario, deep_merge(variant_overrides(variant), extra or {}))


def parse_set(items) -> dict:
    """``['a.b.c=1.5', ...]`` -> ``{'a': {'b': {'c': 1.5}}}`` (values parsed as YAML)."""
    import yaml
    out: dict = {}
    for item in items or ():
        key, sep, value = item.partition('=')
        parts = key.strip().split('.')
        if not sep or not all(parts):
            raise ConfigError(item, "expected 'section.key=value'", '--set')
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        v = yaml.safe_load(value)
        if isinstance(v, str) and _NUMBER.match(v.strip()):
            v = float(v)    # '1e6': YAML 1.1 reads it as a string; a number here, as in --grid
        node[parts[-1]] = v
    return out


_NUMBER = re.compile(r'^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$')


def set_keys(items) -> set:
    """The dotted keys of ``--set`` items (to name ``--set`` as the source of their errors)."""
    return {item.partition('=')[0].strip() for item in items or ()}


# ---------------------------------------------------------------------------- metrics
def metrics_spec(scenario: Scenario) -> dict:
    spec = dict(scenario.raw.get('metrics') or {})
    spec.setdefault('kind', 'contact')
    return spec


def compute_metrics(scenario: Scenario, ts: TimeSeries) -> dict:
    spec = metrics_spec(scenario)
    kind = spec.pop('kind')
    out = scenario_metrics(kind, ts, **spec)
    out['kind'] = kind
    if kind != 'free_space':
        sim = scenario.sim_config
        theta = ts['theta_e'][-1]
        if np.all(np.isfinite(theta)):
            k = fingertip_stiffness(theta, sim.tendons.stiffness, sim.environment.placement.normal,
                                    sim.environment.stiffness)
            out['fingertip_stiffness_n'] = k['along_normal']
            out['loop_stiffness_n'] = k['in_series']
    return out


def _fmt(v) -> str:
    if v is None:
        return 'none'
    if isinstance(v, (list, tuple)):
        return ', '.join(_fmt(x) for x in v if not (isinstance(x, float) and math.isnan(x)))
    if isinstance(v, float):
        if math.isinf(v):
            return 'not settled'
        if math.isnan(v):
            return 'n/a'
        return f'{v:.3g}' if abs(v) < 100 else f'{v:.0f}'
    return str(v)


# ---------------------------------------------------------------------------- plots
def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _force_axes(fig_title, t, ts, window=None):
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
    for a, ax in enumerate(axes):
        ax.plot(t[sel], ts['fd'][sel, a], 'k--', label=f'desired F{"xyz"[a]}')
        ax.plot(t[sel], ts['fe'][sel, a], 'C3', label=f'actual F{"xyz"[a]}')
        ax.set_ylabel('N')
        ax.legend(loc='best')
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel('time (s)')
    fig.suptitle(fig_title)
    fig.tight_layout()
    return fig


def plot_run(scenario: Scenario, ts: TimeSeries, out_dir: str) -> list[str]:
    """PNG plots of one run (desired vs actual) in ``out_dir``; returns their paths."""
    plt = _plt()
    spec = metrics_spec(scenario)
    kind = spec['kind']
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
        fig.tight_layout()
    else:
        fig = _force_axes(f'{scenario.name}: force tracking', t, ts)
    path = os.path.join(out_dir, f'{scenario.name}.png')
    fig.savefig(path, dpi=90)
    plt.close(fig)
    paths.append(path)
    if kind == 'step':
        t0 = float(spec['t_step'])
        fig = _force_axes(f'{scenario.name}: around the surface step at {t0:g} s (cf. Fig. 17)', t, ts,
                          window=(t0 - 0.02, t0 + 0.1))
        path = os.path.join(out_dir, f'{scenario.name}_step.png')
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_comparison(scenario: Scenario, series: dict, out_dir: str) -> str | None:
    """One PNG comparing variants: force along the contact normal (contact kinds) or joint
    error (free space), ``series[variant] = TimeSeries``."""
    if not series:
        return None
    plt = _plt()
    kind = metrics_spec(scenario)['kind']
    fig, ax = plt.subplots(figsize=(7, 3.6))
    if kind == 'free_space':
        for i, (name, ts) in enumerate(series.items()):
            err = np.max(np.abs(ts['theta_d'][:, :3] - ts['theta_e'][:, :3]), axis=1)
            ax.plot(ts['t'], err, color=f'C{i}', label=name)
        ax.set_ylabel('max |θd - θe| (rad)')
    else:
        n = np.asarray(scenario.sim_config.environment.placement.normal, dtype=float)
        n /= np.linalg.norm(n)
        first = next(iter(series.values()))
        ax.plot(first['t'], first['fd'] @ n, 'k--', label='desired')
        for i, (name, ts) in enumerate(series.items()):
            ax.plot(ts['t'], ts['fe'] @ n, color=f'C{i}', label=name, lw=1.2)
        ax.set_ylabel('force along n (N)')
        ax.set_xlim(0.4, first['t'][-1])
    ax.set_xlabel('time (s)')
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    ax.set_title(f'{scenario.name}: controller variants')
    fig.tight_layout()
    path = os.path.join(out_dir, f'{scenario.name}_variants.png')
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------- tables
def goal_checks(kind: str, metrics: dict) -> dict:
    """``{metric key: True/False/None}`` for the rows of ``kind`` that have a goal (None: the
    goal does not apply to this run)."""
    return {key: check(metrics.get(key), metrics) for key, _l, _p, _g, check in ROWS[kind] if check}


def markdown_table(results: dict) -> str:
    """``results[scenario][variant] = metrics``: one table per scenario, a column per variant.

    A measured value that meets the row's goal is marked ✓, one that misses it ✗ (no mark: the
    goal does not apply, e.g. the overshoot of a force that had not converged before the step).
    A run that failed (``metrics['error']``, e.g. the physics diverged) reads "run failed".
    """
    lines = []
    for name, per in results.items():
        kind = next(iter(per.values()))['kind']
        ctrls = list(per)
        lines.append(f'### {name} ({kind})\n')
        lines.append('| metric | paper | goal | ' + ' | '.join(ctrls) + ' |')
        lines.append('| --- | --- | --- | ' + ' | '.join('---' for _ in ctrls) + ' |')
        for key, label, paper, goal, check in ROWS[kind]:
            cells = []
            for c in ctrls:
                if 'error' in per[c]:
                    cells.append('run failed' + (' ✗' if check is not None else ''))
                    continue
                v = per[c].get(key)
                cell = _fmt(v)
                ok = check(v, per[c]) if check is not None else None
                if ok is not None:
                    cell += ' ✓' if ok else ' ✗'
                cells.append(cell)
            lines.append(f'| {label} | {paper} | {goal} | ' + ' | '.join(cells) + ' |')
        lines.append('')
    return '\n'.join(lines)


def run_report(out_dir: str, scenarios=None, controllers=None, plots: bool = True,
               progress: bool = True, log=print, overrides: dict | None = None) -> dict:
    """Run every scenario (default: all of config/scenarios) with every controller variant
    (default: all of config/controllers); write ``report.md``, ``results.json`` and per run
    ``<out>/<scenario>/<variant>/`` (time series, metrics, plots). ``overrides`` (scenario
    sections, e.g. from ``--set``) apply to every run after the variant. Returns
    ``results[scenario][variant] = metrics``."""
    from .embedded import run_embedded, write_run
    controllers = list(controllers) if controllers else list_variants() or list(LAWS)
    if scenarios:
        scenarios = list(scenarios)
    else:
        found = list_scenarios()
        scenarios = [n for n in PAPER_ORDER if n in found] + [n for n in found if n not in PAPER_ORDER]
    per_variant = {c: deep_merge(variant_overrides(c), overrides or {}) for c in controllers}
    results: dict = {}
    for name in scenarios:
        results[name] = {}
        series = {}
        scenario = None
        for ctrl in controllers:
            scenario = load_scenario(name, per_variant[ctrl])
            run_dir = os.path.join(out_dir, name, ctrl)
            os.makedirs(run_dir, exist_ok=True)
            snap = os.path.join(run_dir, 'snapshot.png') if plots and ctrl == controllers[0] else None
            try:
                ts = run_embedded(scenario, progress=progress, snapshot=snap)
            except FingerError as exc:          # e.g. the physics diverged: report it, go on
                results[name][ctrl] = {'kind': metrics_spec(scenario)['kind'], 'error': str(exc)}
                with open(os.path.join(run_dir, 'error.txt'), 'w', encoding='utf-8') as fh:
                    fh.write(str(exc) + '\n')
                log(f'[report] {name} / {ctrl}: run failed: {exc}')
                continue
            results[name][ctrl] = write_run(scenario, ts, run_dir, plots=plots)
            series[ctrl] = ts
            log(f'[report] {name} / {ctrl}: ' + json.dumps(
                {k: v for k, v in results[name][ctrl].items() if k != 'kind'}, default=float))
        if plots and scenario is not None:
            plot_comparison(scenario, series, os.path.join(out_dir, name))
    md = markdown_table(results)
    legend = '\n'.join(f'* `{c}`: {variant_description(c)}' for c in controllers)
    with open(os.path.join(out_dir, 'report.md'), 'w', encoding='utf-8') as fh:
        extra = f'Overrides of every run: `{json.dumps(overrides)}`\n\n' if overrides else ''
        fh.write('# Results\n\nController variants (config/controllers/):\n\n' + legend + '\n\n' + extra + md)
    with open(os.path.join(out_dir, 'results.json'), 'w', encoding='utf-8') as fh:
        json.dump(results, fh, indent=2, sort_keys=True, default=float)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='report', description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', default=os.path.join('runs', 'report'))
    ap.add_argument('--scenarios', nargs='*', default=None)
    ap.add_argument('--controllers', nargs='*', default=None,
                    help='controller variants (config/controllers/<name>.yaml); default: all')
    ap.add_argument('--no-plots', action='store_true')
    ap.add_argument('--set', action='append', default=[], metavar='SECTION.KEY=VALUE',
                    help='override one parameter of every run (YAML value), repeatable')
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
    try:
        results = run_report(ns.out, ns.scenarios, ns.controllers, plots=not ns.no_plots,
                             overrides=parse_set(ns.set))
    except ConfigError as exc:
        where = f'--set {exc.key}: {exc.reason}' if exc.key in set_keys(ns.set) else exc
        print(f'[report] invalid configuration: {where}', file=sys.stderr)
        return 2
    print(markdown_table(results))
    failed = [f'{n}/{c}' for n, per in results.items() for c, m in per.items() if 'error' in m]
    if failed:
        print(f'[report] failed runs: {", ".join(failed)}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
