"""The deterministic one-process simulator: a scenario driven through the core's stepper.

All control forces are computed by the C++ core (``ringleader._core.World``); this module only
builds the world from a :class:`~ringleader.scenario.Scenario`, runs it from event to event, and
collects the samples into a :class:`~ringleader.results.Trajectory`.

Time is counted in integer steps of ``dt`` (t = k dt), so runs are reproducible to the bit.
An event at time t acts at step round(t / dt), just after the sample of that instant (so the
row at the event time still shows the world before the event).
"""

from __future__ import annotations

import time as _time
from typing import Any, Callable, Optional, Protocol

import numpy as np

from ..scenario.errors import ScenarioError
from ..results import SimResult, Trajectory
from ..events import EventHandler, Timeline, dispatch
from ..scenario import ACTIONS, Scenario

#: The core runs at most about this many robot-pair steps per call, so that ``stop`` is asked
#: at least every few milliseconds of compute (a whole 120 s mission of 4 robots is one call).
CHUNK_PAIR_STEPS = 4_000_000
#: ``progress`` is called about this many times over a mission (every 1 % of it), never per step,
#: and at most once per this many robot-pair steps (about 10 ms of the core's compute here: a
#: call splits the core's stepping, about 30 us of Python per split), so that a short run is not
#: slowed by its bar (Scenario 3, 1.9e6 pair steps, has 2 calls and the end's).
PROGRESS_CALLS = 100
PROGRESS_PAIR_STEPS = 1_000_000

#: With a ``sink``, the core's stepping is split at least every this many samples, so that
#: whoever writes them (run.mcap's child) has work while the run goes on (Scenario 3: 13 parts).
SINK_SAMPLES = 1000

#: ``progress(t, t_end)``: the mission time reached and the mission's end, s.
Progress = Callable[[float, float], None]


class RecordSink(Protocol):
    """What :func:`simulate` hands the samples to as it records them (``sink``; run.mcap's
    child, report/output.py's McapWorker): ``samples`` with each part's rows as the trajectory
    will hold them (t, id and the columns x, y, vx, vy, status, and a unicycle's theta, v,
    omega), in time order, and ``event`` with each event applied, as ``SimResult.events`` will
    hold it, after the samples up to its time."""

    def samples(self, t: np.ndarray, ids: np.ndarray, data: np.ndarray) -> None: ...

    def event(self, e: dict[str, Any]) -> None: ...

__all__ = ["CENTRAL_ACTIONS", "PROGRESS_CALLS", "PROGRESS_PAIR_STEPS", "Progress", "RecordSink",
           "SINK_SAMPLES", "SimResult", "build_world", "simulate"]


def _code(e) -> list[tuple[int, float]]:
    return [(int(op), float(arg)) for op, arg in e.code]


def build_world(scn: Scenario, dt: float, *, single: bool = False):
    """A core World (double, or float with single=True) holding the scenario's initial state."""
    from .. import _core

    cls = _core.WorldF32 if single else _core.World
    av = scn.avoidance
    lead = scn.leader
    world = cls(
        mass=scn.robot.mass,
        damping=scn.robot.damping,
        kd=scn.robot.kd,
        alpha=scn.formation.radius if scn.formation else 1.0,
        kr=scn.formation.kr if scn.formation else 0.0,
        max_force=scn.robot.max_force or 0.0,
        ra=av.ra if av else 1.0,
        tau=av.tau if av else 4.0,
        kp=av.kp if av else 0.0,
        field=av.field if av else "rotational",
        has_leader=lead is not None,
        leader_fixed=bool(lead.fixed) if lead else False,
        leader_force=[_code(lead.force[0]), _code(lead.force[1])] if lead else None,
        dt=dt,
        robot=scn.core_robot(),
    )
    if lead is not None:
        world.set_leader(lead.position, lead.velocity)
    for ob in scn.obstacles:
        if ob.polygon is not None:
            world.add_polygon([list(v) for v in ob.polygon])
        else:
            world.add_obstacle(ob.center, ob.half_size)
    for r in scn.robots:
        force = [_code(r.force[0]), _code(r.force[1])] if r.force is not None else None
        world.add_robot(r.id, r.position, r.velocity, r.charge, r.ks, force, r.heading)
    # [run] knowledge = "held": the others' states of the previous step, as the robot nodes know
    # them over an ideal network with control period dt (docs/design.md, "Held knowledge").
    world.set_held_knowledge(1 if getattr(scn.run, "knowledge", "fresh") == "held" else 0)
    world.reset_stats()
    return world


class _CentralEvents(EventHandler):
    """What the centralized stepper can do (it models no network and no processes)."""

    def __init__(self, world, formation) -> None:
        self.world = world
        self.formation = formation

    def on_freeze(self, ev, t: float) -> None:
        self.world.freeze_robot(ev.robot)

    def on_kill(self, ev, t: float) -> None:
        self.world.remove_robot(ev.robot)

    def on_add(self, ev, t: float) -> None:
        f = self.formation
        self.world.add_robot(ev.robot, ev.position, (0.0, 0.0), f.charge if f else 0.0,
                             f.ks if f else 0.0, None, 0.0)


#: What the centralized stepper can do (it models no network and no processes).
CENTRAL_ACTIONS = tuple(a for a in ACTIONS if _CentralEvents.handles(a))


class _Collector:
    """Accumulates (times, ids, samples) chunks and builds one sorted Trajectory."""

    def __init__(self, columns: int = 5) -> None:
        self.t: list[np.ndarray] = []
        self.ids: list[np.ndarray] = []
        self.data: list[np.ndarray] = []
        self.columns = columns  # 5, or 8 with a unicycle's theta, v, omega

    def add(self, times: np.ndarray, ids: np.ndarray, samples: np.ndarray,
            sink: Optional[RecordSink] = None) -> None:
        if times.size == 0:
            return
        order = np.argsort(ids, kind="stable")
        nb = ids.size
        self.t.append(np.repeat(times, nb))
        self.ids.append(np.tile(ids[order], times.size))
        self.data.append(samples[:, order, :].reshape(-1, self.columns))
        if sink is not None:
            sink.samples(self.t[-1], self.ids[-1], self.data[-1])

    def trajectory(self) -> Trajectory:
        d = np.concatenate(self.data) if self.data else np.zeros((0, self.columns))
        return Trajectory(
            t=np.concatenate(self.t) if self.t else np.zeros(0),
            ids=np.concatenate(self.ids) if self.ids else np.zeros(0, np.int64),
            pos=d[:, 0:2],
            vel=d[:, 2:4],
            status=d[:, 4].astype(np.int8),
            pose=d[:, 5:8] if self.columns == 8 else None,
        )


def simulate(scn: Scenario, *, t_end: float | None = None, dt: float | None = None,
             single: bool = False, stop: Optional[Callable[[], bool]] = None,
             progress: Optional[Progress] = None,
             sink: Optional[RecordSink] = None) -> SimResult:
    """Run the scenario to t_end (default scn.run.t_end) with step dt (default scn.run.dt).

    ``stop``: asked between chunks of the core's stepping, each ending on a sample; when it
    returns True the run ends there and returns what it recorded (``interrupted`` True, t_end
    the last sample's time): a signal handler sets it (``ringleader simulate``). Splitting the
    stepping changes nothing of the numbers (the core samples by its absolute step count). The
    network mode asks it before every control tick.

    ``progress(t, t_end)``: called with the mission time reached about every 1 % of the mission
    (:data:`PROGRESS_CALLS` times, at most once per :data:`PROGRESS_PAIR_STEPS` of compute; the
    core's stepping is split there, which changes no number) and once at the end, with the time
    reached (a progress bar: ``ringleader simulate`` on a terminal).

    ``sink`` (the centralized stepper only; the network mode hands it nothing): given the samples
    as they are recorded, at least every :data:`SINK_SAMPLES` samples, and each event applied
    (:class:`RecordSink`), so that run.mcap is written while the run goes on.

    With a ``[network]`` section, the network mode (:mod:`ringleader.sim.netsim`): control period,
    sample-and-hold knowledge and impairments, as ``ringleader swarm`` runs it. Without, the
    centralized stepper: every robot knows every other exactly, at every step, or with
    ``[run] knowledge = "held"`` as of the previous step (the network mode's ideal network)."""
    if t_end is not None or dt is not None:
        scn = scn.with_run(t_end=t_end, dt=dt)
    if getattr(scn, "network", None) is not None and not single:
        from .netsim import simulate_network

        return simulate_network(scn, stop=stop, progress=progress)
    dt = scn.run.dt
    t_end = scn.run.t_end
    n_total = int(round(t_end / dt))
    every = max(1, int(round(scn.run.sample / dt)))
    # with a progress callback, the core is called at least every 1 % of the mission (whole
    # samples: the stepping ends on one), unless that is less than PROGRESS_PAIR_STEPS
    report = n_total // PROGRESS_CALLS if progress else None
    for i, ev in enumerate(scn.events):
        if not _CentralEvents.handles(ev.action):
            raise ScenarioError(scn.path, f"events[{i}].action",
                                f"'{ev.action}' needs the network simulation (add a [network] "
                                f"section): the centralized stepper supports "
                                f"{', '.join(CENTRAL_ACTIONS)} only")
    wall0 = _time.perf_counter()
    world = build_world(scn, dt, single=single)
    col = _Collector(world.columns)
    col.add(np.array([0.0]), world.ids(), world.snapshot()[None, :, :], sink)
    applied: list[dict[str, Any]] = []
    formation = scn.formation

    stopped = False

    def advance(to_step: int) -> None:
        nonlocal stopped
        while world.steps < to_step and not stopped:
            s0 = world.steps
            nb = max(1, len(world.ids()))
            chunk = every * max(1, (CHUNK_PAIR_STEPS // (nb * nb)) // every)
            if report is not None:
                chunk = min(chunk, every * max(1, max(report, PROGRESS_PAIR_STEPS // (nb * nb))
                                               // every))
            if sink is not None:
                chunk = min(chunk, every * SINK_SAMPLES)
            end = min(to_step, (s0 // every) * every + chunk)  # ends on a sample (or to_step)
            ids = world.ids()
            samples = world.run(end - s0, every)
            first = (s0 // every + 1) * every
            steps = np.arange(first, end + 1, every, dtype=np.int64)
            col.add(steps * dt, ids, samples, sink)
            if progress is not None and end < n_total:
                progress(end * dt, t_end)
            if stop is not None and end < n_total and stop():
                stopped = True

    handler = _CentralEvents(world, formation)
    timeline = Timeline.of(scn)
    while (ev := timeline.pop()) is not None:
        k = min(n_total, int(round(ev.t / dt)))
        advance(k)
        if stopped:
            break
        dispatch(handler, ev, k * dt)
        applied.append({"t": k * dt, "action": ev.action, "robot": ev.robot})
        if sink is not None:
            sink.event(applied[-1])
    advance(n_total)
    stats = world.stats()
    traj = col.trajectory()
    reached = float(traj.times()[-1]) if stopped else n_total * dt
    if progress is not None:
        progress(reached, t_end)
    return SimResult(scenario=scn, traj=traj, stats=stats, dt=dt, t_end=reached,
                     events=applied, wall_s=_time.perf_counter() - wall0, interrupted=stopped)
