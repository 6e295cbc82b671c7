"""Seeded network impairments in a robot's own receive path (docs/protocol.md, "Impairments").

Every received message is offered to the receiver's :class:`ReceivePath` with the receiver's
mission time; the path decides per link (sender -> receiver), with the link's own random stream,
whether it is dropped (partition, burst, Bernoulli loss), duplicated, delayed or reordered, and
hands it back from :meth:`ReceivePath.ready` when it is due. All times are mission seconds.

Per offered message, in this order (a drop ends the sequence):

1. partition: blocked links drop (``dropped_partition``); no random draw.
2. burst (Gilbert-Elliott): the two-state chain steps once (good -> bad with p_enter, bad ->
   good with p_exit), then the message is lost with loss_bad (bad) or loss_good (good)
   (``dropped_burst``).
3. Bernoulli loss with probability ``loss`` (``dropped_loss``).
4. duplicate with probability ``duplicate``: two copies, each delayed independently
   (``duplicated``).
5. each copy: delay = latency + jitter * U[0, 1); with probability ``reorder`` an extra delay of
   U[1, 3) * (latency + jitter), or of U[1, 3) * REORDER_MIN_DELAY when latency + jitter is 0,
   so the copy arrives after messages sent after it. ``delayed`` counts copies with delay > 0.

A link whose spec is all zero (and which is not partitioned) makes no random draws at all; when
every link of a path is so, offer/ready is a plain FIFO pass-through delivering at ``now``.

Bounded whatever the peers send: a sender id outside 1..65535 (or not among ``senders``, when
the path is given them) gets no stream and its messages are dropped (``rejected_sender``); at
most ``max_links`` streams are kept (default MAX_LINKS): when a new sender finds them all taken,
the less recently offered half makes room (``evicted_links``; their counters stay in
:meth:`totals`; a peer that talks every tick is never among them); a link holds at
most ``max_pending_per_link`` messages not yet handed out, the path ``max_pending`` in all, and a
message beyond that is dropped (``dropped_queue``: a peer at many times the rate cannot grow a
queue, nor crowd the other links out of theirs).

Random streams: ``random.Random`` (Mersenne Twister, cheap per draw) seeded with 128 bits from
``numpy.random.SeedSequence([seed, sender, receiver])``: stable across runs, platforms and Python
versions, independent between links. Never Python's salted ``hash()``.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import random
from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from ..scenario.units import parse_duration

__all__ = [
    "BurstSpec",
    "LinkSpec",
    "ImpairmentConfig",
    "ReceivePath",
    "Partition",
    "REORDER_MIN_DELAY",
    "MAX_LINKS",
    "MAX_PENDING_PER_LINK",
    "MAX_PENDING",
    "parse_duration",
    "parse_probability",
    "skewed_time",
]

# s: reorder's base delay on a link with no latency and no jitter (2.5 ticks at 50 Hz)
REORDER_MIN_DELAY = 0.05
MAX_SENDER = 0xFFFF  # robot ids are u16, >= 1 (docs/protocol.md)
MAX_LINKS = 1024  # random streams (and counters) one receive path keeps, least recent evicted
MAX_PENDING_PER_LINK = 1024  # messages of one link not yet handed out (20 s of a 50 Hz peer)
MAX_PENDING = 65536  # messages of all links not yet handed out

# -- parsing ------------------------------------------------------------------------------------
# Durations: the one grammar of files, flags and control messages (scenario/units.py).

def parse_probability(p) -> float:
    """A probability in [0, 1] from a number, "0.05" or "5%". ValueError otherwise."""
    if isinstance(p, bool):
        raise ValueError(f"probability must be a number in [0, 1] or a percentage, got {p!r}")
    if isinstance(p, (int, float)):
        v = float(p)
    elif isinstance(p, str):
        t = p.strip()
        try:
            v = float(t[:-1]) / 100.0 if t.endswith("%") else float(t)
        except ValueError:
            raise ValueError(f"invalid probability {p!r}: expected a number in [0, 1] or a "
                             "percentage like '5%'") from None
    else:
        raise ValueError(f"probability must be a number in [0, 1] or a percentage, got {p!r}")
    if not (0.0 <= v <= 1.0):
        raise ValueError(f"invalid probability {p!r}: must be in [0, 1]")
    return v


# -- specifications -----------------------------------------------------------------------------

@dataclass(frozen=True)
class BurstSpec:
    """Gilbert-Elliott burst loss, stepped once per offered message (starts in the good state).
    Mean burst (bad-state run) length 1/p_exit messages; bad fraction p_enter/(p_enter+p_exit)."""

    p_enter: float
    p_exit: float
    loss_bad: float = 1.0
    loss_good: float = 0.0

    def __post_init__(self):
        for name in ("p_enter", "p_exit", "loss_bad", "loss_good"):
            object.__setattr__(self, name, parse_probability(getattr(self, name)))

    @classmethod
    def from_dict(cls, d: dict) -> "BurstSpec":
        _check_keys(d, {"p_enter", "p_exit", "loss_bad", "loss_good"}, "burst")
        if "p_enter" not in d or "p_exit" not in d:
            raise ValueError("burst needs p_enter and p_exit")
        return cls(**d)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LinkSpec:
    """Impairments of one link. Durations in seconds (or strings like "50ms" when built from a
    dict); probabilities in [0, 1]."""

    loss: float = 0.0
    latency: float = 0.0
    jitter: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    burst: Optional[BurstSpec] = None

    def __post_init__(self):
        for name in ("loss", "duplicate", "reorder"):
            object.__setattr__(self, name, parse_probability(getattr(self, name)))
        for name in ("latency", "jitter"):
            object.__setattr__(self, name, parse_duration(getattr(self, name)))
        if isinstance(self.burst, dict):
            object.__setattr__(self, "burst", BurstSpec.from_dict(self.burst))
        elif self.burst is not None and not isinstance(self.burst, BurstSpec):
            raise ValueError(f"burst must be a BurstSpec, a dict or None, got {self.burst!r}")

    @property
    def is_zero(self) -> bool:
        return (self.loss == 0.0 and self.latency == 0.0 and self.jitter == 0.0
                and self.duplicate == 0.0 and self.reorder == 0.0 and self.burst is None)

    @classmethod
    def from_dict(cls, d: dict, base: Optional["LinkSpec"] = None) -> "LinkSpec":
        """Fields given in d over base (default: all zero). Unknown keys: ValueError."""
        if not isinstance(d, dict):
            raise ValueError(f"a link spec is an object, got {d!r}")
        _check_keys(d, {f.name for f in dataclasses.fields(cls)}, "link spec")
        return dataclasses.replace(base or cls(), **d)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["burst"] = None if self.burst is None else self.burst.to_dict()
        return d


def _check_keys(d: dict, allowed: set, what: str) -> None:
    extra = set(d) - allowed
    if extra:
        raise ValueError(f"unknown {what} key(s) {sorted(map(str, extra))}; "
                         f"allowed: {sorted(allowed)}")


def _parse_link_key(k) -> tuple[int, int]:
    if isinstance(k, tuple) and len(k) == 2:
        s, r = k
    elif isinstance(k, str) and "->" in k:
        a, b = k.split("->", 1)
        try:
            s, r = int(a), int(b)
        except ValueError:
            raise ValueError(f"invalid link {k!r}: expected 'sender->receiver'") from None
    else:
        raise ValueError(f"invalid link {k!r}: expected 'sender->receiver' or (sender, receiver)")
    for i in (s, r):
        if isinstance(i, bool) or not isinstance(i, int) or not 1 <= i <= 0xFFFF:
            raise ValueError(f"invalid link {k!r}: ids are ints in 1..65535")
    return s, r


@dataclass
class ImpairmentConfig:
    """The whole swarm's impairments: ``default`` for every link, ``links[(sender, receiver)]``
    full overrides, ``skew[id]`` the seconds robot id adds to its mission-time stamps, ``seed``
    (int >= 0) of every link's random stream."""

    default: LinkSpec = field(default_factory=LinkSpec)
    links: dict = field(default_factory=dict)
    skew: dict = field(default_factory=dict)
    seed: int = 0

    def __post_init__(self):
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an int >= 0, got {self.seed!r}")
        if not isinstance(self.default, LinkSpec):
            raise ValueError("default must be a LinkSpec")
        links = {}
        for k, v in self.links.items():
            if not isinstance(v, LinkSpec):
                raise ValueError(f"link {k!r}: expected a LinkSpec, got {v!r}")
            links[_parse_link_key(k)] = v
        self.links = links
        skew = {}
        for k, v in self.skew.items():
            i = int(k) if isinstance(k, str) and k.isdecimal() else k
            if isinstance(i, bool) or not isinstance(i, int):
                raise ValueError(f"skew key {k!r} is not a robot id")
            if isinstance(v, str):
                neg = v.strip().startswith("-")
                x = parse_duration(v.strip()[1:] if neg else v)
                x = -x if neg else x
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                x = float(v)
            else:
                raise ValueError(f"skew of robot {k}: expected seconds or a duration, got {v!r}")
            if not math.isfinite(x):
                raise ValueError(f"skew of robot {k}: must be finite")
            skew[i] = x
        self.skew = skew

    def link(self, sender: int, receiver: int) -> LinkSpec:
        return self.links.get((sender, receiver), self.default)

    def skewed_time(self, id: int, t: float) -> float:
        """The mission time robot id stamps on a message sent at true mission time t."""
        return t + self.skew.get(id, 0.0)

    @classmethod
    def from_dict(cls, d: dict) -> "ImpairmentConfig":
        """From the JSON of an ``impair`` control command::

            {"default": {"loss": 0.1, "latency": "20ms", "jitter": "5ms", "duplicate": 0.01,
                         "reorder": 0.02, "burst": {"p_enter": 0.01, "p_exit": 0.2}},
             "links": {"1->2": {"loss": 0.5}},      # fields not given: taken from default
             "skew": {"3": "15ms", "4": -0.01},
             "seed": 7}
        """
        if not isinstance(d, dict):
            raise ValueError(f"an impairment spec is an object, got {d!r}")
        _check_keys(d, {"default", "links", "skew", "seed"}, "impairment spec")
        default = LinkSpec.from_dict(d.get("default", {}))
        links_in = d.get("links", {})
        if not isinstance(links_in, dict):
            raise ValueError("'links' must be an object {\"s->r\": spec}")
        links = {_parse_link_key(k): LinkSpec.from_dict(v, default) for k, v in links_in.items()}
        skew = d.get("skew", {})
        if not isinstance(skew, dict):
            raise ValueError("'skew' must be an object {\"id\": seconds}")
        return cls(default=default, links=links, skew=skew, seed=d.get("seed", 0))

    def to_dict(self) -> dict:
        return {
            "default": self.default.to_dict(),
            "links": {f"{s}->{r}": v.to_dict() for (s, r), v in sorted(self.links.items())},
            "skew": {str(k): v for k, v in sorted(self.skew.items())},
            "seed": self.seed,
        }


def skewed_time(config: Optional[ImpairmentConfig], id: int, t: float) -> float:
    """t + skew[id] (t unchanged without a config)."""
    return t if config is None else t + config.skew.get(id, 0.0)


# -- partitions ---------------------------------------------------------------------------------

class Partition:
    """Groups of robot ids; robots in no group form one more group, "the rest", ranked last.

    two-way: a message passes iff sender and receiver are in the same group.
    one-way: a message passes iff rank(sender) >= rank(receiver), where rank is the group's
    position in the list (the rest: len(groups)). So with [A, B]: A -> B and A -> rest and
    B -> rest are dropped; B -> A, rest -> A, rest -> B pass; within a group everything passes.
    """

    __slots__ = ("groups", "oneway", "_rank", "_rest")

    def __init__(self, groups: Iterable[Iterable[int]], oneway: bool = False):
        self.groups = [frozenset(int(i) for i in g) for g in groups]
        self.oneway = bool(oneway)
        self._rank: dict[int, int] = {}
        for k, g in enumerate(self.groups):
            for i in g:
                if i in self._rank:
                    raise ValueError(f"robot {i} is in two partition groups")
                self._rank[i] = k
        self._rest = len(self.groups)

    def rank(self, id: int) -> int:
        return self._rank.get(id, self._rest)

    def blocks(self, sender: int, receiver: int) -> bool:
        rs, rr = self.rank(sender), self.rank(receiver)
        return rs < rr if self.oneway else rs != rr

    def to_dict(self) -> dict:
        return {"groups": [sorted(g) for g in self.groups], "oneway": self.oneway}


# -- the receive path ---------------------------------------------------------------------------

def _link_rng(seed: int, sender: int, receiver: int) -> random.Random:
    words = np.random.SeedSequence([seed, sender, receiver]).generate_state(4, np.uint32)
    return random.Random(int.from_bytes(words.astype("<u4").tobytes(), "little"))


def counter_names() -> tuple:
    """The per-link counters' names (``ReceivePath.stats``)."""
    return _COUNTERS


_COUNTERS = ("offered", "dropped_loss", "dropped_burst", "dropped_partition", "dropped_queue",
             "duplicated", "delayed", "delivered")


class _Link:
    __slots__ = ("sender", "spec", "rng", "bad", "blocked", "fast", "pending", "gen", "now_q",
                 "last", "retired", "offered", "dropped_loss", "dropped_burst", "dropped_partition",
                 "dropped_queue", "duplicated", "delayed", "delivered")

    def __init__(self, sender: int, spec: LinkSpec, rng: Optional[random.Random], blocked: bool):
        self.sender = sender
        self.spec = spec
        self.rng = rng  # None until the link's first draw (ReceivePath._rng_of)
        self.bad = False
        self.blocked = blocked
        self.fast = spec.is_zero and not blocked
        self.pending = 0  # in the delay heap
        self.gen = -1     # ReceivePath._gen when now_q was last counted
        self.now_q = 0    # in the immediate list since it was last handed out
        self.last = -1    # ReceivePath._gen of its last offer on the impaired path
        self.retired = False  # evicted: its later deliveries count in the path's evicted totals
        self.offered = self.dropped_loss = self.dropped_burst = self.dropped_partition = 0
        self.dropped_queue = self.duplicated = self.delayed = self.delivered = 0

    def counters(self) -> dict:
        return {"offered": self.offered, "dropped_loss": self.dropped_loss,
                "dropped_burst": self.dropped_burst, "dropped_partition": self.dropped_partition,
                "dropped_queue": self.dropped_queue, "duplicated": self.duplicated,
                "delayed": self.delayed, "delivered": self.delivered}


class ReceivePath:
    """One robot's receive path. ``offer`` every received payload with the receiver's mission
    time; ``ready(now)`` returns what is due, in delivery-time order (ties: offer order)."""

    def __init__(self, receiver_id: int, config: Optional[ImpairmentConfig] = None, *,
                 senders: Optional[Iterable[int]] = None, max_links: int = MAX_LINKS,
                 max_pending_per_link: int = MAX_PENDING_PER_LINK,
                 max_pending: int = MAX_PENDING):
        self.receiver_id = receiver_id
        self.config = config if config is not None else ImpairmentConfig()
        self.partition: Optional[Partition] = None
        self._senders = None if senders is None else frozenset(int(i) for i in senders)
        self._max_links = max(1, int(max_links))
        self._link_cap = max(1, int(max_pending_per_link))
        self._max_pending = max(1, int(max_pending))
        self._links: dict[int, _Link] = {}
        self._heap: list = []
        self._immediate: list = []
        self._gen = 0  # bumped by each ready(): the links' recency, and the per-read queue cap
        self._n = 0  # tie-breaker: offer order
        self.rejected_sender = 0  # messages of a sender id that gets no stream
        self.evicted_links = 0    # streams evicted to make room for a new sender
        self._evicted = dict.fromkeys(_COUNTERS, 0)  # the counters of evicted streams
        self._refresh_passthrough()

    # -- configuration --------------------------------------------------------------------------
    def _refresh_passthrough(self) -> None:
        cfg = self.config
        rid = self.receiver_id
        self._passthrough = (self.partition is None and cfg.default.is_zero
                             and all(v.is_zero for (s, r), v in cfg.links.items() if r == rid))

    def _new_link(self, sender) -> Optional[_Link]:
        """The stream of a sender heard for the first time; None (counted) for an id that may
        not have one."""
        if (type(sender) is not int or not 1 <= sender <= MAX_SENDER
                or (self._senders is not None and sender not in self._senders)):
            self.rejected_sender += 1
            return None
        links = self._links
        if len(links) >= self._max_links:  # make room: the less recently offered half goes
            old = sorted(links.values(), key=lambda ln: max(ln.gen, ln.last))
            ev = self._evicted
            for ln in old[:max(1, len(old) // 2)]:
                del links[ln.sender]
                ln.retired = True
                for k, v in ln.counters().items():
                    ev[k] += v
                self.evicted_links += 1
        p = self.partition
        link = _Link(sender, self.config.link(sender, self.receiver_id), None,
                     p is not None and p.blocks(sender, self.receiver_id))
        links[sender] = link
        return link

    def _rng_of(self, link: _Link) -> random.Random:
        """The link's random stream, seeded at its first draw (seeding costs ~15 us: a link
        that never draws, on an unimpaired path, never pays it; the stream is the same)."""
        if link.rng is None:
            link.rng = _link_rng(self.config.seed, link.sender, self.receiver_id)
        return link.rng

    def update(self, config: ImpairmentConfig) -> None:
        """New impairments from now on (an ``impair`` event). Messages already scheduled keep
        their delivery times; the partition is unchanged; each link's random stream and burst
        state continue, unless the seed changed (streams restart from the new seed, chains good)
        or the link's new spec has no burst (chain reset to good)."""
        reseed = config.seed != self.config.seed
        self.config = config
        rid = self.receiver_id
        for s, link in self._links.items():
            link.spec = config.link(s, rid)
            if reseed:
                link.rng = None  # the new seed's stream, from its start, at the next draw
                link.bad = False
            if link.spec.burst is None:
                link.bad = False
            link.fast = link.spec.is_zero and not link.blocked
        self._refresh_passthrough()

    def set_partition(self, groups: Iterable[Iterable[int]], oneway: bool = False) -> None:
        """Partition the swarm (see :class:`Partition`); replaces any previous partition."""
        self.partition = Partition(groups, oneway)
        rid = self.receiver_id
        for s, link in self._links.items():
            link.blocked = self.partition.blocks(s, rid)
            link.fast = link.spec.is_zero and not link.blocked
        self._refresh_passthrough()

    def heal(self) -> None:
        """Remove the partition."""
        self.partition = None
        for link in self._links.values():
            link.blocked = False
            link.fast = link.spec.is_zero
        self._refresh_passthrough()

    @property
    def transparent(self) -> bool:
        """True when every link delivers at once and unchanged (no impairment, no partition) and
        nothing is pending: records may then skip this path (ReceivePath counters for them are
        the PeerTable's batch arrivals)."""
        return self._passthrough and not self._heap and not self._immediate

    # -- hot path -------------------------------------------------------------------------------
    def offer(self, sender_id: int, payload, now: float) -> None:
        link = self._links.get(sender_id)
        if link is None:
            link = self._new_link(sender_id)
            if link is None:
                return
        link.offered += 1
        if link.fast:
            if self._passthrough and not self._heap:
                if link.gen != self._gen:  # its first since the last read: the common case
                    link.gen = self._gen
                    link.now_q = 1
                elif self._full_now(link):
                    return
                link.delivered += 1
                self._immediate.append((sender_id, payload))
            else:  # keep time order with delayed messages of other links
                link.last = self._gen
                self._push(link, now, payload)
            return
        link.last = self._gen
        if link.blocked:
            link.dropped_partition += 1
            return
        spec = link.spec
        rnd = (link.rng or self._rng_of(link)).random
        b = spec.burst
        if b is not None:
            if link.bad:
                if rnd() < b.p_exit:
                    link.bad = False
            elif rnd() < b.p_enter:
                link.bad = True
            pl = b.loss_bad if link.bad else b.loss_good
            if pl > 0.0 and rnd() < pl:
                link.dropped_burst += 1
                return
        if spec.loss > 0.0 and rnd() < spec.loss:
            link.dropped_loss += 1
            return
        copies = 1
        if spec.duplicate > 0.0 and rnd() < spec.duplicate:
            link.duplicated += 1
            copies = 2
        heap = self._heap
        lat, jit, reo = spec.latency, spec.jitter, spec.reorder
        for _ in range(copies):
            d = lat
            if jit > 0.0:
                d += jit * rnd()
            if reo > 0.0 and rnd() < reo:
                base = lat + jit
                d += (1.0 + 2.0 * rnd()) * (base if base > 0.0 else REORDER_MIN_DELAY)
            if d > 0.0:
                link.delayed += 1
            elif not heap:  # due now and nothing earlier pending: no heap needed
                if link.gen != self._gen:
                    link.gen = self._gen
                    link.now_q = 1
                elif self._full_now(link):
                    continue
                link.delivered += 1
                self._immediate.append((sender_id, payload))
                continue
            self._push(link, now + d, payload)

    def _full_now(self, link: _Link) -> bool:
        """For a link's second and later message since the last read: True (counted) if the
        link or the immediate list is full, else it takes one more place. (A link's first
        message of a read is not checked: at most one per stream, max_links in all.)"""
        if link.now_q >= self._link_cap or len(self._immediate) >= self._max_pending:
            link.dropped_queue += 1
            return True
        link.now_q += 1
        return False

    def _push(self, link: _Link, due: float, payload) -> None:
        """Queue a message for ``due``, unless its link or the path is full (counted)."""
        if link.pending >= self._link_cap or len(self._heap) + len(self._immediate) \
                >= self._max_pending:
            link.dropped_queue += 1
            return
        link.pending += 1
        self._n += 1
        heapq.heappush(self._heap, (due, self._n, link, payload))

    def ready(self, now: float) -> list:
        """[(sender_id, payload), ...] due at ``now`` (delivery time <= now), earliest first."""
        self._gen += 1
        out = self._immediate
        if out:
            self._immediate = []
        else:
            out = []
        heap = self._heap
        pop = heapq.heappop
        while heap and heap[0][0] <= now:
            _, _, link, payload = pop(heap)
            link.pending -= 1
            if link.retired:
                self._evicted["delivered"] += 1
            else:
                link.delivered += 1
            out.append((link.sender, payload))
        return out

    def next_due(self) -> Optional[float]:
        """Delivery time of the earliest pending message (None if none pending)."""
        if self._immediate:
            return -math.inf
        return self._heap[0][0] if self._heap else None

    @property
    def pending(self) -> int:
        return len(self._heap) + len(self._immediate)

    # -- statistics -----------------------------------------------------------------------------
    def counters(self, sender: int) -> dict:
        link = self._links.get(sender)
        return dict.fromkeys(_COUNTERS, 0) if link is None else link.counters()

    def stats(self) -> dict:
        """{"s->r": counters} for every link seen by this receiver; JSON-able."""
        rid = self.receiver_id
        return {f"{s}->{rid}": self._links[s].counters() for s in sorted(self._links)}

    def totals(self) -> dict:
        """The counters summed over this receiver's links, evicted ones included."""
        total = dict(self._evicted)
        for link in self._links.values():
            for k, v in link.counters().items():
                total[k] += v
        return total

    def bounds(self) -> dict:
        """What the caps cost (JSON-able): messages of senders that got no stream, streams
        evicted, the counters of the evicted streams, and the streams kept now."""
        return {"rejected_sender": self.rejected_sender, "evicted_links": self.evicted_links,
                "evicted_counters": dict(self._evicted), "links": len(self._links)}
