"""A graph run recorded to a bag gives the same time series and metrics as the embedded run
of the same scenario (issue 6: reports from recordings). Both runs come from the project's
pytest plugin (``finger_run``, finger_bringup.testing): the graph run on a fresh locked ROS
domain, its time series read back from the run's own bag."""
import json

import numpy as np
import pytest

pytestmark = pytest.mark.integration


@pytest.mark.parametrize('scenario, duration', [('contact_10k', 0.7)])
def test_report_from_bag_equals_embedded(finger_run, scenario, duration):
    graph = finger_run(scenario, runner='graph', duration=duration)
    embedded = finger_run(scenario, duration=duration)
    assert graph.bag is not None and graph.domain is not None
    from_bag, ref = graph.timeseries, embedded.timeseries
    assert from_bag.n == ref.n == int(round(duration * 1000)) + 1
    diff = {name: np.argwhere(~((from_bag[name] == ref[name]) |
                                (np.isnan(from_bag[name]) & np.isnan(ref[name])))).tolist()[:5]
            for name in from_bag.data}
    assert from_bag.equal_bits(ref), {k: v for k, v in diff.items() if v}
    mb, me = graph.metrics, embedded.metrics
    assert json.dumps(mb, sort_keys=True, default=float) == json.dumps(me, sort_keys=True, default=float)
    assert mb['first_contact_time'] is not None


def test_graph_run_with_overrides_runs_the_merged_scenario(finger_run):
    """Overrides reach the graph (through the merged scenario file the plugin writes): a shorter
    run on the stiffer surface, compared with the embedded runner bit for bit."""
    over = {'hand_sim_node': {'environment': {'stiffness': 80000.0}}}
    graph = finger_run('contact_10k', runner='graph', duration=0.6, overrides=over)
    embedded = finger_run('contact_10k', duration=0.6, overrides=over)
    assert graph.scenario.sim_config.environment.stiffness == 80000.0
    assert graph.timeseries.equal_bits(embedded.timeseries)
    assert not graph.timeseries.equal_bits(finger_run('contact_10k', duration=0.6).timeseries)
