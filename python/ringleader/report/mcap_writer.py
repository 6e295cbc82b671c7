"""A chunked, indexed MCAP file written in bulk (https://mcap.dev/spec; docs/live.md, "MCAP").

``run.mcap`` holds tens of thousands of small messages; the ``mcap`` package's ``Writer`` builds
each record in Python (about 20 us a message here), so this module writes the same records
in bulk: the Message records come whole (:meth:`ChunkedMcapWriter.add_records`, built in C++
by ``_core.mcap_records``), a chunk's records one ``bytes.join``, each MessageIndex one array. The layout is the
package writer's with its defaults, but zstd's level (:data:`ZSTD_LEVEL`; a test reads both
back record by record and compares their bytes, the package's compressing at the same level):

    magic, Header, Chunk (Schemas, Channels, Messages), MessageIndex per channel of the chunk,
    ... more chunks and their indexes ..., DataEnd,
    summary: Schemas, Channels, Statistics, ChunkIndexes, SummaryOffset per group, Footer, magic

A chunk is closed after the message that takes its records past ``chunk_size`` bytes
(uncompressed), compressed with zstd (at :data:`ZSTD_LEVEL`) or lz4 or not at all; its
uncompressed CRC and the summary's CRC are written, the data section's CRC is 0 (as the package
writes it). The message indexes and the summary's chunk indexes let a reader
(Foxglove) seek by time without reading the chunks.
"""

from __future__ import annotations

import struct
import zlib
from collections import deque
from typing import Mapping, Optional, Sequence

import numpy as np

__all__ = ["MAGIC", "ZSTD_LEVEL", "ChunkedMcapWriter", "zstd_compress"]

#: zstd's level for the chunks. Decision (session 10): 1, not zstandard's default 3. On run.mcap
#: of Scenario 3 (21.8 MB of JSON in 21 chunks) level 1 took 0.024 s against 0.041 s and came
#: out smaller (2.47 MB against 2.83 MB: docs/performance.md, "End to end").
ZSTD_LEVEL = 1

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA_INDEX = 0x0A, 0x0B, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

_INDEX = np.dtype([("t", "<u8"), ("offset", "<u8")])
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
    """A chunk as zstd compresses it at :data:`ZSTD_LEVEL` (what ``zstandard.compress(data,
    ZSTD_LEVEL)`` gives)."""
    import zstandard

    return zstandard.compress(data, ZSTD_LEVEL)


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
            import threading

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
        import threading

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
    """An MCAP file written message batch by batch (:meth:`add_records`), closed by :meth:`finish`.

    ``schemas``: (name, encoding, data), ids 1, 2, ... in this order; ``channels``: (topic,
    message encoding, schema id, metadata), ids 1, 2, .... A closed chunk is compressed on a
    second thread while the caller builds the next batch; chunks are written in order."""

    def __init__(self, f, *, schemas: Sequence[tuple[str, str, bytes]],
                 channels: Sequence[tuple[str, str, int, Mapping[str, str]]],
                 profile: str = "", library: str = "", compression: str = "zstd",
                 chunk_size: int = _CHUNK_SIZE) -> None:
        _compress(b"", compression)  # an unknown compression fails here, before any write
        self._f = f
        self._compression = compression
        self._chunk_size = int(chunk_size)
        self._n_schemas, self._n_channels = len(schemas), len(channels)
        self._schema_recs = [_schema(k + 1, *s) for k, s in enumerate(schemas)]
        self._channel_recs = [_channel(k + 1, *c) for k, c in enumerate(channels)]
        self._prefix = b"".join(self._schema_recs + self._channel_recs)  # opens chunk 1
        head = MAGIC + _record(OP_HEADER, _string(profile) + _string(library))
        f.write(head)
        self._pos = len(head)
        # messages not yet in a chunk: channel, log time, record size (arrays) and the records'
        # bytes (whole records, in order, in one or more pieces)
        self._ch = np.zeros(0, np.uint16)
        self._log = np.zeros(0, np.uint64)
        self._sizes = np.zeros(0, np.int64)
        self._parts: deque = deque()
        self._chunk_indexes: list[bytes] = []
        self._pool = _Packer()
        self._queue: deque = deque()  # (packed chunk's slot, chunk metadata) in file order
        self._n = 0
        self._first: dict[int, int] = {}  # channel id -> messages (in first-message order)
        self._t_start: Optional[int] = None
        self._t_end = 0

    def add_records(self, records: bytes, sizes: np.ndarray, channel_ids: np.ndarray,
                    log_times: np.ndarray) -> None:
        """Messages in file order, as whole Message records already built (``records``, their
        ``sizes``: ``_core.mcap_records``), with their ``channel_ids`` and ``log_times`` (for
        the indexes and statistics)."""
        ch = np.asarray(channel_ids, dtype=np.uint16).reshape(-1)
        log = np.asarray(log_times, dtype=np.uint64).reshape(-1)
        sizes = np.asarray(sizes, dtype=np.int64).reshape(-1)
        if not (ch.shape[0] == log.shape[0] == sizes.shape[0]):
            raise ValueError(f"MCAP: {sizes.shape[0]} records but {ch.shape[0]} channel ids, "
                             f"{log.shape[0]} log times")
        if int(sizes.sum()) != len(records):
            raise ValueError(f"MCAP: the records' sizes add up to {int(sizes.sum())} bytes, "
                             f"not their {len(records)}")
        if ch.shape[0] == 0:
            return
        if int(ch.min()) < 1 or int(ch.max()) > self._n_channels:
            raise ValueError(f"MCAP: a message's channel id is not one of "
                             f"1..{self._n_channels}")
        self._stage(ch, log, sizes, records)

    def _stage(self, ch: np.ndarray, log: np.ndarray, sizes: np.ndarray, records) -> None:
        """Pending records (their bytes in order) into chunks, closing each as it fills."""
        n = ch.shape[0]
        counts = np.bincount(ch, minlength=self._n_channels + 1)  # (ids 1..n_channels: checked)
        present = np.flatnonzero(counts).tolist()
        for c in sorted((c for c in present if c not in self._first),
                        key=lambda c: int(np.argmax(ch == c))):  # in first-message order
            self._first[c] = 0
        for c in present:
            self._first[c] += int(counts[c])
        t0, t1 = int(log.min()), int(log.max())
        self._t_start = t0 if self._t_start is None else min(self._t_start, t0)
        self._t_end = max(self._t_end, t1)
        self._n += n
        self._ch = np.concatenate([self._ch, ch])
        self._log = np.concatenate([self._log, log])
        self._sizes = np.concatenate([self._sizes, sizes])
        self._parts.append(memoryview(records))
        # the package's rule: a chunk closes after the message that takes it past chunk_size
        while self._sizes.size:
            ends = np.cumsum(self._sizes) + len(self._prefix)
            i1 = int(np.searchsorted(ends, self._chunk_size, side="right"))
            if i1 >= ends.size:
                break
            self._close(i1 + 1)

    def _close(self, m: int) -> None:
        """The first ``m`` pending messages as a chunk: built here, compressed on the thread."""
        sizes = self._sizes[:m]
        left = int(sizes.sum())
        take = [self._prefix]
        while left:
            piece = self._parts[0]
            if len(piece) <= left:
                take.append(self._parts.popleft())
                left -= len(piece)
            else:
                take.append(piece[:left])
                self._parts[0] = piece[left:]
                left = 0
        body = b"".join(take)
        starts = (np.cumsum(sizes) - sizes + len(self._prefix)).astype(np.uint64)
        meta = (self._ch[:m], self._log[:m], starts, len(body))
        self._queue.append((self._pool.submit(body, self._compression), meta))
        self._ch, self._log, self._sizes = self._ch[m:], self._log[m:], self._sizes[m:]
        self._prefix = b""
        while len(self._queue) > 2:  # keep at most two chunks in memory
            self._write_chunk()

    def _write_chunk(self) -> None:
        future, (ch, log, starts, size) = self._queue.popleft()
        crc, packed = future.result()
        t0, t1 = int(log.min()), int(log.max())
        chunk = _record(OP_CHUNK, struct.pack("<QQQI", t0, t1, size, crc)
                        + _string(self._compression) + struct.pack("<Q", len(packed)) + packed)
        chunk_start = self._pos
        out = [chunk]
        pos = self._pos + len(chunk)
        # one MessageIndex per channel, in the order the channels first appear in the chunk
        offsets, index_len = [], 0
        for cid in sorted(np.flatnonzero(np.bincount(ch)).tolist(),
                          key=lambda c: int(np.argmax(ch == c))):
            m = ch == cid
            entries = np.empty(int(m.sum()), _INDEX)
            entries["t"] = log[m]
            entries["offset"] = starts[m]
            rec = _record(OP_MESSAGE_INDEX, struct.pack("<HI", cid, entries.nbytes)
                          + entries.tobytes())
            offsets.append(struct.pack("<HQ", cid, pos + index_len))
            out.append(rec)
            index_len += len(rec)
        self._chunk_indexes.append(_record(
            OP_CHUNK_INDEX, struct.pack("<QQQQI", t0, t1, chunk_start, len(chunk),
                                        10 * len(offsets)) + b"".join(offsets)
            + struct.pack("<Q", index_len) + _string(self._compression)
            + struct.pack("<QQ", len(packed), size)))
        for b in out:
            self._f.write(b)
        self._pos = pos + index_len

    def finish(self) -> int:
        """The last chunk, DataEnd, the summary and the footer; returns the bytes written."""
        try:
            if self._sizes.size:
                self._close(int(self._sizes.size))
            while self._queue:
                self._write_chunk()
        finally:
            self._pool.shutdown()
        data_end = _record(OP_DATA_END, struct.pack("<I", 0))
        self._f.write(data_end)
        summary_start = self._pos + len(data_end)
        per_channel = b"".join(struct.pack("<HQ", c, k) for c, k in self._first.items())
        statistics = _record(OP_STATISTICS, struct.pack(
            "<QHIIIIQQI", self._n, self._n_schemas, self._n_channels, 0, 0,
            len(self._chunk_indexes), self._t_start or 0, self._t_end, len(per_channel))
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
