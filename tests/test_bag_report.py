"""A graph run recorded to a bag gives the same time series and metrics as the embedded run
of the same scenario (issue 6: reports from recordings)."""
import subprocess
import sys

import numpy as np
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
    assert from_bag.equal_bits(embedded)
    mb, me = compute_metrics(sc, from_bag), compute_metrics(sc, embedded)
    assert mb.keys() == me.keys()
    for k in mb:
        if isinstance(mb[k], (int, float)) and mb[k] is not None:
            assert mb[k] == pytest.approx(me[k], abs=1e-9), k
        else:
            assert np.allclose(np.asarray(mb[k], dtype=float), np.asarray(me[k], dtype=float), atol=1e-9,
                               equal_nan=True) or mb[k] == me[k], k
