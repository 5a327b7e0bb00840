"""The lockstep schedule of the control loop (ROS-free): which spool command applies over
step k -> k+1 for a fixed delay D >= 1, shared by the simulator node and the embedded runner.

Step ``k`` is sim time ``k * control_dt``. The command computed from the state of step ``j``
is "command j". With delay ``D`` the command applied over step k -> k+1 is command
``k - D + 1``; for the first ``D - 1`` steps (``k - D + 1 < 0``) no such command exists and
the initial ``hold`` command is applied. D = 1 is the sequential loop (the command of step
k drives k -> k+1); D = 2 the pipelined one (the chain works on state k while the
simulator applies command k - 1).

Commands arrive in stamp order (each stage processes the stamps in order and the transport
is reliable and ordered), so the queue expects them one by one: :meth:`awaited` is the only
stamp :meth:`put` accepts; a lower one is a re-sent duplicate, a higher one is out of order
(it cannot come from the loop, see :meth:`classify`).

Use (the embedded runner, one state and its command per step)::

    q = LockstepQueue(D, hold)
    for k in range(n):
        q.put(k, command_from(state(k)))
        apply(q.pop(k))          # never None here: command k - D + 1 <= k was put
        step()

The simulator node calls :meth:`classify` on each arriving command, :meth:`put` the
accepted ones and steps while :meth:`pop` returns a command.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from .errors import ConfigError, InputError

#: :meth:`LockstepQueue.classify` verdicts.
ACCEPT, DUPLICATE, FUTURE, OUT_OF_ORDER = 'accept', 'duplicate', 'future', 'out_of_order'


class LockstepQueue:
    """Commands in flight between the loop's state publication and their application.

    ``delay``: D >= 1 (steps). ``hold``: (4,) m, the spool command applied while
    ``k - D + 1 < 0``. Commands are whatever the caller puts (returned as given, not copied).
    """

    def __init__(self, delay: int, hold):
        if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 1:
            raise ConfigError('lockstep_delay', f'must be an integer >= 1, got {delay!r}')
        self.delay = int(delay)
        self.hold = np.asarray(hold, dtype=float)
        self._queue: deque = deque()
        self._next = 0          # stamp of the next command expected

    def awaited(self) -> int:
        """Stamp (step) of the next command the queue accepts: the lowest step whose command
        has not been put yet."""
        return self._next

    def needed(self, k: int) -> int:
        """Step whose command applies over ``k -> k+1``: ``k - D + 1`` (< 0: the hold)."""
        return k - self.delay + 1

    def classify(self, j: int, k: int) -> str:
        """Verdict on a command stamped step ``j`` arriving while the simulator is at step ``k``
        (states 0..k published): ``ACCEPT`` if ``j`` is :meth:`awaited` and ``j <= k``;
        ``DUPLICATE`` if its command was put already (a re-sent result: harmless);
        ``FUTURE`` if ``j > k`` (no state of that step exists yet); ``OUT_OF_ORDER`` if an
        earlier command is still missing (the loop delivers in order)."""
        if j > k:
            return FUTURE
        if j < self._next:
            return DUPLICATE
        return ACCEPT if j == self._next else OUT_OF_ORDER

    def put(self, j: int, cmd) -> None:
        """Store command ``j``; ``j`` must be :meth:`awaited` (InputError otherwise)."""
        if j != self._next:
            raise InputError(f'lockstep: command for step {j} put while step {self._next} is awaited')
        self._queue.append(cmd)
        self._next = j + 1

    def ready(self, k: int) -> bool:
        """True if the command for ``k -> k+1`` is known (the hold, or put already)."""
        need = k - self.delay + 1
        return need < 0 or need < self._next

    def pop(self, k: int):
        """The command to apply over ``k -> k+1`` (removed from the queue), or None if it has
        not arrived yet. Steps must be popped in order, each once."""
        need = k - self.delay + 1
        if need < 0:
            return self.hold
        if need >= self._next:
            return None
        if need != self._next - len(self._queue):
            raise InputError(f'lockstep: step {k} popped out of order (command {need} is not '
                             f'the oldest in flight)')
        return self._queue.popleft()

    def in_flight(self) -> int:
        """Commands put and not popped yet."""
        return len(self._queue)
