from collections import deque

import numpy as np
import pytest

from finger_core.errors import ConfigError, InputError
from finger_core.lockstep import ACCEPT, DUPLICATE, FUTURE, OUT_OF_ORDER, LockstepQueue

HOLD = np.array([0.001, -0.002, 0.003, 0.0])


def reference_schedule(delay, cmds):
    """The schedule as the embedded runner wrote it before LockstepQueue (a deque)."""
    queue, out = deque(), []
    for k, c in enumerate(cmds):
        queue.append(c)
        out.append(HOLD if k - delay + 1 < 0 else queue.popleft())
    return out


@pytest.mark.parametrize('delay', [1, 2, 3, 5])
def test_same_commands_as_the_deque_schedule(delay):
    rng = np.random.default_rng(delay)
    cmds = [rng.normal(size=4) for _ in range(50)]
    q = LockstepQueue(delay, HOLD)
    got = []
    for k, c in enumerate(cmds):
        q.put(k, c)
        got.append(q.pop(k))
    want = reference_schedule(delay, cmds)
    assert all(a is b or (a is q.hold and b is HOLD) for a, b in zip(got, want))
    # the hold for the first D - 1 steps, then command k - D + 1, the very same object
    assert all(np.array_equal(g, HOLD) for g in got[:delay - 1])
    assert all(got[k] is cmds[k - delay + 1] for k in range(delay - 1, 50))
    assert q.in_flight() == delay - 1


def test_node_order_commands_arrive_after_states():
    """The simulator node's order: state k published, then its command may arrive; it steps
    while pop returns a command."""
    q = LockstepQueue(2, HOLD)
    assert q.ready(0) and q.pop(0) is q.hold          # k=0 -> 1 under the hold (D = 2)
    assert not q.ready(1) and q.pop(1) is None        # needs command 0: not there yet
    q.put(0, 'c0')
    assert q.ready(1) and q.pop(1) == 'c0'
    assert q.awaited() == 1 and q.needed(2) == 1


def test_classify():
    q = LockstepQueue(1, HOLD)
    assert q.classify(0, 0) == ACCEPT
    assert q.classify(1, 0) == FUTURE
    q.put(0, 'c0')
    assert q.classify(0, 1) == DUPLICATE
    assert q.classify(2, 3) == OUT_OF_ORDER
    assert q.classify(10_000_000, 1) == FUTURE


def test_refuses_bad_use():
    with pytest.raises(ConfigError, match='lockstep_delay'):
        LockstepQueue(0, HOLD)
    with pytest.raises(ConfigError, match='lockstep_delay'):
        LockstepQueue(True, HOLD)
    q = LockstepQueue(1, HOLD)
    with pytest.raises(InputError, match='step 1 put while step 0'):
        q.put(1, 'c1')
    q.put(0, 'c0')
    q.put(1, 'c1')
    with pytest.raises(InputError, match='out of order'):
        q.pop(1)
