#!/usr/bin/env python3
"""Wall time of the paper's Scenario 3 (scenarios/paper/scenario3.toml) simulated to t = 120.

Times ringleader.sim.simulate(load_scenario(path)) (build the world, step, record the samples
into arrays) and, separately, writing the trajectory CSV with ringleader.report.output's writer;
median of 7 runs; speed-up over real time = t_end / wall.

    python3 benchmarks/bench_scenario3.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import REPO, median, save, table, use_repo_python  # noqa: E402

use_repo_python()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="t_end = 10, 3 runs (CI smoke)")
    ap.add_argument("--scenario", default=str(REPO / "scenarios" / "paper" / "scenario3.toml"))
    args = ap.parse_args()

    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    try:
        from ringleader.report.output import write_trajectory_csv
    except ImportError:
        write_trajectory_csv = None

    scn = load_scenario(args.scenario)
    t_end = 10.0 if args.quick else 120.0
    runs = 3 if args.quick else 7
    if abs(scn.run.t_end - t_end) > 1e-12:
        scn = scn.with_run(t_end=t_end)
    simulate(scn.with_run(t_end=min(1.0, t_end)))  # warm-up (imports, caches)
    sim_walls, csv_walls, rows_out = [], [], None
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(runs):
            t0 = time.perf_counter()
            res = simulate(scn)
            sim_walls.append(time.perf_counter() - t0)
            if write_trajectory_csv is not None:
                t0 = time.perf_counter()
                write_trajectory_csv(res, os.path.join(tmp, "trajectory.csv"))
                csv_walls.append(time.perf_counter() - t0)
                csv_bytes = os.path.getsize(os.path.join(tmp, "trajectory.csv"))
        rows_out = int(res.traj.t.size)
    sim = median(sim_walls)
    out = {"scenario": args.scenario, "t_end": res.t_end, "dt": res.dt, "steps": int(round(res.t_end / res.dt)),
           "bodies": int(res.traj.ids.max() + 1) if rows_out else 0, "samples_rows": rows_out,
           "runs": runs, "simulate_wall_s_median": sim, "simulate_wall_s_all": sim_walls,
           "simulate_speedup_over_real_time": res.t_end / sim,
           "simulate_wall_s_reported_by_sim": res.wall_s}
    rows = [["simulate() (build + step + record)", f"{sim:.4f}", f"{res.t_end / sim:.0f}x"]]
    if csv_walls:
        csv = median(csv_walls)
        out.update({"csv_wall_s_median": csv, "csv_wall_s_all": csv_walls, "csv_bytes": csv_bytes,
                    "total_wall_s_median": sim + csv,
                    "total_speedup_over_real_time": res.t_end / (sim + csv)})
        rows.append(["write_trajectory_csv()", f"{csv:.4f}", ""])
        rows.append(["simulate() + CSV", f"{sim + csv:.4f}", f"{res.t_end / (sim + csv):.0f}x"])
    print(f"{os.path.relpath(args.scenario, REPO)}: t = 0 .. {res.t_end:g}, dt = {res.dt:g} "
          f"({out['steps']} steps), {rows_out} sample rows; median of {runs}")
    print(table(["what", "wall s", "x real time"], rows))
    print("saved", save("quick/bench_scenario3" if args.quick else "bench_scenario3", out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
