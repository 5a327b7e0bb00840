"""A graph run recorded to a bag gives the same time series and metrics as the embedded run
of the same scenario (issue 6: reports from recordings)."""
import json

import numpy as np
import subprocess
import sys

import pytest

from rosgraph import ros_env, unique_domain_id

pytestmark = pytest.mark.integration


@pytest.mark.parametrize('scenario, duration', [('contact_10k', 0.7)])
def test_report_from_bag_equals_embedded(scenario, duration, tmp_path):
    from finger_bringup.bag_series import timeseries_from_bag
    from finger_bringup.embedded import run_embedded
    from finger_bringup.report import compute_metrics
    from finger_bringup.scenario import load_scenario
    bag = tmp_path / 'bag'
    out = subprocess.run([sys.executable, '-m', 'finger_bringup.graph', scenario, '--duration', str(duration),
                          '--run-dir', str(tmp_path / 'run'), '--record', str(bag)],
                         env=ros_env(unique_domain_id()), capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    sc = load_scenario(scenario, {'duration': duration})
    from_bag = timeseries_from_bag(str(bag), sc)
    embedded = run_embedded(sc)
    assert from_bag.n == embedded.n == int(round(duration * 1000)) + 1
    diff = {name: np.argwhere(~((from_bag[name] == embedded[name]) |
                                (np.isnan(from_bag[name]) & np.isnan(embedded[name])))).tolist()[:5]
            for name in from_bag.data}
    assert from_bag.equal_bits(embedded), {k: v for k, v in diff.items() if v}
    mb, me = compute_metrics(sc, from_bag), compute_metrics(sc, embedded)
    assert json.dumps(mb, sort_keys=True, default=float) == json.dumps(me, sort_keys=True, default=float)
    assert mb['first_contact_time'] is not None
