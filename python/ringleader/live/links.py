"""Per-link delivery, measured (docs/live.md "Links", docs/protocol.md "Link counts"): each robot
says, twice a wall second and only while someone listens, how many states of each sender its peer
table has accepted so far (``links/<id>``); the observer takes the difference over the last
LINKS_WINDOW_S wall seconds and divides it by what the sender said over the same window (the
difference of the sender's sequence numbers, which the observer reads from the sender's own state
messages). So the page's j -> i is what robot i's controller actually got of robot j's states,
whatever dropped them (a partition, an impairment, Zenoh itself).

The robot side (:class:`LinksPublisher`) costs one Zenoh matching query every LINKS_PERIOD_S and,
with a listener, one peer-table read and one message of at most 24 bytes per mission id. The
observer side (:func:`decode_links`, :class:`LinkMeter`) treats a report as untrusted input: it
must name the robot its key names, a launched incarnation, and mission ids only; anything else is
counted and dropped.
"""

from __future__ import annotations

import json
import time
from collections import deque
from typing import Any, Iterable, Optional

__all__ = ["LINKS_PERIOD_S", "LINKS_WINDOW_S", "LINKS_VERSION", "LinksPublisher", "LinkMeter",
           "encode_links", "decode_links", "links_max_bytes"]

LINKS_PERIOD_S = 0.5   # wall seconds between two reports of one robot
LINKS_WINDOW_S = 2.0   # wall seconds over which the observer measures a link
LINKS_VERSION = 1
COUNT_MAX = 2 ** 63 - 1
REPORT_STALE_S = LINKS_WINDOW_S + 2 * LINKS_PERIOD_S  # a receiver silent longer: not measured
_KEY = "links"


def links_max_bytes(n_ids: int) -> int:
    """The largest report a mission of ``n_ids`` ids can give rise to (bytes): a header and, per
    sender, ``[id,count],`` with a 5-digit id and a 19-digit count."""
    return 96 + 28 * max(0, int(n_ids))


def encode_links(rid: int, incarnation: int, sent: int, accepted: dict[int, int]) -> bytes:
    """A robot's report: ``{"v": 1, "id": K, "inc": INC, "sent": N, "acc": [[j, n], ...]}``
    (``acc``: sender -> states of it accepted by K's peer table so far, this incarnation)."""
    acc = [[int(j), int(n)] for j, n in sorted(accepted.items()) if n]
    return json.dumps({"v": LINKS_VERSION, "id": int(rid), "inc": int(incarnation),
                       "sent": int(sent), "acc": acc}, separators=(",", ":")).encode()


def _count(v) -> bool:
    return type(v) is int and 0 <= v <= COUNT_MAX


def decode_links(key_id: Optional[int], payload: bytes, *, ids: Iterable[int],
                 launched: dict) -> tuple[Optional[tuple], str]:
    """An untrusted report -> ((robot, incarnation, {sender: accepted}), "") or (None, reason):
    ``oversize``, ``malformed`` (not the JSON object above), ``version``, ``spoofed`` (the key
    names another robot), ``unknown_robot``, ``unknown_incarnation``, ``sender`` (an id not of
    the mission, a repeated one, or more entries than the mission has ids), ``count``."""
    idset = ids if isinstance(ids, (set, frozenset)) else set(ids)
    if len(payload) > links_max_bytes(len(idset)):
        return None, "oversize"
    try:
        m = json.loads(payload, parse_constant=lambda c: None)
    except (ValueError, UnicodeDecodeError, RecursionError):
        return None, "malformed"
    if not (isinstance(m, dict) and set(m) == {"v", "id", "inc", "sent", "acc"}):
        return None, "malformed"
    if m["v"] != LINKS_VERSION or type(m["v"]) is not int:
        return None, "version"
    rid, inc, acc = m["id"], m["inc"], m["acc"]
    if type(rid) is not int or rid != key_id:
        return None, "spoofed"
    incs = launched.get(rid)
    if incs is None:
        return None, "unknown_robot"
    if type(inc) is not int or inc not in incs:
        return None, "unknown_incarnation"
    if not _count(m["sent"]):
        return None, "count"
    if not isinstance(acc, list) or len(acc) > len(idset):
        return None, "sender"
    out: dict[int, int] = {}
    for e in acc:
        if not (isinstance(e, list) and len(e) == 2):
            return None, "malformed"
        j, n = e
        if type(j) is not int or j not in idset or j == rid or j in out:
            return None, "sender"
        if not _count(n):
            return None, "count"
        out[j] = n
    return (rid, inc, out), ""


class LinksPublisher:
    """A robot's side: :meth:`tick` after each state published; a report every LINKS_PERIOD_S
    wall seconds, only while a subscriber matches (the observer of a ``--live`` run)."""

    def __init__(self, link, rid: int, incarnation: int) -> None:
        self.rid, self.incarnation = int(rid), int(incarnation)
        self.due = 0.0  # wall time of the next report (a tick before it may skip tick())
        self.sent = 0
        try:
            import zenoh

            self._pub = link.session.declare_publisher(
                f"{link.prefix}/{_KEY}/{self.rid}",
                congestion_control=zenoh.CongestionControl.DROP)
        except Exception:  # noqa: BLE001 - (an access-control refusal: no reports, no harm)
            self._pub = None
            self.due = float("inf")

    def tick(self, rt, wall: float) -> None:
        if self._pub is None or wall < self.due:
            return
        self.due = wall + LINKS_PERIOD_S
        try:
            if not self._pub.matching_status.matching:
                return
            acc = {int(i): int(row[0]) for i, row in rt.node.peers().items()}
            self._pub.put(encode_links(self.rid, self.incarnation, rt.node.seq, acc))
            self.sent += 1
        except Exception:  # noqa: BLE001 - a closing session: the report is not worth a robot
            pass

    def close(self) -> None:
        if self._pub is not None:
            try:
                self._pub.undeclare()
            except Exception:  # noqa: BLE001
                pass
            self._pub = None


class LinkMeter:
    """The observer's side (read by live.feed): drains the reports, keeps each receiver's last
    LINKS_WINDOW_S of them with the senders' sequence numbers seen at the same moment, and gives
    per ordered pair (j, i) the states i accepted of j and the states j said over that window.

    Memory: per receiver at most ``LINKS_WINDOW_S / LINKS_PERIOD_S + 2`` reports kept (older
    ones dropped even if a robot reports faster), each at most the mission's ids."""

    RING = 1024  # reports waiting in Zenoh's ring between two drains (newest kept)

    def __init__(self, orc) -> None:
        self.orc = orc
        self._sub = None
        self._hist: dict[int, deque] = {}  # receiver -> deque[(wall, inc, acc, {j: (inc, seq)})]
        self.reports = 0
        self.rejected: dict[str, int] = {}
        self._ids = frozenset(orc.ids)
        self.version = 0  # bumped on every report taken in
        self.superseded = 0  # reports a newer one of the same robot replaced before decoding

    def _subscribe(self) -> None:
        import zenoh

        link = self.orc.link
        self._sub = link.session.declare_subscriber(f"{link.prefix}/{_KEY}/*",
                                                    zenoh.handlers.RingChannel(self.RING))

    def close(self) -> None:
        sub, self._sub = self._sub, None
        if sub is not None:
            try:
                sub.undeclare()
            except Exception:  # noqa: BLE001 - the session already closed
                pass

    def _reject(self, why: str) -> None:
        self.rejected[why] = self.rejected.get(why, 0) + 1

    def drain(self, now: Optional[float] = None) -> int:
        """Take in the reports heard since the last call; how many were kept."""
        from ..transport.codec import id_from_key

        orc = self.orc
        if self._sub is None:
            if orc.link is None:
                return 0
            try:
                self._subscribe()
            except Exception:  # noqa: BLE001 - access control, a closed session
                self._sub = False
        if not self._sub:
            return 0
        now = time.time() if now is None else now
        ids = set(orc.ids)
        if len(ids) != len(self._ids):
            self._ids = frozenset(ids)
        lim = links_max_bytes(len(self._ids))
        prefix = f"{orc.link.prefix}/{_KEY}"
        last = orc.log.last
        kept = 0
        newest: dict = {}  # key id -> its newest payload this call
        for _ in range(self.RING):
            try:
                s = self._sub.try_recv()
            except Exception:  # noqa: BLE001
                break
            if s is None:
                break
            p = s.payload
            if len(p) > lim:  # (len reads the length: no copy)
                self._reject("oversize")
                continue
            kid = id_from_key(str(s.key_expr), prefix)
            if kid is None or kid not in self._ids:
                self._reject("spoofed")  # a key that names no robot of the mission
                continue
            if kid in newest:  # counts are cumulative: a newer report of a key supersedes
                self.superseded += 1
            newest[kid] = p
        # at most one decode per mission id per call, however many a robot said
        for kid, p in newest.items():
            got, why = decode_links(kid, p.to_bytes(), ids=self._ids, launched=orc.launched)
            if got is None:
                self._reject(why)
                continue
            rid, inc, acc = got
            said = {j: (int(r[10]), int(r[11])) for j, r in last.items() if j != rid}
            h = self._hist.get(rid)
            if h is None or (h and h[-1][1] != inc):  # a new receiver, or it restarted
                h = self._hist[rid] = deque()
            h.append((now, inc, acc, said))
            while len(h) > 2 and h[1][0] <= now - LINKS_WINDOW_S:
                h.popleft()
            while len(h) > int(LINKS_WINDOW_S / LINKS_PERIOD_S) + 2:
                h.popleft()
            self.reports += 1
            kept += 1
        if kept:
            self.version += 1
        return kept

    def cells(self, now: Optional[float] = None) -> list[list]:
        """``[[j, i, got, said, span_s], ...]``: for each receiver i that reported within
        REPORT_STALE_S over at least half a window, and each sender j that the observer heard at
        both ends of it (same incarnation, said something or nothing): the states of j that i
        accepted (``got``) and j said (``said``) over the ``span_s`` wall seconds between them."""
        now = time.time() if now is None else now
        out = []
        for i, h in sorted(self._hist.items()):
            if len(h) < 2 or now - h[-1][0] > REPORT_STALE_S:
                continue
            w0, _, a0, s0 = h[0]
            w1, _, a1, s1 = h[-1]
            span = w1 - w0
            if span < 0.5 * LINKS_WINDOW_S:
                continue
            for j, (inc1, q1) in sorted(s1.items()):
                e0 = s0.get(j)
                if e0 is None or e0[0] != inc1 or q1 < e0[1]:
                    continue  # not heard then, or restarted within the window
                got = a1.get(j, 0) - a0.get(j, 0)
                if got < 0:
                    continue
                out.append([j, i, got, q1 - e0[1], round(span, 2)])
        return out

    def forget(self, rid: int) -> None:
        self._hist.pop(rid, None)

    def summary(self) -> dict[str, Any]:
        return {"reports": self.reports, "superseded": self.superseded,
                "rejected": dict(sorted(self.rejected.items())),
                "window_s": LINKS_WINDOW_S, "period_s": LINKS_PERIOD_S}


