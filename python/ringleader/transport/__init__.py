"""Transport of the decentralized runtime (docs/protocol.md): one process per robot, state over
Eclipse Zenoh pub/sub.

Pure-Python pieces, importable without Zenoh:

- ``codec``: the 112-byte state message v1, key expressions, JSON control messages;
- ``impair``: seeded loss / burst / latency / jitter / duplication / reordering / partitions in
  each robot's own receive path;
- ``knowledge``: ``PeerTable``, what one robot knows of the others (replay rules, liveliness,
  sample-and-hold neighbours for ``Onboard.set_neighbours``).

The Zenoh session code (``zenoh_link``) is imported only by whoever needs it. Transport never
computes control.
"""

from .codec import (
    STATE_SIZE,
    STATUS_ACTIVE,
    STATUS_FROZEN,
    STATUS_LEAVING,
    Reject,
    State,
    check_control,
    decode,
    decode_control,
    encode,
    encode_control,
    id_from_key,
    key_for,
    swarm_prefix,
)
from .impair import (
    BurstSpec,
    ImpairmentConfig,
    LinkSpec,
    Partition,
    ReceivePath,
    parse_duration,
    parse_probability,
    skewed_time,
)
from .knowledge import PeerTable

__all__ = [
    "STATE_SIZE", "STATUS_ACTIVE", "STATUS_FROZEN", "STATUS_LEAVING", "Reject", "State",
    "check_control", "decode", "decode_control", "encode", "encode_control", "id_from_key",
    "key_for", "swarm_prefix",
    "BurstSpec", "ImpairmentConfig", "LinkSpec", "Partition", "ReceivePath", "parse_duration",
    "parse_probability", "skewed_time",
    "PeerTable",
]
