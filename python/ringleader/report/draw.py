"""Drawing shared by plot.png (report/plot.py) and swarm.gif (report/gif.py): robot colours,
obstacles as they are (rectangle or polygon) with their ellipse and active region, events as
markers where and when they happened, and the legend entries of both.

Matplotlib's object API only (no pyplot). Artists that a test looks for carry a ``gid``:
``event-<k>`` (the k-th event's marker and label), ``end-<id>`` (a robot's id at the end of its
path), ``gone-<id>`` (a robot no longer there), ``obstacle-<j>`` (the j-th obstacle's outline).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..results import distinct
from .metrics import LEADER_ID, ObstacleShape, Trajectory, formation_shape, obstacle_shapes

__all__ = [
    "EVENT_STYLE",
    "EventMark",
    "MAP_MARGIN",
    "MAP_MARGIN_MIN",
    "MAP_MIN_RATIO",
    "Paths",
    "draw_events",
    "draw_obstacles",
    "event_marks",
    "TAB10",
    "map_limits",
    "robot_color",
    "robot_hex",
]

#: Marker and colour of each event's action (hollow markers, drawn over the paths): faults in
#: red, what brings a robot back in green, the network's in purple.
EVENT_STYLE: dict[str, tuple[str, str]] = {
    "kill": ("o", "C3"), "freeze": ("D", "C3"), "stop": ("s", "C3"), "restart": ("*", "C3"),
    "unfreeze": ("d", "C2"), "resume": (">", "C2"), "add": ("P", "C2"),
    "partition": ("^", "C4"), "heal": ("v", "C4"), "impair": ("h", "C4"),
}
_OTHER_STYLE = ("o", "C3")
GONE_COLOR = "0.55"

#: Points drawn of a path: a figure 880 pixels wide cannot show more (a path longer than this is
#: thinned by a fixed stride, its last point kept).
_MAX_PLOT_POINTS = 1500
#: Points drawn of e(t): its samples taken in buckets, each bucket's least and greatest kept (in
#: time order), so a spike shows however many samples there are.
_MAX_ERROR_BUCKETS = 1000
_E_FLOOR = 1e-6


#: The map's margin about the paths: this share of their larger extent, plus MAP_MARGIN_MIN
#: (nondimensional), on every side.
MAP_MARGIN = 0.05
MAP_MARGIN_MIN = 0.5
#: The map's shorter side is at least this share of its longer one (a straight run along one
#: axis still gets a readable strip, not a line).
MAP_MIN_RATIO = 0.25


def _thin(x: np.ndarray) -> np.ndarray:
    """Deterministic stride thinning of a long path, always keeping the last point."""
    n = x.shape[0]
    if n <= _MAX_PLOT_POINTS:
        return x
    step = int(math.ceil(n / _MAX_PLOT_POINTS))
    idx = np.arange(0, n, step)
    return x[idx] if idx[-1] == n - 1 else x[np.r_[idx, n - 1]]


def _envelope(t: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, e) reduced to each bucket's least and greatest point, in time order, when longer than
    2 * _MAX_ERROR_BUCKETS points (the curve's envelope: what a figure can show of it)."""
    n = t.shape[0]
    if n <= 2 * _MAX_ERROR_BUCKETS:
        return t, e
    size = int(math.ceil(n / _MAX_ERROR_BUCKETS))
    pad = (-n) % size
    ep = np.concatenate([e, np.full(pad, e[-1])]).reshape(-1, size)
    base = np.arange(ep.shape[0]) * size
    lo = base + np.argmin(ep, axis=1)
    hi = base + np.argmax(ep, axis=1)
    idx = distinct(np.minimum(np.concatenate([lo, hi, [0, n - 1]]), n - 1))
    return t[idx], e[idx]


def _percent(v: float, _pos: Any = None) -> str:
    """A tick label of e as a percentage, in plain text (no mathtext to lay out)."""
    p = 100.0 * v
    return f"{p:.0f} %" if p >= 1.0 else f"{p:.2g} %"


def map_limits(traj: Trajectory) -> tuple[tuple[float, float], tuple[float, float]]:
    """((x0, x1), (y0, y1)) of the map: the extent of every body's samples (robots and leader),
    MAP_MARGIN of its larger side plus MAP_MARGIN_MIN on each side, the shorter side widened
    about its middle to MAP_MIN_RATIO of the longer one."""
    if not len(traj):
        return (-1.0, 1.0), (-1.0, 1.0)
    x, y = traj.pos[:, 0], traj.pos[:, 1]  # (column by column: 15x NumPy's axis=0 on (n, 2))
    lo = np.array([x.min(), y.min()])
    hi = np.array([x.max(), y.max()])
    span = hi - lo
    big = float(span.max())
    for k in range(2):
        short = MAP_MIN_RATIO * big
        if span[k] < short:
            mid = 0.5 * (lo[k] + hi[k])
            lo[k], hi[k] = mid - 0.5 * short, mid + 0.5 * short
    m = MAP_MARGIN * big + MAP_MARGIN_MIN
    return (float(lo[0] - m), float(hi[0] + m)), (float(lo[1] - m), float(hi[1] + m))


def _final_shape(traj: Trajectory, t_end: float, final_ids, has_leader):
    ids, pos, _vel, st = traj.at(t_end)
    if final_ids is not None:
        keep = np.isin(ids, np.asarray(list(final_ids), dtype=np.int64)) | (ids == LEADER_ID)
        st = np.where(ids >= 1, 0, st).astype(np.int8)  # the caller chose the members
        ids, pos, st = ids[keep], pos[keep], st[keep]
    return formation_shape(ids, pos, st, has_leader), (ids, pos, st)


def _closed(p: np.ndarray) -> np.ndarray:
    return np.vstack([p, p[:1]]) if p.shape[0] >= 3 else p


def _outward(p: np.ndarray, centre: np.ndarray, pts: float = 8.0) -> tuple[float, float]:
    """An offset in points from centre's side of p: a label pushed away from the polygon."""
    d = np.asarray(p, dtype=np.float64) - centre
    n = float(np.hypot(d[0], d[1]))
    if not (n > 1e-12 and math.isfinite(n)):
        return (pts * 0.7, pts * 0.7)
    return (pts * float(d[0]) / n, pts * float(d[1]) / n)


#: matplotlib's tab10 cycle as hex colours (robot 1 = C0), written out so that plot.svg and
#: run.mcap draw the robots in plot.png's colours without loading matplotlib.
TAB10 = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
         "#7f7f7f", "#bcbd22", "#17becf")


def robot_color(body_id: int) -> str:
    """Stable colour per robot id (matplotlib's tab10 cycle, robot 1 = C0)."""
    return f"C{(int(body_id) - 1) % 10}"


def robot_hex(body_id: int) -> str:
    """:func:`robot_color` as a hex colour (TAB10)."""
    return TAB10[(int(body_id) - 1) % 10]


@dataclass(frozen=True)
class EventMark:
    """One event as drawn: when (mission time), what, which robot (0 or None: the whole team,
    a partition, a heal, an impairment) and the text beside its marker."""

    t: float
    action: str
    robot: int | None
    text: str


def event_marks(events: Any) -> list[EventMark]:
    """Events as :class:`EventMark`: dicts with ``t``, ``action``, ``robot`` (what every run
    records: metrics.json's ``events``), (t, label) pairs, or bare times."""
    out = []
    for ev in events or ():
        if isinstance(ev, dict):
            t = float(ev["t"])
            action = str(ev.get("action", ev.get("label", "")))
            rid = ev.get("robot")
            rid = int(rid) if rid else None
            text = ev.get("label") or (f"{action} {rid}" if rid else action)
        elif isinstance(ev, (int, float, np.floating, np.integer)):
            t, action, rid, text = float(ev), "", None, ""
        else:  # (t, label): a label "action robot" ("kill 6") names the robot too
            t, text = float(ev[0]), str(ev[1]) if len(ev) > 1 else ""
            words = text.split()
            action = words[0] if words else ""
            rid = int(words[1]) if len(words) == 2 and words[1].isdigit() else None
            rid = rid or None
        out.append(EventMark(t, action, rid, str(text)))
    return out


class Paths:
    """Every body's (t, pos, status) over the samples where it is there, taken from the
    trajectory once (a figure and a GIF's frames look them up many times)."""

    def __init__(self, traj: Trajectory) -> None:
        self.traj = traj
        self.times = traj.times()
        ids = traj.ids
        if ids.size and 0 <= int(ids.min()) and int(ids.max()) < 1 << 15:
            ids = ids.astype(np.int16)  # (the same order: NumPy's stable sort of 16-bit keys is a
            #                             radix sort, twice as fast as its merge sort of 64-bit)
        order = np.argsort(ids, kind="stable")  # rows by id, in time order within one
        ids = traj.ids[order]
        cut = np.flatnonzero(np.diff(ids)) + 1
        self.by_id: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for rows in np.split(order, cut) if order.size else ():
            rid = int(traj.ids[rows[0]])
            self.by_id[rid] = (traj.t[rows], traj.pos[rows], traj.status[rows])

    def robots(self) -> list[int]:
        return sorted(i for i in self.by_id if i >= 1)

    def position(self, rid: int, t: float) -> np.ndarray | None:
        """Where body ``rid`` was at time t: its last sample at or before t (a killed robot:
        where it died), else its first after t (a robot added at t); None if never there."""
        p = self.by_id.get(int(rid))
        if p is None:
            return None
        j = int(np.searchsorted(p[0], t + 1e-9, side="right")) - 1
        return p[1][max(j, 0)]

    def team_position(self, t: float) -> np.ndarray | None:
        """The leader's position at t (or the robots' centroid there, with no leader)."""
        lead = self.position(LEADER_ID, t)
        if lead is not None:
            return lead
        if not self.times.size:
            return None
        ids, pos, _v, _s = self.traj.at(float(np.clip(t, self.times[0], self.times[-1])))
        rob = ids >= 1
        return pos[rob].mean(axis=0) if rob.any() else None


def _ellipse_patch(e: tuple[float, float, float, float, float], **kw: Any):
    from matplotlib.patches import Ellipse

    cx, cy, a, b, ang = e
    return Ellipse((cx, cy), 2 * a, 2 * b, angle=math.degrees(ang), fill=False, **kw)


def draw_obstacles(ax, obstacles: Any, ra: float | None = None, *, labels: bool = True,
                   lw: float = 0.8) -> list[ObstacleShape]:
    """Each obstacle as it is (the filled rectangle or polygon, ``gid`` obstacle-<j>), its
    minimum-area ellipse (solid) and, with ``ra`` > 0, its active region's boundary, the level
    1 + ra^2 of the same ellipse (dotted). ``labels``: legend labels on the first one. Returns
    the shapes drawn (:func:`~ringleader.report.metrics.obstacle_shapes`)."""
    from matplotlib.patches import Polygon

    shapes = obstacle_shapes(obstacles)
    for k, ob in enumerate(shapes):
        first = labels and k == 0
        patch = Polygon(ob.outline(), closed=True, facecolor="0.6", edgecolor="0.3", lw=lw,
                        zorder=1, label="obstacle" if first else None)
        patch.set_gid(f"obstacle-{k}")
        ax.add_patch(patch)
        ax.add_patch(_ellipse_patch(ob.ellipse_at(1.0), edgecolor="0.25", lw=lw, ls="-",
                                    zorder=1, label="minimum ellipse" if first else None))
        if ra is not None and ra > 0:
            ax.add_patch(_ellipse_patch(ob.ellipse_at(1.0 + float(ra) ** 2), edgecolor="0.25",
                                        lw=lw + 0.1, ls=":", zorder=1,
                                        label="active region" if first else None))
    return shapes


def draw_events(ax, paths: Paths, marks: Sequence[EventMark], *, until: float = math.inf,
                ms: float = 11.0, fontsize: float = 7.0, legend: bool = True) -> int:
    """A hollow marker per event (EVENT_STYLE) at the robot's position at the event's time (the
    team's, the leader's, for an event of no one robot), labelled with the action, the robot
    and the time; events after ``until`` are left out. Legend labels: one per action. Returns
    the number of markers drawn."""
    seen: set = set()
    n = 0
    for k, ev in enumerate(marks):
        if ev.t > until + 1e-9:
            continue
        p = paths.position(ev.robot, ev.t) if ev.robot else None
        if p is None:
            p = paths.team_position(ev.t)
        if p is None:
            continue
        marker, color = EVENT_STYLE.get(ev.action, _OTHER_STYLE)
        label = ev.action if legend and ev.action and ev.action not in seen else None
        seen.add(ev.action)
        (ln,) = ax.plot([p[0]], [p[1]], marker, mfc="none", mec=color, ms=ms, mew=1.4, zorder=6,
                        label=label or None)
        ln.set_gid(f"event-{k}")
        txt = ax.annotate(f"{ev.text} (t = {ev.t:g})", (p[0], p[1]), xytext=(6, -9),
                          textcoords="offset points", fontsize=fontsize, color=color, zorder=7,
                          annotation_clip=True)
        txt.set_gid(f"event-{k}")
        n += 1
    return n
