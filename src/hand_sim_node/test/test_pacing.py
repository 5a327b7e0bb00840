import pytest

from hand_sim_node.pacing import RealtimePacer


class FakeClock:
    def __init__(self):
        self.t = 1_000

    def __call__(self):
        return self.t


def test_absolute_deadlines_and_missed_periods():
    clock = FakeClock()
    pacer = RealtimePacer(4_000, clock)
    t0 = pacer.start()
    waits = []

    def wait(timeout):       # a command arrives halfway: the pacer must wait again
        waits.append(timeout)
        clock.t += max(1, timeout // 2)

    now, missed = pacer.wait_next(wait)
    assert now >= t0 + 4_000 and missed == 0 and waits[0] == 4_000 and len(waits) > 1
    # the next period starts 2.5 periods late: 2 whole periods missed, schedule kept
    clock.t = t0 + 2 * 4_000 + 10_000
    now, missed = pacer.wait_next(wait)
    assert missed == 2 and pacer.missed == 2 and pacer.periods == 2
    # the following deadline is t0 + 5 periods (not catching up in a burst)
    waits.clear()
    now, missed = pacer.wait_next(wait)
    assert waits[0] == t0 + 5 * 4_000 - (t0 + 2 * 4_000 + 10_000)
    s = pacer.stats()
    assert s['missed_periods'] == 2 and s['periods'] == 3 and s['start_lateness']['n'] == 3
    assert s['missed_fraction'] == pytest.approx(2 / 5)


def test_must_start_and_have_a_period():
    with pytest.raises(ValueError):
        RealtimePacer(0)
    with pytest.raises(RuntimeError):
        RealtimePacer(10, FakeClock()).wait_next(lambda t: None)
