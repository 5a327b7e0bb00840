"""Tables and heatmaps of a finished sweep (one map per law).

The *law* key is ``variant`` or ``impedance_controller.controller`` (whichever the grid has);
the map's rows are the first other grid key with more than one value, its columns the
second. Further keys with several values make one map per combination of their values.
Writes ``results.csv`` (every point), ``maps.md`` (one table per map: class letter and the
tail's mean |Fd - Fe| in N) and ``map_<law>[_<extra>].png``.
"""
from __future__ import annotations

import csv
import itertools
import os
import re

from .classify import CONVERGED, DIVERGED, ERROR, LIMIT_CYCLE

LAW_KEYS = ('variant', 'impedance_controller.controller')
_COLOUR = {CONVERGED: 0, LIMIT_CYCLE: 1, DIVERGED: 2, ERROR: 3}
_LETTER = {CONVERGED: 'C', LIMIT_CYCLE: 'L', DIVERGED: 'D', ERROR: 'E'}
FIELDS = ('class', 'tail_error', 'amplitude', 'mean_error_norm', 'finger_stiffness', 'loop_stiffness',
          'first_contact', 'overshoot_percent', 'settling_time', 'reason')


def _fmt(v) -> str:
    if isinstance(v, float):
        return f'{v:.4g}'
    if isinstance(v, list):
        return ' '.join(_fmt(x) for x in v)
    return str(v)


def write_csv(path: str, grid, records: list[dict]) -> None:
    keys = [k for k, _ in grid]
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(['id', 'scenario', *keys, *FIELDS])
        for r in records:
            w.writerow([r['id'], r['scenario'], *[r['values'].get(k) for k in keys],
                        *[_fmt(r.get(f, '')) for f in FIELDS]])


def _layout(grid):
    law = next((k for k in LAW_KEYS if k in dict(grid)), None)
    axes = [k for k, v in grid if k != law and len(v) > 1]
    return law, axes[:2], axes[2:]


def _safe(text: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', str(text))


def maps(grid, records: list[dict]):
    """``[(title, row_key, row_values, col_key, col_values, cells)]``, cells[i][j] a record or None."""
    vals = dict(grid)
    law, axes, extra = _layout(grid)
    by_values = {tuple(sorted((k, repr(v)) for k, v in r['values'].items() if k in vals)): r for r in records}
    rows_key = axes[0] if axes else None
    cols_key = axes[1] if len(axes) > 1 else None
    rows = vals[rows_key] if rows_key else [None]
    cols = vals[cols_key] if cols_key else [None]
    fixed = {k: v[0] for k, v in grid if len(v) == 1}
    out = []
    for lv in (vals[law] if law else [None]):
        for combo in itertools.product(*[vals[k] for k in extra]):
            title = ' '.join([str(lv) if law else 'all'] + [f'{k}={v}' for k, v in zip(extra, combo)])
            cells = []
            for rv in rows:
                line = []
                for cv in cols:
                    want = dict(fixed)
                    want.update(zip(extra, combo))
                    for k, v in ((law, lv), (rows_key, rv), (cols_key, cv)):
                        if k:
                            want[k] = v
                    line.append(by_values.get(tuple(sorted((k, repr(v)) for k, v in want.items()))))
                cells.append(line)
            out.append((title, rows_key, rows, cols_key, cols, cells))
    return out


def markdown(grid, records: list[dict]) -> str:
    parts = ['Class: C converged, L limit cycle, D diverged, E error; number: mean |Fd - Fe| (N) '
             'on the tail (docs/results.md "Robustness maps").\n']
    for title, rk, rows, ck, cols, cells in maps(grid, records):
        parts.append(f'#### {title}\n')
        parts.append(f'| {rk or ""} \\ {ck or ""} | ' + ' | '.join(_fmt(c) for c in cols) + ' |')
        parts.append('| --- ' * (len(cols) + 1) + '|')
        for rv, line in zip(rows, cells):
            txt = [f'{_LETTER[r["class"]]} {r["tail_error"]:.2g}' if r else '-' for r in line]
            parts.append(f'| {_fmt(rv)} | ' + ' | '.join(txt) + ' |')
        parts.append('')
    return '\n'.join(parts)


def heatmaps(grid, records: list[dict], out_dir: str) -> list[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import ListedColormap
    cmap = ListedColormap(['#4caf50', '#ff9800', '#e53935', '#9e9e9e'])
    paths = []
    for title, rk, rows, ck, cols, cells in maps(grid, records):
        z = np.full((len(rows), len(cols)), np.nan)
        fig, ax = plt.subplots(figsize=(1.0 + 0.75 * len(cols), 1.2 + 0.45 * len(rows)), dpi=90)
        for i, line in enumerate(cells):
            for j, r in enumerate(line):
                if r:
                    z[i, j] = _COLOUR[r['class']]
                    e = r.get('tail_error')
                    ax.text(j, i, '-' if e is None or e != e else f'{e:.2g}', ha='center', va='center', fontsize=7)
        ax.imshow(z, cmap=cmap, vmin=-0.5, vmax=3.5, aspect='auto', origin='lower')
        ax.set_xticks(range(len(cols)), [_fmt(c) for c in cols], rotation=45, fontsize=7)
        ax.set_yticks(range(len(rows)), [_fmt(r) for r in rows], fontsize=7)
        ax.set_xlabel(ck or '', fontsize=8)
        ax.set_ylabel(rk or '', fontsize=8)
        ax.set_title(f'{title}: green converged, orange limit cycle, red diverged\n'
                     '(number: tail mean |Fd - Fe|, N)', fontsize=8)
        fig.tight_layout()
        path = os.path.join(out_dir, f'map_{_safe(title)}.png')
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths
