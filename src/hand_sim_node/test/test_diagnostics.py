from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus

from hand_sim_node import diagnostics as diag


class FakePublisher:
    def __init__(self, fail=False):
        self.sent, self.fail = [], fail

    def publish(self, msg):
        if self.fail:
            raise RuntimeError('context shut down')
        self.sent.append(msg)


def test_one_array_per_status_with_flattened_values():
    pub = FakePublisher()
    stamp = Time(sec=3, nanosec=5)
    d = diag.Diagnostics(pub, lambda: stamp)
    assert d.publish(diag.WARN, 'command boundary', 'refused', {'b': 2, 'a': {'x': 1, 'y': None}})
    (arr,) = pub.sent
    assert arr.header.stamp == stamp and len(arr.status) == 1
    st = arr.status[0]
    assert st.level == DiagnosticStatus.WARN and st.name == 'hand_sim_node: command boundary'
    assert st.hardware_id == 'tendon_finger' and st.message == 'refused'
    assert [(kv.key, kv.value) for kv in st.values] == [('a.x', '1'), ('a.y', 'None'), ('b', '2')]


def test_publish_after_shutdown_is_reported_not_raised():
    assert diag.Diagnostics(FakePublisher(fail=True), Time).publish(diag.OK, 'loop', 'x') is False
