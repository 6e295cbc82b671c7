"""Writing a run's results: trajectory.csv, metrics.json, plot.png (see docs/scenarios.md).

Every file is written atomically (:func:`atomic_path`: a temporary file in the same folder,
flushed to disk, then renamed over the target), so a reader, or a run killed half-way, never
sees half a file; every JSON file is strict JSON (:func:`write_json`: a value that is not finite
is written as null and counted, never as ``Infinity`` or ``NaN``).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .metrics import compute_metrics, time_to_formation
from ..results import SimResult

__all__ = ["CSV_HEADER", "write_trajectory_csv", "run_metrics", "write_results", "atomic_path",
           "finite_json", "write_json"]

CSV_HEADER = "t,id,x,y,vx,vy,status"
#: unicycle runs (Trajectory.pose): x, y the axle centre, then the heading (rad), v and omega
CSV_HEADER_UNICYCLE = CSV_HEADER + ",theta,v,omega"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder (same suffix, so writers that go by the
    suffix, like matplotlib's, pick the same format); when the block ends without an exception
    the file is flushed to disk (fsync) and renamed over ``path`` (os.replace: atomic on POSIX);
    otherwise it is removed and ``path`` is left as it was."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)  # as open() would have made it (mkstemp: 0600)
        yield tmp_path
        with open(tmp_path, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        raise


def finite_json(obj: Any) -> tuple[Any, int]:
    """A copy of ``obj`` (dicts, lists, tuples, numbers, strings, None, NumPy scalars and
    arrays) that strict JSON can hold: each float that is not finite becomes None; NumPy values
    become plain Python ones. Returns (copy, how many values were replaced)."""
    count = 0

    def walk(o):
        nonlocal count
        if isinstance(o, bool) or o is None or isinstance(o, str):
            return o
        if isinstance(o, int):
            return o
        if isinstance(o, float):
            if math.isfinite(o):
                return o
            count += 1
            return None
        if isinstance(o, np.generic):
            return walk(o.item())
        if isinstance(o, np.ndarray):
            return walk(o.tolist())
        if isinstance(o, dict):
            return {(k if isinstance(k, str) else str(walk(k))): walk(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [walk(v) for v in o]
        if isinstance(o, Path):
            return str(o)
        raise TypeError(f"not JSON-serialisable: {type(o).__name__}")

    return walk(obj), count


def write_json(path: str | os.PathLike, obj: Any) -> int:
    """Write ``obj`` to ``path`` as strict JSON (indent 2, sorted keys, a final newline),
    atomically; values that are not finite are written as null. Returns how many were."""
    clean, count = finite_json(obj)
    text = json.dumps(clean, indent=2, sort_keys=True, allow_nan=False) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return count


def write_trajectory_csv(res: SimResult, path: str | os.PathLike) -> None:
    """One row per present body per sample; id 0 = leader / fixed centre; status 0 active, 1 frozen.

    Times are written from the integer step count (t = k dt), so the last rows are exactly t_end.
    Numbers use 10 significant digits; the same input gives the same bytes.
    """
    tr = res.traj
    pose = getattr(tr, "pose", None)
    cols = np.column_stack([tr.t, tr.ids, tr.pos, tr.vel, tr.status]
                           + ([pose] if pose is not None else []))
    fmt = ["%.10g", "%d", "%.10g", "%.10g", "%.10g", "%.10g", "%d"] + \
        (["%.10g"] * 3 if pose is not None else [])
    with atomic_path(path) as tmp, open(tmp, "w", encoding="ascii", newline="\n") as f:
        f.write((CSV_HEADER if pose is None else CSV_HEADER_UNICYCLE) + "\n")
        np.savetxt(f, cols, fmt=fmt, delimiter=",")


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


def write_results(res: SimResult, out_dir: str | os.PathLike, *, plot: bool = True,
                  nulled: dict | None = None) -> dict[str, Any]:
    """Write trajectory.csv, metrics.json and (optionally) plot.png into out_dir; return metrics.
    ``nulled``: if given, ``nulled["metrics.json"]`` = how many non-finite values were written
    as null (compute_metrics writes null itself where a value is undefined: 0 is the rule)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_trajectory_csv(res, out / "trajectory.csv")
    m, n_null = finite_json(run_metrics(res))
    write_json(out / "metrics.json", m)
    if nulled is not None:
        nulled["metrics.json"] = n_null
    if plot:
        from .plot import plot_run

        scn = res.scenario
        with atomic_path(out / "plot.png") as tmp:
            plot_run(
                res.traj,
                tmp,
                title=f"{scn.name}: t = 0 .. {res.t_end:g}",
                obstacles=[(o.center, o.half_size) for o in scn.obstacles],
                ra=scn.avoidance.ra if scn.avoidance else None,
                events=[(e["t"], f"{e['action']} {e['robot']}") for e in res.events],
                has_leader=scn.leader is not None,
            )
    return m
