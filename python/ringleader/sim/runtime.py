"""One robot, independent of how its messages travel: an adapter over the core's robot node.

Everything a robot does between the bytes it receives and the force it applies is the C++ robot
node (``cpp/include/ringleader/node.hpp``, bound as ``ringleader._core.Node``): decoding, the
plausibility bounds, the replay and identity rules, what it knows of its peers, the leader
agreement, joining, its own dynamics and controller, its state message. :class:`RobotRuntime`
only builds the node from a scenario (:func:`node_config`), puts the scenario's seeded impairments
in front of it (``transport/impair.py``: the receive path that drops, delays and partitions) and
turns its statistics into JSON. The same class runs inside ``ringleader agent`` (one OS process
per robot, over Zenoh) and inside ``simulate``'s network mode (all robots in one process).

Times are mission seconds on the robot's own clock (true mission time + its clock skew).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Iterable, Optional

from .. import _core
from ..scenario import (DEFAULT_CONTROL_PERIOD, DEFAULT_SILENT_TIMEOUT, EventCfg, LinkSpecCfg,
                       NetworkCfg, Scenario)
from ..transport import codec
from ..transport.impair import BurstSpec, ImpairmentConfig, LinkSpec, ReceivePath
from ..transport.impair import counter_names as rx_counters
from ..transport.knowledge import batch_arrivals_of, table_stats

__all__ = ["NetworkModel", "RobotRuntime", "network_of", "node_config", "plausibility_bounds",
           "safety_totals", "DEFAULT_CONSENSUS", "SAFETY_KEYS"]

DEFAULT_CONSENSUS = 0.1
#: The safety filter's flags on a node's tick (types.hpp kSafetyActive / kSafetyInfeasible).
_SAFETY_ACTIVE = int(_core.STATUS_FLAGS["safety_active"])
_SAFETY_INFEASIBLE = int(_core.STATUS_FLAGS["safety_infeasible"])
#: The run statistics' safety keys (docs/metrics.md), as every runtime reports them.
SAFETY_KEYS = ("safety_active_steps", "safety_infeasible_steps", "safety_by_robot")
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
            # every link: the default, and every override as it resolves now (a partial one
            # taken at an earlier event is a tuple: merge over what it resolves to, lazily)
            self.overrides.append((None, None, ("partial", part, list(self.overrides),
                                                self.default)))
            self.default = part.merged_over(self.default)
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


def spec_of(scn: Scenario, robot_id: int):
    """The [[robots]] entry of robot_id (None for a robot an event adds)."""
    return next((r for r in scn.robots if r.id == robot_id), None)


def mission_ids(scn: Scenario) -> list[int]:
    """Every robot id of the mission: the robots and those added by events."""
    return sorted({r.id for r in scn.robots} | {e.robot for e in scn.events if e.action == "add"})


@functools.lru_cache(maxsize=8)
def _leader_envelope(scn: Scenario) -> tuple[float, float, float, float, float]:
    """(xmin, xmax, ymin, ymax, peak speed) of the virtual leader's own path over the mission
    (its programme alone, eq. (10) without the IV-B feedback, which pulls it toward the robots,
    inside their envelope), integrated by a node of the core that knows nobody."""
    lead = scn.leader
    if lead is None:
        return (0.0, 0.0, 0.0, 0.0, 0.0)
    x, y = lead.position
    if lead.fixed:
        return (x, x, y, y, 0.0)
    net = network_of(scn)
    node = _core.Node(id=1, mass=scn.robot.mass, damping=scn.robot.damping, kd=scn.robot.kd,
                      has_leader=True, leader_force=[_code(lead.force[0]), _code(lead.force[1])],
                      dt=scn.run.dt, period=net.control_period, silent_timeout=1.0)
    node.start((0.0, 0.0), (0.0, 0.0), lead.position, lead.velocity)
    node.set_frozen(True)  # it does not move, so the leader copy runs on its programme alone
    xs, ys, vmax = [x], [y], math.hypot(*lead.velocity)
    n = int(round(scn.run.t_end / net.control_period))
    for k in range(n + 1):
        node.tick(k * net.control_period)
        lx, ly, lvx, lvy = node.leader4
        if not (math.isfinite(lx) and math.isfinite(ly)):
            break
        xs.append(lx)
        ys.append(ly)
        vmax = max(vmax, math.hypot(lvx, lvy))
    return (min(xs), max(xs), min(ys), max(ys), vmax)


def plausibility_bounds(scn: Scenario) -> dict:
    """What a peer's message may claim (docs/protocol.md, "What a peer can make a robot do"),
    from the scenario: the workspace is the box holding every robot's start, every added robot,
    every obstacle and the leader's own path, widened by 10 formation radii + 10 (robots circle
    the leader at the radius and overshoot while they gather); the speed bound 10 x (the
    leader's peak speed + 1 + max_force / (damping + kd) + the box's half-width); the charge bound 10 x the largest
    charge (+1); stamps at most ``stamp_tolerance`` (0.5 s) plus the scenario's clock skew
    spread ahead; leader copies averaged in within ``leader_tolerance`` (default: 2 formation
    radii, at least 1). ``[network]`` keys override each (workspace: the half-width of the box,
    about its centre)."""
    net = network_of(scn)
    xs, ys = [], []
    for r in scn.robots:
        xs.append(r.position[0])
        ys.append(r.position[1])
    for e in scn.events:
        if getattr(e, "position", None) is not None:
            xs.append(e.position[0])
            ys.append(e.position[1])
    for o in scn.obstacles:
        xs += [o.center[0] - o.half_size[0], o.center[0] + o.half_size[0]]
        ys += [o.center[1] - o.half_size[1], o.center[1] + o.half_size[1]]
    x0, x1, y0, y1, vlead = _leader_envelope(scn)
    xs += [x0, x1]
    ys += [y0, y1]
    alpha = scn.formation.radius if scn.formation else 1.0
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    extent = max(max(xs) - min(xs), max(ys) - min(ys)) / 2 + 10 * alpha + 10
    f = scn.robot.max_force or 0.0
    v_term = f / (scn.robot.damping + scn.robot.kd) if f > 0 else 0.0
    # (a robot pulled from afar without saturation is fast: Example 1 reaches 15 per second,
    # in a workspace 44 wide; the speed bound only refuses the absurd, the box bounds the rest)
    max_speed = 10 * (vlead + 1 + v_term + extent)
    charges = [r.charge for r in scn.robots] + [scn.formation.charge if scn.formation else 0.0]
    skews = [v for _, v in net.skew] + [0.0]
    out = {"cx": cx, "cy": cy, "extent": extent, "max_speed": max_speed,
           "max_charge": 10 * max(charges) + 1,
           "stamp_tolerance": getattr(net, "stamp_tolerance", 0.5) + (max(skews) - min(skews)),
           "leader_tolerance": max(2 * alpha, 1.0)}
    for key, name in (("workspace", "extent"), ("max_speed", "max_speed"),
                      ("leader_tolerance", "leader_tolerance")):
        v = getattr(net, key, None)
        if v is not None:
            out[name] = float(v)
    return out


def node_config(scn: Scenario, robot_id: int, incarnation: int = 1,
                stamp_slack: float = 0.0, state_version: int = 0) -> dict:
    """The keyword arguments of ``_core.Node`` for robot ``robot_id`` of the scenario.
    stamp_slack (mission seconds) widens the stamp tolerance: a robot process may run behind its
    schedule by up to its hang threshold before it skips ahead (agent.py), and then sees its
    peers' stamps that far ahead."""
    net = network_of(scn)
    spec = next((r for r in scn.robots if r.id == robot_id), None)
    form = scn.formation
    av = scn.avoidance
    lead = scn.leader
    charge = spec.charge if spec else (form.charge if form else 0.0)
    ks = spec.ks if spec else (form.ks if form else 0.0)
    own = spec.force if spec else None
    ids = mission_ids(scn)
    return dict(
        id=int(robot_id), incarnation=int(incarnation) & 0xFFFFFFFF,
        mass=scn.robot.mass, damping=scn.robot.damping, kd=scn.robot.kd,
        alpha=form.radius if form else 1.0, kr=form.kr if form else 0.0, ks=ks, charge=charge,
        max_force=scn.robot.max_force or 0.0, ra=av.ra if av else 1.0,
        tau=av.tau if av else 4.0, kp=av.kp if av else 0.0,
        field=av.field if av else "rotational",
        force=[_code(own[0]), _code(own[1])] if own is not None else None,
        has_leader=lead is not None, leader_fixed=bool(lead.fixed) if lead else False,
        leader_force=[_code(lead.force[0]), _code(lead.force[1])] if lead else None,
        dt=scn.run.dt, period=net.control_period, silent_timeout=net.silent_timeout,
        consensus=net.leader_consensus, max_id=max(ids + [int(robot_id)]),
        max_peers=int(getattr(net, "max_peers", None) or 0),
        bounds=_widen(plausibility_bounds(scn), stamp_slack),
        outside=[r.id for r in scn.robots if r.force is not None],
        robot=scn.core_robot(), state_version=int(state_version))


def _widen(bounds: dict, stamp_slack: float) -> dict:
    out = dict(bounds)
    out["stamp_tolerance"] += max(0.0, float(stamp_slack))
    return out


class RobotRuntime:
    """One robot: the core's robot node, behind the scenario's receive path (impairments)."""

    def __init__(self, scn: Scenario, robot_id: int, *, position, velocity=(0.0, 0.0),
                 incarnation: int = 1, impairments: Optional[ImpairmentConfig] = None,
                 leader_state=None, joining: bool = False, stamp_slack: float = 0.0,
                 heading: Optional[float] = None, state_version: int = 0) -> None:
        net = network_of(scn)
        self.scn = scn
        self.id = int(robot_id)
        self.incarnation = int(incarnation) & 0xFFFFFFFF
        self.period = net.control_period
        self.dt = scn.run.dt
        self.silent_timeout = net.silent_timeout
        self.has_leader = scn.leader is not None
        self.node = _core.Node(**node_config(scn, self.id, self.incarnation, stamp_slack,
                                             state_version))
        self.n_sub = self.node.sub_steps
        if scn.obstacles:
            self.node.set_obstacles([o.core_shape() for o in scn.obstacles])
        if heading is None:  # a unicycle's heading at t = 0 ([[robots]] heading), else 0
            heading = 0.0 if spec_of(scn, self.id) is None else spec_of(scn, self.id).heading
        lead = scn.leader
        if leader_state is not None:
            ls = leader_state
        elif lead is not None:
            ls = (lead.position, lead.velocity)
        else:
            ls = ((0.0, 0.0), (0.0, 0.0))
        self.node.start(tuple(position), tuple(velocity), tuple(ls[0]), tuple(ls[1]),
                        bool(joining), float(heading))
        self.rx = ReceivePath(self.id, impairments, senders=mission_ids(scn))
        self.flags = 0
        # control ticks whose status had the safety filter's flag (robot control steps)
        self.safety_active = 0
        self.safety_infeasible = 0

    # -- inputs ------------------------------------------------------------------------------
    def offer(self, sender: Optional[int], payload: bytes, now: float) -> None:
        """A payload that arrived on the key of robot ``sender`` (None: a key naming no robot)."""
        if sender is None:
            self.node.receive(payload, 0, now)  # a key naming no robot: counted, not used
            return
        self.rx.offer(sender, payload, now)

    def take_in(self, batches: list, states: list, now: float) -> tuple[int, int]:
        """Everything that arrived since the last tick, in one call: relay batches (bytes) and
        direct state messages ((sender or None, bytes)). With no impairment on this receiver
        the node takes them all in one call; otherwise every record goes through the receive
        path. Returns (batches, malformed batches)."""
        if self.rx.transparent:
            return self.node.take(batches, states, now)
        n, bad = self.offer_batches(batches, now) if batches else (0, 0)
        for sid, payload in states:
            self.offer(sid, payload, now)
        return n, bad

    def offer_batches(self, batches: list, now: float) -> tuple[int, int]:
        """Relay batches (bytes, docs/protocol.md "Relays") that arrived since the last tick.
        With no impairment on this receiver the node takes their records in directly, a whole
        tick's in one call; otherwise each record goes through the receive path like a direct
        message. Returns (batches, malformed batches)."""
        if self.rx.transparent:
            return self.node.take(batches, [], now)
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
        self.node.presence(int(peer), bool(alive), now)

    def control(self, msg: dict, now: float) -> Optional[str]:
        """Apply an orchestrator command (checked by codec.check_control first); returns "leave"
        when the robot should stop."""
        cmd = msg.get("cmd")
        if cmd == "freeze":
            self.node.set_frozen(True)
        elif cmd == "unfreeze":
            self.node.set_frozen(False)
        elif cmd == "impair":
            self.rx.update(ImpairmentConfig.from_dict(msg["spec"]))
        elif cmd == "partition":
            self.rx.set_partition([set(g) for g in msg["groups"]], bool(msg.get("oneway", False)))
        elif cmd == "heal":
            self.rx.heal()
        elif cmd == "leave":
            self.node.leave()
            return "leave"
        return None

    def leave(self) -> None:
        """Say 'leaving' from the next message on."""
        self.node.leave()

    # -- the tick ------------------------------------------------------------------------------
    def _deliver(self, now: float) -> None:
        if self.rx.transparent:  # (nothing pending in it then)
            return
        receive = self.node.receive
        for sender, payload in self.rx.ready(now):
            receive(payload, sender, now)

    def tick(self, now: float, *, advance: bool = True, wall: float = 0.0) -> bytes:
        """One control tick at mission time ``now`` (own clock): deliver what the receive path
        holds for now, then the node's tick (forget the silent, agree on the leader, say our
        state at ``now`` (returned, to be published), integrate to ``now + period``)."""
        self._deliver(now)
        msg, st = self.node.tick(now, advance, wall)
        self.flags |= st
        if st & _SAFETY_ACTIVE:
            self.safety_active += 1
        if st & _SAFETY_INFEASIBLE:
            self.safety_infeasible += 1
        return msg

    def lagging(self, now: float, max_age: float, window: float) -> int:
        """How many known peers are behind at ``now`` but keeping up: their last state, after
        taking in what is due, is older than ``max_age`` and no older than ``window`` (the
        core's ``PeerTable::lagging``). A robot catching up waits for these (agent.py)."""
        self._deliver(now)
        return self.node.lagging(now, max_age, window)

    def catch_up_leader(self, t: float) -> None:
        """A robot whose first tick comes at t > 0 (it heard the start late) brings its copy of
        the leader from the common start at 0 to t, as every other copy has run, without moving
        itself (no team knowledge yet: no feedback)."""
        self.node.catch_up_leader(t)

    def stand_still(self) -> None:
        """After a hang (SIGSTOP): the robot did not move meanwhile."""
        self.node.stand_still()

    @property
    def state4(self) -> tuple:
        """(x, y, vx, vy) of the robot's controlled point now (a unicycle: its look-ahead
        point)."""
        return self.node.state4

    @property
    def unicycle(self) -> bool:
        return bool(self.node.unicycle)

    @property
    def pose(self) -> tuple:
        """A unicycle's (axle x, axle y, heading, v, omega) now."""
        return self.node.pose

    def stats(self, now: float) -> dict:
        """JSON-able statistics (fixed size: histograms and the last forgettings, not logs)."""
        ns = self.node.stats()
        rx = self.rx.stats()
        peers = self.node.peers()
        for sid, n in batch_arrivals_of(peers).items():  # records that skipped the path
            c = rx.setdefault(f"{sid}->{self.id}", dict.fromkeys(rx_counters(), 0))
            c["offered"] += n
            c["delivered"] += n
        n_age = ns["age_samples"]
        why = {"expired": "silent"}
        return {
            "id": self.id,
            "incarnation": self.incarnation,
            "sent": self.node.seq,
            "receive_path": rx,
            "receive_path_bounds": self.rx.bounds(),
            "peers": table_stats(self.id, self.node.live, self.node.counters(), peers, now),
            "forgotten": [{"t": t, "peer": p, "why": why.get(w, w)}
                          for t, p, w in self.node.forgotten()],
            "age_p50": ns["age_p50_periods"] * self.period if n_age else None,
            "age_p99": ns["age_p99_periods"] * self.period if n_age else None,
            "age_samples": n_age,
            # ages in whole control periods (stamps are tick times): {periods: count}, so that
            # percentiles over many robots can be pooled exactly
            "age_periods": dict(ns["age_periods"]),
            "leader": {"outliers": ns["leader_outliers"], "updates": ns["leader_updates"]},
            "status_flags": int(self.flags),
            # control ticks at which the safety filter changed the command at one sub-step at
            # least / found none admissible (docs/metrics.md); 0 without [safety]
            "safety": {"active": self.safety_active, "infeasible": self.safety_infeasible},
        }


def safety_totals(robot_stats: Iterable[dict]) -> dict:
    """The run statistics' safety keys (:data:`SAFETY_KEYS`) from robots' statistics
    (:meth:`RobotRuntime.stats`, or a swarm agent's statistics file): the totals and
    ``safety_by_robot`` {id: {"active", "infeasible"}}, summed over a robot's incarnations
    (a restart is the same robot). Entries without a well-formed ``safety`` count nothing;
    none at all with one: {} (the keys stay unknown, metrics.json's null)."""
    by: dict[int, dict[str, int]] = {}
    for s in robot_stats:
        c = s.get("safety") if isinstance(s, dict) else None
        rid = s.get("id") if isinstance(s, dict) else None
        if not isinstance(c, dict) or type(rid) is not int:
            continue
        d = by.setdefault(rid, {"active": 0, "infeasible": 0})
        for k in ("active", "infeasible"):
            v = c.get(k)
            if type(v) is int and v >= 0:
                d[k] += v
    if not by:
        return {}
    by = dict(sorted(by.items()))
    return {"safety_active_steps": sum(d["active"] for d in by.values()),
            "safety_infeasible_steps": sum(d["infeasible"] for d in by.values()),
            "safety_by_robot": by}
