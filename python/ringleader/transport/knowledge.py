"""What one robot knows of the others (docs/protocol.md, "Replay rules").

The rules and the table live in the C++ core (``cpp/include/ringleader/peers.hpp``, bound as
``ringleader._core.PeerTable``): a robot hands it raw payloads (``offer``) or whole relay batches
(``ingest``), and it decodes, checks and keeps them without a Python call per record. This class
is its Python face, used by the robot process and by the in-process network simulator alike; the
receiver's own clock is ``now`` throughout.

Replay rules, per sender id, against the newest (incarnation, seq) ever accepted from it (kept
even after the peer is forgotten, so a late copy cannot resurrect old state):

- incarnation older than known: REPLAYED;
- same incarnation and seq <= last accepted seq: REPLAYED (a duplicate or a reordered older
  message is never used twice nor goes backwards);
- newer incarnation: the peer is replaced entirely (a restart keeps nothing of the old process);
- a message with the receiver's own id: SELF;
- after ``mark_dead`` (the sender's liveliness token went away), a message of an incarnation no
  newer, stamped no later than that moment, was in flight then: "dead" (no ghost); a newer
  incarnation, a later stamp, or ``mark_alive`` lifts it.

A 'leaving' message is accepted (it advances the watermark) and forgets the peer at once; a
'frozen' peer stays known with active = 0. Knowledge is sample-and-hold: positions are exactly
as last received, never extrapolated.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from .codec import Reject, STATUS_ACTIVE, State, encode

__all__ = ["PeerTable", "FRESH_COLUMNS", "table_stats", "batch_arrivals_of"]

#: Columns of :meth:`PeerTable.fresh` (float64).
FRESH_COLUMNS = ("id", "incarnation", "seq", "status", "t", "x", "y", "vx", "vy", "q", "r_min",
                 "lx", "ly", "lvx", "lvy", "received")
_C = {k: i for i, k in enumerate(FRESH_COLUMNS)}
_LEADER = [_C["lx"], _C["ly"], _C["lvx"], _C["lvy"]]

_BY_NAME = {r.value: r for r in Reject}


class PeerTable:
    """The peers one robot knows. ``silent_timeout`` (receiver seconds): a peer whose last state
    is older than this is left out of the fresh set (neighbours_array, fresh, leader_copies) and
    dropped by expire."""

    def __init__(self, self_id: int, silent_timeout: float):
        from .. import _core

        if not silent_timeout > 0.0:
            raise ValueError(f"silent_timeout must be > 0, got {silent_timeout!r}")
        self.self_id = self_id
        self.silent_timeout = float(silent_timeout)
        #: the core's table itself, for the per-tick calls of the robot's runtime (no wrapper
        #: in between on the hot path)
        self.core = _core.PeerTable(int(self_id), float(silent_timeout))
        self._t = self.core
        self._names = list(_core.VERDICTS)
        self._codes = {n: i for i, n in enumerate(self._names)}
        self._other: dict[str, int] = {}  # count_reject reasons the core has no code for
        self.last_reject = None
        self.last_now = 0.0

    # -- hot path -------------------------------------------------------------------------------
    def offer(self, payload, key_id: Optional[int], now: float) -> int:
        """Decode and take in one payload that arrived on robot ``key_id``'s key (None: no key
        check). Returns the verdict code: 0 accepted, else an index into ``_core.VERDICTS``."""
        v = self._t.offer(payload, -1 if key_id is None else int(key_id), now)
        self.last_now = now
        if v:
            self.last_reject = _BY_NAME.get(self._names[v], self._names[v])
        return v

    def ingest(self, batches: list, now: float) -> tuple[int, int]:
        """Take in every record of these relay batches (bytes), one call per tick: own records
        and a record a second relay brought too are skipped. Returns (batches, malformed)."""
        self.last_now = now
        return self._t.ingest(batches, now)

    def accept(self, state: State, now: float) -> bool:
        """Take a decoded state received at ``now``. False if rejected (the reason is in
        ``last_reject`` and counted)."""
        s = state
        return self.offer(encode(s.id, s.incarnation, s.seq, s.t, s.x, s.y, s.vx, s.vy, s.q,
                                 s.r_min, s.lx, s.ly, s.lvx, s.lvy, status=s.status, wall=s.wall),
                          None, now) == 0

    def count_reject(self, reason) -> None:
        """Count a rejection decided elsewhere (a codec Reject, or any string)."""
        k = reason.value if isinstance(reason, Reject) else str(reason)
        code = self._codes.get(k, 0)
        if code:
            self._t.count(code)
        else:
            self._other[k] = self._other.get(k, 0) + 1
        if isinstance(reason, Reject):
            self.last_reject = reason

    # -- presence and forgetting ----------------------------------------------------------------
    def mark_dead(self, id: int, now: float) -> bool:
        """Its liveliness token went away at ``now``: forget it and refuse what it said before
        (in flight). True if it was known."""
        return self._t.mark_dead(int(id), now)

    def mark_alive(self, id: int) -> None:
        self._t.mark_alive(int(id))

    def forget(self, id: int, reason: str = "liveliness") -> bool:
        """Forget a peer at once (reason: liveliness, leaving or expired). Its watermark is kept,
        so only newer messages bring it back. True if it was known."""
        return self._t.forget(int(id), reason)

    def expire(self, now: float) -> list[int]:
        """Forget peers silent for more than silent_timeout at ``now``; their ids, sorted."""
        self.last_now = now
        return self._t.expire(now)

    # -- queries (per control tick) -------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._t)

    def __contains__(self, id: int) -> bool:
        return isinstance(id, int) and self._t.received_at(id) is not None

    def known(self) -> list[int]:
        """Ids of the known peers, sorted."""
        return self._t.live_ids()

    def get(self, id: int) -> Optional[State]:
        t = self._t.state(int(id))
        return None if t is None else State._make(t)

    def last_incarnation(self, id: int) -> Optional[int]:
        """The newest incarnation ever accepted from id (known or forgotten), or None."""
        return self._t.last_incarnation(int(id))

    def received_at(self, id: int) -> Optional[float]:
        return self._t.received_at(int(id))

    def fresh(self, now: float) -> np.ndarray:
        """float64 (n, 16), columns FRESH_COLUMNS: every known peer heard within silent_timeout,
        sorted by id. A new array each call."""
        return self._t.fresh(now)

    def neighbours_array(self, now: float) -> np.ndarray:
        """float64 (n, 5) [x, y, q, r_min, active] of the fresh peers, sorted by id; active 1.0
        for status active, 0.0 for frozen or joining. For ``Onboard.set_neighbours``."""
        self.last_now = now
        return self._t.neighbours(now)

    def leader_copies(self, now: Optional[float] = None) -> list[tuple]:
        """[(lx, ly, lvx, lvy, age), ...] of the active, fresh peers, sorted by id; age =
        now - receipt time (receiver's clock). now=None: the latest ``now`` this table saw."""
        if now is None:
            now = self.last_now
        f = self._t.fresh(now)
        f = f[f[:, _C["status"]] == STATUS_ACTIVE]
        return [(r[0], r[1], r[2], r[3], now - rec)
                for r, rec in zip(f[:, _LEADER].tolist(), f[:, _C["received"]].tolist())]

    def ages(self, now: float) -> dict[int, float]:
        """{id: now - receipt time} of every known peer (receiver's clock)."""
        return {i: now - self._t.received_at(i) for i in self._t.live_ids()}

    def batch_arrivals(self) -> dict[int, int]:
        """{sender: records that came through ingest} (the receive path's per-link counters for
        records that skipped it)."""
        return batch_arrivals_of(self._t.peers())

    def stats(self, now: Optional[float] = None) -> dict:
        """JSON-able: totals, rejections by reason, forgettings by reason, per-peer counters."""
        if now is None:
            now = self.last_now
        return table_stats(self.self_id, len(self._t), self._t.counters(), self._t.peers(), now,
                           self._other)


def batch_arrivals_of(peers: dict) -> dict[int, int]:
    """{sender: records that came through relay batches} from a core table's peers()."""
    return {i: v[7] for i, v in peers.items() if v[7]}


def table_stats(self_id: int, known: int, c: dict, peer_rows: dict, now: float,
                other: Optional[dict] = None) -> dict:
    """JSON-able statistics of a core peer table (its counters() and peers(); the Node's and the
    PeerTable's are the same): totals, rejections by reason, forgettings by reason, per peer."""
    rejected = dict(c["rejected"])
    for k, v in (other or {}).items():
        rejected[k] = rejected.get(k, 0) + v
    peers = {}
    for i, row in sorted(peer_rows.items()):
        acc, rep, rst, inc, seq, live, rec, _arr, has, takeovers = row
        if has:
            peers[str(i)] = {"accepted": acc, "replayed": rep, "restarts": rst,
                             "takeovers": takeovers, "incarnation": inc, "seq": seq,
                             "live": live, "age": (now - rec) if live else None}
    return {
        "self_id": self_id,
        "known": known,
        "accepted": c["accepted"],
        "rejected": dict(sorted(rejected.items())),
        "forgotten": dict(sorted(c["forgotten"].items())),
        "takeovers": c.get("takeovers", 0),
        "relay": {"batches": c["batches"], "malformed_batches": c["bad_batches"],
                  "duplicates_skipped": c["relay_duplicates"]},
        "peers": peers,
    }
