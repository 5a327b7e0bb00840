"""Real-time factor of realtime mode (hand_sim_node ``real_time_factor``, runner flag
``--real-time-factor``): the loop is paced at control_dt / factor of wall time while sim time
(stamps, /clock) still advances by control_dt per step.

Never a wall-clock assertion in the sense of "fast enough": a loaded machine only makes the
run slower, so the tests bound sim time per wall time from above (a loop that ignored the
factor would run at ~1 sim s per wall s when it keeps up); they never ask for a minimum
speed."""
import json
import time

import pytest
from rosgraph_msgs.msg import Clock

from finger_core.errors import ConfigError
from finger_bringup.testing import ros_env, unique_domain_id
from rosgraph import Probe, run_graph


def test_real_time_factor_is_validated_before_anything_starts():
    from finger_bringup.scenario import load_scenario
    sc = load_scenario('contact_10k', {'hand_sim_node': {'mode': 'realtime', 'real_time_factor': 0.25}})
    assert sc.params['hand_sim_node']['real_time_factor'] == 0.25
    assert load_scenario('contact_10k').params['hand_sim_node']['real_time_factor'] == 1.0
    for bad in (0.0, -1.0, 0.001, 11.0, 'fast'):
        with pytest.raises(ConfigError) as exc:
            load_scenario('contact_10k', {'hand_sim_node': {'real_time_factor': bad}})
        assert 'real_time_factor' in str(exc.value)


@pytest.mark.integration
def test_realtime_at_factor_one_half_runs_sim_time_at_most_half_wall_speed(tmp_path):
    factor, duration = 0.5, 4.0
    domain = unique_domain_id()
    received: list[tuple[float, float]] = []   # (monotonic receive time, sim time of the stamp)
    with Probe(domain, 'rtf_probe') as probe:
        probe.subscribe(Clock, '/clock', callback=lambda m: received.append(
            (time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)))
        code, out = run_graph(probe, ['contact_10k', '--mode', 'realtime', '--real-time-factor', factor,
                                      '--duration', duration, '--max-restarts', '0',
                                      '--run-dir', tmp_path / 'run',
                                      # about pacing, not the watchdog (test_controller_crash)
                                      '-p', 'hand_sim_node:watchdog.timeout:=1.0'],
                              ros_env(domain))
        assert code == 0, out
        assert f'real-time factor {factor}' in out
    log = (tmp_path / 'run' / 'hand_sim_node.log').read_text()
    assert f'real_time_factor={factor}' in log
    stats = json.loads(log.rsplit('loop stats: ', 1)[1].splitlines()[0])
    # sim time really advanced to the end of the scenario, 1 ms per step
    assert stats['steps'] >= round(duration / 0.001)
    assert stats['real_time_factor'] == factor and stats['period_ns'] == 2_000_000
    # the node's own clock: step k never starts before t0 + k * 2 ms, so sim/wall <= 0.5 by
    # construction whatever the load (1 % for the rounding of the logged figures)
    assert stats['sim_s_per_wall_s'] <= factor * 1.01, stats
    # the probe's clock: /clock messages received over a window of >= 1.5 s of sim time. A
    # run ignoring the factor gives ~0.8-1.0 here (1 kHz, less only the periods it misses);
    # load only lowers the ratio. An honest run could exceed 0.7 only if the probe received
    # its first message later, relative to the last, than ~0.4 of the window (> 1.2 s).
    assert len(received) > 100
    (w0, s0), (w1, s1) = received[0], received[-1]
    assert s1 - s0 >= 1.5, (s0, s1)
    assert (s1 - s0) / (w1 - w0) < 0.7, (s0, s1, w0, w1)
