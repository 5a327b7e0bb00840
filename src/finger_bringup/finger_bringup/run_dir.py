"""A run's directory on disk (embedded runner, report, demo, graph runs read back from a bag)."""
from __future__ import annotations

import json
import os

import yaml

from .metrics import compute_metrics
from .plots import plot_run
from .scenario import Scenario
from .timeseries import TimeSeries


def write_run(scenario: Scenario, ts: TimeSeries, out_dir: str, metrics: dict | None = None,
              plots: bool = True) -> dict:
    """Write a run directory: ``timeseries.csv``, ``metrics.json`` (computed unless given),
    ``scenario.yaml`` (the merged parameters) and the PNG plots; returns the metrics."""
    os.makedirs(out_dir, exist_ok=True)
    ts.write_csv(os.path.join(out_dir, 'timeseries.csv'))
    m = compute_metrics(scenario, ts) if metrics is None else metrics
    with open(os.path.join(out_dir, 'metrics.json'), 'w', encoding='utf-8') as fh:
        json.dump(m, fh, indent=2, sort_keys=True, default=float)
    with open(os.path.join(out_dir, 'scenario.yaml'), 'w', encoding='utf-8') as fh:
        yaml.safe_dump({'source': scenario.source, 'raw': scenario.raw, 'parameters': scenario.params},
                       fh, sort_keys=True)
    if plots:
        plot_run(scenario, ts, out_dir)
    return m
