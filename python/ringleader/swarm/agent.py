"""``ringleader agent``: one robot, as its own OS process, over Zenoh.

    ringleader agent --scenario FILE --id K --swarm NAME --listen tcp/127.0.0.1:PORT
                     [--connect EP ...] [--t0 EPOCH] [--speed X] [--incarnation N]
                     [--position X,Y] [--heading RAD] [--joining] [--stats-out FILE]
                     [impairment flags]
                     [--secure DIR] [--zenoh-config FILE]
    ringleader agent --standby      (a warm interpreter: reads the arguments above, as one JSON
                                     list, from stdin; the orchestrator's add and restart)

It integrates its own dynamics with the core every physics sub-step (its own state is always
fresh) and runs the same per-robot controller as ``simulate``; what it knows of the others comes
only from Zenoh messages, through its seeded receive path (docs/protocol.md). It exits by itself
at the end of the mission (``run.t_end`` of the scenario, on its own clock), so no robot outlives
its mission even if the orchestrator is gone.

Mission time: t = (time.time() - t0) * speed + skew, with t0 the wall-clock instant of t = 0,
given by --t0 or by the orchestrator's ``start`` command. Control ticks every
``network.control_period`` of mission time. A process that was hung (SIGSTOP) for more than a few
ticks and half a second does not replay them on resume: the robot stood still meanwhile and goes
on from now. Shorter delays (a busy machine) are caught up tick by tick.

Exit status: 0 at the end of the mission or when told to leave; 2 bad input; 1 an internal error.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

from ..scenario.errors import OneLineParser, ScenarioError

__all__ = ["main", "add_impairment_flags", "impairment_overrides"]

EXIT_BAD_INPUT = 2
HANG_WALL_S = 0.5  # later than this (wall seconds, and > 5 ticks): we were hung (SIGSTOP)
HANG_TICKS = 5
RELAY_TIMEOUT_S = 2.0  # wall seconds without a relay batch: subscribe to the robots directly
RELAY_SWITCH_S = 0.25  # wall seconds without a batch from our relay: take the next relay's
# Catching up in step (docs/design.md). A catch-up starts with a tick more than CATCH_UP_START
# periods late (a stall: the herd of robots waking together makes ticks a few ms late at 64 and
# more, which is not one) and lasts until a tick is on time again (at most CATCH_UP_LATE periods
# late). During it, a late tick waits, at most CATCH_UP_WAIT periods of wall time, until no peer
# that keeps up (last state at most CATCH_UP_WINDOW periods old) is more than CATCH_UP_AGE
# periods behind, so that a robot replaying missed ticks does not run ahead on its peers' states
# from before the stall. A wait that runs out means the peers could not catch up (their messages
# are slow, not they: an overloaded machine or network): no more waiting in this catch-up. A tick
# more than CATCH_UP_MAX_LATE periods late does not wait either (catching up comes first).
CATCH_UP_AGE = 2
CATCH_UP_WINDOW = 5
CATCH_UP_START = 1.0
CATCH_UP_LATE = 0.05
CATCH_UP_WAIT = 3.0
CATCH_UP_MAX_LATE = 10.0
ORCHESTRATOR_GRACE_S = 30.0  # an orchestrator gone this long before the start: leave
MAX_DELAY_S = 86400.0  # a day: the bound on delays and start times (codec.check_control's)
MIN_SPEED, MAX_SPEED = 1e-3, 1e3  # mission seconds per wall second


_NONE: list = []  # no batches or no direct states this tick (never appended to)


class _Leave(Exception):
    pass


def add_impairment_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("impairments (override the scenario's [network] defaults)")
    g.add_argument("--loss", help="Bernoulli loss probability per message, e.g. 0.3")
    g.add_argument("--latency", help="latency, mission time, e.g. 50ms")
    g.add_argument("--jitter", help="jitter on top of latency, e.g. 10ms")
    g.add_argument("--duplicate", help="duplication probability")
    g.add_argument("--reorder", help="reordering probability")
    g.add_argument("--burst", help="Gilbert-Elliott loss: P_ENTER,P_EXIT[,LOSS_BAD]")
    g.add_argument("--seed", type=int, help="seed of every link's random stream")


def impairment_overrides(args) -> tuple[dict, Optional[int]]:
    """The impairment flags as LinkSpecCfg field overrides (ValueError with the flag named)."""
    from ..scenario import BurstCfg
    from ..transport.impair import parse_duration, parse_probability

    out: dict = {}
    for name, conv in (("loss", parse_probability), ("duplicate", parse_probability),
                       ("reorder", parse_probability), ("latency", parse_duration),
                       ("jitter", parse_duration)):
        v = getattr(args, name, None)
        if v is None:
            continue
        try:
            out[name] = conv(v)
        except ValueError as e:
            raise ValueError(f"--{name}: {e}") from None
        if name in ("latency", "jitter") and out[name] > MAX_DELAY_S:
            # (what an agent accepts in an impair message too: codec.check_control)
            raise ValueError(f"--{name}: at most one day ({MAX_DELAY_S:g} s), got {v!r}")
    if getattr(args, "burst", None):
        try:
            parts = [parse_probability(x) for x in args.burst.split(",")]
            if len(parts) not in (2, 3) or parts[0] <= 0 or parts[1] <= 0:
                raise ValueError("expected P_ENTER,P_EXIT[,LOSS_BAD] with P_ENTER, P_EXIT > 0")
        except ValueError as e:
            raise ValueError(f"--burst: {e}") from None
        out["burst"] = BurstCfg(parts[0], parts[1], parts[2] if len(parts) == 3 else 1.0, 0.0)
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed < 2 ** 63:
        raise ValueError("--seed: must be 0 <= seed < 2^63")
    return out, seed


def _pair(s: str, flag: str) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in s.split(","))
    except ValueError:
        raise ValueError(f"{flag}: expected X,Y, got {s!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{flag}: not finite: {s!r}")
    return a, b


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="ringleader agent", description="one robot process")
    p.add_argument("--scenario", required=True)
    p.add_argument("--id", type=int, required=True)
    p.add_argument("--swarm", required=True, help="swarm name (the key-expression prefix)")
    p.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on")
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to")
    p.add_argument("--mode", default="peer", choices=["peer", "client"])
    p.add_argument("--lease-ms", type=int, default=1000)
    p.add_argument("--t0", type=float, help="wall-clock time (s since epoch) of mission t = 0")
    p.add_argument("--start-timeout", type=float, default=60.0,
                   help="wall seconds to wait for the orchestrator's start (without --t0)")
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--incarnation", type=int)
    p.add_argument("--position", help="X,Y: start here at rest (add, restart)")
    p.add_argument("--heading", type=float,
                   help="RAD: a unicycle's heading at the start (restart: where it was "
                   "heading); default the scenario's [[robots]] heading, 0 for an added robot")
    p.add_argument("--joining", action="store_true",
                   help="join a running mission: adopt the leader copies heard first")
    p.add_argument("--stats-out", help="write this robot's network statistics (JSON) at exit")
    p.add_argument("--relayed", action="store_true",
                   help="take the others' states from relay batches (ringleader relay); "
                   "subscribe to them directly only while no relay is heard")
    p.add_argument("--relays", type=int, default=0,
                   help="with --relayed: the relays are 1..K; take one relay's batches at a time "
                   "(robot r starts with ((r - 1) mod K) + 1) and move to the next one when it "
                   "is silent for 0.25 s (default 0: every relay's batches)")
    p.add_argument("--catch-up", choices=["in-step", "free"], default="in-step",
                   help="how a robot behind its schedule (a stalled machine) runs its missed "
                   "ticks: in-step (default) waits before each, at most "
                   f"{CATCH_UP_WAIT:g} periods of wall time, for the peers more than "
                   f"{CATCH_UP_AGE} periods behind that are still keeping up; free runs them back "
                   "to back on what it holds. Only with an unimpaired receive path and no clock "
                   "skew (else free); docs/design.md")
    p.add_argument("--nice", type=int, default=0,
                   help="add this to the process's niceness first (0..19; the orchestrator uses "
                   "it so that shared processes are not starved while the robots tick)")
    add_impairment_flags(p)
    from .keys import add_security_flags

    add_security_flags(p)  # --secure DIR (this robot's certificate: DIR/robot-K.pem), --zenoh-config
    return p


def _standby() -> Optional[list]:
    """``ringleader agent --standby``: a warm interpreter for an ``add`` or ``restart`` event.
    Imports everything a robot needs (the slow part of starting a Python robot: about 0.3 s idle,
    seconds on a loaded machine), then waits for its real command line: one JSON list of strings
    on stdin. End of file (the orchestrator is gone, or did not need it) means leave quietly."""
    import numpy  # noqa: F401
    import zenoh  # noqa: F401

    from .. import _core, scenario  # noqa: F401
    from ..sim import runtime  # noqa: F401
    from ..transport import codec, impair, knowledge, zenoh_link  # noqa: F401

    line = sys.stdin.readline()
    if not line.strip():
        return None
    try:
        argv = json.loads(line)
    except ValueError:
        argv = None
    if not (isinstance(argv, list) and all(isinstance(a, str) for a in argv)):
        raise ValueError("--standby: expected one JSON list of strings on stdin, got "
                         f"{line[:80]!r}")
    return argv


def main(argv: Optional[Sequence[str]] = None) -> int:
    from .lifeline import hold_on

    hold_on()  # (started by an orchestrator: die with it)
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--standby"] and (len(argv) == 1 or (len(argv) == 3 and argv[1] == "--swarm")):
        # (--swarm NAME only names the swarm in the process list, for ps and pkill)
        try:
            got = _standby()
        except ValueError as e:
            print(f"ringleader agent: {e}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if got is None:
            return 0
        argv = got
    p = _parser()
    args = p.parse_args(argv)
    from ..transport.zenoh_link import SessionError

    try:
        return _run(args)
    except ScenarioError as e:
        print(f"ringleader agent {args.id}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ValueError as e:
        print(f"ringleader agent {args.id}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SessionError as e:  # the network refused (no router there, a port in use)
        print(f"ringleader agent {args.id}: {e}", file=sys.stderr)
        return 1


def _run(args) -> int:
    from ..report.metrics import LogHistogram
    from ..sim.runtime import NetworkModel, RobotRuntime, mission_ids, network_of
    from ..scenario import load_scenario
    from ..transport import codec
    from ..transport.zenoh_link import LinkConfig, SwarmLink

    if not 0 <= args.nice <= 19:
        raise ValueError("--nice: must be 0..19")
    if args.nice:
        os.nice(args.nice)
    scn = load_scenario(args.scenario)
    if not (MIN_SPEED <= args.speed <= MAX_SPEED):
        raise ValueError(f"--speed: must be {MIN_SPEED:g}..{MAX_SPEED:g}, got {args.speed!r}")
    if args.t0 is not None and not (math.isfinite(args.t0)
                                    and abs(args.t0 - time.time()) <= MAX_DELAY_S):
        # the rule of a start command (codec.check_control): within a day of our clock
        raise ValueError(f"--t0: must be within one day of this machine's clock, got {args.t0!r}")
    if not (0 < args.start_timeout <= MAX_DELAY_S):
        raise ValueError("--start-timeout: must be > 0 and at most one day")
    ids = {r.id for r in scn.robots} | {e.robot for e in scn.events if e.action == "add"}
    if args.id not in ids:
        raise ValueError(f"--id: robot {args.id} is not in {args.scenario}")
    spec = next((r for r in scn.robots if r.id == args.id), None)
    if args.position is not None:
        pos, vel = _pair(args.position, "--position"), (0.0, 0.0)
    elif spec is not None:
        pos, vel = spec.position, spec.velocity
    else:
        ev = next(e for e in scn.events if e.action == "add" and e.robot == args.id)
        pos, vel = ev.position, (0.0, 0.0)
    if args.heading is not None and not (scn.robot.unicycle and math.isfinite(args.heading)):
        raise ValueError("--heading: a finite number of radians, for a unicycle only "
                         f'(robot.model = "unicycle"), got {args.heading!r}')
    cli, seed = impairment_overrides(args)
    model = NetworkModel.from_scenario(scn, cli, seed)
    net = network_of(scn)
    skew = net.skew_of(args.id)
    incarnation = args.incarnation if args.incarnation is not None else codec.default_incarnation()
    rt = RobotRuntime(scn, args.id, position=pos, velocity=vel, incarnation=incarnation,
                      impairments=model.config_for(args.id, sorted(ids)), joining=args.joining,
                      stamp_slack=HANG_WALL_S * args.speed,  # says v2 if a unicycle, else v1
                      heading=args.heading)

    # where it starts (a unicycle: axle x, y, heading; a point mass: x, y), for its statistics
    start_pose = list(rt.pose[:3]) if rt.unicycle else list(rt.state4[:2])

    def on_term(signum, frame):
        raise _Leave()

    rt.stats(0.0)  # load what the statistics at exit need (numpy.ma, ...) now, not then
    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, on_term)
    period = rt.period
    t_end = scn.run.t_end
    from ..transport.security import robot_name
    from .keys import security_of

    link = SwarmLink(args.swarm, args.id,
                     LinkConfig(listen=args.listen if args.mode != "client" else [],
                                connect=args.connect, mode=args.mode,
                                lease_ms=args.lease_ms,
                                security=security_of(args, robot_name(args.id)),
                                user_config=args.zenoh_config), relayed=args.relayed,
                     relays=args.relays if args.relays > 0 else 0,
                     senders=mission_ids(scn))  # state/<id> for these only: docs/protocol.md
    from ..live.links import LinksPublisher

    links = LinksPublisher(link, args.id, incarnation)  # per-sender counts: "Link counts"
    lateness = LogHistogram(lo=1e-6, hi=3600.0, per_decade=100)  # wall s; fixed memory
    stats: dict = {"ticks": 0, "late_ticks": 0, "hangs": 0, "bad_control": 0,
                   "batches": 0, "bad_batches": 0, "direct_ticks": 0, "relay_switches": 0,
                   "in_step_waits": 0, "in_step_timeouts": 0, "in_step_wait_s": 0.0}
    # Waiting makes sense only when every state a peer sends comes at once: no impairment
    # (checked each tick: impair and partition events change it) and no skewed clock (whose
    # stamps would read as behind).
    in_step = args.catch_up == "in-step" and not any(v for _, v in net.skew)
    max_age = (CATCH_UP_AGE + 0.5) * period  # stamps lie on the tick grid: "more than two
    window = (CATCH_UP_WINDOW + 0.5) * period  # periods" is three or more
    catching_up = may_wait = False  # in a catch-up; waits still allowed in it

    # The loop below runs 50 times a second in each of up to ~100 processes sharing two cores,
    # each woken with cold caches: it looks things up once here (bound methods, the queues),
    # counts in locals (written into stats at the end) and skips calls that have nothing to do
    # (docs/performance.md "Robot tick CPU").
    relayed = args.relayed
    drain_batches, drain_states = link.drain_batches, link.drain_states
    rt_take, rt_tick, publish = rt.take_in, rt.tick, link.publish_state
    pres_q, ctl_q = link.presence_queue, link.control_queue
    lateness_add = lateness.add
    clock, sleep = time.time, time.sleep
    direct = link.direct  # the direct subscription declared (always, unless relayed)
    n_ticks = n_late = n_batches = n_bad = n_direct = 0

    def take_in(t_tick: float) -> int:
        """Hand every relay batch and state message that arrived to the runtime; the batches."""
        nonlocal n_batches, n_bad
        nb, bad = rt_take(drain_batches() if relayed else _NONE,
                          drain_states() if direct else _NONE, t_tick)
        n_batches += nb
        n_bad += bad
        return nb

    last_batch = last_switch = None
    worst: dict = {}  # mission second -> worst tick lateness (wall s) in it
    now = 0.0
    try:
        t0 = args.t0
        deadline = time.time() + args.start_timeout
        gone_since = None
        while t0 is None:  # wait for the orchestrator's start (a deadline, not a blind sleep)
            for up in link.orchestrator_changes():
                gone_since = None if up else (gone_since or time.time())
            if gone_since is not None and time.time() - gone_since > ORCHESTRATOR_GRACE_S:
                # it died before the start (a busy machine can flap a link: hence the grace)
                print(f"ringleader agent {args.id}: the orchestrator is gone before the start; "
                      "leaving", file=sys.stderr)
                return 0
            for raw in link.drain_control():
                msg = codec.decode_control(raw)
                if (msg and msg.get("cmd") == "start"
                        and codec.check_control(msg, now_wall=time.time()) is None):
                    t0 = float(msg["t0"])
            if t0 is None:
                if time.time() > deadline:
                    print(f"ringleader agent {args.id}: no start within {args.start_timeout} s",
                          file=sys.stderr)
                    return 1
                # The orchestrator announces t0 at least a second ahead: a 20 ms poll is in time,
                # and 64 robots polling every 5 ms kept both cores busy before the start.
                time.sleep(0.02)
        speed = args.speed
        # Everything built so far (modules, the scenario, the session) lives to the end: move it
        # out of the collector's reach, so that a collection during the mission does not walk
        # it (and robots allocate alike, tick for tick: their collections come in step).
        gc.collect()
        gc.freeze()
        own_now = lambda: (time.time() - t0) * speed + skew  # noqa: E731
        k = max(0, math.ceil(own_now() / period - 1e-9))
        if k > 0 and not args.joining:  # we heard the start late: our leader copy catches up
            rt.catch_up_leader(k * period)
        t_last = t_end + 1e-9
        while True:
            t_tick = k * period
            if t_tick > t_last:
                break
            due = t0 + (t_tick - skew) / speed
            wait = due - clock()
            if wait > 0:
                sleep(wait)
            wall = clock()
            late = wall - due
            if late > HANG_WALL_S and late * speed > HANG_TICKS * period:
                # We were hung (SIGSTOP): do not replay the missed ticks; the robot stood still.
                # (Smaller delays, a busy machine, are caught up tick by tick without sleeping.)
                stats["hangs"] += 1
                k = math.ceil(own_now() / period - 1e-9)
                rt.stand_still()
                continue
            if pres_q:  # (empty on almost every tick)
                for pid, alive in link.drain_presence():
                    rt.presence(pid, alive, t_tick)
            if ctl_q:
                for raw in link.drain_control():
                    msg = codec.decode_control(raw)
                    if msg is None or codec.check_control(msg, now_wall=wall) is not None:
                        stats["bad_control"] += 1
                        continue
                    try:
                        if rt.control(msg, t_tick) == "leave":
                            raise _Leave()
                    except (ValueError, TypeError, KeyError, OverflowError):
                        # (check_control passes only what applies; this is the belt to its
                        # braces: no control message may end a robot)
                        stats["bad_control"] += 1
            nb = take_in(t_tick)
            if relayed:
                if nb or last_batch is None:
                    last_batch = last_switch = wall
                elif link.relays > 1 and wall - last_switch > RELAY_SWITCH_S:
                    link.next_relay()  # ours fell silent: the next relay's batches instead
                    stats["relay_switches"] += 1
                    last_switch = wall
                if (wall - last_batch > RELAY_TIMEOUT_S) != direct:  # no relay heard: mesh
                    link.set_direct(not direct)
                    direct = link.direct
                n_direct += direct
            lp = late * speed / period  # periods late
            if lp <= CATCH_UP_LATE:
                catching_up = False
            elif lp > CATCH_UP_START and not catching_up:
                catching_up = may_wait = True
            if (in_step and catching_up and may_wait and lp <= CATCH_UP_MAX_LATE
                    and rt.rx.transparent and rt.lagging(t_tick, max_age, window)):
                # Behind schedule, and peers that keep up are behind us: wait for their states
                # (they are catching up too) rather than run on old ones.
                stats["in_step_waits"] += 1
                end = wall + CATCH_UP_WAIT * period / speed
                while True:
                    rem = end - time.time()
                    if rem <= 0.0:
                        stats["in_step_timeouts"] += 1
                        may_wait = False
                        break
                    link.wait_states(rem)
                    take_in(t_tick)
                    if not rt.lagging(t_tick, max_age, window):
                        break
                now_w = time.time()
                stats["in_step_wait_s"] += now_w - wall
                wall = now_w
                late = wall - due
            lateness_add(late if late > 0.0 else 0.0)
            sec = int(t_tick)
            if late > worst.get(sec, 0.0):
                worst[sec] = late
            if late * speed > period:
                n_late += 1
            publish(rt_tick(t_tick, wall=wall))
            if wall >= links.due:  # (twice a wall second: a links report, if someone listens)
                links.tick(rt, wall)
            n_ticks += 1
            now = t_tick
            k += 1
    except _Leave:
        pass
    finally:
        # Leaving now: a second SIGTERM (the orchestrator reaping a slow robot) must not cut the
        # goodbye and the statistics short with a traceback; SIGKILL remains the last word.
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:  # say goodbye: peers forget us at once (no wait for liveliness or a timeout)
            rt.leave()
            # Stamped when the state it carries holds: the last tick integrated to now + period.
            # So the goodbye after the tick at t_end falls after the last sample, where every
            # robot that finished is recorded (docs/protocol.md "The goodbye").
            link.publish_state(rt.tick(now + period if n_ticks else now, advance=False))
        except Exception:  # noqa: BLE001 - the session may already be gone
            pass
        links.close()
        link.close()
        stats["ticks"] += n_ticks
        stats["late_ticks"] += n_late
        stats["batches"] += n_batches
        stats["bad_batches"] += n_bad
        stats["direct_ticks"] += n_direct
        if args.stats_out:
            out = rt.stats(now)
            out.update(stats)
            out["oversize_dropped"] = dict(link.oversize)
            # the state message it said: 112 bytes (v1, a point mass) or 128 (v2, a unicycle)
            out["state_message_bytes"] = rt.node.message_size
            out["start_pose"] = start_pose
            out["links_reports"] = links.sent
            out["worst_lateness_by_second"] = {str(k): v for k, v in sorted(worst.items())}
            out["tick_lateness_p50_s"] = lateness.percentile(50)
            out["tick_lateness_p99_s"] = lateness.percentile(99)
            tmp = Path(args.stats_out + ".tmp")
            tmp.write_text(json.dumps(out, allow_nan=False, default=float) + "\n")
            os.replace(tmp, args.stats_out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

