"""The ``ringleader`` command line.

    ringleader simulate SCENARIO.toml [--out DIR] [--t-end T] [--dt DT] [--no-plot] [--png]
    ringleader swarm SCENARIO.toml [--out DIR] [--speed X] [--live [HOST:]PORT] [--foxglove [HOST:]PORT]
                                   [impairment flags]
                                                                                 (swarm/orchestrator.py)
    ringleader agent ...                                                         (swarm/agent.py)
    ringleader router [--listen EP]                                              (swarm/router.py)
    ringleader relay ...                                                         (swarm/relay.py)
    ringleader keys DIR --robots 1-64 [--relays K] [--routers K] [--hosts H,...] (swarm/keys.py)
    ringleader demo [--out DIR] [--speed X] [--local] [--live [HOST:]PORT] [--foxglove [HOST:]PORT]
    ringleader view OUT_DIR [--listen [HOST:]PORT]                               (live/)
    ringleader --version

Exit status: 0 success; 2 bad input (one line on stderr naming the file, the key and what is
wrong; no traceback); 1 an operating-system error (one line naming the path: a full disk, a
folder it may not write) or an unexpected internal error; 130 / 143 interrupted by SIGINT /
SIGTERM (``simulate`` and ``swarm`` still write what they recorded up to then, metrics.json
saying ``"interrupted": true``).

On a terminal, ``simulate`` draws a progress bar on stderr (redrawn every 1 % of the mission);
when stderr is not a terminal (a pipe, a log file) it draws nothing.

Start-up is kept short: this module imports argparse and the scenario errors only; NumPy, the
core, matplotlib and Zenoh are imported by the command that needs them.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
from collections.abc import Sequence  # (not typing's: the CLI's start-up does not import typing)
from pathlib import Path

__all__ = ["main"]

# NumPy's OpenBLAS starts a thread per core when NumPy is imported, and those threads spin for
# a while (about 0.06 CPU-s here, measured with `time`) on the core that a run's second process
# (run.mcap's writer) or a swarm's other robots need; nothing of ours calls BLAS on more than
# tiny matrices. A value the user set is kept (docs/performance.md, "End to end").
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

EXIT_BAD_INPUT = 2
EXIT_OS_ERROR = 1
COMMANDS = ("simulate", "swarm", "agent", "router", "relay", "keys", "demo")


class _Parser(argparse.ArgumentParser):
    """scenario.errors.OneLineParser's rule (one line, exit 2), without importing the scenario
    package at start-up; the subcommands' parsers say "ringleader: ...", as they always have."""

    def error(self, message: str) -> None:  # exit 2 with one line, as for bad scenario input
        self.exit(EXIT_BAD_INPUT, f"ringleader: {message}\n")


class _Signals:
    """SIGINT and SIGTERM while a run is on: the first is recorded (the run stops at its next
    chance and writes what it has: ``stop()`` is true); a second one stops at once
    (KeyboardInterrupt). ``exit_status``: 130 for SIGINT, 143 for SIGTERM, as a shell reports
    a process killed by them."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old: dict = {}

    def __enter__(self) -> "_Signals":
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)

    def _handle(self, signum, _frame) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
        if not first:
            raise KeyboardInterrupt()

    def stop(self) -> bool:
        return self.signum is not None

    @property
    def exit_status(self) -> int:
        return 128 + int(self.signum if self.signum is not None else signal.SIGINT)


class _Bar:
    """``simulate``'s progress bar, on a terminal only (the CLI makes one when stderr is a tty):
    one line, redrawn with a carriage return when the whole percent changes,
    ``[#######-------------]  35 %  t = 42.0 / 120 s``; :meth:`close` ends the line. Called
    about every 1 % of the mission (``progress`` of ``sim.central.simulate``)."""

    WIDTH = 30  # characters between the brackets

    def __init__(self, stream) -> None:
        self.stream = stream
        self.shown = -1  # the percent on screen (-1: nothing drawn yet)

    def __call__(self, t: float, t_end: float) -> None:
        frac = min(1.0, max(0.0, t / t_end)) if t_end > 0 else 1.0
        pct = int(frac * 100 + 1e-9)
        if pct == self.shown:
            return
        self.shown = pct
        n = int(frac * self.WIDTH + 1e-9)
        self.stream.write(f"\r[{'#' * n}{'-' * (self.WIDTH - n)}] {pct:3d} %  "
                          f"t = {t:.1f} / {t_end:g} s")
        self.stream.flush()

    def close(self) -> None:
        if self.shown >= 0:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = -1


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


def _demo(out: str | None, speed: float, local: bool, live: str | None = None,
          secure: str | None = None, zenoh_config: str | None = None,
          foxglove: str | None = None) -> int:
    """The main job: six robot processes over Zenoh (scenarios/demo.toml), or --local: the same
    file predicted in one process."""
    path = str(_default_scenario("demo"))
    if local:
        return _simulate(path, out or "out/demo-local", None, None, True)
    from .swarm.orchestrator import run_swarm

    if secure:  # the demo's certificates made in DIR if it holds none (docs/security.md)
        from .scenario import load_scenario
        from .sim.runtime import mission_ids
        from .swarm.keys import ensure

        try:
            made = ensure(secure, mission_ids(load_scenario(path)))
        except ValueError as e:
            print(f"ringleader demo: --secure {secure}: {e}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if made:
            print(f"ringleader demo: made a certificate authority and the demo's certificates "
                  f"in {secure}", flush=True)
    args = argparse.Namespace(scenario=path, out=out or "out/demo", speed=speed, router=None,
                              quiet=False, no_gif=False, swarm_name=None, port=None, loss=None,
                              latency=None, jitter=None, duplicate=None, reorder=None, burst=None,
                              seed=None, live=live, secure=secure, zenoh_config=zenoh_config,
                              foxglove=foxglove)
    return run_swarm(args)


def _view(out_dir: str, listen: str) -> int:
    """Replay a finished run in the live page until Ctrl-C (live/replay.py)."""
    import time

    from .live.replay import ReplayError, serve
    from .live.server import ListenError

    try:
        server = serve(out_dir, listen)
    except ReplayError as e:
        print(f"ringleader: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ListenError as e:  # the port in use: the environment's, not bad input
        print(f"ringleader: {e}", file=sys.stderr)
        return 1
    print(f"ringleader view: {out_dir} at {server.url} (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


def _summary(m: dict, out: Path, wall: float, t_end: float, plot: bool, png: bool) -> str:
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
    lines.append(f"  wrote {out}/trajectory.csv, " + ("plot.svg, " if plot else "")
                 + ("plot.png, " if plot and png else "") + "metrics.json, run.mcap")
    lines.append(m["verdict"])
    return "\n".join(lines)


def _simulate(path: str, out: str | None, t_end: float | None, dt: float | None,
              plot: bool, png: bool = False) -> int:
    from .scenario import load_scenario

    scn = load_scenario(path)
    if t_end is not None or dt is not None:
        scn = scn.with_run(t_end=t_end, dt=dt)
    from .report.output import (OUTPUT_FILES, McapWorker, PlotWorker, clear_outputs,
                                 remove_files, write_results)

    out_dir = Path(out) if out else Path("out") / scn.name
    # the first signal stops the run (either mode) at its next chance, and what it recorded is
    # written; a second one stops at once
    bar = _Bar(sys.stderr) if sys.stderr.isatty() else None  # a terminal only
    with _Signals() as sigs:
        worker = mcap_worker = None
        trash: list = []
        try:
            # the folder never mixes two runs' files: the last run's are moved aside now and
            # removed by run.mcap's child while the run goes on (what is left, below)
            trash = clear_outputs(out_dir, OUTPUT_FILES, defer=True)
            # plot.png's process (--png), forked now: it imports matplotlib while this one
            # simulates
            worker = PlotWorker() if plot and png and hasattr(os, "fork") else None
            # run.mcap's, forked now too (the centralized stepper): it writes the samples as
            # the run records them, on the core the run leaves idle
            if getattr(scn, "network", None) is None and hasattr(os, "fork"):
                mcap_worker = McapWorker(out_dir / "run.mcap", scn,
                                         close=[worker._jw] if worker is not None else [],
                                         trash=trash)  # (it removes them meanwhile)
            from .sim.central import simulate

            try:
                res = simulate(scn, stop=sigs.stop, progress=bar, sink=mcap_worker)
            finally:
                if bar is not None:
                    bar.close()
            # (parallel: run.mcap written by a child meanwhile, and plot.png by the worker)
            m = write_results(res, out_dir, plot=plot, png=png,
                              parallel=worker if worker is not None else True,
                              mcap_worker=mcap_worker)
            remove_files(trash)  # (what run.mcap's child has not removed meanwhile)
        except KeyboardInterrupt:
            print(f"ringleader: interrupted again (signal {sigs.signum or signal.SIGINT}) before "
                  f"{out_dir} was written", file=sys.stderr)
            return sigs.exit_status
        finally:  # (write_results finished them, unless the run failed first)
            for w in (worker, mcap_worker):
                if w is not None:
                    w.finish(kill=True)
            try:  # (a run that failed: the next run removes what is left)
                remove_files(trash)
            except OSError:
                pass
    print(_summary(m, out_dir, res.wall_s, res.t_end, plot, png))
    if res.stats.get("nonfinite_steps"):
        print(f"ringleader: warning: {res.stats['nonfinite_steps']} steps had a non-finite force "
              "program value or input (set to 0); see metrics.json", file=sys.stderr)
    if res.interrupted:
        print(f"ringleader: interrupted at t = {res.t_end:g} of {scn.run.t_end:g}; wrote what was "
              "recorded up to then", file=sys.stderr)
        return sigs.exit_status
    return 0


def _version() -> str:
    from . import __version__

    return f"ringleader {__version__}"


def _bare(p: argparse.ArgumentParser) -> int:
    print(f"ringleader: a command is needed: {', '.join(COMMANDS)} (ringleader -h: what each "
          "does; ringleader COMMAND -h: its options)", file=sys.stderr)
    return EXIT_BAD_INPUT


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return _main(argv)
    except Exception as e:  # (the error types imported only when one is raised)
        from .scenario.errors import ScenarioError

        if isinstance(e, ScenarioError):
            print(f"ringleader: {e}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if isinstance(e, OSError):  # an output file (OutputError names it), another OS error
            print(f"ringleader: {_os_error(e)}", file=sys.stderr)
            return EXIT_OS_ERROR
        raise


def console() -> None:
    """The ``ringleader`` command (pyproject.toml's entry point, and ``python -m
    ringleader.cli``): :func:`main` on the command line. After ``simulate`` the process ends
    without Python's teardown (``os._exit``, once stdout and stderr are flushed): every file is
    closed and renamed and every child reaped by then, and freeing NumPy's and the core's
    objects one by one took about 0.035 s of the command's 0.3 s here (docs/performance.md,
    "End to end"). The other commands exit as usual (``swarm`` and ``demo`` close Zenoh
    sessions and servers on the way out)."""
    argv = sys.argv[1:]
    code = main(argv)
    if argv[:1] == ["simulate"]:
        import os

        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except OSError:  # (a closed pipe: nothing more can be said)
            pass
        os._exit(code)
    sys.exit(code)


def _os_error(e: OSError) -> str:
    from .report.output import OutputError

    if isinstance(e, OutputError):
        return str(e)
    where = e.filename if e.filename is not None else ""
    return f"{where}: {e.strerror or e}" if where else str(e.strerror or e)


def _simulate_args(s: argparse.ArgumentParser) -> None:
    s.add_argument("scenario", help="scenario TOML file (docs/scenarios.md)")
    s.add_argument("--out", help="output folder (default out/<name>/)")
    s.add_argument("--t-end", type=_number("--t-end"), help="override run.t_end")
    s.add_argument("--dt", type=_number("--dt"), help="override run.dt")
    s.add_argument("--no-plot", action="store_true", help="skip plot.svg (and plot.png)")
    s.add_argument("--png", action="store_true",
                   help="also write plot.png, the same figure through matplotlib (about 0.5 s "
                   "more here)")


def _demo_args(d: argparse.ArgumentParser) -> None:
    d.add_argument("--out", help="output folder (default out/demo/)")
    d.add_argument("--speed", type=_number("--speed"), default=2.0,
                   help="mission time / wall time (default 2: about a minute)")
    d.add_argument("--local", action="store_true",
                   help="predict the same run in one process (simulate's network mode)")
    d.add_argument("--live", metavar="[HOST:]PORT",
                   help="serve a page that shows the run as it goes and steers it (HOST default "
                   "127.0.0.1; docs/live.md)")
    d.add_argument("--foxglove", metavar="[HOST:]PORT",
                   help="serve the run to Foxglove through its WebSocket protocol (needs the "
                   "foxglove-sdk package; docs/live.md)")
    d.add_argument("--secure", metavar="DIR",  # (swarm/keys.py's flags, without its imports)
                   help="mutual TLS and access control (docs/security.md); DIR is made with the "
                   "demo's certificates if it holds none")
    d.add_argument("--zenoh-config", metavar="FILE",
                   help="a Zenoh configuration file (JSON5) merged over ringleader's settings")


def _view_args(v: argparse.ArgumentParser) -> None:
    v.add_argument("out_dir", help="the run's output folder (trajectory.csv, run.mcap, ...)")
    v.add_argument("--listen", metavar="[HOST:]PORT", default="127.0.0.1:8765",
                   help="where to serve the page (default 127.0.0.1:8765)")


#: Each command's one-line help (``ringleader -h``), in the order listed there.
_COMMAND_HELP = {
    "simulate": "run a scenario file in one process (deterministic)",
    "swarm": "one process per robot over Zenoh (ringleader swarm -h)",
    "agent": "one robot process (started by swarm; ringleader agent -h)",
    "router": "a Zenoh router for robots on several machines",
    "relay": "forwards robots' states in batches (swarm --relays K)",
    "keys": "a certificate authority and certificates for --secure (ringleader keys -h)",
    "demo": "the main job: six robot processes over Zenoh form a hexagon, pass an obstacle, "
            "lose a robot and gain one",
    "view": "replay a finished run (simulate or swarm) in the live page",
}
#: The commands whose flags this module parses (the others parse their own).
_OWN_ARGS = {"simulate": _simulate_args, "demo": _demo_args, "view": _view_args}


def _full_parser() -> argparse.ArgumentParser:
    """``ringleader``'s parser with every command (for ``-h``, ``--version``, a bare or an
    unknown command)."""
    p = _Parser(prog="ringleader", description="Decentralized formation control of mobile robots "
                "(Rezaee & Abdollahi, IEEE TIE 2014).")
    p.add_argument("--version", action="store_true", help="print the version and exit")
    sub = p.add_subparsers(dest="cmd", parser_class=_Parser, metavar="COMMAND")
    for cmd, text in _COMMAND_HELP.items():
        c = sub.add_parser(cmd, help=text)
        if cmd in _OWN_ARGS:
            _OWN_ARGS[cmd](c)
    return p


def _main(argv: list) -> int:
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
    if argv and argv[0] in _OWN_ARGS:  # one command: its parser alone (the others cost 3 ms)
        p = _Parser(prog=f"ringleader {argv[0]}", description=_COMMAND_HELP[argv[0]])
        _OWN_ARGS[argv[0]](p)
        args = p.parse_args(argv[1:])
        args.cmd, args.version = argv[0], False
    else:
        p = _full_parser()
        args = p.parse_args(argv)
    if args.version:
        print(_version())
        return 0
    if args.cmd is None:
        return _bare(p)
    if args.cmd == "simulate":
        return _simulate(args.scenario, args.out, args.t_end, args.dt, not args.no_plot,
                         args.png)
    if args.cmd == "demo":
        if not args.speed > 0:
            from .scenario.errors import ScenarioError

            raise ScenarioError("--speed", "", "must be > 0")
        if (args.live or args.foxglove) and args.local:
            from .scenario.errors import ScenarioError

            raise ScenarioError("--live" if args.live else "--foxglove", "",
                                "shows a swarm; not with --local")
        return _demo(args.out, args.speed, args.local, args.live, args.secure, args.zenoh_config,
                     args.foxglove)
    if args.cmd == "view":
        return _view(args.out_dir, args.listen)
    return 1


if __name__ == "__main__":
    console()
