#!/usr/bin/env python3
"""A robot's tick time with and without a flood (issue 9: a flood of distinct ids or a peer at 100
times the rate may not double it), side by side in one run.

Two measurements, each printed as a table and saved in benchmarks/results/flood[_TAG].json:

in process (--in-process, a few seconds)
    One robot's runtime (ringleader.sim.runtime.RobotRuntime: what `ringleader agent` runs at each
    tick) of a 5-robot scenario (ids 1, 2, 3, 4, 7), fed each tick the states of its 4 honest
    peers, and in the flood conditions also --flood-per-tick (default 40: 2000 per second at
    50 Hz) valid-looking states from distinct ids (cycling over 5000 ids from 1000, among the
    robots) or --fast-factor x 1 (100) states of peer 6 (a mission id no robot uses until the
    end), or the newest 8 of them (fast-ring: what the link's ring for peer 6 hands the agent
    each tick); each condition has its own runtime, run in interleaved blocks.
    Tick time = wall time of handing the tick's messages in (take_in: one call, as the agent
    does; offer per message for a runtime from before the node) and the tick itself, the
    payloads encoded beforehand. Median and p90 over the ticks, and the ratio to the baseline.

live (--live, about 2 minutes)
    A 5-robot `ringleader swarm` at speed 1 (50 Hz); this process attacks it through
    tests/python/hostile.py in phases of --phase seconds: none, flood-ids (--flood-rate per wall
    second, default 2000, 5000 distinct ids), none, fast (peer 6 at --fast-factor x the control
    rate), none.
    Tick time, two figures per robot per control tick in the phase: the CPU time of the whole
    process (utime + stime, /proc/PID/stat: the Zenoh thread that receives the flood included)
    and of its control loop alone (its main thread, /proc/PID/task/PID/stat: drain, node,
    publish); ratio = a phase over the mean of the attack-free phases around it.

    --secure DIR: the live swarm runs secure (ringleader swarm --secure DIR: mutual TLS and
    access control; DIR made by ringleader keys, or made here if it holds no roster) and the
    attacker holds robot 2's certificate (hostile.py --secure DIR: a robot whose key was
    stolen), so its flood and fast peer are refused by the access control where they enter.

    nice -n 10 python3 benchmarks/bench_flood.py [--in-process] [--live] [--phase 15]
        [--secure DIR]
    python3 benchmarks/bench_flood.py --quick     # in process, 300 ticks per condition (smoke)
"""

from __future__ import annotations

import argparse
import math
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fixed_ring_scenario, save, table, use_repo_python  # noqa: E402

use_repo_python()
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "python"))

PERIOD = 0.02
N = 5
IDS = [1, 2, 3, 4, 7]  # the mission's robots: 5 and 6 are unused ids within its range
FAST_ID = 6  # the fast peer: a mission id (robot 6 is added at t_end - 2, after the figures
# are taken: until then its key is a mission robot's that no robot uses, so every robot
# subscribes to it; a faulty robot 6, or anyone publishing on its key, at 100x the rate)
RADIUS = 3.0


def _vertex(k: int) -> tuple[float, float]:
    a = 2 * math.pi * k / N + 0.3
    return RADIUS * math.cos(a), RADIUS * math.sin(a)


def scenario(folder: Path, t_end: float) -> Path:
    robots = "\n".join(f"[[robots]]\nid = {IDS[k]}\nposition = [{0.8 * _vertex(k)[0]:.6f}, "
                       f"{0.8 * _vertex(k)[1]:.6f}]" for k in range(N))
    robots += (f"\n[[events]]\nt = {t_end - 2.0}\naction = \"add\"\nrobot = {FAST_ID}\n"
               f"position = [{RADIUS:.6f}, 0.0]\n")
    p = folder / "flood.toml"
    p.write_text(fixed_ring_scenario("flood", RADIUS, robots, t_end, PERIOD,
                                     network="silent_timeout = 1.0\n"))
    return p


# -- in process ----------------------------------------------------------------------------------

def in_process(folder: Path, ticks: int, block: int, flood_per_tick: int, fast_factor: int,
               flood_ids: int = 5000) -> dict:
    from ringleader.sim.runtime import RobotRuntime
    from ringleader.scenario import load_scenario
    from ringleader.transport import codec

    scn = load_scenario(scenario(folder, ticks * PERIOD + 10.0))
    rng = random.Random(3)
    from ringleader.transport.zenoh_link import SENDER_RING

    # fast: the peer's states as a node fed message by message gets them (a firmware robot on
    # its own transport, the worst case); fast-ring: what the agent hands its node, the newest
    # SENDER_RING of peer 6's ring of the link
    conds = ["none", "flood-ids", "fast", "fast-ring"]
    rts = {c: RobotRuntime(scn, 1, position=_vertex(0), incarnation=1) for c in conds}
    k_of = {c: 0 for c in conds}
    flood_k = [0]
    times: dict = {c: [] for c in conds}

    def messages(cond: str, k: int) -> list:
        t = k * PERIOD
        out = []
        for j in range(1, N):  # the four honest peers, at rest on the pentagon
            x, y = _vertex(j)
            out.append((IDS[j], codec.encode(IDS[j], 1, k + 1, t, x, y, 0.0, 0.0, 10.0,
                                             math.inf, 0.0, 0.0, 0.0, 0.0)))
        if cond == "flood-ids":
            for _ in range(flood_per_tick):
                rid = 1000 + flood_k[0] % flood_ids
                seq = flood_k[0] // flood_ids + 1
                flood_k[0] += 1
                a, d = rng.random() * 2 * math.pi, RADIUS * (0.5 + rng.random())
                out.append((rid, codec.encode(rid, 1, seq, t, d * math.cos(a), d * math.sin(a),
                                              0.0, 0.0, 10.0, math.inf, 0.0, 0.0, 0.0, 0.0)))
        elif cond in ("fast", "fast-ring"):
            first = 0 if cond == "fast" else max(0, fast_factor - SENDER_RING)
            for i in range(first, fast_factor):
                out.append((FAST_ID, codec.encode(FAST_ID, 1, k * fast_factor + i + 1,
                                            t - (fast_factor - 1 - i) * PERIOD / fast_factor,
                                            0.0, 3 * RADIUS, 0.0, 0.0, 0.0, math.inf, 0.0, 0.0,
                                            0.0, 0.0)))
        return out

    pc = time.perf_counter
    take_in = getattr(RobotRuntime, "take_in", None)
    done = 0
    while done < ticks:
        for c in conds:
            rt = rts[c]
            for _ in range(block):
                k = k_of[c]
                msgs = messages(c, k)
                now = k * PERIOD
                t0 = pc()
                if take_in is not None:  # the agent's path: a tick's messages in one call
                    rt.take_in([], msgs, now)
                else:  # (a runtime from before the node: one call per message)
                    for sid, payload in msgs:
                        rt.offer(sid, payload, now)
                rt.tick(now)
                times[c].append(pc() - t0)
                k_of[c] += 1
        done += block
    warm = min(ticks // 5, 500)  # the tables fill during the first ticks
    out = {}
    for c in conds:
        xs = sorted(times[c][warm:])
        out[c] = {"ticks": len(xs), "median_us": statistics.median(xs) * 1e6,
                  "p90_us": xs[int(0.9 * (len(xs) - 1))] * 1e6,
                  "messages_per_tick": len(messages(c, 0)),
                  "known_peers_at_end": rts[c].stats(k_of[c] * PERIOD)["peers"]["known"]}
    base = out["none"]["median_us"]
    for c in conds:
        out[c]["ratio"] = out[c]["median_us"] / base
    return out


# -- live ----------------------------------------------------------------------------------------

def _cpu_s(pid: int, main_thread: bool = False):
    """CPU seconds (utime + stime) of a process, all its threads, or of its main thread alone
    (the control loop: drain, node, publish; Zenoh's receive runs on its own thread)."""
    try:
        stat = Path(f"/proc/{pid}/task/{pid}/stat" if main_thread
                    else f"/proc/{pid}/stat").read_text()
        f = stat[stat.rindex(")") + 2:].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _robot_pids(swarm: str) -> dict[int, int]:
    """{pid: robot id} of the running `ringleader agent` processes of this swarm."""
    pids = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                cmd = Path(f"/proc/{d}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"ringleader.swarm.agent" in cmd and swarm.encode() in cmd and b"--id" in cmd:
                pids[int(d)] = int(cmd[cmd.index(b"--id") + 1])
    return pids


def live(folder: Path, phase: float, flood_rate: float, fast_factor: float,
         secure: Optional[str] = None) -> dict:
    import hostile
    from ringleader.transport.zenoh_link import free_port

    scheme, sec = "tcp", []
    if secure:
        from ringleader.swarm.keys import ensure

        ensure(secure, range(1, max(IDS + [FAST_ID]) + 1))  # (kept if it has a roster)
        scheme, sec = "tls", ["--secure", secure]

    phases = ["none", "flood-ids", "none", "fast", "none"]
    t_end = 12.0 + phase * len(phases) + 8.0
    path = scenario(folder, t_end)
    port = free_port()
    swarm = f"flood-{os.getpid()}"
    out = folder / "out"
    orc = subprocess.Popen([sys.executable, "-m", "ringleader.cli", "swarm", str(path), "--out",
                            str(out), "--speed", "1", "--quiet", "--no-gif", "--swarm-name", swarm,
                            "--port", str(port), *sec], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    atk = None
    rows = []
    try:
        atk = hostile.Attack(swarm, [f"{scheme}/127.0.0.1:{port}"], ["watch"], speed=1.0,
                             period=PERIOD, flood_rate=flood_rate, fast_factor=fast_factor,
                             ids=(5, 5, FAST_ID), secure=secure, identity="robot-2")
        # the mission runs and the formation has settled
        atk.run(start_t=10.0, duration=0.1, give_up=120.0)
        if not atk.clock.known():
            raise SystemExit("bench_flood: the swarm did not start")
        pids = _robot_pids(swarm)
        for ph in phases:
            atk.set_modes(["watch" if ph == "none" else ph])
            before = {p: _cpu_s(p) for p in pids}
            before_main = {p: _cpu_s(p, True) for p in pids}
            t0 = atk.clock.now()
            sent0 = dict(atk.sent)
            atk.run(duration=phase)
            t1 = atk.clock.now()
            after = {p: _cpu_s(p) for p in pids}
            after_main = {p: _cpu_s(p, True) for p in pids}
            per, per_main = {}, {}
            ticks = (t1 - t0) / PERIOD
            for p, rid in pids.items():
                if before[p] is not None and after[p] is not None:
                    per[rid] = (after[p] - before[p]) / ticks * 1000.0
                if before_main[p] is not None and after_main[p] is not None:
                    per_main[rid] = (after_main[p] - before_main[p]) / ticks * 1000.0
            sent = {m: atk.sent[m] - sent0.get(m, 0) for m in atk.sent}
            rows.append({"phase": ph, "t0": t0, "t1": t1, "cpu_ms_per_tick": per,
                         "median_ms": statistics.median(per.values()) if per else None,
                         "max_ms": max(per.values()) if per else None,
                         "loop_ms_per_tick": per_main,
                         "loop_median_ms": statistics.median(per_main.values()) if per_main
                         else None,
                         "sent_per_s": sum(sent.values()) / max(1e-9, (t1 - t0)),
                         "load1": os.getloadavg()[0]})
            print(f"  {ph:10s} t {t0:6.1f}-{t1:6.1f}  CPU/tick median {rows[-1]['median_ms']:.3f} "
                  f"ms, max {rows[-1]['max_ms']:.3f} ms (control loop "
                  f"{rows[-1]['loop_median_ms']:.3f} ms), attacker "
                  f"{rows[-1]['sent_per_s']:.0f} msg/s", flush=True)
        # The figures are taken; the orchestrator writes its outputs after t_end (a minute at
        # most: one that cannot cope with the flood's ids is noted, not waited for).
        try:
            _so, se = orc.communicate(timeout=max(0.0, t_end - atk.clock.now()) + 60.0)
        except subprocess.TimeoutExpired:
            orc.kill()
            _so, se = orc.communicate()
            se = (se or "") + "\n(bench_flood: the orchestrator did not finish within a minute " \
                              "of t_end: killed)"
    finally:
        if atk is not None:
            atk.close()
        if orc.poll() is None:
            orc.kill()
            orc.wait()
        for p in _robot_pids(swarm):
            try:
                os.kill(p, 9)
            except ProcessLookupError:
                pass
    for i, r in enumerate(rows):
        if r["phase"] == "none":
            continue
        around = [rows[j] for j in (i - 1, i + 1)
                  if 0 <= j < len(rows) and rows[j]["phase"] == "none"]
        for per_key, med_key, out in (("cpu_ms_per_tick", "median_ms", ""),
                                      ("loop_ms_per_tick", "loop_median_ms", "loop_")):
            base = [a[med_key] for a in around if a[med_key]]
            r[out + "ratio"] = r[med_key] / statistics.fmean(base) if base and r[med_key] \
                else None
            worst = []
            for rid, v in r[per_key].items():
                b = [x for x in (a[per_key].get(rid) for a in around) if x]
                if b:
                    worst.append(v / statistics.fmean(b))
            r[out + "ratio_worst_robot"] = max(worst) if worst else None
    return {"phases": rows, "secure": bool(secure), "orchestrator_exit": orc.returncode,
            "orchestrator_stderr": se[-2000:] if se else ""}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--in-process", action="store_true", help="only the in-process measurement")
    ap.add_argument("--live", action="store_true", help="only the live swarm")
    ap.add_argument("--ticks", type=int, default=3000, help="in process: ticks per condition")
    ap.add_argument("--block", type=int, default=100, help="in process: ticks per block")
    ap.add_argument("--flood-per-tick", type=int, default=40)
    ap.add_argument("--fast-factor", type=int, default=100)
    ap.add_argument("--phase", type=float, default=15.0, help="live: wall seconds per phase")
    ap.add_argument("--flood-rate", type=float, default=2000.0, help="live: messages per second")
    ap.add_argument("--quick", action="store_true",
                    help="a smoke run: in process only, 300 ticks per condition; saved under "
                    "benchmarks/results/quick/")
    ap.add_argument("--tag", help="saved as benchmarks/results/flood_TAG.json")
    ap.add_argument("--secure", metavar="DIR", help="live: a secure swarm, the attacker with "
                    "robot 2's certificate (DIR: a ringleader keys folder, made if empty)")
    args = ap.parse_args()
    if args.quick:
        args.in_process, args.live, args.ticks = True, False, 300
    both = not (args.in_process or args.live)
    res: dict = {"load_before": os.getloadavg()}
    with tempfile.TemporaryDirectory() as d:
        if args.in_process or both:
            ip = in_process(Path(d), args.ticks, args.block, args.flood_per_tick,
                            args.fast_factor)
            res["in_process"] = {"flood_per_tick": args.flood_per_tick,
                                 "fast_factor": args.fast_factor, "conditions": ip}
            print("\nin process: one robot's tick (offers + tick), 4 honest peers")
            print(table(["condition", "msgs/tick", "median us", "p90 us", "ratio", "peers kept"],
                        [[c, v["messages_per_tick"], f"{v['median_us']:.1f}", f"{v['p90_us']:.1f}",
                          f"{v['ratio']:.2f}", v["known_peers_at_end"]] for c, v in ip.items()]))
        if args.live or both:
            print(f"\nlive: 5 robots at 50 Hz, phases of {args.phase:g} s", flush=True)
            lv = live(Path(d), args.phase, args.flood_rate, args.fast_factor,
                      os.path.abspath(args.secure) if args.secure else None)
            res["live"] = {"phase_s": args.phase, "flood_rate": args.flood_rate,
                           "fast_factor": args.fast_factor, **lv}
            def ratio(r, k):
                return f"{r[k]:.2f}" if r.get(k) else "-"

            print(table(["phase", "t (mission s)", "process CPU ms/tick", "ratio", "worst robot",
                         "control loop ms/tick", "ratio", "worst robot", "attacker msg/s"],
                        [[r["phase"], f"{r['t0']:.0f}-{r['t1']:.0f}", f"{r['median_ms']:.3f}",
                          ratio(r, "ratio"), ratio(r, "ratio_worst_robot"),
                          f"{r['loop_median_ms']:.3f}", ratio(r, "loop_ratio"),
                          ratio(r, "loop_ratio_worst_robot"), f"{r['sent_per_s']:.0f}"]
                         for r in lv["phases"]]))
    res["load_after"] = os.getloadavg()
    name = "quick/flood" if args.quick else "flood"
    path = save(name + (f"_{args.tag}" if args.tag else ""), res)
    print("saved", path, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
