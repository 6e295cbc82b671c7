#!/usr/bin/env python3
"""End to end: the files, metrics and plot of a mission against the simulation alone, and the
CLI's start-up (docs/performance.md, "End to end").

In one process (the modules imported), interleaved, median of R rounds, Scenario 3 to t = 120:
  simulate()                       build the world, step, record (the simulation alone)
  simulate(sink=McapWorker) + write_results(parallel=True, mcap_worker=...)
                                   ... + trajectory.csv, plot.svg, run.mcap (written by a child
                                   forked before the run, fed the samples as they come),
                                   metrics.json (what `ringleader simulate` does after its
                                   start-up)
  simulate() + write_results(parallel=True)   ... run.mcap by a child forked after the run
                                   (session 10's way)
  simulate() + write_results()     ... the same in one process
  simulate() + write_results(png=True, parallel=PlotWorker())   ... and plot.png drawn by
                                   matplotlib in a child forked before the run (`--png`)
  simulate() + write_results(plot=False)
and the parts of write_results, each beside what it replaced: plot.svg (report/svg.py) beside
plot.png (matplotlib, report/plot.py), the same figure; the CSV writer against
np.savetxt (the writer before, the same bytes), run.mcap's bulk writer against the mcap
package's Writer fed message by message (write_mcap(writer="package"), the writer before, the
same bytes), the formation error series against
formation_shape sample by sample (the loop before; metrics.json, the summary and the plot each
ran it: three times).

In fresh interpreters, interleaved, median of R: `python -c pass`, `ringleader --version`, the
imports `simulate` needs before its first step (without and with matplotlib), and the whole
`ringleader simulate SCENARIO --out DIR` command (and with `--png`, and `--no-plot`).

    python3 benchmarks/bench_end_to_end.py [--quick] [--scenario FILE] [--rounds R]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import REPO, median, save, steal_s, table, use_repo_python  # noqa: E402

use_repo_python()

# The start-up: the imports simulate needs, and the process's end as simulate's (os._exit:
# no teardown, cli.console), so that "the whole command less its start-up" leaves the work.
IMPORTS_SIMULATE = ("import ringleader.cli, ringleader.scenario, ringleader.sim.central, "
                    "ringleader.report.output, ringleader._core")
IMPORTS_PLOT = IMPORTS_SIMULATE + ", ringleader.report.plot"
_END = "; import os; os._exit(0)"


def _savetxt(res, path) -> None:
    """trajectory.csv as the writer before this one wrote it (np.savetxt)."""
    import numpy as np

    tr = res.traj
    cols = np.column_stack([tr.t, tr.ids, tr.pos, tr.vel, tr.status])
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write("t,id,x,y,vx,vy,status\n")
        np.savetxt(f, cols, fmt=["%.10g", "%d", "%.10g", "%.10g", "%.10g", "%.10g", "%d"],
                   delimiter=",")


def _loop_series(traj, has_leader):
    """The formation error series as it was computed before: formation_shape per sample."""
    import numpy as np

    from ringleader.report.metrics import formation_shape

    return np.array([formation_shape(i, p, s, has_leader).error
                     for _t, i, p, _v, s in traj.samples()])


def _chunks_of(res, scn, path) -> list:
    """The uncompressed chunks of the run's run.mcap, as its writer hands them to be packed
    (collected by wrapping report/mcap_writer.py's _pack while one file is written)."""
    from ringleader.report import mcap_writer
    from ringleader.report.mcap import write_mcap
    from ringleader.report.metrics import formation_error_series

    chunks: list = []
    pack = mcap_writer._pack

    def keep(body, compression):
        chunks.append(bytes(body))
        return pack(body, compression)

    mcap_writer._pack = keep
    try:
        write_mcap(path, res.traj, scenario_name=scn.name, obstacles=scn.obstacles,
                   ra=scn.avoidance.ra if scn.avoidance else None, events=res.events,
                   has_leader=scn.leader is not None,
                   error_series=formation_error_series(res.traj, scn.leader is not None))
    finally:
        mcap_writer._pack = pack
    return chunks


def _wall(cmd, cwd=None) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {r.stderr[-2000:]}")
    return dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 rounds, t_end 20 (CI smoke)")
    ap.add_argument("--scenario", default=str(REPO / "scenarios" / "paper" / "scenario3.toml"))
    ap.add_argument("--rounds", type=int, default=None)
    args = ap.parse_args()
    rounds = args.rounds or (3 if args.quick else 9)
    # The installed package's bytecode compiled first, as `pip install` leaves it: a module
    # copied over an installed one has stale bytecode, which Python compiles again at every
    # start where PYTHONDONTWRITEBYTECODE is set (bench_startup.py does the same; session 12's
    # first run here was slowed so, in the command and in run.mcap's child alike).
    import compileall

    import ringleader

    compileall.compile_dir(os.path.dirname(ringleader.__file__), quiet=1, force=False)

    import zstandard

    from ringleader.report import metrics as metrics_mod
    from ringleader.report.mcap import write_mcap
    from ringleader.report.mcap_writer import zstd_compress
    from ringleader.report.output import (McapWorker, PlotWorker, network_figures, run_metrics,
                                          write_results, write_trajectory_csv)
    from ringleader.report.plot import plot_run  # noqa: F401 (imported: start-up, not timed)
    from ringleader.report.svg import plot_svg
    from ringleader.scenario import load_scenario
    from ringleader.sim.central import simulate

    scn = load_scenario(args.scenario)
    if args.quick:
        scn = scn.with_run(t_end=20.0)
    t_end = scn.run.t_end
    has_leader = scn.leader is not None
    steal0 = steal_s()
    load0 = os.getloadavg()
    names = ["sim", "sim+files", "sim+files-after", "sim+files-seq", "sim+files-png",
             "sim+files-no-plot", "csv", "savetxt",
             "series", "loop_series", "metrics", "svg", "plot", "mcap", "mcap_package",
             "zstd", "zstd_level1"]
    walls: dict = {k: [] for k in names}
    with tempfile.TemporaryDirectory() as tmp:
        res = simulate(scn)  # warm-up (caches, fonts)
        chunks = _chunks_of(res, scn, os.path.join(tmp, "chunks.mcap"))
        write_results(res, os.path.join(tmp, "warm"))
        for r in range(rounds):
            order = names[r % len(names):] + names[:r % len(names)]  # rotated
            for k in order:
                out = os.path.join(tmp, f"{k}{r}")
                t0 = time.perf_counter()
                if k == "sim":
                    simulate(scn)
                elif k == "sim+files":  # as `simulate`: run.mcap written while it runs
                    os.makedirs(out)
                    w = McapWorker(os.path.join(out, "run.mcap"), scn)
                    write_results(simulate(scn, sink=w), out, parallel=True, mcap_worker=w)
                elif k == "sim+files-after":  # session 10: run.mcap in a child forked after
                    write_results(simulate(scn), out, parallel=True)
                elif k == "sim+files-seq":
                    write_results(simulate(scn), out)
                elif k == "sim+files-png":  # as `simulate --png`: the PNG's child forked first
                    os.makedirs(out)
                    worker = PlotWorker()
                    w = McapWorker(os.path.join(out, "run.mcap"), scn, close=[worker._jw])
                    write_results(simulate(scn, sink=w), out, png=True, parallel=worker,
                                  mcap_worker=w)
                elif k == "sim+files-no-plot":
                    os.makedirs(out)
                    w = McapWorker(os.path.join(out, "run.mcap"), scn)
                    write_results(simulate(scn, sink=w), out, plot=False, parallel=True,
                                  mcap_worker=w)
                elif k == "csv":
                    write_trajectory_csv(res, out + ".csv")
                elif k == "savetxt":
                    _savetxt(res, out + ".csv")
                elif k == "series":
                    metrics_mod.formation_error_series(res.traj, has_leader)
                elif k == "loop_series":
                    _loop_series(res.traj, has_leader)
                elif k == "metrics":
                    run_metrics(res)
                elif k in ("mcap", "mcap_package"):
                    write_mcap(out + ".mcap", res.traj, scenario_name=scn.name,
                               obstacles=scn.obstacles,
                               ra=scn.avoidance.ra if scn.avoidance else None,
                               events=res.events, network=network_figures(res),
                               has_leader=has_leader,
                               writer="bulk" if k == "mcap" else "package")
                elif k == "zstd":  # the chunks as run.mcap's writer compresses them
                    packed = sum(len(zstd_compress(c)) for c in chunks)
                elif k == "zstd_level1":  # ... and at zstd's plain level 1 (session 10-11)
                    packed1 = sum(len(zstandard.compress(c, 1)) for c in chunks)
                elif k in ("plot", "svg"):
                    series = metrics_mod.formation_error_series(res.traj, has_leader)
                    t0 = time.perf_counter()  # (the series apart: timed above)
                    (plot_run if k == "plot" else plot_svg)(
                        res.traj, out + (".png" if k == "plot" else ".svg"),
                        obstacles=scn.obstacles,
                        ra=scn.avoidance.ra if scn.avoidance else None, events=res.events,
                        has_leader=has_leader, error_series=series)
                walls[k].append(time.perf_counter() - t0)
        with open(os.path.join(tmp, "csv0.csv")) as a, open(os.path.join(tmp, "savetxt0.csv")) as b:
            same = a.read() == b.read()
        with open(os.path.join(tmp, "mcap0.mcap"), "rb") as a, \
                open(os.path.join(tmp, "mcap_package0.mcap"), "rb") as b:
            same_mcap = a.read() == b.read()
    med = {k: median(v) for k, v in walls.items()}

    # Start-up, in fresh interpreters.
    py = sys.executable
    cli = [py, "-m", "ringleader.cli"]
    cmds = {
        "python -c pass": [py, "-c", "pass"],
        "ringleader --version": cli + ["--version"],
        "imports of simulate": [py, "-c", IMPORTS_SIMULATE + _END],
        "imports of simulate + plot": [py, "-c", IMPORTS_PLOT + _END],
        "ringleader simulate (whole command)": None,
        "... run.mcap by a child forked after the run": None,
        "... run.mcap written in the same process": None,
        "ringleader simulate --png (whole command)": None,
        "ringleader simulate --no-plot (whole command)": None,
    }
    starts: dict = {k: [] for k in cmds}
    with tempfile.TemporaryDirectory() as tmp:
        scen = args.scenario
        if args.quick:
            scen = os.path.join(tmp, "quick.toml")
            with open(args.scenario) as f, open(scen, "w") as g:
                g.write(f.read().replace("t_end = 120.0", "t_end = 20.0"))
        cmds["ringleader simulate (whole command)"] = cli + ["simulate", scen, "--out",
                                                              os.path.join(tmp, "o")]
        # the same command with run.mcap's child forked after the run (session 10's way: no
        # McapWorker), and with no child at all (A/Bs of the two)
        cmds["... run.mcap by a child forked after the run"] = [py, "-c", (
            "import sys; from ringleader import cli; import ringleader.report.output as o; "
            "o.McapWorker = lambda *a, **k: None; "
            f"sys.argv[1:] = ['simulate', {scen!r}, '--out', {os.path.join(tmp, 'a')!r}]; "
            "cli.console()")]
        cmds["... run.mcap written in the same process"] = [py, "-c", (
            "import sys; from ringleader import cli; import ringleader.report.output as o; "
            "o.McapWorker = lambda *a, **k: None; f = o.write_results; "
            "o.write_results = lambda *a, **k: f(*a, **dict(k, parallel=False)); "
            f"sys.argv[1:] = ['simulate', {scen!r}, '--out', {os.path.join(tmp, 's')!r}]; "
            "cli.console()")]
        cmds["ringleader simulate --png (whole command)"] = cli + [
            "simulate", scen, "--out", os.path.join(tmp, "p"), "--png"]
        cmds["ringleader simulate --no-plot (whole command)"] = cli + [
            "simulate", scen, "--out", os.path.join(tmp, "n"), "--no-plot"]
        keys = list(cmds)
        _wall(cmds["ringleader --version"])  # warm the page cache
        for r in range(rounds):
            for k in keys[r % len(keys):] + keys[:r % len(keys)]:
                starts[k].append(_wall(cmds[k], cwd=tmp))
    smed = {k: median(v) for k, v in starts.items()}
    steal1 = steal_s()
    load1 = os.getloadavg()

    rows = [
        ["simulate() alone", f"{med['sim']:.4f}", f"{t_end / med['sim']:.0f}x", "1.00"],
        ["simulate() + files, metrics, plot.svg (ringleader simulate)",
         f"{med['sim+files']:.4f}", f"{t_end / med['sim+files']:.0f}x",
         f"{med['sim+files'] / med['sim']:.2f}"],
        ["... run.mcap by a child forked after the run (session 10)",
         f"{med['sim+files-after']:.4f}", f"{t_end / med['sim+files-after']:.0f}x",
         f"{med['sim+files-after'] / med['sim']:.2f}"],
        ["... all in one process", f"{med['sim+files-seq']:.4f}",
         f"{t_end / med['sim+files-seq']:.0f}x", f"{med['sim+files-seq'] / med['sim']:.2f}"],
        ["... and plot.png drawn in a child (--png)", f"{med['sim+files-png']:.4f}",
         f"{t_end / med['sim+files-png']:.0f}x",
         f"{med['sim+files-png'] / med['sim']:.2f}"],
        ["simulate() + files, metrics (no plot)", f"{med['sim+files-no-plot']:.4f}",
         f"{t_end / med['sim+files-no-plot']:.0f}x",
         f"{med['sim+files-no-plot'] / med['sim']:.2f}"],
    ]
    parts = [
        ["trajectory.csv (this writer)", f"{med['csv']:.4f}",
         f"np.savetxt {med['savetxt']:.4f}", f"{med['savetxt'] / med['csv']:.2f}x"],
        ["formation error series (arrays)", f"{med['series']:.4f}",
         f"per-sample loop {med['loop_series']:.4f} (x3 before)",
         f"{3 * med['loop_series'] / med['series']:.0f}x"],
        ["run_metrics (metrics.json's dict)", f"{med['metrics']:.4f}", "", ""],
        ["plot.svg (report/svg.py)", f"{med['svg']:.4f}",
         f"plot.png (matplotlib) {med['plot']:.4f}", f"{med['plot'] / med['svg']:.1f}x"],
        ["run.mcap (bulk writer)", f"{med['mcap']:.4f}",
         f"mcap package's Writer {med['mcap_package']:.4f}",
         f"{med['mcap_package'] / med['mcap']:.2f}x"],
        [f"run.mcap's chunks, zstd ({sum(map(len, chunks)) / 1e6:.1f} MB -> "
         f"{packed / 1e6:.2f} MB)", f"{med['zstd']:.4f}",
         f"zstd level 1 {med['zstd_level1']:.4f} (-> {packed1 / 1e6:.2f} MB)",
         f"{med['zstd_level1'] / med['zstd']:.2f}x"],
    ]
    srows = [[k, f"{v:.3f}"] for k, v in smed.items()]
    whole = smed["ringleader simulate (whole command)"]
    # start-up = the CLI's imports (those of simulate); everything after them is the work
    beyond_cli = whole - smed["imports of simulate"]
    # --png: matplotlib is imported by the PNG's child, forked before the run, while the parent
    # simulates (here counted as start-up, so this figure flatters --png)
    beyond = smed["ringleader simulate --png (whole command)"] - smed["imports of simulate + plot"]
    beyond_no_plot = smed["ringleader simulate --no-plot (whole command)"] - smed["imports of simulate"]
    beyond_one = smed["... run.mcap written in the same process"] - smed["imports of simulate"]
    beyond_after = (smed["... run.mcap by a child forked after the run"]
                    - smed["imports of simulate"])
    print(f"{os.path.relpath(args.scenario, REPO)}: t = 0 .. {t_end:g}, {len(res.traj)} rows; "
          f"median of {rounds} rounds; load average {load0[0]:.1f} -> {load1[0]:.1f}")
    print(table(["in one process", "wall s", "x real time", "/ simulate()"], rows))
    print()
    print(table(["part", "wall s", "before", "gain"], parts))
    print(f"trajectory.csv byte for byte np.savetxt's: {same}")
    print(f"run.mcap byte for byte the mcap package Writer's: {same_mcap}")
    print()
    print(table(["fresh interpreter", "wall s"], srows))
    print(f"the whole command less the CLI's imports (start-up): {beyond_cli:.3f} s "
          f"({t_end / beyond_cli:.0f}x real time); --no-plot: {beyond_no_plot:.3f} s "
          f"({t_end / beyond_no_plot:.0f}x)")
    # the same round's runs side by side (the machine drifts between rounds): the median of
    # the differences, and in how many rounds the command was the faster
    def paired(k):
        d = [a - b for a, b in zip(starts["ringleader simulate (whole command)"], starts[k])]
        return median(d), sum(x < 0 for x in d)

    d_after, n_after = paired("... run.mcap by a child forked after the run")
    d_one, n_one = paired("... run.mcap written in the same process")
    print(f"the same with run.mcap by a child forked after the run (session 10): "
          f"{beyond_after:.3f} s ({t_end / beyond_after:.0f}x); written in the same process: "
          f"{beyond_one:.3f} s ({t_end / beyond_one:.0f}x)")
    print(f"round by round, the command less the child forked after the run: {d_after * 1e3:+.1f} ms "
          f"(faster in {n_after} of {rounds}); less one process: {d_one * 1e3:+.1f} ms "
          f"(faster in {n_one} of {rounds})")
    print(f"--png, less the imports of simulate and of matplotlib: {beyond:.3f} s "
          f"({t_end / beyond:.0f}x real time)" if beyond > 0 else "")
    out = {"scenario": args.scenario, "t_end": t_end, "rows": len(res.traj), "rounds": rounds,
           "in_process_median_s": med, "in_process_all_s": walls,
           "speedup_over_real_time": {"simulate": t_end / med["sim"],
                                      "end_to_end": t_end / med["sim+files"],
                                      "end_to_end_png_in_a_child":
                                          t_end / med["sim+files-png"],
                                      "end_to_end_no_plot": t_end / med["sim+files-no-plot"]},
           "csv_same_bytes_as_savetxt": same, "mcap_same_bytes_as_package": same_mcap,
           "start_up_median_s": smed, "start_up_all_s": starts,
           "whole_command_png_less_imports_s": beyond,
           "whole_command_less_cli_imports_s": beyond_cli,
           "whole_command_no_plot_less_cli_imports_s": beyond_no_plot,
           "whole_command_one_process_less_cli_imports_s": beyond_one,
           "whole_command_child_after_the_run_less_cli_imports_s": beyond_after,
           "paired_whole_minus_child_after_s": d_after, "paired_whole_faster_rounds": n_after,
           "paired_whole_minus_one_process_s": d_one, "paired_whole_faster_than_one": n_one,
           "load_average_before_after": [load0, load1],
           "cpu_stolen_s": (steal1 - steal0) if steal0 is not None and steal1 is not None
           else None}
    print("saved", save("quick/end_to_end" if args.quick else "end_to_end", out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
