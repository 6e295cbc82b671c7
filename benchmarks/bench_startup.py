#!/usr/bin/env python3
"""Start-up of the ``ringleader`` command: what a user waits for before (and around) the
simulation, and what it is spent on (docs/performance.md, "Start-up").

In fresh interpreters, interleaved and rotated, median of R rounds:
  python -c pass                          the interpreter (and the venv's site) alone
  python -c "import numpy"                NumPy alone (the floor of any command that steps)
  ringleader --version                    the CLI itself (argparse)
  the imports simulate needs to step      the CLI, scenario, core, NumPy, the runtime, report
  ... and to write its files              + the MCAP writer (run.mcap)
  ringleader simulate (a 0.01 s mission)  the whole command, nothing to compute: start-up and
                                          the writers of four tiny files (--no-plot)
Then, for the last one, ``python -X importtime`` (min of R per module): the self time of each
top-level package, largest first. And in one process: ``simulate()`` of Scenario 3 with the
progress callback the CLI's bar uses against without (interleaved, median of R): the bar's cost.

Before measuring it compiles the installed package's bytecode (``compileall``, what
``pip install`` does): a file copied over an installed one, as the test set-up does, has stale
bytecode, and with PYTHONDONTWRITEBYTECODE set (as here) every start would compile it from source
again (``--stale`` measures that case instead).

    python3 benchmarks/bench_startup.py [--rounds R] [--tag TAG] [--stale]
"""

from __future__ import annotations

import argparse
import collections
import compileall
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import REPO, median, save, table, use_repo_python  # noqa: E402

use_repo_python()

IMPORTS_STEP = ("import ringleader.cli, ringleader.scenario, ringleader.sim.central, "
                "ringleader.report.output, ringleader._core")
IMPORTS_WRITE = IMPORTS_STEP + ", ringleader.report.mcap, mcap.writer"
TINY = REPO / "scenarios" / "paper" / "example1.toml"
SCENARIO3 = REPO / "scenarios" / "paper" / "scenario3.toml"


def _wall(cmd, cwd=None) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed: {r.stderr[-2000:]}")
    return dt


def _ringleader() -> list:
    """The console script beside this interpreter (what a user types), else python -m."""
    script = Path(sys.executable).with_name("ringleader")
    return [str(script)] if script.exists() else [sys.executable, "-m", "ringleader.cli"]


def _importtime(cmd, rounds: int) -> dict:
    """Per top-level package (ringleader's per module): the sum of its modules' self times, s,
    each module's the least of ``rounds`` runs of ``python -X importtime``."""
    best: dict = {}
    for _ in range(rounds):
        err = subprocess.run([sys.executable, "-X", "importtime", *cmd], capture_output=True,
                             text=True).stderr
        for line in err.splitlines():
            if not line.startswith("import time:") or "self [us]" in line:
                continue
            self_us, _cum, name = (x.strip() for x in line[len("import time:"):].split("|"))
            best[name] = min(best.get(name, 10**12), int(self_us))
    groups: collections.Counter = collections.Counter()
    for name, us in best.items():
        parts = name.split(".")
        groups[".".join(parts[:3]) if parts[0] == "ringleader" else parts[0]] += us
    return {k: v / 1e6 for k, v in groups.most_common()}


def _stale_modules(pkg: Path) -> int:
    """How many of the package's modules have no bytecode matching their source."""
    import importlib.util

    n = 0
    for src in pkg.rglob("*.py"):
        pyc = Path(importlib.util.cache_from_source(str(src)))
        try:
            data = pyc.read_bytes()[8:12]
        except OSError:
            n += 1
            continue
        if int.from_bytes(data, "little") != int(src.stat().st_mtime):
            n += 1
    return n


def _progress_cost(rounds: int) -> dict:
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    scn = load_scenario(SCENARIO3)
    simulate(scn)  # warm
    calls = []
    walls: dict = {"without": [], "with": []}
    for r in range(rounds):
        for k in (("without", "with") if r % 2 == 0 else ("with", "without")):
            t0 = time.perf_counter()
            simulate(scn, progress=(lambda t, e: calls.append(t)) if k == "with" else None)
            walls[k].append(time.perf_counter() - t0)
    return {"median_s": {k: median(v) for k, v in walls.items()}, "all_s": walls,
            "calls_per_run": len(calls) // rounds}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--tag", default="", help="saved as benchmarks/results/startup_TAG.json")
    ap.add_argument("--stale", action="store_true",
                    help="do not compile the package's bytecode first")
    args = ap.parse_args()
    rounds = args.rounds
    import ringleader

    pkg = Path(ringleader.__file__).parent
    if not args.stale:
        compileall.compile_dir(str(pkg), quiet=1, force=False)
    stale = _stale_modules(pkg)
    py = sys.executable
    rl = _ringleader()
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        tiny = rl + ["simulate", str(TINY), "--t-end", "0.01", "--no-plot", "--out",
                     os.path.join(tmp, "o")]
        cmds = {
            "python -c pass": [py, "-c", "pass"],
            "python -c 'import numpy'": [py, "-c", "import numpy"],
            "ringleader --version": rl + ["--version"],
            "imports simulate needs to step": [py, "-c", IMPORTS_STEP],
            "... and to write its files (+ mcap)": [py, "-c", IMPORTS_WRITE],
            "ringleader simulate, a 0.01 s mission, --no-plot": tiny,
        }
        keys = list(cmds)
        for k in keys:  # warm the page cache
            _wall(cmds[k], cwd=tmp)
        walls: dict = {k: [] for k in keys}
        for r in range(rounds):
            for k in keys[r % len(keys):] + keys[:r % len(keys)]:
                walls[k].append(_wall(cmds[k], cwd=tmp))
        groups = _importtime(["-m", "ringleader.cli"] + tiny[len(rl):], rounds)
    med = {k: median(v) for k, v in walls.items()}
    prog = _progress_cost(rounds)
    load1 = os.getloadavg()

    print(f"fresh interpreters, median of {rounds} rounds; load average {load0[0]:.1f} -> "
          f"{load1[0]:.1f}; {stale} of the package's modules with stale bytecode")
    print(table(["command", "wall s"], [[k, f"{v:.3f}"] for k, v in med.items()]))
    print()
    top = list(groups.items())[:15]
    print(table(["package (self time, least of R)", "s"], [[k, f"{v:.4f}"] for k, v in top]))
    print(f"(all packages: {sum(groups.values()):.3f} s)")
    print()
    pm = prog["median_s"]
    print(table(["simulate() of Scenario 3", "wall s"],
                [["without progress", f"{pm['without']:.4f}"],
                 [f"with progress ({prog['calls_per_run']} calls)", f"{pm['with']:.4f}"],
                 ["ratio with / without", f"{pm['with'] / pm['without']:.3f}"]]))
    out = {"rounds": rounds, "stale_bytecode_modules": stale, "start_up_median_s": med, "start_up_all_s": walls,
           "importtime_self_s_by_package": groups, "progress": prog,
           "load_average_before_after": [load0, load1]}
    print("saved", save(f"startup_{args.tag}" if args.tag else "startup", out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
