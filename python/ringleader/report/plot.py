"""Figures of a run in the spirit of the paper's Fig. 1 and Fig. 4-7.

Uses matplotlib's object API with the Agg canvas (no pyplot, no global backend switch), and writes
PNGs without a Software/date stamp, so the same input gives the same bytes.
"""

from __future__ import annotations

import math
import os
from typing import Any, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse, Rectangle
from matplotlib.ticker import FuncFormatter, NullLocator

from .metrics import (
    FROZEN,
    LEADER_ID,
    Trajectory,
    ellipse_semi_axes,
    formation_error_series,
    formation_shape,
    parse_obstacles,
)

__all__ = ["plot_run", "plot_small", "robot_color"]

#: Points drawn of a path: a figure 880 pixels wide cannot show more (a path longer than this is
#: thinned by a fixed stride, its last point kept).
_MAX_PLOT_POINTS = 1500
#: Points drawn of e(t): its samples taken in buckets, each bucket's least and greatest kept (in
#: time order), so a spike shows however many samples there are.
_MAX_ERROR_BUCKETS = 1000
_E_FLOOR = 1e-6


def robot_color(body_id: int) -> str:
    """Stable colour per robot id (matplotlib's tab10 cycle, robot 1 = C0)."""
    return f"C{(int(body_id) - 1) % 10}"


def _thin(x: np.ndarray) -> np.ndarray:
    """Deterministic stride thinning of a long path, always keeping the last point."""
    n = x.shape[0]
    if n <= _MAX_PLOT_POINTS:
        return x
    step = int(math.ceil(n / _MAX_PLOT_POINTS))
    idx = np.r_[np.arange(0, n, step), n - 1]
    return x[np.unique(idx)]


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
    idx = np.unique(np.minimum(np.concatenate([lo, hi, [0, n - 1]]), n - 1))
    return t[idx], e[idx]


def _percent(v: float, _pos: Any = None) -> str:
    """A tick label of e as a percentage, in plain text (no mathtext to lay out)."""
    p = 100.0 * v
    return f"{p:.0f} %" if p >= 1.0 else f"{p:.2g} %"


def _events(events: Any) -> list[tuple[float, str]]:
    out = []
    for ev in events or ():
        if isinstance(ev, (int, float, np.floating, np.integer)):
            out.append((float(ev), ""))
        elif isinstance(ev, dict):
            out.append((float(ev["t"]), str(ev.get("label", ""))))
        else:
            t, label = ev[0], (ev[1] if len(ev) > 1 else "")
            out.append((float(t), str(label)))
    return out


def plot_run(traj: Trajectory, path_png: str | os.PathLike, *, title: str = "",
             obstacles: Any = (), ra: float | None = None, final_ids: Sequence[int] | None = None,
             events: Any = (), dpi: float = 110, figsize: tuple[float, float] = (8.0, 6.0),
             show_error: bool = True, has_leader: bool | None = None,
             error_series: tuple[np.ndarray, np.ndarray] | None = None,
             band: float | None = None, formed_at: float | None = None) -> str:
    """Draw paths, final polygon, obstacles (rectangle, ellipse, active region) and e(t); save PNG.

    final_ids: robots whose final positions form the polygon (default: the active robots at the
    last sample). events: (t, label) pairs (or bare times) marked on the e(t) panel and, on the
    map, by a small tick at each robot's position at that time. error_series: e(t) if the caller
    has it (formation_error_series(traj, has_leader)). band, formed_at: the formation's band and
    the time it formed (docs/metrics.md, "Did it form?"), drawn on the e(t) panel (a dotted
    line; a dot where it formed). Returns the path written.
    """
    obs = parse_obstacles(obstacles)
    evs = _events(events)
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    if show_error and traj.n_samples > 0:
        gs = fig.add_gridspec(2, 1, height_ratios=[3.2, 1.0], hspace=0.32)
        ax = fig.add_subplot(gs[0])
        ax_e = fig.add_subplot(gs[1])
    else:
        ax = fig.add_subplot(1, 1, 1)
        ax_e = None

    # Obstacles: filled rectangle, minimum-area ellipse (solid), active region (dotted).
    for k, ((cx, cy), (v1, v2)) in enumerate(obs):
        ax.add_patch(Rectangle((cx - v1, cy - v2), 2 * v1, 2 * v2, facecolor="0.6",
                               edgecolor="0.3", lw=0.8, zorder=1,
                               label="obstacle" if k == 0 else None))
        a, b = ellipse_semi_axes((v1, v2), 1.0)
        ax.add_patch(Ellipse((cx, cy), 2 * a, 2 * b, fill=False, edgecolor="0.25", lw=0.8,
                             ls="-", zorder=1))
        if ra is not None and ra > 0:
            a, b = ellipse_semi_axes((v1, v2), 1.0 + float(ra) ** 2)
            ax.add_patch(Ellipse((cx, cy), 2 * a, 2 * b, fill=False, edgecolor="0.25", lw=0.9,
                                 ls=":", zorder=1))

    times = traj.times()
    t_end = float(times[-1]) if times.size else 0.0

    # Leader / centre.
    lt, lp, _ = traj.path(LEADER_ID)
    if lt.size:
        lp_t = _thin(lp)
        moving = float(np.ptp(lp[:, 0]) + np.ptp(lp[:, 1])) > 1e-12
        if moving:
            ax.plot(lp_t[:, 0], lp_t[:, 1], ls="--", color="k", lw=1.2, label="leader", zorder=3)
            ax.plot(lp[0, 0], lp[0, 1], "o", mfc="none", mec="k", ms=6, zorder=4)
            ax.plot(lp[-1, 0], lp[-1, 1], "s", color="k", ms=5, zorder=4)
        else:
            ax.plot(lp[0, 0], lp[0, 1], "+", color="k", ms=10, mew=1.5, label="centre", zorder=4)

    # Robots.
    killed_labelled = False
    for rid in (int(i) for i in traj.body_ids() if i >= 1):
        rt, rp, rs = traj.path(rid)
        c = robot_color(rid)
        rp_t = _thin(rp)
        ax.plot(rp_t[:, 0], rp_t[:, 1], "-", color=c, lw=1.3, label=f"robot {rid}", zorder=3)
        ax.plot(rp[0, 0], rp[0, 1], "o", mfc="none", mec=c, ms=6, mew=1.2, zorder=4)
        stopped = rs[-1] == FROZEN or rt[-1] < t_end
        if stopped:
            ax.plot(rp[-1, 0], rp[-1, 1], "x", color=c, ms=9, mew=2.0, zorder=5,
                    label=None if killed_labelled else "frozen / lost")
            killed_labelled = True
        else:
            ax.plot(rp[-1, 0], rp[-1, 1], "s", color=c, ms=6, zorder=5)
        for te, _ in evs:
            j = np.searchsorted(rt, te)
            if 0 <= j < rt.size:
                ax.plot(rp[j, 0], rp[j, 1], "|", color=c, ms=8, mew=1.5, zorder=5)

    # Final polygon of the active robots, closed, in angular order about the leader/centroid.
    if times.size:
        ids, pos, _vel, st = traj.at(t_end)
        if final_ids is not None:
            keep = np.isin(ids, np.asarray(list(final_ids), dtype=np.int64)) | (ids == LEADER_ID)
            st = np.where(ids >= 1, 0, st).astype(np.int8)  # the caller chose the members
            ids, pos, st = ids[keep], pos[keep], st[keep]
        shape = formation_shape(ids, pos, st, has_leader)
        if shape.ids.size >= 2:
            poly = np.vstack([shape.pos, shape.pos[:1]]) if shape.ids.size >= 3 else shape.pos
            ax.plot(poly[:, 0], poly[:, 1], "-", color="0.15", lw=1.0, alpha=0.8, zorder=4,
                    label="final formation")

    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (nondimensional)")
    ax.set_ylabel("y (nondimensional)")
    ax.grid(True, lw=0.4, alpha=0.5)
    if title:
        ax.set_title(title, fontsize=11)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85, ncol=2)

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
        for t_ev, label in evs:
            ax_e.axvline(t_ev, color="C3", lw=0.8, ls="--")
            if label:
                ax_e.annotate(label, (t_ev, 1.0), xycoords=("data", "axes fraction"),
                              xytext=(2, -2), textcoords="offset points", fontsize=7,
                              color="C3", va="top")
        ax_e.set_xlabel("t (nondimensional)")
        ax_e.set_ylabel("formation error e", fontsize=8)
        ax_e.grid(True, which="major", lw=0.4, alpha=0.5)
        if times.size:
            ax_e.set_xlim(float(times[0]), max(t_end, float(times[0]) + 1e-9))

    fig.savefig(os.fspath(path_png), dpi=dpi, metadata={"Software": None})
    return os.fspath(path_png)


def plot_small(traj: Trajectory, path_png: str | os.PathLike, **kw: Any) -> str:
    """A small PNG for docs (about 360x270 px, typically well under 80 KB)."""
    kw.setdefault("dpi", 60)
    kw.setdefault("figsize", (6.0, 4.5))
    return plot_run(traj, path_png, **kw)
