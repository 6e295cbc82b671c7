"""Figures of a run in the spirit of the paper's Fig. 1 and Fig. 4-7: plot.png (docs/metrics.md,
"The plot"). :func:`build_figure` builds the figure (a test looks at its artists), :func:`plot_run`
saves it; what swarm.gif draws the same way is in draw.py.

Uses matplotlib's object API with the Agg canvas (no pyplot, no global backend switch), and writes
PNGs without a Software/date stamp, so the same input gives the same bytes.
"""

from __future__ import annotations

import os
from typing import Any, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter, NullLocator

from .draw import (  # noqa: F401 (MAP_*, map_limits: this module's names too)
    _E_FLOOR,
    MAP_MARGIN,
    MAP_MARGIN_MIN,
    MAP_MIN_RATIO,
    Paths,
    _closed,
    _envelope,
    _final_shape,
    _outward,
    _percent,
    _thin,
    draw_events,
    draw_obstacles,
    event_marks,
    map_limits,
    robot_color,
)
from .metrics import FROZEN, LEADER_ID, Trajectory, formation_error_series

__all__ = ["MAP_MARGIN", "MAP_MARGIN_MIN", "MAP_MIN_RATIO", "build_figure", "map_limits",
           "plot_run", "plot_small", "robot_color"]

def _draw_inset(ax, traj: Trajectory, shape, final, obstacles, t_end: float) -> None:
    """The final polygon, close up: robots at the end (ids beside them), leader, polygon."""
    ids, pos, st = final
    centre = shape.centre if np.all(np.isfinite(shape.centre)) else (
        pos[ids >= 1].mean(axis=0) if np.any(ids >= 1) else np.zeros(2))
    rob = ids >= 1
    # the window: about the polygon (its members, the active robots; a robot frozen far
    # behind is on the map, and in here only if it is near)
    r = float(np.max(shape.radii)) if shape.radii.size and np.all(np.isfinite(shape.radii)) \
        else 1.0
    half = 1.35 * max(r, 0.5)
    draw_obstacles(ax, obstacles, labels=False, lw=0.6)
    if shape.ids.size >= 2:
        poly = _closed(shape.pos)
        ax.plot(poly[:, 0], poly[:, 1], "-", color="0.15", lw=1.0, alpha=0.8, zorder=4)
    lead = np.flatnonzero(ids == LEADER_ID)
    if lead.size:
        ax.plot(pos[lead[0], 0], pos[lead[0], 1], "+", color="k", ms=9, mew=1.5, zorder=5)
    for rid, p, s in zip(ids[rob].tolist(), pos[rob], st[rob]):
        c = robot_color(rid)
        ax.plot(p[0], p[1], "s" if s != FROZEN else "x", color=c, ms=6, mew=2.0, zorder=5)
        ax.annotate(str(rid), (p[0], p[1]), xytext=_outward(p, centre, 9.0),
                    textcoords="offset points", fontsize=8, color=c, ha="center", va="center",
                    zorder=6, annotation_clip=True)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])  # (no ticks: an axes' ticks cost as much as the rest of it; its
    ax.set_yticks([])  # scale is in the title)
    size = ""
    if shape.sides.size:
        size = f"\nmean side {float(np.mean(shape.sides)):.3g}"
    if shape.radii.size and np.all(np.isfinite(shape.radii)):
        size += f", radius {float(np.mean(shape.radii)):.3g}" if size else \
            f"\nmean radius {float(np.mean(shape.radii)):.3g}"
    ax.set_title(f"final formation, t = {t_end:g}{size}", fontsize=7)


def build_figure(traj: Trajectory, *, title: str = "", obstacles: Any = (),
                 ra: float | None = None, final_ids: Sequence[int] | None = None,
                 events: Any = (), dpi: float = 110, figsize: tuple[float, float] = (8.0, 6.0),
                 show_error: bool = True, has_leader: bool | None = None,
                 error_series: tuple[np.ndarray, np.ndarray] | None = None,
                 band: float | None = None, formed_at: float | None = None,
                 inset: bool = True, legend_kinds: bool = True) -> Figure:
    """plot.png's figure, not saved: the map (paths, their ids at their ends, the final polygon,
    obstacles as they are with their ellipse and active region, events where and when they
    happened) fitted to where the robots went (:func:`map_limits`); beside it the legend and
    (``inset``) the final polygon close up with the robots' ids; below, e(t).

    obstacles: the scenario's (ObstacleCfg: a polygon is drawn as one) or (center, half_size)
    pairs. final_ids: robots whose final positions form the polygon (default: the active robots
    at the last sample). events: dicts with t, action, robot (a run's events), or (t, label)
    pairs, or bare times: a marker each on the map and a dashed line on e(t). error_series: e(t)
    if the caller has it (formation_error_series(traj, has_leader)). band, formed_at: the
    formation's band and the time it formed (docs/metrics.md, "Did it form?"), drawn on the
    e(t) panel (a dotted line; a dot where it formed). legend_kinds: the legend also says what
    the marks of the robots are (start, end, ...; plot_small leaves them out for room). The map is ``fig.axes[0]``, e(t)
    ``fig.axes[1]`` (if shown), the close-up the last."""
    marks = event_marks(events)
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    times = traj.times()
    w_in, h_in = fig.get_size_inches()
    # margins in inches (the labels' room does not shrink with the figure)
    box = dict(left=0.75 / w_in, right=1.0 - 0.25 / w_in, top=1.0 - 0.4 / h_in,
               bottom=0.5 / h_in)
    if show_error and traj.n_samples > 0:
        gs = fig.add_gridspec(2, 1, height_ratios=[3.2, 1.0], hspace=0.3, **box)
        top = gs[0].subgridspec(1, 2, width_ratios=[3.0, 1.25], wspace=0.12)
    else:
        top = fig.add_gridspec(1, 2, width_ratios=[3.0, 1.25], wspace=0.12, **box)
    ax = fig.add_subplot(top[0])  # (fig.axes[0]; then e(t), then the close-up)
    ax_e = fig.add_subplot(gs[1]) if show_error and traj.n_samples > 0 else None
    side = top[1].subgridspec(2, 1, height_ratios=[1.15, 1.0], hspace=0.15)

    draw_obstacles(ax, obstacles, ra)
    t_end = float(times[-1]) if times.size else 0.0
    paths = Paths(traj)

    # Leader / centre.
    if LEADER_ID in paths.by_id:
        _lt, lp, _ = paths.by_id[LEADER_ID]
        lp_t = _thin(lp)
        moving = float(np.ptp(lp[:, 0]) + np.ptp(lp[:, 1])) > 1e-12
        if moving:
            ax.plot(lp_t[:, 0], lp_t[:, 1], ls="--", color="k", lw=1.2, label="leader", zorder=3)
            ax.plot(lp[0, 0], lp[0, 1], "o", mfc="none", mec="k", ms=6, zorder=4)
            ax.plot(lp[-1, 0], lp[-1, 1], "+", color="k", ms=9, mew=1.5, zorder=4)
        else:
            ax.plot(lp[0, 0], lp[0, 1], "+", color="k", ms=10, mew=1.5, label="centre", zorder=4)

    shape, final = (_final_shape(traj, t_end, final_ids, has_leader) if times.size
                    else (None, None))
    centre = None
    if shape is not None:
        centre = shape.centre if np.all(np.isfinite(shape.centre)) else None
    if centre is None and len(traj):
        centre = traj.pos[traj.t == t_end].mean(axis=0)

    # Robots: path, start (hollow circle), end (square; an x where it stopped, was frozen or
    # went), its id beside the end, pushed away from the final centre.
    for rid in paths.robots():
        rt, rp, rs = paths.by_id[rid]
        c = robot_color(rid)
        rp_t = _thin(rp)
        ax.plot(rp_t[:, 0], rp_t[:, 1], "-", color=c, lw=1.3, zorder=3)
        ax.plot(rp[0, 0], rp[0, 1], "o", mfc="none", mec=c, ms=6, mew=1.2, zorder=4)
        stopped = rs[-1] == FROZEN or rt[-1] < t_end
        ax.plot(rp[-1, 0], rp[-1, 1], "x" if stopped else "s", color=c,
                ms=9 if stopped else 6, mew=2.0, zorder=5)
        txt = ax.annotate(str(rid), (rp[-1, 0], rp[-1, 1]),
                          xytext=_outward(rp[-1], centre if centre is not None else rp[0]),
                          textcoords="offset points", fontsize=7, color=c, ha="center",
                          va="center", zorder=6)
        txt.set_gid(f"end-{rid}")

    if shape is not None and shape.ids.size >= 2:
        poly = _closed(shape.pos)
        ax.plot(poly[:, 0], poly[:, 1], "-", color="0.15", lw=1.0, alpha=0.8, zorder=4)

    draw_events(ax, paths, marks)

    (x0, x1), (y0, y1) = map_limits(traj)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (nondimensional)")
    ax.set_ylabel("y (nondimensional)")
    ax.grid(True, lw=0.4, alpha=0.5)
    if title:
        fig.suptitle(title, fontsize=11)

    if inset and shape is not None:
        ax_in = fig.add_subplot(side[1])
        _draw_inset(ax_in, traj, shape, final, obstacles, t_end)
        lo = np.array(ax_in.get_xlim()), np.array(ax_in.get_ylim())
        ax.add_patch(Rectangle((lo[0][0], lo[1][0]), np.ptp(lo[0]), np.ptp(lo[1]), fill=False,
                               edgecolor="0.3", lw=0.6, ls="--", zorder=2))

    # The legend: what each kind of mark is (the robots: their colour and the id at their end).
    h, lab = ax.get_legend_handles_labels()
    kinds = [] if not legend_kinds else [
             Line2D([], [], color="0.3", lw=1.3, label="robot path (id at end)"),
             Line2D([], [], ls="none", marker="o", mfc="none", mec="0.3", ms=6, label="start"),
             Line2D([], [], ls="none", marker="s", color="0.3", ms=6, label="end"),
             Line2D([], [], ls="none", marker="x", color="0.3", ms=8, mew=2,
                    label="end: frozen / gone"),
             Line2D([], [], color="0.15", lw=1.0, label="final formation")]
    box = side[0].get_position(fig)  # (a figure legend there: no axes to lay out for it)
    fig.legend(kinds + h, [k.get_label() for k in kinds] + lab, loc="upper left",
               bbox_to_anchor=(box.x0, box.y1), fontsize=6.5, framealpha=0.85,
               borderaxespad=0.0)

    # Formation error e(t) = max(side spread, radius spread) on a log axis.
    if ax_e is not None:
        te, e = error_series if error_series is not None else formation_error_series(traj,
                                                                                     has_leader)
        ok = np.isfinite(e)
        if np.any(ok):
            te_d, e_d = _envelope(te[ok], np.maximum(e[ok], _E_FLOOR))
            ax_e.semilogy(te_d, e_d, "-", color="k", lw=1.0)
        else:
            ax_e.set_yscale("log")
        ax_e.yaxis.set_minor_locator(NullLocator())  # (the decades are labelled: enough)
        ax_e.yaxis.set_major_formatter(FuncFormatter(_percent))
        if band is not None and band > 0:
            ax_e.axhline(band, color="C2", lw=0.8, ls=":")
            if formed_at is not None:
                ax_e.plot([formed_at], [band], "o", color="C2", ms=4)
                ax_e.annotate(f"formed (e within {100 * band:.3g} %)", (formed_at, band),
                              xytext=(4, 3), textcoords="offset points", fontsize=7, color="C2")
        for ev in marks:
            ax_e.axvline(ev.t, color="C3", lw=0.8, ls="--")
            if ev.text:
                ax_e.annotate(ev.text, (ev.t, 1.0), xycoords=("data", "axes fraction"),
                              xytext=(2, -2), textcoords="offset points", fontsize=7,
                              color="C3", va="top")
        ax_e.set_xlabel("t (nondimensional)")
        ax_e.set_ylabel("formation error e", fontsize=8)
        ax_e.grid(True, which="major", lw=0.4, alpha=0.5)
        if times.size:
            ax_e.set_xlim(float(times[0]), max(t_end, float(times[0]) + 1e-9))
    return fig


def plot_run(traj: Trajectory, path_png: str | os.PathLike, *, dpi: float = 110,
             compress_level: int = 1, **kw: Any) -> str:
    """:func:`build_figure` saved as a PNG (no Software stamp: the same input, the same bytes).
    ``compress_level``: zlib's, 0..9 (1: a run's plot.png, ~8 % larger than at 6 and its
    encoding half as long; plot_small's figures for docs use 9). Returns the path written."""
    fig = build_figure(traj, dpi=dpi, **kw)
    fig.savefig(os.fspath(path_png), dpi=dpi, metadata={"Software": None},
                pil_kwargs={"compress_level": int(compress_level)})
    return os.fspath(path_png)


def plot_small(traj: Trajectory, path_png: str | os.PathLike, **kw: Any) -> str:
    """A small PNG for docs (about 360x270 px, typically well under 80 KB)."""
    kw.setdefault("dpi", 60)
    kw.setdefault("figsize", (6.0, 4.5))
    kw.setdefault("compress_level", 9)
    kw.setdefault("legend_kinds", False)
    return plot_run(traj, path_png, **kw)
