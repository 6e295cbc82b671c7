"""The ``ringleader`` command line.

    ringleader simulate SCENARIO.toml [--out DIR] [--t-end T] [--dt DT] [--no-plot]
    ringleader swarm SCENARIO.toml [--out DIR] [--speed X] [impairment flags]   (swarm.py)
    ringleader agent ...                                                         (agent.py)
    ringleader router [--listen EP] [--secure DIR]                               (router.py)
    ringleader keys DIR --robots 1-64 [--relays K] [--routers K] [--hosts H,...]  (keys.py)
    ringleader demo [--out DIR] [--speed X] [--local] [--secure DIR]

Exit status: 0 success; 2 bad input (one line on stderr naming the file, the key and what is
wrong; no traceback); 1 an unexpected internal error.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Optional, Sequence

from .scenario.errors import OneLineParser, ScenarioError

__all__ = ["main"]

EXIT_BAD_INPUT = 2


class _Parser(OneLineParser):
    """(the subcommands' parsers say "ringleader: ...", as they always have)"""

    def error(self, message: str) -> None:  # exit 2 with one line, as for bad scenario input
        self.exit(EXIT_BAD_INPUT, f"ringleader: {message}\n")


def _number(flag: str):
    def conv(s: str) -> float:
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag}: not a number: {s!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{flag}: must be finite, got {s!r}")
        return v

    return conv


def _default_scenario(name: str) -> Path:
    """A bundled scenario (the paper's and the demo, shipped inside the package)."""
    here = Path(__file__).resolve().parent / "scenarios" / f"{name}.toml"
    if here.exists():
        return here
    root = Path(__file__).resolve().parents[2] / "scenarios"
    return root / f"{name}.toml" if (root / f"{name}.toml").exists() else root / "paper" / f"{name}.toml"


def _demo(out: Optional[str], speed: float, local: bool, secure: Optional[str] = None,
          zenoh_config: Optional[str] = None) -> int:
    """The main job: six robot processes over Zenoh (scenarios/demo.toml), or --local: the same
    file predicted in one process."""
    path = str(_default_scenario("demo"))
    if local:
        return _simulate(path, out or "out/demo-local", None, None, True)
    from .swarm.orchestrator import run_swarm

    if secure:  # the demo's certificates made in DIR if it holds none (docs/security.md)
        from .scenario import load_scenario
        from .swarm.keys import ensure

        scn = load_scenario(path)
        try:
            from .sim.runtime import mission_ids

            made = ensure(secure, mission_ids(scn))
        except ValueError as e:
            print(f"ringleader demo: --secure {secure}: {e}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if made:
            print(f"ringleader demo: made a certificate authority and the demo's certificates "
                  f"in {secure}", flush=True)
    args = argparse.Namespace(scenario=path, out=out or "out/demo", speed=speed, router=None,
                              quiet=False, no_gif=False, swarm_name=None, port=None, loss=None,
                              latency=None, jitter=None, duplicate=None, reorder=None, burst=None,
                              seed=None, secure=secure, zenoh_config=zenoh_config)
    return run_swarm(args)


def _summary(m: dict, out: Path, wall: float, t_end: float) -> str:
    sides = m.get("final_sides") or []
    lines = [
        f"{m['scenario']}: t = 0 .. {t_end:g} in {wall:.3f} s of compute "
        f"({t_end / wall if wall > 0 else float('inf'):.0f}x real time)",
        f"  robots at the end: {m['final_robot_ids']} (active {m['final_active_ids']})",
        "  final sides: " + ", ".join(f"{s:.3f}" for s in sides)
        + (f"  (spread {m['final_side_spread']:.3%})" if m.get("final_side_spread") is not None else ""),
    ]
    if m.get("final_radius_mean") is not None:
        lines.append(f"  mean radius: {m['final_radius_mean']:.4f}")
    if m.get("min_clearance"):
        lines.append("  least clearance to each obstacle: "
                     + ", ".join(f"{c:.3f}" for c in m["min_clearance"])
                     + ("  (COLLIDED)" if m.get("collided") else "  (never touched)"))
    if m.get("min_pair_distance") is not None:
        lines.append(f"  least distance between two robots: {m['min_pair_distance']:.3f}")
    ttf = m.get("time_to_formation")
    lines.append(f"  time to formation (error <= {m['formation_tol']:.0%}): "
                 + (f"{ttf:.2f}" if ttf is not None else "not reached"))
    lines.append(f"  wrote {out}/trajectory.csv, metrics.json, plot.png")
    return "\n".join(lines)


def _simulate(path: str, out: Optional[str], t_end: Optional[float], dt: Optional[float],
              plot: bool) -> int:
    from .report.output import write_results
    from .scenario import load_scenario
    from .sim.central import simulate

    scn = load_scenario(path)
    if t_end is not None or dt is not None:
        scn = scn.with_run(t_end=t_end, dt=dt)
    res = simulate(scn)
    out_dir = Path(out) if out else Path("out") / scn.name
    m = write_results(res, out_dir, plot=plot)
    print(_summary(m, out_dir, res.wall_s, res.t_end))
    if res.stats.get("nonfinite_steps"):
        print(f"ringleader: warning: {res.stats['nonfinite_steps']} steps had a non-finite force "
              "program value or input (set to 0); see metrics.json", file=sys.stderr)
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "keys":
        from .swarm.keys import main as keys_main

        return keys_main(argv[1:])
    if argv and argv[0] == "relay":
        from .swarm.relay import main as relay_main

        return relay_main(argv[1:])
    if argv and argv[0] in ("agent", "swarm", "router"):  # own parsers, own flags
        if argv[0] == "agent":
            from .swarm.agent import main as agent_main

            return agent_main(argv[1:])
        if argv[0] == "swarm":
            from .swarm.orchestrator import main as swarm_main

            return swarm_main(argv[1:])
        from .swarm.router import main as router_main

        return router_main(argv[1:])
    p = _Parser(prog="ringleader", description="Decentralized formation control of mobile robots "
                "(Rezaee & Abdollahi, IEEE TIE 2014).")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    s = sub.add_parser("simulate", help="run a scenario file in one process (deterministic)")
    s.add_argument("scenario", help="scenario TOML file (docs/scenarios.md)")
    s.add_argument("--out", help="output folder (default out/<name>/)")
    s.add_argument("--t-end", type=_number("--t-end"), help="override run.t_end")
    s.add_argument("--dt", type=_number("--dt"), help="override run.dt")
    s.add_argument("--no-plot", action="store_true", help="skip plot.png")
    sub.add_parser("swarm", help="one process per robot over Zenoh (ringleader swarm -h)")
    sub.add_parser("agent", help="one robot process (started by swarm; ringleader agent -h)")
    sub.add_parser("router", help="a Zenoh router for robots on several machines")
    sub.add_parser("relay", help="forwards robots' states in batches (swarm --relays K)")
    sub.add_parser("keys", help="a certificate authority and certificates for --secure "
                   "(ringleader keys -h)")
    d = sub.add_parser("demo", help="the main job: six robot processes over Zenoh form a "
                       "hexagon, pass an obstacle, lose a robot and gain one")
    d.add_argument("--out", help="output folder (default out/demo/)")
    d.add_argument("--speed", type=_number("--speed"), default=2.0,
                   help="mission time / wall time (default 2: about a minute)")
    d.add_argument("--local", action="store_true",
                   help="predict the same run in one process (simulate's network mode)")
    from .swarm.keys import add_security_flags

    add_security_flags(d)  # --secure DIR: made with the demo's certificates if it holds none
    args = p.parse_args(argv)
    try:
        if args.cmd == "simulate":
            return _simulate(args.scenario, args.out, args.t_end, args.dt, not args.no_plot)
        if args.cmd == "demo":
            if not args.speed > 0:
                raise ScenarioError("--speed", "", "must be > 0")
            return _demo(args.out, args.speed, args.local, args.secure, args.zenoh_config)
    except ScenarioError as e:
        print(f"ringleader: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:
        print(f"ringleader: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 1


if __name__ == "__main__":
    sys.exit(main())
