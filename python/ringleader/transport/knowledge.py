"""What one robot knows of the others (docs/protocol.md, "Replay rules"). Pure Python + NumPy.

Used by the robot process and by an in-process network simulator alike: feed it decoded
:class:`~ringleader.transport.codec.State` messages with the receiver's own clock ``now``.

Replay rules, per sender id, against the newest (incarnation, seq) ever accepted from it (kept
even after the peer is forgotten, so a late copy cannot resurrect old state):

- incarnation older than known: REPLAYED;
- same incarnation and seq <= last accepted seq: REPLAYED (a duplicate or a reordered older
  message is never used twice nor goes backwards);
- newer incarnation: the peer is replaced entirely (a restart keeps nothing of the old process);
- a message with the receiver's own id: SELF.

A 'leaving' message is accepted (it advances the watermark) and forgets the peer at once; a
'frozen' peer stays known with active = 0. Knowledge is sample-and-hold: positions are exactly
as last received, never extrapolated.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from .codec import Reject, STATUS_ACTIVE, STATUS_LEAVING, State

__all__ = ["PeerTable"]

_REPLAYED = Reject.REPLAYED
_SELF = Reject.SELF


class _Peer:
    __slots__ = ("id", "state", "received", "live", "accepted", "replayed", "restarts")

    def __init__(self, id: int):
        self.id = id
        self.state: Optional[State] = None  # last accepted (watermark: state.incarnation, .seq)
        self.received = 0.0                 # receiver's clock at acceptance
        self.live = False                   # known now (not forgotten)
        self.accepted = 0
        self.replayed = 0
        self.restarts = 0                   # accepted messages with a newer incarnation


class PeerTable:
    """The peers one robot knows. ``silent_timeout`` (receiver seconds): a peer whose last state
    is older than this is left out of neighbours_array / leader_copies and dropped by expire."""

    def __init__(self, self_id: int, silent_timeout: float):
        if not silent_timeout > 0.0:
            raise ValueError(f"silent_timeout must be > 0, got {silent_timeout!r}")
        self.self_id = self_id
        self.silent_timeout = float(silent_timeout)
        self._all: dict[int, _Peer] = {}   # every id ever accepted (watermarks and counters)
        self._live: dict[int, _Peer] = {}  # currently known
        self._rejects: dict[str, int] = {}
        self._forgotten: dict[str, int] = {}
        self._accepted = 0
        self.last_reject: Optional[Reject] = None
        self.last_now = 0.0
        self._order: Optional[list] = None  # sorted live ids; None = recompute

    # -- hot path -------------------------------------------------------------------------------
    def accept(self, state: State, now: float) -> bool:
        """Take a decoded state received at ``now`` (receiver's clock). False if rejected
        (REPLAYED or SELF; the reason is in ``last_reject`` and counted). O(1)."""
        pid = state.id
        p = self._all.get(pid)
        if p is None:
            if pid == self.self_id:
                return self._reject(_SELF)
            p = self._all[pid] = _Peer(pid)
        else:
            old = p.state
            inc = state.incarnation
            if inc == old.incarnation:
                if state.seq <= old.seq:
                    p.replayed += 1
                    return self._reject(_REPLAYED)
            elif inc < old.incarnation:
                p.replayed += 1
                return self._reject(_REPLAYED)
            else:
                p.restarts += 1
        p.state = state
        p.received = now
        p.accepted += 1
        self._accepted += 1
        self.last_now = now
        if state.status == STATUS_LEAVING:
            if p.live:
                self._forget(p, "leaving")
            return True
        if not p.live:
            p.live = True
            self._live[pid] = p
            self._order = None
        return True

    def _reject(self, reason: Reject) -> bool:
        self.last_reject = reason
        k = reason.value
        self._rejects[k] = self._rejects.get(k, 0) + 1
        return False

    def count_reject(self, reason) -> None:
        """Count a rejection decided elsewhere (a codec Reject, or any string)."""
        k = reason.value if isinstance(reason, Reject) else str(reason)
        self.last_reject = reason if isinstance(reason, Reject) else self.last_reject
        self._rejects[k] = self._rejects.get(k, 0) + 1

    # -- forgetting -----------------------------------------------------------------------------
    def _forget(self, p: _Peer, reason: str) -> None:
        p.live = False
        del self._live[p.id]
        self._order = None
        self._forgotten[reason] = self._forgotten.get(reason, 0) + 1

    def forget(self, id: int, reason: str = "liveliness") -> bool:
        """Forget a peer at once (e.g. its liveliness token was deleted). Its watermark is kept,
        so only newer messages bring it back. True if it was known."""
        p = self._live.get(id)
        if p is None:
            return False
        self._forget(p, reason)
        return True

    def expire(self, now: float) -> list[int]:
        """Forget peers silent for more than silent_timeout at ``now``; their ids, sorted."""
        self.last_now = now
        limit = now - self.silent_timeout
        live = self._live
        gone = [i for i in self._sorted() if live[i].received < limit]
        for i in gone:
            self._forget(self._live[i], "expired")
        return gone

    # -- queries (per control tick) -------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._live)

    def __contains__(self, id: int) -> bool:
        return id in self._live

    def known(self) -> list[int]:
        """Ids of the known peers, sorted."""
        return list(self._sorted())

    def get(self, id: int) -> Optional[State]:
        p = self._live.get(id)
        return None if p is None else p.state

    def last_incarnation(self, id: int) -> Optional[int]:
        """The newest incarnation ever accepted from id (known or forgotten), or None."""
        p = self._all.get(id)
        return None if p is None or p.state is None else p.state.incarnation

    def received_at(self, id: int) -> Optional[float]:
        p = self._live.get(id)
        return None if p is None else p.received

    def _sorted(self) -> list:
        if self._order is None:
            self._order = sorted(self._live)
        return self._order

    def _fresh(self, now: float) -> list[_Peer]:
        limit = now - self.silent_timeout
        live = self._live
        return [p for p in map(live.__getitem__, self._sorted()) if p.received >= limit]

    def fresh_states(self, now: float) -> list:
        """The last State of every known peer heard within silent_timeout, sorted by id: what a
        robot uses at a tick (the rows of neighbours_array, in the same order)."""
        return [p.state for p in self._fresh(now)]

    def neighbours_array(self, now: float) -> np.ndarray:
        """float64 (n, 5) [x, y, q, r_min, active] of the known peers not silent for more than
        silent_timeout, sorted by id; active 1.0 for status active, 0.0 for frozen. For
        ``Onboard.set_neighbours``. A new array each call (the caller may keep it)."""
        self.last_now = now
        limit = now - self.silent_timeout
        live = self._live
        flat: list = []
        ext = flat.extend
        for i in self._sorted():
            p = live[i]
            if p.received >= limit:
                s = p.state
                ext((s.x, s.y, s.q, s.r_min, 1.0 if s.status == STATUS_ACTIVE else 0.0))
        return np.array(flat, dtype=np.float64).reshape(-1, 5)

    def leader_copies(self, now: Optional[float] = None) -> list[tuple]:
        """[(lx, ly, lvx, lvy, age), ...] of the active, fresh peers, sorted by id; age =
        now - receipt time (receiver's clock). now=None: the latest ``now`` this table saw."""
        if now is None:
            now = self.last_now
        return [(s.lx, s.ly, s.lvx, s.lvy, now - p.received)
                for p in self._fresh(now) for s in (p.state,) if s.status == STATUS_ACTIVE]

    def ages(self, now: float) -> dict[int, float]:
        """{id: now - receipt time} of every known peer (receiver's clock)."""
        live = self._live
        return {i: now - live[i].received for i in self._sorted()}

    def stats(self, now: Optional[float] = None) -> dict:
        """JSON-able: totals, rejections by reason, forgettings by reason, per-peer counters."""
        if now is None:
            now = self.last_now
        return {
            "self_id": self.self_id,
            "known": len(self._live),
            "accepted": self._accepted,
            "rejected": dict(sorted(self._rejects.items())),
            "forgotten": dict(sorted(self._forgotten.items())),
            "peers": {
                str(i): {
                    "accepted": p.accepted,
                    "replayed": p.replayed,
                    "restarts": p.restarts,
                    "incarnation": p.state.incarnation,
                    "seq": p.state.seq,
                    "live": p.live,
                    "age": (now - p.received) if p.live else None,
                }
                for i, p in sorted(self._all.items())
            },
        }
