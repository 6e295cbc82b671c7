"""One robot's brain, independent of how its messages travel.

:class:`RobotRuntime` is what a robot runs at each control tick: take what reached it (through its
seeded receive path), update what it knows of the others (the peer table: replay and spoof rules,
presence, timeouts), pull its copy of the virtual leader toward the copies it hears (agreement),
hand the held knowledge to the core's onboard loop, say its own state, and integrate its physics to
the next tick. The same class runs inside ``ringleader agent`` (one OS process per robot, over
Zenoh) and inside ``simulate``'s network mode (all robots in one process, a deterministic bus), so
the two runtimes share one law and one knowledge model.

Times are mission seconds on the robot's own clock (true mission time + its clock skew).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from . import _core
from .scenario import (DEFAULT_CONTROL_PERIOD, DEFAULT_SILENT_TIMEOUT, EventCfg, LinkSpecCfg,
                       NetworkCfg, Scenario)
from .transport import codec
from .transport.impair import BurstSpec, ImpairmentConfig, LinkSpec, ReceivePath
from .transport.impair import counter_names as rx_counters
from .transport.knowledge import FRESH_COLUMNS, PeerTable

__all__ = ["NetworkModel", "RobotRuntime", "network_of", "DEFAULT_CONSENSUS"]

DEFAULT_CONSENSUS = 0.1
_F = {k: i for i, k in enumerate(FRESH_COLUMNS)}
_COPY = [_F["lx"], _F["ly"], _F["lvx"], _F["lvy"], _F["t"]]
_ZERO = LinkSpecCfg(loss=0.0, latency=0.0, jitter=0.0, duplicate=0.0, reorder=0.0, burst=None)


def network_of(scn: Scenario) -> NetworkCfg:
    """The scenario's [network] section, or the defaults (50 Hz, no impairment)."""
    if getattr(scn, "network", None) is not None:
        return scn.network
    return NetworkCfg(control_period=DEFAULT_CONTROL_PERIOD, silent_timeout=DEFAULT_SILENT_TIMEOUT,
                      seed=0, leader_consensus=DEFAULT_CONSENSUS, default=_ZERO, links=(), skew=())


def _link_spec(c: LinkSpecCfg) -> LinkSpec:
    b = None
    if c.burst is not None:
        b = BurstSpec(c.burst.p_enter, c.burst.p_exit, c.burst.loss_bad, c.burst.loss_good)
    return LinkSpec(loss=c.loss or 0.0, latency=c.latency or 0.0, jitter=c.jitter or 0.0,
                    duplicate=c.duplicate or 0.0, reorder=c.reorder or 0.0, burst=b)


@dataclass
class NetworkModel:
    """The swarm's impairments as they stand (the [network] section, command-line overrides,
    then each ``impair`` event in turn), turned into each receiver's ImpairmentConfig."""

    default: LinkSpecCfg
    overrides: list = field(default_factory=list)  # [(senders or None, receivers or None, spec)]
    skew: dict = field(default_factory=dict)
    seed: int = 0

    @classmethod
    def from_scenario(cls, scn: Scenario, cli: Optional[dict] = None,
                      seed: Optional[int] = None) -> "NetworkModel":
        net = network_of(scn)
        default = net.default
        if cli:
            default = dataclasses.replace(default, **cli)
        m = cls(default=default, skew=dict(net.skew), seed=net.seed if seed is None else seed)
        for o in net.links:
            spec = o.spec if not cli else dataclasses.replace(
                o.spec, **{k: v for k, v in cli.items() if k not in o.keys})
            m.overrides.append((frozenset(o.senders), frozenset(o.receivers), spec))
        return m

    def apply_impair(self, ev: EventCfg) -> None:
        """An ``impair`` event: the given keys change on every link it names (all links when it
        names none: the default and every override)."""
        part = ev.spec
        if ev.senders is None and ev.receivers is None:
            self.default = part.merged_over(self.default)
            self.overrides = [(s, r, part.merged_over(sp)) for s, r, sp in self.overrides]
        else:
            s = frozenset(ev.senders) if ev.senders is not None else None
            r = frozenset(ev.receivers) if ev.receivers is not None else None
            # merged over what those links have now: resolve per link lazily via a wrapper
            self.overrides.append((s, r, ("partial", part, list(self.overrides), self.default)))

    def _spec(self, s: int, r: int, overrides=None, default=None) -> LinkSpecCfg:
        overrides = self.overrides if overrides is None else overrides
        spec = self.default if default is None else default
        for snd, rcv, sp in overrides:
            if (snd is None or s in snd) and (rcv is None or r in rcv):
                if isinstance(sp, tuple):  # a partial override taken at its event
                    _, part, before, dflt = sp
                    spec = part.merged_over(self._spec(s, r, before, dflt))
                else:
                    spec = sp
        return spec

    def config_for(self, receiver: int, ids: Iterable[int]) -> ImpairmentConfig:
        """The ImpairmentConfig of one receiver's path, with a link entry for every sender in ids
        whose spec differs from the default."""
        default = _link_spec(self.default)
        links = {}
        for s in ids:
            if s == receiver:
                continue
            sp = self._spec(s, receiver)
            if sp != self.default:
                links[(s, receiver)] = _link_spec(sp)
        return ImpairmentConfig(default=default, links=links, skew=dict(self.skew), seed=self.seed)


def _code(e) -> list:
    return [(int(op), float(arg)) for op, arg in e.code]


class RobotRuntime:
    """One robot: its core Onboard loop, its knowledge of the others, its receive path."""

    def __init__(self, scn: Scenario, robot_id: int, *, position, velocity=(0.0, 0.0),
                 incarnation: int = 1, impairments: Optional[ImpairmentConfig] = None,
                 leader_state=None, joining: bool = False) -> None:

        net = network_of(scn)
        self.scn = scn
        self.id = int(robot_id)
        self.incarnation = int(incarnation) & 0xFFFFFFFF
        self.period = net.control_period
        self.dt = scn.run.dt
        self.n_sub = max(1, int(round(self.period / self.dt)))
        self.consensus = net.leader_consensus
        self.silent_timeout = net.silent_timeout
        spec = next((r for r in scn.robots if r.id == self.id), None)
        form = scn.formation
        av = scn.avoidance
        lead = scn.leader
        charge = spec.charge if spec else (form.charge if form else 0.0)
        ks = spec.ks if spec else (form.ks if form else 0.0)
        own = spec.force if spec else None
        self.charge = float(charge)
        self.has_leader = lead is not None
        self.onboard = _core.Onboard(
            mass=scn.robot.mass, damping=scn.robot.damping, kd=scn.robot.kd,
            alpha=form.radius if form else 1.0, kr=form.kr if form else 0.0, ks=ks, charge=charge,
            max_force=scn.robot.max_force or 0.0, ra=av.ra if av else 1.0,
            tau=av.tau if av else 4.0, kp=av.kp if av else 0.0,
            field=av.field if av else "rotational",
            force=[_code(own[0]), _code(own[1])] if own is not None else None,
            has_leader=lead is not None, leader_fixed=bool(lead.fixed) if lead else False,
            leader_force=[_code(lead.force[0]), _code(lead.force[1])] if lead else None,
            dt=self.dt)
        self.onboard.set_state(tuple(position), tuple(velocity))
        if lead is not None:
            ls = leader_state if leader_state is not None else (lead.position, lead.velocity)
            self.onboard.set_leader(tuple(ls[0]), tuple(ls[1]))
        if scn.obstacles:
            self.onboard.set_obstacles(np.array(
                [[o.center[0], o.center[1], o.half_size[0], o.half_size[1]] for o in scn.obstacles],
                dtype=np.float64))
        self.peers = PeerTable(self.id, self.silent_timeout)
        self.rx = ReceivePath(self.id, impairments)
        self.seq = 0
        self.status = codec.STATUS_ACTIVE
        # A robot that joins a running mission adopts the leader copies it hears first.
        self.awaiting_leader = bool(joining and self.has_leader and not (lead and lead.fixed))
        self.join_deadline: Optional[float] = None
        self.forgotten: list[tuple[float, int, str]] = []  # (time, peer, why)
        # Our leader copy at our last ticks, to compare peers' copies stamped at them (core).
        self._lead_hist = _core.LeaderHistory(
            min(1024, max(2, int(round(2 * self.silent_timeout / self.period)))))
        self._disagreement = _core.leader_disagreement
        self.flags = 0

    # -- inputs ------------------------------------------------------------------------------
    def offer(self, sender: Optional[int], payload: bytes, now: float) -> None:
        """A payload that arrived on the key of robot ``sender`` (None: a key naming no robot)."""
        if sender is None:
            self.peers.count_reject(codec.Reject.MALFORMED)
            return
        self.rx.offer(sender, payload, now)

    def offer_batches(self, batches: list, now: float) -> tuple[int, int]:
        """Relay batches (bytes, docs/protocol.md "Relays") that arrived since the last tick.
        With no impairment on this receiver (nothing to drop, delay or partition) the core takes
        their records in directly, a whole tick's in one call; otherwise each record goes through
        the receive path like a direct message. Returns (batches, malformed batches)."""
        if self.rx.transparent:
            return self.peers.ingest(batches, now)
        seen: set = set()  # a record a second relay brought too
        bad = 0
        own = self.id
        for b in batches:
            recs = codec.decode_batch(b)
            if recs is None:
                bad += 1
                continue
            for sid, payload in recs:
                if sid != own and payload not in seen:
                    seen.add(payload)
                    self.rx.offer(sid, payload, now)
        return len(batches), bad

    def presence(self, peer: int, alive: bool, now: float) -> None:
        """A liveliness change. Gone: forgotten at once, and what it said before now, still in
        flight (latency, reordering), must not bring a ghost back; a new token, a newer
        incarnation, or a message said after the notice (a resumed or re-connected process)
        does (the "dead" rule of the core's PeerTable)."""
        if alive:
            self.peers.mark_alive(peer)
        elif self.peers.mark_dead(peer, now):
            self.forgotten.append((now, peer, "liveliness"))

    def control(self, msg: dict, now: float) -> Optional[str]:
        """Apply an orchestrator command; returns "leave" when the robot should stop."""
        cmd = msg.get("cmd")
        if cmd == "freeze":
            self.onboard.set_frozen(True)
            self.status = codec.STATUS_FROZEN
        elif cmd == "unfreeze":
            self.onboard.set_frozen(False)
            self.status = codec.STATUS_ACTIVE
        elif cmd == "impair":
            self.rx.update(ImpairmentConfig.from_dict(msg["spec"]))
        elif cmd == "partition":
            self.rx.set_partition([set(g) for g in msg["groups"]], bool(msg.get("oneway", False)))
        elif cmd == "heal":
            self.rx.heal()
        elif cmd == "leave":
            self.status = codec.STATUS_LEAVING
            return "leave"
        return None

    # -- the tick ------------------------------------------------------------------------------
    def _deliver(self, now: float) -> None:
        peers = self.peers
        offer = peers.core.offer  # the core decodes and checks (codec.decode's rules, in C++)
        for sender, payload in self.rx.ready(now):
            offer(payload, sender, now)
        for pid in peers.expire(now):
            self.forgotten.append((now, pid, "silent"))

    def _adopt_leader(self, now: float) -> None:
        """A robot that joined a running mission takes the mean of the active peers' leader
        copies (each carried forward along its velocity to ``now``) instead of its own stale
        start. Nothing heard yet: nothing done."""
        fresh = self.peers.fresh(now)
        arr = fresh[fresh[:, _F["status"]] == codec.STATUS_ACTIVE][:, _COPY]
        if not arr.shape[0]:
            return
        age = now - arr[:, 4]
        self.onboard.set_leader((float((arr[:, 0] + arr[:, 2] * age).mean()),
                                 float((arr[:, 1] + arr[:, 3] * age).mean())),
                                (float(arr[:, 2].mean()), float(arr[:, 3].mean())))
        self.awaiting_leader = False
        self._lead_hist.reset()

    def _agree_on_leader(self, now: float) -> None:
        """Agreement on the virtual leader (cpp/include/ringleader/agreement.hpp): each active
        peer's copy, stamped at its tick t_s, is compared with this robot's own copy at the same
        tick (kept for a while): identical computations differ by exactly zero, so the agreement
        corrects disagreement only and adds no bias (a copy carried forward along its velocity
        would lag while the leader accelerates). Our copy then moves by ``leader_consensus`` x
        the mean difference x n / (n + 1) (the mean over us and the n peers). A copy older than
        our history is carried forward along its velocity."""
        if self.awaiting_leader:
            self._adopt_leader(now)
            return
        g = self.consensus
        if g <= 0.0:
            return
        x, y, vx, vy = self.onboard.leader4
        n, dx, dy, dvx, dvy = self._disagreement(self.peers.core, now, self.period, self._lead_hist,
                                                 x, y, vx, vy)
        if n == 0 or (dx == 0.0 and dy == 0.0 and dvx == 0.0 and dvy == 0.0):
            return  # the copies agree exactly (no obstacle: the same computation)
        k = g / (n + 1)
        self.onboard.set_leader((x + k * dx, y + k * dy), (vx + k * dvx, vy + k * dvy))

    def tick(self, now: float, *, advance: bool = True, wall: float = 0.0) -> bytes:
        """One control tick at mission time ``now`` (own clock): deliver what is due, update the
        knowledge, agree on the leader, say our state at ``now`` (returned, to be published),
        then integrate to ``now + period`` with the held knowledge."""
        self._deliver(now)
        if self.has_leader:
            self._agree_on_leader(now)
            if self.awaiting_leader:
                if self.join_deadline is None:
                    self.join_deadline = now + self.silent_timeout
                elif now >= self.join_deadline:
                    self.awaiting_leader = False  # nobody to hear: keep the scenario's leader
        self.flags |= self.onboard.set_neighbours(self.peers.core.neighbours(now, True))
        s = self.onboard.state4
        lead = self.onboard.leader4
        if self.has_leader:  # our copy at this tick, for comparing peers' copies stamped at it
            self._lead_hist.record(int(round(now / self.period)), *lead)
        r = self.onboard.obstacle_radius
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        status = self.status
        if self.awaiting_leader and status == codec.STATUS_ACTIVE:
            status = codec.STATUS_JOINING
        msg = codec.encode(self.id, self.incarnation, self.seq, now, s[0], s[1], s[2], s[3],
                           self.charge, r if r == r else math.inf, lead[0], lead[1], lead[2],
                           lead[3], status=status, wall=wall)
        if advance and not self.awaiting_leader:
            self.flags |= self.onboard.advance(self.n_sub, now)
        return msg

    def lagging(self, now: float, max_age: float, window: float) -> int:
        """How many known peers are behind at ``now`` but keeping up: their last state, after
        taking in what is due, is older than ``max_age`` and no older than ``window`` (the
        core's ``PeerTable.lagging``). A robot catching up waits for these (agent.py)."""
        self._deliver(now)
        return self.peers.core.lagging(now, max_age, window)

    def catch_up_leader(self, t: float) -> None:
        """A robot whose first tick comes at t > 0 (it heard the start late) brings its copy of
        the leader from the common start at 0 to t, as every other copy has run, without moving
        itself (no team knowledge yet: no feedback)."""
        if not self.has_leader or t <= 0.0 or self.awaiting_leader:
            return
        s = self.onboard.state
        was = self.onboard.frozen
        self.onboard.set_frozen(True)
        self.onboard.advance(int(round(t / self.dt)), 0.0)
        self.onboard.set_frozen(was)
        self.onboard.set_state((float(s[0]), float(s[1])), (float(s[2]), float(s[3])))

    def stand_still(self) -> None:
        """After a hang (SIGSTOP): the robot did not move meanwhile."""
        s = self.onboard.state
        self.onboard.set_state((float(s[0]), float(s[1])), (0.0, 0.0))

    @property
    def ages(self) -> np.ndarray:
        """Age (own clock - sender's stamp) of every neighbour state used at a tick, in order."""
        return self.peers.core.ages()

    def stats(self, now: float) -> dict:
        a = self.ages
        rx = self.rx.stats()
        for sid, n in self.peers.batch_arrivals().items():  # records that skipped the path
            c = rx.setdefault(f"{sid}->{self.id}", dict.fromkeys(rx_counters(), 0))
            c["offered"] += n
            c["delivered"] += n
        return {
            "id": self.id,
            "incarnation": self.incarnation,
            "sent": self.seq,
            "receive_path": rx,
            "peers": self.peers.stats(now),
            "forgotten": [{"t": t, "peer": p, "why": w} for t, p, w in self.forgotten],
            "age_p50": float(np.percentile(a, 50)) if a.size else None,
            "age_p99": float(np.percentile(a, 99)) if a.size else None,
            "age_samples": int(a.size),
            # ages in whole control periods (stamps are tick times): {periods: count}, so that
            # percentiles over many robots can be pooled exactly
            "age_periods": {str(k): int(v) for k, v in zip(*np.unique(
                np.rint(a / self.period).astype(np.int64), return_counts=True))},
            "status_flags": int(self.flags),
        }
