"""A chunked, indexed MCAP file written in bulk (https://mcap.dev/spec; docs/live.md, "MCAP").

``run.mcap`` holds tens of thousands of small messages; the ``mcap`` package's ``Writer`` builds
each record in Python (about 20 us a message here), so this module writes the same records
in bulk: the messages come as one text per channel (:meth:`ChunkedMcapWriter.add_streams`), and
the Message records, the chunks and their MessageIndex records are built in C++
(``_core.McapChunker``, bindings/mcap.cpp). The layout is the package writer's with its
defaults, but zstd's settings (:data:`ZSTD_LEVEL`, :data:`ZSTD_PARAMS`; a test reads both back
record by record and compares their bytes, the package's compressing with the same settings):

    magic, Header, Chunk (Schemas, Channels, Messages), MessageIndex per channel of the chunk,
    ... more chunks and their indexes ..., DataEnd,
    summary: Schemas, Channels, Statistics, ChunkIndexes, SummaryOffset per group, Footer, magic

A chunk is closed after the message that takes its records past ``chunk_size`` bytes
(uncompressed), compressed with zstd (:func:`zstd_compress`) or lz4 or not at all; its
uncompressed CRC and the summary's CRC are written, the data section's CRC is 0 (as the package
writes it). The message indexes and the summary's chunk indexes let a reader
(Foxglove) seek by time without reading the chunks.
"""

from __future__ import annotations

import struct
import threading
import zlib
from collections import deque
from typing import Mapping, Sequence


__all__ = ["MAGIC", "ZSTD_LEVEL", "ZSTD_PARAMS", "ChunkedMcapWriter", "zstd_compress"]

#: zstd's level for the chunks. Decision (session 10): 1, not zstandard's default 3. On run.mcap
#: of Scenario 3 (21.8 MB of JSON in 21 chunks) level 1 took 0.024 s against 0.041 s and came
#: out smaller (2.47 MB against 2.83 MB: docs/performance.md, "End to end").
ZSTD_LEVEL = 1
#: ... with a smaller match table than level 1 takes for a 1 MiB chunk (2^11 entries, not 2^14;
#: matches from 6 bytes, not 7): JSON repeats itself at short distances, and the small table stays
#: in the CPU's first-level cache. Decision (session 12): on Scenario 3's 21 MB of chunks, 18.8 ms
#: against 23.1 ms at plain level 1 (least of 5), and 2.05 MB against 2.16 MB
#: (benchmarks/bench_end_to_end.py times both: docs/performance.md, "End to end").
ZSTD_PARAMS = {"window_log": 19, "hash_log": 11, "min_match": 6}

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA_INDEX = 0x0A, 0x0B, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

_CHUNK_SIZE = 1024 * 1024  # the package writer's default


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _string(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def _string_map(d: Mapping[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in d.items())
    return struct.pack("<I", len(body)) + body


def _schema(sid: int, name: str, encoding: str, data: bytes) -> bytes:
    return _record(OP_SCHEMA, struct.pack("<H", sid) + _string(name) + _string(encoding)
                   + struct.pack("<I", len(data)) + data)


def _channel(cid: int, topic: str, message_encoding: str, schema_id: int,
             metadata: Mapping[str, str]) -> bytes:
    return _record(OP_CHANNEL, struct.pack("<HH", cid, schema_id) + _string(topic)
                   + _string(message_encoding) + _string_map(metadata))


def zstd_compress(data: bytes) -> bytes:
    """A chunk as zstd compresses it at :data:`ZSTD_LEVEL` with :data:`ZSTD_PARAMS` (a zstd frame
    with its content size, as ``zstandard.compress`` writes it; any zstd reader decodes it)."""
    c = getattr(_ZSTD, "compressor", None)
    if c is None:  # (one a thread: a compressor is not for two threads at once)
        import zstandard

        c = _ZSTD.compressor = zstandard.ZstdCompressor(
            compression_params=zstandard.ZstdCompressionParameters.from_level(ZSTD_LEVEL,
                                                                             **ZSTD_PARAMS))
    return c.compress(data)


_ZSTD = threading.local()  # this thread's compressor (zstd_compress)


def _compress(data: bytes, compression: str) -> bytes:
    if compression == "zstd":
        return zstd_compress(data)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress(data)
    if compression == "":
        return data
    raise ValueError(f"MCAP: unknown compression {compression!r} (zstd, lz4 or '')")


def _crc32():
    """zlib's crc32 as zlib-ng computes it (the same values, about ten times as fast here:
    0.8 ms against 8.9 ms for run.mcap's 20 MB of chunks); zlib's own without zlib-ng."""
    try:
        from zlib_ng.zlib_ng import crc32
    except ImportError:  # (a dependency: only a broken install lacks it)
        return zlib.crc32
    return crc32


def _pack(body: bytes, compression: str) -> tuple[int, bytes]:
    """(uncompressed CRC, compressed bytes): run on the writer's thread (zlib-ng and zstandard
    release the GIL, so the next messages are formatted meanwhile)."""
    return _CRC32(body), _compress(body, compression)


_CRC32 = _crc32()


class _Packer:
    """One thread that packs chunks (:func:`_pack`) in the order they are given: ``submit``
    returns a slot whose ``result()`` waits for that chunk (and raises what packing it raised).
    (A plain thread, not concurrent.futures': that module and the logging it imports cost
    run.mcap's writer about 9 ms to import.)"""

    class _Slot:
        def __init__(self) -> None:
            self.done = threading.Event()
            self.value: tuple[int, bytes] | None = None
            self.error: BaseException | None = None

        def result(self) -> tuple[int, bytes]:
            self.done.wait()
            if self.error is not None:
                raise self.error
            assert self.value is not None
            return self.value

    def __init__(self) -> None:
        import queue

        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        # (the thread holds the queue, not the packer: a writer dropped half-way, on an error,
        # is collected and its thread told to end)
        self._thread = threading.Thread(target=_Packer._run, args=(self._jobs,),
                                        name="mcap-pack", daemon=True)
        self._thread.start()

    @staticmethod
    def _run(jobs) -> None:
        while (job := jobs.get()) is not None:
            slot, body, compression = job
            try:
                slot.value = _pack(body, compression)
            except BaseException as e:  # noqa: BLE001 - raised by result(), in the writer
                slot.error = e
            slot.done.set()

    def submit(self, body: bytes, compression: str) -> _Packer._Slot:
        slot = self._Slot()
        self._jobs.put((slot, body, compression))
        return slot

    def shutdown(self) -> None:
        self._jobs.put(None)
        self._thread.join()

    def __del__(self) -> None:
        self._jobs.put(None)  # (after shutdown: one more None, for a thread already gone)


class ChunkedMcapWriter:
    """An MCAP file written batch by batch of messages (:meth:`add_streams`), closed by
    :meth:`finish`.

    ``schemas``: (name, encoding, data), ids 1, 2, ... in this order; ``channels``: (topic,
    message encoding, schema id, metadata), ids 1, 2, .... The records are built and cut into
    chunks in C++ (``_core.McapChunker``: the package writer's rule, a chunk closed after the
    record that takes it past ``chunk_size`` bytes); a closed chunk is checksummed and
    compressed on a second thread while the caller builds the next batch; chunks are written in
    order."""

    def __init__(self, f, *, schemas: Sequence[tuple[str, str, bytes]],
                 channels: Sequence[tuple[str, str, int, Mapping[str, str]]],
                 profile: str = "", library: str = "", compression: str = "zstd",
                 chunk_size: int = _CHUNK_SIZE) -> None:
        from .. import _core

        _compress(b"", compression)  # an unknown compression fails here, before any write
        self._f = f
        self._compression = compression
        self._n_schemas, self._n_channels = len(schemas), len(channels)
        self._schema_recs = [_schema(k + 1, *s) for k, s in enumerate(schemas)]
        self._channel_recs = [_channel(k + 1, *c) for k, c in enumerate(channels)]
        # (the Schema and Channel records open chunk 1)
        self._chunker = _core.McapChunker(b"".join(self._schema_recs + self._channel_recs),
                                          max(1, len(channels)), int(chunk_size))
        head = MAGIC + _record(OP_HEADER, _string(profile) + _string(library))
        f.write(head)
        self._pos = len(head)
        self._chunk_indexes: list[bytes] = []
        self._pool = _Packer()
        self._queue: deque = deque()  # (packed chunk's slot, the chunk) in file order

    def add_streams(self, streams: Sequence[tuple]) -> None:
        """The next messages, one stream per channel: (channel id, order keys, log times (ns),
        text, offsets), message j of a stream ``text[offsets[j]:offsets[j + 1]]`` (what
        ``_core.format_messages`` gives), its key ``keys[j]`` (rising within the stream). They
        are written in key order (a tie to the stream given first), after those added before;
        each channel's sequence numbers count on."""
        for chunk in self._chunker.add(list(streams)):
            self._queue_chunk(chunk)

    def _queue_chunk(self, chunk) -> None:
        self._queue.append((self._pool.submit(memoryview(chunk), self._compression), chunk))
        while len(self._queue) > 2:  # keep at most two chunks in memory
            self._write_chunk()

    def _write_chunk(self) -> None:
        slot, c = self._queue.popleft()
        crc, packed = slot.result()
        size = len(c)
        head = (struct.pack("<QQQI", c.t0, c.t1, size, crc) + _string(self._compression)
                + struct.pack("<Q", len(packed)))
        chunk = struct.pack("<BQ", OP_CHUNK, len(head) + len(packed)) + head  # then packed
        chunk_start = self._pos
        pos = self._pos + len(chunk) + len(packed)
        indexes = c.indexes  # one MessageIndex per channel, in first-message order
        offsets = b"".join(struct.pack("<HQ", cid, pos + at) for cid, at in c.index_at)
        self._chunk_indexes.append(_record(
            OP_CHUNK_INDEX, struct.pack("<QQQQI", c.t0, c.t1, chunk_start,
                                        len(chunk) + len(packed), len(offsets))
            + offsets + struct.pack("<Q", len(indexes)) + _string(self._compression)
            + struct.pack("<QQ", len(packed), size)))
        self._f.write(chunk)
        self._f.write(packed)
        self._f.write(indexes)
        self._pos = pos + len(indexes)

    def finish(self) -> int:
        """The last chunk, DataEnd, the summary and the footer; returns the bytes written."""
        try:
            last = self._chunker.close()
            if last is not None:
                self._queue_chunk(last)
            while self._queue:
                self._write_chunk()
        finally:
            self._pool.shutdown()
        data_end = _record(OP_DATA_END, struct.pack("<I", 0))
        self._f.write(data_end)
        summary_start = self._pos + len(data_end)
        ck = self._chunker
        per_channel = b"".join(struct.pack("<HQ", c, k) for c, k in ck.channel_counts)
        statistics = _record(OP_STATISTICS, struct.pack(
            "<QHIIIIQQI", ck.messages, self._n_schemas, self._n_channels, 0, 0,
            len(self._chunk_indexes), ck.t_start, ck.t_end, len(per_channel))
            + per_channel)
        groups = [(OP_SCHEMA, b"".join(self._schema_recs)),
                  (OP_CHANNEL, b"".join(self._channel_recs)),
                  (OP_STATISTICS, statistics), (OP_CHUNK_INDEX, b"".join(self._chunk_indexes)),
                  (OP_ATTACHMENT_INDEX, b""), (OP_METADATA_INDEX, b"")]
        summary, offsets, at = [], [], summary_start
        for op, block in groups:
            summary.append(block)
            offsets.append(_record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, at, len(block))))
            at += len(block)
        summary_offset_start = at
        summary_bytes = b"".join(summary + offsets)
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary_bytes))
        self._f.write(summary_bytes + footer_head + struct.pack("<I", crc) + MAGIC)
        return summary_start + len(summary_bytes) + len(footer_head) + 4 + len(MAGIC)
