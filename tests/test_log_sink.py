"""MessageSink.add_many writes what add() one by one writes, across chunk boundaries too."""

from __future__ import annotations

import io

import pytest
from mcap.writer import CompressionType, IndexType, Writer

from machine.log.sink import MessageSink


def _write(batched: bool, fast: bool) -> bytes:
    out = io.BytesIO()
    writer = Writer(out, chunk_size=3000, compression=CompressionType.ZSTD,
                    index_types=IndexType.ALL, enable_crcs=True)
    writer.start(profile="test", library="test")
    sid = writer.register_schema(name="s", encoding="jsonschema", data=b"{}")
    a = writer.register_channel(topic="/a", message_encoding="json", schema_id=sid)
    b = writer.register_channel(topic="/b", message_encoding="json", schema_id=sid)
    sink = MessageSink(writer, fast=fast)
    for k in range(5):  # a few chunks' worth, messages of varying size, times not sorted
        sink.add(a, 1000 * k, b'{"k":%d}' % k, k)
        batch = [(1000 * k + 7 * j + 30 * (j % 3 == 0), b'{"j":%d}' % j * (1 + j % 5))
                 for j in range(120)]
        if batched:
            sink.add_many(b, batch)
        else:
            for t, data in batch:
                sink.add(b, t, data, 0)
    writer.finish()
    return out.getvalue()


@pytest.mark.parametrize("fast", [True, False])
def test_add_many_is_add_one_by_one(fast: bool) -> None:
    assert _write(True, fast) == _write(False, fast) == _write(False, False)
