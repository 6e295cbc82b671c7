"""Writing a run's results: trajectory.csv, metrics.json, plot.png (see docs/scenarios.md)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .metrics import compute_metrics, time_to_formation
from .sim import SimResult

__all__ = ["CSV_HEADER", "write_trajectory_csv", "run_metrics", "write_results"]

CSV_HEADER = "t,id,x,y,vx,vy,status"


def write_trajectory_csv(res: SimResult, path: str | os.PathLike) -> None:
    """One row per present body per sample; id 0 = leader / fixed centre; status 0 active, 1 frozen.

    Times are written from the integer step count (t = k dt), so the last rows are exactly t_end.
    Numbers use 10 significant digits; the same input gives the same bytes.
    """
    tr = res.traj
    cols = np.column_stack([tr.t, tr.ids, tr.pos, tr.vel, tr.status])
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write(CSV_HEADER + "\n")
        np.savetxt(f, cols, fmt=["%.10g", "%d", "%.10g", "%.10g", "%.10g", "%.10g", "%d"],
                   delimiter=",")


def run_metrics(res: SimResult) -> dict[str, Any]:
    """metrics.json contents: see docs/metrics.md."""
    scn = res.scenario
    m = compute_metrics(
        res.traj,
        res.stats,
        radius_alpha=scn.formation.radius if scn.formation else None,
        obstacles=[(o.center, o.half_size) for o in scn.obstacles],
        has_leader=scn.leader is not None,
    )
    last = res.events[-1]["t"] if res.events else None
    m["time_to_formation_after_last_event"] = (
        time_to_formation(res.traj, since=last, tol=m["formation_tol"]) if last is not None else None
    )
    m["scenario"] = scn.name
    m["dt"] = res.dt
    m["t_end"] = res.t_end
    m["events"] = res.events
    m["saturated_steps"] = int(res.stats.get("saturated_steps", 0))
    m["coincident_steps"] = int(res.stats.get("coincident_steps", 0))
    return m


def write_results(res: SimResult, out_dir: str | os.PathLike, *, plot: bool = True) -> dict[str, Any]:
    """Write trajectory.csv, metrics.json and (optionally) plot.png into out_dir; return metrics."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_trajectory_csv(res, out / "trajectory.csv")
    m = run_metrics(res)
    with open(out / "metrics.json", "w", encoding="utf-8") as f:
        json.dump(m, f, indent=2, sort_keys=True, allow_nan=False)
        f.write("\n")
    if plot:
        from .plot import plot_run

        scn = res.scenario
        plot_run(
            res.traj,
            out / "plot.png",
            title=f"{scn.name}: t = 0 .. {res.t_end:g}",
            obstacles=[(o.center, o.half_size) for o in scn.obstacles],
            ra=scn.avoidance.ra if scn.avoidance else None,
            events=[(e["t"], f"{e['action']} {e['robot']}") for e in res.events],
            has_leader=scn.leader is not None,
        )
    return m
