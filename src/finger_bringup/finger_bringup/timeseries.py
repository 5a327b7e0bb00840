"""The time series of a run: one row per control step, every signal of the paper's figures.

Columns (SI units, base frame ``finger_base``):

``k`` step, ``t`` s; ``theta_d0..3`` desired joints (trajectory), ``theta_e0..3`` measured
joints, ``theta_r0..3`` IK reference, rad; ``xd0..2`` desired, ``xe0..2`` measured,
``xr0..2`` reference fingertip position, m; ``fd0..2`` desired and ``fe0..2`` measured
fingertip force (environment on fingertip), N; ``spool0..3`` applied spool command, m;
``cmd0..3`` spool command computed from this step's state, m; ``tension0..3`` N;
``env0..2`` environment position, m; ``contact`` 0/1; ``g0..2, kp0..2, kv0..2`` adaptive
state (controller-specific entries are NaN when a law has none).

Written as CSV with 17 significant digits, so a file round-trips to the bit.
"""
from __future__ import annotations

import csv
import hashlib
import os

import numpy as np

GROUPS: tuple[tuple[str, int], ...] = (
    ('k', 1), ('t', 1), ('theta_d', 4), ('theta_e', 4), ('theta_r', 4), ('xd', 3), ('xe', 3),
    ('xr', 3), ('fd', 3), ('fe', 3), ('spool', 4), ('cmd', 4), ('tension', 4), ('env', 3),
    ('contact', 1), ('g', 3), ('kp', 3), ('kv', 3),
)


def columns() -> list[str]:
    out = []
    for name, n in GROUPS:
        out += [name] if n == 1 else [f'{name}{i}' for i in range(n)]
    return out


class TimeSeries:
    """Column store: ``ts['fe']`` is an (N, 3) array, ``ts['t']`` an (N,) array."""

    def __init__(self, n: int):
        self.n = n
        self.data = {name: np.full((n, w) if w > 1 else n, np.nan) for name, w in GROUPS}

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    def set_row(self, i: int, **values):
        for name, v in values.items():
            self.data[name][i] = v

    def truncate(self, n: int) -> 'TimeSeries':
        out = TimeSeries(n)
        for name in self.data:
            out.data[name] = self.data[name][:n].copy()
        return out

    def to_matrix(self) -> np.ndarray:
        return np.column_stack([self.data[name].reshape(self.n, -1) for name, _ in GROUPS])

    def write_csv(self, path: str):
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        m = self.to_matrix()
        with open(path, 'w', newline='', encoding='utf-8') as fh:
            w = csv.writer(fh)
            w.writerow(columns())
            for row in m:
                w.writerow(['%.17g' % v for v in row])

    @classmethod
    def read_csv(cls, path: str) -> 'TimeSeries':
        with open(path, newline='', encoding='utf-8') as fh:
            r = csv.reader(fh)
            header = next(r)
            if header != columns():
                raise ValueError(f'{path}: unexpected columns')
            rows = np.array([[float(v) for v in row] for row in r], dtype=float).reshape(-1, len(header))
        ts = cls(rows.shape[0])
        c = 0
        for name, w in GROUPS:
            block = rows[:, c:c + w]
            ts.data[name] = block[:, 0].copy() if w == 1 else block.copy()
            c += w
        return ts

    def equal_bits(self, other: 'TimeSeries') -> bool:
        a, b = self.to_matrix(), other.to_matrix()
        return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))

    def sha256(self) -> str:
        """Hex SHA-256 of every column, to the bit: for each column name in sorted order, the
        name (UTF-8) then the column's float64 bytes (C order). Pinned per scenario by
        tests/test_scenario_hashes.py (a behaviour change moves it)."""
        h = hashlib.sha256()
        for name in sorted(self.data):
            h.update(name.encode())
            h.update(np.ascontiguousarray(self.data[name], dtype=np.float64).tobytes())
        return h.hexdigest()
