"""A chunked, indexed MCAP file written in bulk (https://mcap.dev/spec; docs/live.md, "MCAP").

``run.mcap`` holds tens of thousands of small messages; the ``mcap`` package's ``Writer`` builds
each record in Python (about 20 us a message here), so this module writes the same records
from arrays: every Message record's fixed part (opcode, length, channel, sequence, log and
publish time) is one NumPy structured row, the chunk's records one ``bytes.join``, each
MessageIndex one array. The layout is the package writer's with its defaults (what run.mcap had
before; a test reads both back record by record and compares their bytes):

    magic, Header, Chunk (Schemas, Channels, Messages), MessageIndex per channel of the chunk,
    ... more chunks and their indexes ..., DataEnd,
    summary: Schemas, Channels, Statistics, ChunkIndexes, SummaryOffset per group, Footer, magic

A chunk is closed after the message that takes its records past ``chunk_size`` bytes
(uncompressed), compressed with zstd (``zstandard.compress``, its default level) or lz4 or not
at all; its uncompressed CRC and the summary's CRC are written, the data section's CRC is 0 (as
the package writes it). The message indexes and the summary's chunk indexes let a reader
(Foxglove) seek by time without reading the chunks.
"""

from __future__ import annotations

import struct
import zlib
from typing import Mapping, Sequence

import numpy as np

__all__ = ["MAGIC", "write_chunked_mcap"]

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA_INDEX = 0x0A, 0x0B, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

# A Message record's fixed part: opcode, record length (bytes after these 9), channel id,
# sequence, log time (ns), publish time (ns); then the data. Packed (no padding): 31 bytes.
_MSG = np.dtype([("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("seq", "<u4"),
                 ("log", "<u8"), ("pub", "<u8")])
_MSG_FIXED = _MSG.itemsize  # 31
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


def _compress(data: bytes, compression: str) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.compress(data)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress(data)
    if compression == "":
        return data
    raise ValueError(f"MCAP: unknown compression {compression!r} (zstd, lz4 or '')")


def write_chunked_mcap(f, *, schemas: Sequence[tuple[str, str, bytes]],
                       channels: Sequence[tuple[str, str, int, Mapping[str, str]]],
                       channel_ids: np.ndarray, log_times: np.ndarray,
                       publish_times: np.ndarray, sequences: np.ndarray,
                       data: Sequence[bytes], profile: str = "", library: str = "",
                       compression: str = "zstd", chunk_size: int = _CHUNK_SIZE) -> int:
    """Write a whole MCAP file to the binary stream ``f``; returns the bytes written.

    ``schemas``: (name, encoding, data), ids 1, 2, ... in this order; ``channels``: (topic,
    message encoding, schema id, metadata), ids 1, 2, ...; then the messages in file order:
    ``channel_ids``, ``log_times`` and ``publish_times`` (ns, >= 0), ``sequences`` (arrays of
    one length) and ``data`` (bytes each)."""
    n = len(data)
    ch = np.asarray(channel_ids, dtype=np.uint16).reshape(-1)
    log = np.asarray(log_times, dtype=np.uint64).reshape(-1)
    pub = np.asarray(publish_times, dtype=np.uint64).reshape(-1)
    seq = np.asarray(sequences, dtype=np.uint32).reshape(-1)
    if not (ch.shape[0] == log.shape[0] == pub.shape[0] == seq.shape[0] == n):
        raise ValueError(f"MCAP: {n} messages but {ch.shape[0]} channel ids, {log.shape[0]} "
                         f"log times, {pub.shape[0]} publish times, {seq.shape[0]} sequences")
    if n and (int(ch.min()) < 1 or int(ch.max()) > len(channels)):
        raise ValueError(f"MCAP: a message's channel id is not one of 1..{len(channels)}")

    schema_recs = [_schema(k + 1, *s) for k, s in enumerate(schemas)]
    channel_recs = [_channel(k + 1, *c) for k, c in enumerate(channels)]

    lengths = np.fromiter(map(len, data), dtype=np.int64, count=n)
    fixed = np.empty(n, _MSG)
    fixed["op"] = OP_MESSAGE
    fixed["len"] = lengths + (_MSG_FIXED - 9)
    fixed["channel"] = ch
    fixed["seq"] = seq
    fixed["log"] = log
    fixed["pub"] = pub
    parts: list = [None] * (2 * n)  # fixed part, data, fixed part, data, ...
    parts[0::2] = fixed.view(np.dtype((np.void, _MSG_FIXED))).tolist()  # bytes each
    parts[1::2] = data
    ends = np.cumsum(lengths + _MSG_FIXED)  # end of message k in the message bytes

    out: list = [MAGIC, _record(OP_HEADER, _string(profile) + _string(library))]
    pos = sum(map(len, out))
    chunk_indexes: list[bytes] = []
    i0, prefix = 0, b"".join(schema_recs + channel_recs)  # the first chunk opens with them
    while i0 < n:
        before = int(ends[i0 - 1]) if i0 else 0
        # the package's rule: close the chunk after the message that takes it past chunk_size
        i1 = min(int(np.searchsorted(ends, chunk_size - len(prefix) + before, side="right")),
                 n - 1)
        body = prefix + b"".join(parts[2 * i0:2 * i1 + 2])
        starts = (ends[i0:i1 + 1] - (lengths[i0:i1 + 1] + _MSG_FIXED) - before
                  + len(prefix)).astype(np.uint64)
        t = log[i0:i1 + 1]
        t0, t1 = int(t.min()), int(t.max())
        packed = _compress(body, compression)
        chunk = _record(OP_CHUNK, struct.pack("<QQQI", t0, t1, len(body), zlib.crc32(body))
                        + _string(compression) + struct.pack("<Q", len(packed)) + packed)
        chunk_start = pos
        out.append(chunk)
        pos += len(chunk)
        # one MessageIndex per channel, in the order the channels first appear in the chunk
        c = ch[i0:i1 + 1]
        uniq, first = np.unique(c, return_index=True)
        offsets, index_len = [], 0
        for cid in uniq[np.argsort(first, kind="stable")].tolist():
            m = c == cid
            entries = np.empty(int(m.sum()), _INDEX)
            entries["t"] = t[m]
            entries["offset"] = starts[m]
            rec = _record(OP_MESSAGE_INDEX, struct.pack("<HI", cid, entries.nbytes)
                          + entries.tobytes())
            offsets.append(struct.pack("<HQ", cid, pos + index_len))
            out.append(rec)
            index_len += len(rec)
        pos += index_len
        chunk_indexes.append(_record(
            OP_CHUNK_INDEX, struct.pack("<QQQQI", t0, t1, chunk_start, len(chunk),
                                        10 * len(offsets)) + b"".join(offsets)
            + struct.pack("<Q", index_len) + _string(compression)
            + struct.pack("<QQ", len(packed), len(body))))
        i0, prefix = i1 + 1, b""
    data_end = _record(OP_DATA_END, struct.pack("<I", 0))
    out.append(data_end)
    pos += len(data_end)

    # the summary: each group's records and where they are
    summary_start = pos
    if n:
        uniq, first, counts = np.unique(ch, return_index=True, return_counts=True)
        order = np.argsort(first, kind="stable")
        per_channel = b"".join(struct.pack("<HQ", int(uniq[j]), int(counts[j])) for j in order)
        t_start, t_end = int(log.min()), int(log.max())
    else:
        per_channel, t_start, t_end = b"", 0, 0
    statistics = _record(OP_STATISTICS, struct.pack(
        "<QHIIIIQQI", n, len(schemas), len(channels), 0, 0, len(chunk_indexes), t_start, t_end,
        len(per_channel)) + per_channel)
    groups = [(OP_SCHEMA, b"".join(schema_recs)), (OP_CHANNEL, b"".join(channel_recs)),
              (OP_STATISTICS, statistics), (OP_CHUNK_INDEX, b"".join(chunk_indexes)),
              (OP_ATTACHMENT_INDEX, b""), (OP_METADATA_INDEX, b"")]
    summary, offsets, at = [], [], summary_start
    for op, block in groups:
        summary.append(block)
        offsets.append(_record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, at, len(block))))
        at += len(block)
    summary_offset_start = at
    summary.extend(offsets)
    summary_bytes = b"".join(summary)
    footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, summary_offset_start)
    crc = zlib.crc32(footer_head, zlib.crc32(summary_bytes))
    out += [summary_bytes, footer_head, struct.pack("<I", crc), MAGIC]
    for b in out:
        f.write(b)
    return pos + len(summary_bytes) + 20 + 9 + len(MAGIC)
