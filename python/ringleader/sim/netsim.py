"""``simulate``'s network mode: every robot's :class:`~ringleader.sim.runtime.RobotRuntime` in one
process, ticking in lockstep at the control period, exchanging the same binary messages through
the same seeded receive paths as ``ringleader swarm`` does over Zenoh. Deterministic: the same file
gives the same bytes. Used when the scenario has a ``[network]`` section.

Clock skew: a robot whose clock is off by s lives its whole mission s early (as a real process
ticking on its own clock does: its tick k happens at true time k * period - s, its copy of the
leader runs s ahead). Here s is rounded to whole control periods (m = round(s / period) ticks);
``ringleader swarm`` applies it exactly.

Per control tick k (true mission time t = k * period): events due are applied; every running robot
ticks (its robot node, ``_core.Node``: knowledge, leader agreement, its state message, integration
to t + period); the tick's messages are in flight until the next tick, where, after that tick's
events, they go to every robot that was there to hear them, in one call per receiver (the node
decodes and checks them in C++; a receiver with impairments takes them through its seeded receive
path at their send time), so with no impairment a robot uses its peers' tick-k states at tick
k + 1 -- what happens over a real network too, where all robots wake at the same instant. Presence: a killed robot's
token is gone at once (its peers forget it at the same tick); a stopped one is only noticed by the
silent timeout; a partition hides messages, not tokens, in this model.

The trajectory is built, as the orchestrator builds it, from every message said
(``report.trajectory.trajectory_from_messages``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time as _time
from typing import Callable, Optional

from ..events import EventHandler, Timeline, dispatch
from ..report.trajectory import pose_rows, sampled_stats, trajectory_from_messages
from ..results import SimResult
from .runtime import NetworkModel, RobotRuntime, network_of, safety_totals
from ..scenario import Scenario
from ..transport import codec

__all__ = ["simulate_network"]


def simulate_network(scn: Scenario, *, cli: Optional[dict] = None, seed: Optional[int] = None,
                     stop: Optional[Callable[[], bool]] = None,
                     progress: Optional[Callable[[float, float], None]] = None) -> SimResult:
    """Run the scenario's robots as network runtimes in one process; returns a SimResult
    (``runtime`` "network") whose ``network`` holds the per-robot statistics.

    ``stop``: asked before every control tick after the first; when it returns True the run
    ends there and returns what it recorded up to the tick before (``interrupted`` True, t_end
    the last sample's time): ``ringleader simulate``'s signal handler sets it, as for the
    centralized stepper. Asking changes nothing of the numbers. ``progress(t, t_end)``: called
    with the mission time reached every 1 % of the mission's ticks and once at the end (as
    ``sim.central.simulate`` calls it)."""
    net = network_of(scn)
    period = net.control_period
    model = NetworkModel.from_scenario(scn, cli, seed)
    ids = sorted({r.id for r in scn.robots} | {e.robot for e in scn.events if e.action == "add"})
    n_ticks = int(round(scn.run.t_end / period))
    wall0 = _time.perf_counter()
    inc: dict[int, int] = {}
    robots: dict[int, RobotRuntime] = {}
    stopped: set = set()
    records: dict[int, list] = {}
    # unicycles: the trajectory shows the axle centre (records), the whole-run figures are of
    # the controlled (look-ahead) points (ctl_records, as the centralized stepper measures them),
    # and poses[id] the (t, theta, v, omega) of each row
    unicycle = scn.robot.unicycle
    ctl_records: dict[int, list] = {}
    poses: dict[int, list] = {}
    presence: list = []
    events_done: list = []
    finished: list = []

    def start(rid, pos, vel, joining, heading=None):
        inc[rid] = inc.get(rid, 0) + 1
        robots[rid] = RobotRuntime(scn, rid, position=pos, velocity=vel, incarnation=inc[rid],
                                   impairments=model.config_for(rid, ids), joining=joining,
                                   heading=heading)

    def gone(rid, t):
        rt = robots.pop(rid)
        stopped.discard(rid)
        finished.append(rt.stats(t))
        presence.append((t, rid, False))
        for other in robots.values():
            other.presence(rid, False, own(other.id, t))

    shift = {rid: int(round(net.skew_of(rid) / period)) for rid in ids}

    def own(rid, t):  # robot rid's clock at true time t (whole periods)
        return t + shift.get(rid, 0) * period

    for r in scn.robots:
        start(r.id, r.position, r.velocity, False)
        for j in range(shift[r.id]):  # a clock ahead: its mission began m ticks before ours
            robots[r.id].tick(j * period)

    class NetEvents(EventHandler):  # an event at tick time t, on the robots of this run
        def on_kill(self, ev, t):
            if ev.robot in robots:
                gone(ev.robot, t)

        def on_freeze(self, ev, t):
            if ev.robot in robots:
                robots[ev.robot].control({"cmd": ev.action}, t)

        on_unfreeze = on_freeze

        def on_stop(self, ev, t):
            if ev.robot in robots:
                stopped.add(ev.robot)

        def on_resume(self, ev, t):
            if ev.robot in robots:
                stopped.discard(ev.robot)
                robots[ev.robot].stand_still()

        def on_add(self, ev, t):
            start(ev.robot, ev.position, (0.0, 0.0), True, 0.0)
            presence.append((t, ev.robot, True))

        def on_restart(self, ev, t):
            rt = robots.get(ev.robot)
            if rt is None:
                return
            s = rt.pose if rt.unicycle else rt.state4  # (a unicycle restarts at its axle)
            pos = ev.position if ev.position is not None else (float(s[0]), float(s[1]))
            gone(ev.robot, t)
            start(ev.robot, pos, (0.0, 0.0), True, float(s[2]) if rt.unicycle else 0.0)
            presence.append((t, ev.robot, True))

        def on_partition(self, ev, t):
            for o in robots.values():
                o.control({"cmd": "partition", "groups": [list(g) for g in ev.groups],
                           "oneway": bool(ev.oneway)}, t)

        def on_heal(self, ev, t):
            for o in robots.values():
                o.control({"cmd": "heal"}, t)

        def on_impair(self, ev, t):
            model.apply_impair(ev)
            for rid, o in robots.items():
                o.control({"cmd": "impair", "spec": model.config_for(rid, ids).to_dict()}, t)

    handler = NetEvents()
    timeline = Timeline.of(scn)
    said: list = []
    heard_by: list = []
    unusable: dict[int, int] = {}  # robot -> its messages the codec refused
    last = n_ticks  # the last tick run
    report = max(1, n_ticks // 100) if progress is not None else 0
    for k in range(n_ticks + 1):
        if k and stop is not None and stop():
            last = k - 1
            break
        if report and k and k % report == 0 and k < n_ticks:
            progress(k * period, scn.run.t_end)
        t = k * period
        while (ev := timeline.pop_due(t, 1e-9)) is not None:
            events_done.append({"t": t, "action": ev.action, "robot": ev.robot})
            dispatch(handler, ev, t)
        # Last tick's messages, in flight until now (so an event of this tick, a kill, comes
        # first): to every robot that was there to hear them, one call each (the node skips its
        # own); an impaired receiver takes them through its receive path at their send time.
        for o in heard_by:
            if robots.get(o.id) is o:
                o.take_in([], said, own(o.id, t if o.rx.transparent else t - period))
        said = []
        for rid in sorted(robots):
            if rid in stopped or own(rid, t) < -1e-9:  # stopped, or its clock not at 0 yet
                continue
            rt = robots[rid]
            pose = rt.pose if unicycle else None  # (the state the message says: before the advance)
            payload = rt.tick(own(rid, t), advance=k < n_ticks)
            said.append((rid, payload))
            # the observer's row: what this message says (state at t, before the advance); a
            # message the codec refuses (a state driven non-finite) is heard by nobody
            row = _row(t, payload)
            if row is None:
                unusable[rid] = unusable.get(rid, 0) + 1
            elif pose is None:
                records.setdefault(rid, []).append(row)
            else:
                ctl_records.setdefault(rid, []).append(row)
                x, y, th, v, om = pose
                records.setdefault(rid, []).append(
                    (row[0], x, y, v * math.cos(th), v * math.sin(th)) + row[5:])
                poses.setdefault(rid, []).append((row[0], th, v, om))
        heard_by = list(robots.values())
    interrupted = last < n_ticks
    for rid in list(robots):
        finished.append(robots[rid].stats(last * period))
    build = functools.partial(trajectory_from_messages, sample=max(scn.run.sample,
                                                                   net.control_period),
                              t_end=last * period if interrupted else scn.run.t_end,
                              silent_timeout=net.silent_timeout,
                              has_leader=scn.leader is not None)
    traj, spread = build(records, presence)
    if unicycle:
        stats = sampled_stats(build(ctl_records, presence)[0], scn)
        traj = dataclasses.replace(traj, pose=pose_rows(traj, poses))
    else:
        stats = sampled_stats(traj, scn)
    # the safety filter's counts: each robot's control ticks with the flag, every incarnation
    # (a killed robot's too), summed (docs/metrics.md)
    stats.update(safety_totals(finished))
    reached = float(traj.times()[-1]) if interrupted else n_ticks * period
    if progress is not None:
        progress(reached, scn.run.t_end)
    return SimResult(scenario=scn, traj=traj, stats=stats, dt=scn.run.dt,
                     t_end=reached, events=events_done, interrupted=interrupted,
                     wall_s=_time.perf_counter() - wall0, runtime="network",
                     network={"robots": finished, "leader_copy_spread": spread,
                              "unusable_messages": {str(k): v
                                                    for k, v in sorted(unusable.items())}})


def _row(t: float, payload: bytes) -> Optional[tuple]:
    s = codec.decode(payload)
    if type(s) is not codec.State:
        return None
    return (t, s.x, s.y, s.vx, s.vy, s.status, s.lx, s.ly, s.lvx, s.lvy, s.incarnation, s.seq, 0.0)
