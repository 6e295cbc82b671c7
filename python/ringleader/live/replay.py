"""``ringleader view OUT_DIR``: a finished run (``simulate`` or ``swarm``) replayed in the live
page (docs/live.md, "Replay"). The frames come from the run's own files: trajectory.csv (the
positions and statuses at each sample), metrics.json and network.json (the events, a swarm's
with their ``source``), run.mcap (the obstacles); the page asks for the frame at a time and gets
the sample at or just before it, with each robot's last five seconds as its trail. A unicycle
run's robots (trajectory.csv's theta column) are at their axle centres with their heading.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..results import Trajectory

__all__ = ["Replay", "ReplayError", "serve"]

TRAIL_S = 5.0  # mission seconds of trail
TRAIL_POINTS = 60  # points of a trail sent
SERIES_POINTS = 2000  # points of e(t) sent with the scene


class ReplayError(ValueError):
    """An output folder that cannot be replayed (the message names the file)."""


def _read_trajectory(path: Path) -> Trajectory:
    """trajectory.csv as written by report/output.py: a point-mass run's 7 columns, or a
    unicycle run's 10 (then theta, v, omega after status: Trajectory.pose)."""
    from ..report.output import CSV_HEADER, CSV_HEADER_UNICYCLE

    try:
        with open(path, encoding="ascii") as f:
            head = f.readline().strip()
            if head not in (CSV_HEADER, CSV_HEADER_UNICYCLE):
                raise ReplayError(f"{path}: not a trajectory.csv (header {head[:60]!r})")
            a = np.loadtxt(f, delimiter=",", ndmin=2)
    except OSError as e:
        raise ReplayError(f"{path}: {e.strerror or e}") from None
    except ValueError as e:
        if isinstance(e, ReplayError):
            raise
        raise ReplayError(f"{path}: not a trajectory.csv ({str(e)[:80]})") from None
    if a.size == 0:
        raise ReplayError(f"{path}: no rows")
    width = len(head.split(","))
    if a.shape[1] != width or not np.all(np.isfinite(a)):
        raise ReplayError(f"{path}: rows must be {width} finite numbers ({head})")
    try:
        return Trajectory(a[:, 0], a[:, 1].astype(np.int64), a[:, 2:4], a[:, 4:6],
                          a[:, 6].astype(np.int8), pose=a[:, 7:10] if width == 10 else None)
    except ValueError as e:
        raise ReplayError(f"{path}: {e}") from None


def _read_json(path: Path) -> Optional[dict]:
    if not path.exists():
        return None
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ReplayError(f"{path}: not JSON ({str(e)[:80]})") from None
    return d if isinstance(d, dict) else None


def _obstacles_from_mcap(path: Path) -> list[dict]:
    """The obstacles of run.mcap's /obstacles (report/mcap.py writes them: a rectangle as a cube,
    a polygon as its outline and ellipse, closed lines), as live.feed.scene_info gives them: []
    without one."""
    if not path.exists():
        return []
    from mcap.reader import make_reader

    out = []
    try:
        with open(path, "rb") as f:
            for _s, _c, m in make_reader(f).iter_messages(topics=["/obstacles"]):
                for e in json.loads(m.data).get("entities", []):
                    meta = {kv["key"]: kv["value"] for kv in e.get("metadata", [])}
                    if e.get("cubes"):  # a rectangle
                        cube = e["cubes"][0]
                        p, s = cube["pose"]["position"], cube["size"]
                        d = {"center": [p["x"], p["y"]], "half_size": [s["x"] / 2, s["y"] / 2]}
                    else:  # a polygon: its outline, then its ellipse (closed lines)
                        poly = np.array([[q["x"], q["y"]] for q in e["lines"][0]["points"]])
                        ell = np.array([[q["x"], q["y"]] for q in e["lines"][1]["points"]])
                        lo, hi = poly.min(axis=0), poly.max(axis=0)
                        d = {"center": ((lo + hi) / 2).tolist(),
                             "half_size": ((hi - lo) / 2).tolist(), "polygon": poly.tolist(),
                             "ellipse_center": ell.mean(axis=0).tolist(),  # (evenly spaced)
                             "angle": float(meta.get("ellipse_angle_rad", 0.0))}
                    for key, name in (("ellipse_semi_axes", "ellipse"),
                                      ("active_region_semi_axes", "active")):
                        if key in meta:
                            d[name] = [float(v) for v in meta[key].split(",")]
                    d.setdefault("ellipse", [math.sqrt(2) * d["half_size"][0],
                                             math.sqrt(2) * d["half_size"][1]])
                    out.append(d)
                break
    except Exception as e:  # (a damaged file: the replay goes on without obstacles)
        raise ReplayError(f"{path}: cannot read the obstacles ({str(e)[:80]})") from None
    return out


class Replay:
    """A finished run's files, and the frame at any time."""

    def __init__(self, out_dir: str | Path) -> None:
        from ..report.metrics import formation_error_series

        out = Path(out_dir)
        if not out.is_dir():
            raise ReplayError(f"{out}: not a folder")
        self.traj = _read_trajectory(out / "trajectory.csv")
        metrics = _read_json(out / "metrics.json") or {}
        network = _read_json(out / "network.json")
        events = (network or {}).get("events") or metrics.get("events") or []
        self.events = [{"t": float(e.get("t", 0.0)), "action": str(e.get("action", "")),
                        "robot": e.get("robot"), "source": e.get("source")}
                       for e in events if isinstance(e, dict)]
        self.name = str(metrics.get("scenario") or out.name)
        self.obstacles = _obstacles_from_mcap(out / "run.mcap")
        self.times = self.traj.times()
        self.t_end = float(self.times[-1])
        has_leader = bool(np.any(self.traj.ids == 0))
        _t, self.err = formation_error_series(self.traj, has_leader or None)
        self.paths = {int(i): self.traj.path(int(i)) for i in self.traj.body_ids()}
        # a unicycle run's headings (theta, rad), row for row with paths[id]; None: point masses
        pose = self.traj.pose
        self.headings = (None if pose is None else
                         {i: pose[self.traj.ids == i, 0] for i in self.paths})
        self.delivery = (network or {}).get("delivery_ratio")

    def hello(self) -> dict[str, Any]:
        step = max(1, self.times.size // SERIES_POINTS)
        err = [[float(t), (float(e) if math.isfinite(e) else None)]
               for t, e in zip(self.times[::step], self.err[::step])]
        ids = [i for i in self.paths if i >= 1]
        return {"type": "hello", "mode": "replay", "name": self.name, "t_end": self.t_end,
                "speed_set": None, "control_period": None, "ids": ids, "starts": {},
                "obstacles": self.obstacles, "has_leader": 0 in self.paths,
                "events": self.events, "series": {"error": err}, "delivery": self.delivery}

    def frame_at(self, t: float) -> dict[str, Any]:
        """The sample at or just before mission time t (the first one before the start)."""
        t = float(t) if isinstance(t, (int, float)) and math.isfinite(float(t)) else 0.0
        k = max(0, int(np.searchsorted(self.times, t + 1e-9, side="right")) - 1)
        tk = float(self.times[k])
        ids, pos, _vel, st = self.traj.at(tk)
        here = {int(i): (float(p[0]), float(p[1]), int(s)) for i, p, s in zip(ids, pos, st)}
        robots, trails = [], {}
        for rid, (pt, pp, _ps) in self.paths.items():
            if rid < 1 or pt[0] > tk + 1e-9:
                continue
            j = int(np.searchsorted(pt, tk + 1e-9, side="right"))
            i0 = int(np.searchsorted(pt, tk - TRAIL_S, side="left"))
            tr = pp[i0:j]
            if tr.shape[0] > TRAIL_POINTS:
                tr = tr[np.linspace(0, tr.shape[0] - 1, TRAIL_POINTS).astype(int)]
            if rid in here:
                x, y, s = here[rid]
                status = "frozen" if s == 1 else "active"
                trails[str(rid)] = tr.tolist()
            else:  # it was here before and is not now: gone, where it was last seen
                x, y = (float(v) for v in pp[j - 1])
                status = "gone"
            r = [rid, x, y, None, None, status, 0]
            if self.headings is not None:  # theta at the sample shown (or where last seen)
                r.append(float(self.headings[rid][j - 1]))
            robots.append(r)
        leader = list(here[0][:2]) if 0 in here else None
        e = float(self.err[k])
        return {"type": "frame", "t": tk, "speed": None, "robots": robots, "leader": leader,
                "error": e if math.isfinite(e) else None, "delivery": self.delivery,
                "heard": {}, "net": None, "trails": trails, "events": self.events,
                "add_ids": []}

    def handle(self, req: dict) -> Optional[dict]:
        if req.get("type") == "frame_at":
            return self.frame_at(req.get("t", 0.0))
        if req.get("type") == "action":
            return {"type": "reply", "ok": False, "message": "a replay cannot be steered"}
        return None


def serve(out_dir: str | Path, listen: str):
    """Start the replay page of ``out_dir`` on ``listen`` ([HOST:]PORT); returns the server."""
    from .server import ListenError, LiveServer, parse_listen

    rp = Replay(out_dir)
    host, port = parse_listen(listen, "--listen")
    server = LiveServer(host, port, rp.hello(), handler=rp.handle)
    try:
        server.start()
    except OSError as e:
        raise ListenError(f"--listen: cannot listen on {host}:{port}: {e.strerror or e}") \
            from None
    return server
