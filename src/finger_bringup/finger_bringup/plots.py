"""PNG plots of runs: desired vs actual of one run (Figs. 10-12, 14, 15, 17, 19 style) and one
figure comparing controller variants."""
from __future__ import annotations

import os

import numpy as np

from .metrics import metrics_spec
from .scenario import Scenario
from .timeseries import TimeSeries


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
