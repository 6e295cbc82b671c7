"""``swarm.gif``: an animation of a run (written by ``ringleader swarm``; docs/swarm.md).

Each frame: the robots (dots, squares when frozen) with their ids, the leader (+), the last five
seconds' trails, obstacles as they are (rectangle or polygon) with their ellipse, the events so
far as plot.png marks them (report/draw.py), and every robot that has gone (killed, or no longer
heard) as a grey x where it was last seen, kept from then on; a legend; in a window of +-half
that follows the leader (or the centroid). :class:`GifFrames` draws one frame on an axes, so a
test can look at its artists (``gid`` ``gone-<id>``: draw.py).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .draw import (
    EVENT_STYLE,
    GONE_COLOR,
    Paths,
    draw_events,
    draw_obstacles,
    event_marks,
    robot_color,
)
from .metrics import FROZEN, LEADER_ID, Trajectory

__all__ = ["GifFrames", "write_gif"]

TRAIL = 5.0  # mission seconds of trail behind each robot


class GifFrames:
    """The frames of a run's GIF: the trajectory's paths taken once, then :meth:`draw` per
    frame. ``obstacles``: the scenario's (or (center, half_size) pairs); ``events``: dicts with
    t, action, robot (a run's events)."""

    def __init__(self, traj: Trajectory, *, name: str = "", obstacles: Any = (),
                 ra: float | None = None, events: Any = (), half: float = 12.0) -> None:
        self.traj, self.name, self.obstacles, self.ra = traj, name, list(obstacles or ()), ra
        self.half = float(half)
        self.paths = Paths(traj)
        self.times = self.paths.times
        self.marks = event_marks(events)
        self.killed = {m.robot: m.t for m in self.marks if m.action == "kill" and m.robot}

    def gone_at(self, t: float) -> list[tuple[int, float, np.ndarray]]:
        """(id, last time seen, last position) of every robot seen before t and not there in
        the sample at t (killed, left, or no longer heard), in id order."""
        ids = set(self.traj.at(t)[0].tolist()) if self.times.size else set()
        out = []
        for rid in self.paths.robots():
            rt, rp, _ = self.paths.by_id[rid]
            if rid in ids or rt[0] > t + 1e-9:
                continue
            j = int(np.searchsorted(rt, t + 1e-9, side="right")) - 1
            out.append((rid, float(rt[j]), rp[j]))
        return out

    def draw(self, ax, t: float) -> None:
        """Frame at mission time t (the sample at or before it) on ``ax``: what an earlier frame
        drew there is removed first (its artists, not the axes: ax.clear() would rebuild the
        ticks, a third of a frame's cost)."""
        for a in [*ax.lines, *ax.patches, *ax.texts, *ax.collections]:
            a.remove()
        ids, pos, _vel, st = self.traj.at(t)
        lead = np.flatnonzero(ids == LEADER_ID)
        c = pos[lead[0]] if lead.size else (pos.mean(axis=0) if len(pos) else np.zeros(2))
        h = self.half
        ax.set_xlim(c[0] - h, c[0] + h)
        ax.set_ylim(c[1] - h, c[1] + h)
        ax.set_aspect("equal")
        draw_obstacles(ax, self.obstacles, self.ra, labels=False, lw=0.7)
        for rid in ids.tolist():
            tt, pp, _ = self.paths.by_id[int(rid)]
            a, b = np.searchsorted(tt, [t - TRAIL, t + 1e-9])
            if rid == LEADER_ID:
                ax.plot(pp[a:b, 0], pp[a:b, 1], "k--", lw=0.8)
            else:
                ax.plot(pp[a:b, 0], pp[a:b, 1], "-", lw=0.8, color=robot_color(rid))
        gone = self.gone_at(t)
        for k, (rid, t_last, p) in enumerate(gone):
            (ln,) = ax.plot([p[0]], [p[1]], "x", color=GONE_COLOR, ms=9, mew=2.2, zorder=4)
            ln.set_gid(f"gone-{rid}")
            ax.annotate(str(rid), (p[0], p[1]), xytext=(5, 5), textcoords="offset points",
                        fontsize=7, color=GONE_COLOR, annotation_clip=True)
        draw_events(ax, self.paths, self.marks, until=t, ms=10.0, fontsize=6.0, legend=False)
        rob = ids >= 1
        for status, marker, label in ((0, "o", "robot (id)"), (FROZEN, "s", "frozen")):
            m = rob & (st == status) if status == FROZEN else rob & (st != FROZEN)
            if m.any():
                ax.scatter(pos[m, 0], pos[m, 1], s=42, marker=marker, zorder=5,
                           c=[robot_color(i) for i in ids[m].tolist()])
        for rid, p in zip(ids[rob].tolist(), pos[rob]):
            ax.annotate(str(rid), (p[0], p[1]), xytext=(5, 5), textcoords="offset points",
                        fontsize=7, color=robot_color(rid), annotation_clip=True, zorder=6)
        if lead.size:
            ax.plot(pos[lead[0], 0], pos[lead[0], 1], "k+", ms=10, mew=1.8, zorder=5)
        n = int(np.sum(rob))
        title = f"{self.name}: t = {t:.1f}, {n} robots"
        if gone:
            title += "; gone: " + ", ".join(
                f"{rid}" + (f" (killed t = {self.killed[rid]:g})" if rid in self.killed else "")
                for rid, _t, _p in gone)
        ax.set_title(title, fontsize=8)

    def legend_handles(self) -> list:
        """The legend's entries (drawn once per GIF, beside the frames: the same every frame):
        robot, frozen, gone, leader, obstacle, and each action among the events."""
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        h = [Line2D([], [], ls="none", marker="o", color="C0", ms=6, label="robot (id)"),
             Line2D([], [], ls="none", marker="s", color="C0", ms=6, label="frozen"),
             Line2D([], [], ls="none", marker="x", color=GONE_COLOR, ms=7, mew=2,
                    label="gone: killed / not heard"),
             Line2D([], [], ls="none", marker="+", color="k", ms=8, mew=1.8, label="leader")]
        if self.obstacles:
            h.append(Patch(facecolor="0.6", edgecolor="0.3", label="obstacle, its ellipse"))
        for action in dict.fromkeys(m.action for m in self.marks if m.action):
            marker, color = EVENT_STYLE.get(action, ("o", "C3"))
            h.append(Line2D([], [], ls="none", marker=marker, mfc="none", mec=color, ms=7,
                            mew=1.4, label=action))
        return h


def write_gif(traj: Trajectory, scn, path: str | os.PathLike, *, fps: int = 10,
              frames: int = 120, half: float = 12.0, events: Any = None) -> None:
    """The run as an animated GIF at ``path``: ``frames`` frames spread over the samples, at
    ``fps``, each drawn by :class:`GifFrames` (``events``: the run's, default the scenario's)."""
    from matplotlib.animation import PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    times = traj.times()
    if times.size == 0:
        return
    if events is None:
        events = [{"t": e.t, "action": e.action, "robot": e.robot} for e in scn.events]
    gf = GifFrames(traj, name=scn.name, obstacles=scn.obstacles,
                   ra=scn.avoidance.ra if scn.avoidance else None, events=events, half=half)
    pick = np.unique(np.linspace(0, times.size - 1, min(frames, times.size)).astype(int))
    fig = Figure(figsize=(5.8, 5), dpi=72)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.09, 0.07, 0.7, 0.86))
    fig.legend(handles=gf.legend_handles(), loc="upper right", bbox_to_anchor=(1.0, 0.93),
               fontsize=6, framealpha=0.8, borderaxespad=0.3)
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, os.fspath(path), dpi=72):
        for k in pick:
            gf.draw(ax, float(times[k]))
            writer.grab_frame()
