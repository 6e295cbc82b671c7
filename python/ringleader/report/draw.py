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

from .metrics import LEADER_ID, ObstacleShape, Trajectory, obstacle_shapes

__all__ = [
    "EVENT_STYLE",
    "EventMark",
    "Paths",
    "draw_events",
    "draw_obstacles",
    "event_marks",
    "robot_color",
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


def robot_color(body_id: int) -> str:
    """Stable colour per robot id (matplotlib's tab10 cycle, robot 1 = C0)."""
    return f"C{(int(body_id) - 1) % 10}"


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
        order = np.argsort(traj.ids, kind="stable")  # rows by id, in time order within one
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
