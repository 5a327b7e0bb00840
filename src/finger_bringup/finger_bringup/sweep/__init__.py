"""Parameter sweeps of the embedded runner: robustness maps (``python -m finger_bringup.sweep``).

Modules: ``grid`` (grid specs), ``point`` (one run + its record), ``classify`` (converged /
limit cycle / diverged), ``engines`` (serial, local processes, Dask), ``store`` (JSONL results,
resume), ``maps`` (CSV, Markdown tables, heatmaps), ``cli``.
"""
from .classify import CLASSES, classify
from .cli import main, sweep
from .grid import GridError, parse_grid, point_id, points
from .point import run_point

__all__ = ['CLASSES', 'GridError', 'classify', 'main', 'parse_grid', 'point_id', 'points', 'run_point', 'sweep']
