import numpy as np
import pytest

from finger_core.lockstep import LockstepQueue
from hand_sim_node.command_gate import (ACCEPT, DUPLICATE, FUTURE, OFF_GRID, OUT_OF_ORDER, STALE,
                                        CommandGate)

DT = 1_000_000  # ns


def test_realtime_window_at_or_before_the_current_step():
    g = CommandGate('realtime', DT, CommandGate.window_steps(0.1, DT))
    assert g.window == 100
    k = 500
    assert g.verdict(k * DT, k) == (ACCEPT, k)
    assert g.verdict((k - 100) * DT, k) == (ACCEPT, k - 100)
    assert g.verdict((k - 101) * DT, k) == (STALE, k - 101)
    # the hijack of issue 14: the latest /clock + 20 ms
    assert g.verdict((k + 20) * DT, k) == (FUTURE, k + 20)
    assert g.verdict(10_000 * 1_000_000_000, k)[0] == FUTURE
    assert g.verdict(k * DT + 1, k)[0] == OFF_GRID
    assert g.refused == {FUTURE: 2, STALE: 1, OUT_OF_ORDER: 0, OFF_GRID: 1}
    assert g.total_refused == 4 and g.accepted == 2
    assert g.stats()['refused_future'] == 2
    assert g.last_refused == (OFF_GRID, k * DT + 1)


def test_lockstep_accepts_only_the_awaited_step():
    q = LockstepQueue(1, np.zeros(4))
    g = CommandGate('lockstep', DT, 100, q)
    assert g.verdict(DT, 0)[0] == FUTURE
    assert g.verdict(0, 0) == (ACCEPT, 0)
    q.put(0, np.zeros(4))
    assert g.verdict(0, 1)[0] == DUPLICATE           # a re-sent result: not a refusal
    assert g.verdict(3 * DT, 3)[0] == OUT_OF_ORDER
    assert g.verdict(1 * DT, 1)[0] == ACCEPT
    assert g.duplicates == 1 and g.total_refused == 2


def test_describe_names_the_topic_and_the_reason():
    q = LockstepQueue(1, np.zeros(4))
    g = CommandGate('lockstep', DT, 100, q)
    text = g.describe(FUTURE, 20 * DT, 0)
    assert '/tendon_commands' in text and str(20 * DT) in text and 'ahead' in text
    assert 'awaiting step 0' in text


def test_lockstep_needs_its_queue():
    with pytest.raises(ValueError):
        CommandGate('lockstep', DT, 100)
