"""The recorder's lean MCAP message path writes exactly the stock mcap writer's bytes."""
import io
import random

from mcap.writer import CompressionType, Writer

from finger_bringup.bag import _LeanWriter


def _write(cls, messages, chunk_size):
    out = io.BytesIO()
    w = cls(out, chunk_size=chunk_size, compression=CompressionType.ZSTD)
    w.start(profile='ros2', library='test')
    sid = w.register_schema(name='pkg/msg/T', encoding='ros2msg', data=b'float64 x')
    channels = [w.register_channel(topic=f'/t{i}', message_encoding='cdr', schema_id=sid)
                for i in range(3)]
    for ch, log_time, data, seq in messages:
        w.add_message(channels[ch], log_time=log_time, data=data, publish_time=log_time + 1,
                      sequence=seq)
    w.finish()
    return out.getvalue()


def test_lean_writer_writes_the_stock_writers_bytes():
    rng = random.Random(7)
    messages = []
    t = 10**9
    for i in range(5000):
        t += rng.choice([0, 1000, 1_000_000, -500])  # equal, rising and out-of-order times
        messages.append((rng.randrange(3), t, rng.randbytes(rng.randrange(0, 300)), i))
    for chunk_size in (1, 4096, 100_000, 10**7):
        stock = _write(Writer, messages, chunk_size)
        lean = _write(_LeanWriter, messages, chunk_size)
        assert len(stock) > 1000 and lean == stock


def test_lean_writer_first_message_sets_the_start_time():
    # a first message later than 0 but followed by an earlier one: both start times move
    msgs = [(0, 5_000, b'a', 1), (1, 3_000, b'b', 2), (0, 9_000, b'c', 3)]
    assert _write(_LeanWriter, msgs, 10**6) == _write(Writer, msgs, 10**6)
