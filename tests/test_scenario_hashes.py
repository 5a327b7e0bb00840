"""The embedded time series of the five scenarios, pinned to the bit (issue 13: behaviour must
not change while the code is reorganised).

A refactoring that moves one of these hashes changed a result: find out why before updating the
pin, and say why in the commit. The digest is ``TimeSeries.sha256`` (sorted column names, each
followed by its float64 bytes); the reference values were produced on main before issue 13.
"""
from __future__ import annotations

import numpy as np
import pytest

from finger_bringup.testing import run_embedded_scenario
from finger_bringup.scenario import list_scenarios
from finger_bringup.timeseries import TimeSeries

PINNED = {
    'contact_10k': '139ddd3dcc75d6023afd4b002813dce6099eea86656deda4a372b15d90e3374c',
    'contact_80k': '76f890104b06e43e66c66a91ff4287bf07429838356263536ae53e03fb5d6e53',
    'free_space': '81dd9985c062fb03ec676deea8d9b69800db87a5e26d1ee7fec2acaa9c759dbe',
    'moving_surface': 'b53db235eb0a943623bb768a3cecbb747c2cf28351855dc18e1d1ca70db2add5',
    'surface_step': '29eabb15f45187792a74564d3bfa71fb632421705540de13cb4e2142d79d1ff2',
}


@pytest.mark.parametrize('name', sorted(PINNED))
def test_embedded_time_series_hash_is_pinned(name):
    run = run_embedded_scenario(name)
    assert run.timeseries.sha256() == PINNED[name], f'{name}: the embedded time series changed'


def test_every_scenario_of_config_is_pinned():
    assert sorted(list_scenarios()) == sorted(PINNED)


def test_the_digest_sees_one_bit_and_the_column_names():
    ts = TimeSeries(3)
    ts.data['t'][:] = [0.0, 0.001, 0.002]
    base = ts.sha256()
    ts.data['t'][1] = np.nextafter(0.001, 1.0)          # one ulp
    assert ts.sha256() != base
    ts.data['t'][1] = 0.001
    assert ts.sha256() == base
    ts.data['T'] = ts.data.pop('t')                      # same bytes under another name
    assert ts.sha256() != base
