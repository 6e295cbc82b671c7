"""``plot.svg``: a run's figure as SVG, written by this module alone, without matplotlib
(docs/metrics.md, "The plot"). It is what every run writes by default. plot.png, through
matplotlib (report/plot.py), is the same figure as a raster, on request (``simulate --png``).

The figure is report/plot.py's: the map fitted to the paths (:func:`.draw.map_limits`) with
each robot's path, start and end, its id at the end, the final polygon, the obstacles as they
are with their ellipse and active region, and each event where and when it happened; beside it
the legend and the final polygon close up; below, the formation error e(t) on a log axis, with
the formation's band, the time it formed and the events. It draws what 880 x 660 pixels can
show: a path thinned to 1500 points, e(t) as its envelope over 1000 buckets (report/draw.py).

Elements that a test looks for carry an ``id``: ``end-<id>`` (a robot's id at the end of its
path), ``event-<k>`` (the k-th event's marker and label), ``obstacle-<j>`` (the j-th obstacle's
outline), ``map``, ``error``, ``closeup`` (the panels, each with ``data-x0 data-x1 data-y0
data-y1``: its data limits, and ``data-box``: its left, top, width and height in pixels). The
same input gives the same bytes.
"""

from __future__ import annotations

import math
import os
from typing import Any, Sequence

import numpy as np

from .draw import (
    _E_FLOOR,
    EVENT_STYLE,
    TAB10,
    Paths,
    _closed,
    _envelope,
    _final_shape,
    _outward,
    _percent,
    _thin,
    event_marks,
    map_limits,
    robot_hex,
)
from .files import atomic_path
from .metrics import FROZEN, LEADER_ID, Trajectory, formation_error_series, obstacle_shapes

__all__ = ["SVG_SIZE", "plot_svg", "svg_text"]

#: The figure's size in pixels (plot.png's at its 110 dpi).
SVG_SIZE = (880, 660)


def escape(text: str) -> str:
    """``text`` for an SVG element or attribute (``html.escape``'s five characters: not the
    html module itself, whose import, with its table of entities, cost plot.svg 1.5 ms)."""
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;").replace("'", "&#x27;"))


_FONT = "DejaVu Sans, Arial, Helvetica, sans-serif"
_EDGE = "#4d4d4d"
_GRID = "#e0e0e0"


def _color(c: str) -> str:
    """A matplotlib colour name of draw.py ("C3", "0.55") as SVG's."""
    if c.startswith("C") and c[1:].isdigit():
        return TAB10[int(c[1:]) % 10]
    try:
        g = round(float(c) * 255)
        return f"#{g:02x}{g:02x}{g:02x}"
    except ValueError:
        return c


def _nice_ticks(lo: float, hi: float, n: int = 6) -> list[float]:
    """Ticks at 1, 2, 2.5 or 5 times a power of ten, about n of them, within [lo, hi]."""
    span = hi - lo
    if not (span > 0 and math.isfinite(span)):
        return [lo]
    raw = span / n
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw)
    k0, k1 = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    return [round(k * step, 12) for k in range(k0, k1 + 1)]


def _fmt(v: float) -> str:
    return f"{v:g}" if abs(v) >= 1e-9 else "0"


class _Panel:
    """A rectangle of the figure (pixels: left, top, width, height) showing data limits
    (x0, x1) x (y0, y1); ``logy``: y on a log10 axis."""

    def __init__(self, left: float, top: float, w: float, h: float, xl: tuple, yl: tuple,
                 logy: bool = False) -> None:
        self.left, self.top, self.w, self.h = left, top, w, h
        self.x0, self.x1 = xl
        self.logy = logy
        self.y0, self.y1 = (math.log10(yl[0]), math.log10(yl[1])) if logy else yl
        self.sx = w / (self.x1 - self.x0)
        self.sy = h / (self.y1 - self.y0)

    def px(self, x):
        return self.left + (np.asarray(x, dtype=float) - self.x0) * self.sx

    def py(self, y):
        y = np.asarray(y, dtype=float)
        if self.logy:
            y = np.log10(y)
        return self.top + self.h - (y - self.y0) * self.sy

    def xy(self, x: float, y: float) -> tuple[float, float]:
        return float(self.px(x)), float(self.py(y))


def _points(xs: np.ndarray, ys: np.ndarray) -> str:
    """'x,y x,y ...', each number as '%.1f' writes it (in C++: _core.format_points, about 20
    times as fast as Python's formatting, which took half of plot.svg's time)."""
    from .. import _core

    return _core.format_points(np.asarray(xs, dtype=np.float64).reshape(-1),
                               np.asarray(ys, dtype=np.float64).reshape(-1))


def _polyline(p: _Panel, xy: np.ndarray, **attrs: Any) -> str:
    return f'<polyline points="{_points(p.px(xy[:, 0]), p.py(xy[:, 1]))}" fill="none"' \
        + _attrs(attrs) + "/>"


def _attrs(attrs: dict) -> str:
    return "".join(f' {k.rstrip("_").replace("_", "-")}="{v}"' for k, v in attrs.items()
                   if v is not None)


def _text(x: float, y: float, s: str, size: float = 10.0, anchor: str = "start",
          **attrs: Any) -> str:
    return (f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size:g}" text-anchor="{anchor}"'
            + _attrs(attrs) + f">{escape(s)}</text>")


def _marker(kind: str, x: float, y: float, size: float, color: str, *, filled: bool,
            width: float = 1.4, gid: str | None = None) -> str:
    """matplotlib's marker ``kind`` (o s D d * P + x ^ v > h) centred at (x, y) pixels,
    ``size`` pixels across; hollow (``filled`` false) or filled in ``color``."""
    r = size / 2.0
    fill = color if filled else "none"
    a = _attrs({"id": gid, "fill": fill, "stroke": color, "stroke_width": f"{width:g}"})
    if kind == "o":
        return f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{r:.1f}"{a}/>'
    if kind in ("+", "x"):
        d = r if kind == "+" else r * 0.8
        if kind == "+":
            segs = f"M{x - d:.1f},{y:.1f}H{x + d:.1f}M{x:.1f},{y - d:.1f}V{y + d:.1f}"
        else:
            segs = (f"M{x - d:.1f},{y - d:.1f}L{x + d:.1f},{y + d:.1f}"
                    f"M{x - d:.1f},{y + d:.1f}L{x + d:.1f},{y - d:.1f}")
        return f'<path d="{segs}" fill="none" stroke="{color}" stroke-width="{width:g}"' \
            + _attrs({"id": gid}) + "/>"
    if kind == "s":
        pts = [(-r, -r), (r, -r), (r, r), (-r, r)]
    elif kind in ("D", "d"):
        w = r * (0.6 if kind == "d" else 0.9)
        pts = [(0, -r), (w, 0), (0, r), (-w, 0)]
    elif kind in ("^", "v", ">"):
        tri = [(0, -r), (0.87 * r, 0.5 * r), (-0.87 * r, 0.5 * r)]
        if kind == "v":
            tri = [(u, -w) for u, w in tri]
        elif kind == ">":
            tri = [(-w, u) for u, w in tri]
        pts = tri
    elif kind == "h":
        pts = [(r * math.cos(math.pi / 2 + k * math.pi / 3),
                -r * math.sin(math.pi / 2 + k * math.pi / 3)) for k in range(6)]
    elif kind == "*":
        pts = [((r if k % 2 == 0 else 0.4 * r) * math.sin(k * math.pi / 5),
                -(r if k % 2 == 0 else 0.4 * r) * math.cos(k * math.pi / 5)) for k in range(10)]
    elif kind == "P":
        t = r / 3.0
        pts = [(-t, -r), (t, -r), (t, -t), (r, -t), (r, t), (t, t), (t, r), (-t, r), (-t, t),
               (-r, t), (-r, -t), (-t, -t)]
    else:
        return f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{r:.1f}"{a}/>'
    # centred on its bounding box (as matplotlib's markers are)
    du = (min(u for u, _ in pts) + max(u for u, _ in pts)) / 2
    dw = (min(w for _, w in pts) + max(w for _, w in pts)) / 2
    return '<polygon points="' + " ".join(f"{x + u - du:.1f},{y + w - dw:.1f}"
                                          for u, w in pts) + f'"{a}/>'


def _line(x1: float, y1: float, x2: float, y2: float, stroke: str, width: float,
          **attrs: Any) -> str:
    return (f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" stroke="{stroke}" '
            f'stroke-width="{width:g}"' + _attrs(attrs) + "/>")


def _axes(p: _Panel, out: list, *, xticks: bool = True, yticks: bool = True,
          xlabel: str = "", ylabel: str = "", grid: bool = True) -> None:
    """The panel's frame, grid, ticks and labels (appended to ``out``)."""
    right, bottom = p.left + p.w, p.top + p.h
    if xticks:
        for v in _nice_ticks(p.x0, p.x1):
            x = float(p.px(v))
            if grid:
                out.append(_line(x, p.top, x, bottom, _GRID, 0.6))
            out.append(_line(x, bottom, x, bottom + 4, "#000", 0.8))
            out.append(_text(x, bottom + 16, _fmt(v), 11, "middle"))
    if yticks:
        if p.logy:
            ks = range(math.floor(p.y0), math.ceil(p.y1) + 1)
            vals = [10.0 ** k for k in ks if p.y0 - 1e-9 <= k <= p.y1 + 1e-9]
            if len(vals) < 2:  # less than a decade shown: 2 and 5 times each decade too
                vals = sorted(v for k in ks for v in (10.0 ** k, 2 * 10.0 ** k, 5 * 10.0 ** k)
                              if p.y0 - 1e-9 <= math.log10(v) <= p.y1 + 1e-9)
        else:
            vals = _nice_ticks(p.y0, p.y1)
        every = 2 if p.logy and len(vals) > 5 else 1  # (many decades: every other labelled)
        for j, v in enumerate(vals):
            y = float(p.py(v))
            if grid:
                out.append(_line(p.left, y, right, y, _GRID, 0.6))
            out.append(_line(p.left - 4, y, p.left, y, "#000", 0.8))
            if (len(vals) - 1 - j) % every == 0:
                out.append(_text(p.left - 7, y + 4, _percent(v) if p.logy else _fmt(v), 11,
                                 "end"))
    out.append(f'<rect x="{p.left:.1f}" y="{p.top:.1f}" width="{p.w:.1f}" height="{p.h:.1f}" '
               f'fill="none" stroke="#000" stroke-width="0.8"/>')
    if xlabel:
        out.append(_text(p.left + p.w / 2, bottom + 34, xlabel, 12, "middle"))
    if ylabel:
        x, y = p.left - 58, p.top + p.h / 2
        out.append(f'<text x="{x:.1f}" y="{y:.1f}" font-size="11" text-anchor="middle" '
                   f'transform="rotate(-90 {x:.1f} {y:.1f})">{escape(ylabel)}</text>')


def _ellipse(p: _Panel, e: tuple, **attrs: Any) -> str:
    cx, cy, a, b, ang = e
    x, y = p.xy(cx, cy)
    return (f'<ellipse cx="{x:.1f}" cy="{y:.1f}" rx="{a * p.sx:.1f}" ry="{b * p.sy:.1f}" '
            f'transform="rotate({-math.degrees(ang):.3f} {x:.1f} {y:.1f})" fill="none"'
            + _attrs(attrs) + "/>")


def _obstacles(p: _Panel, obstacles: Any, ra: float | None, out: list, lw: float = 1.1,
               ids: bool = True) -> list:
    shapes = obstacle_shapes(obstacles)
    for k, ob in enumerate(shapes):
        pts = np.asarray(ob.outline(), dtype=float)
        out.append(f'<polygon points="{_points(p.px(pts[:, 0]), p.py(pts[:, 1]))}" '
                   f'fill="#999999" stroke="{_EDGE}" stroke-width="{lw:g}"'
                   + (f' id="obstacle-{k}"' if ids else "") + "/>")
        out.append(_ellipse(p, ob.ellipse_at(1.0), stroke="#404040", stroke_width=f"{lw:g}"))
        if ra is not None and ra > 0:
            out.append(_ellipse(p, ob.ellipse_at(1.0 + float(ra) ** 2), stroke="#404040",
                                stroke_width=f"{lw + 0.1:g}", stroke_dasharray="1.5 2.5"))
    return shapes


def _limits(p: _Panel, yl: tuple | None = None) -> str:
    """A panel group's attributes: its data limits (y's as given, for a log axis) and box."""
    y0, y1 = yl if yl is not None else (p.y0, p.y1)
    return (f'data-x0="{float(p.x0)!r}" data-x1="{float(p.x1)!r}" data-y0="{float(y0)!r}" '
            f'data-y1="{float(y1)!r}" '
            f'data-box="{p.left:.2f} {p.top:.2f} {p.w:.2f} {p.h:.2f}"')


def _clip(out: list, cid: str, p: _Panel) -> None:
    out.append(f'<clipPath id="{cid}"><rect x="{p.left:.1f}" y="{p.top:.1f}" '
               f'width="{p.w:.1f}" height="{p.h:.1f}"/></clipPath>')


def _fit(left: float, top: float, w: float, h: float, xl: tuple, yl: tuple) -> _Panel:
    """A panel of equal scales on x and y, as large as fits in the box, centred in it."""
    dx, dy = xl[1] - xl[0], yl[1] - yl[0]
    s = min(w / dx, h / dy)
    pw, ph = dx * s, dy * s
    return _Panel(left + (w - pw) / 2, top + (h - ph) / 2, pw, ph, xl, yl)


def svg_text(traj: Trajectory, *, title: str = "", obstacles: Any = (),
             ra: float | None = None, final_ids: Sequence[int] | None = None,
             events: Any = (), show_error: bool = True, has_leader: bool | None = None,
             error_series: tuple[np.ndarray, np.ndarray] | None = None,
             band: float | None = None, formed_at: float | None = None,
             inset: bool = True, legend_kinds: bool = True) -> str:
    """plot.svg's text; the arguments are :func:`.plot.build_figure`'s (less its matplotlib
    sizes)."""
    W, H = SVG_SIZE
    out: list[str] = []
    marks = event_marks(events)
    times = traj.times()
    t_end = float(times[-1]) if times.size else 0.0
    paths = Paths(traj)
    with_error = show_error and traj.n_samples > 0
    (x0, x1), (y0, y1) = map_limits(traj)
    mp = _fit(70, 42, 520, 388 if with_error else 560, (x0, x1), (y0, y1))
    if title:
        out.append(_text(W / 2, 24, title, 15, "middle"))
    out.append(f'<g id="map" {_limits(mp)}>')
    _clip(out, "clip-map", mp)
    _axes(mp, out, xlabel="x (nondimensional)", ylabel="y (nondimensional)")
    out.append('<g clip-path="url(#clip-map)">')
    _obstacles(mp, obstacles, ra, out)
    legend: list[tuple[str, str]] = []  # (SVG of the sample at (0, 0), label)
    if legend_kinds:
        legend += [
            ('<line x1="-9" y1="0" x2="9" y2="0" stroke="#4d4d4d" stroke-width="1.6"/>',
             "robot path (id at end)"),
            (_marker("o", 0, 0, 8, "#4d4d4d", filled=False), "start"),
            (_marker("s", 0, 0, 8, "#4d4d4d", filled=True), "end"),
            (_marker("x", 0, 0, 11, "#4d4d4d", filled=False, width=2.4), "end: frozen / gone"),
            ('<line x1="-9" y1="0" x2="9" y2="0" stroke="#262626" stroke-width="1.2"/>',
             "final formation")]
    if obstacle_shapes(obstacles):
        legend += [('<rect x="-9" y="-4" width="18" height="8" fill="#999999" '
                    f'stroke="{_EDGE}"/>', "obstacle"),
                   ('<rect x="-9" y="-4" width="18" height="8" fill="none" '
                    'stroke="#404040"/>', "minimum ellipse")]
        if ra is not None and ra > 0:
            legend.append(('<rect x="-9" y="-4" width="18" height="8" fill="none" '
                           'stroke="#404040" stroke-dasharray="1.5 2.5"/>', "active region"))

    # the leader (or the fixed centre)
    if LEADER_ID in paths.by_id:
        _lt, lp, _ = paths.by_id[LEADER_ID]
        if float(np.ptp(lp[:, 0]) + np.ptp(lp[:, 1])) > 1e-12:
            out.append(_polyline(mp, _thin(lp), stroke="#000", stroke_width="1.6",
                                 stroke_dasharray="6 3"))
            out.append(_marker("o", *mp.xy(*lp[0]), 9, "#000", filled=False, width=1.2))
            out.append(_marker("+", *mp.xy(*lp[-1]), 14, "#000", filled=False, width=2.0))
            legend.append(('<line x1="-9" y1="0" x2="9" y2="0" stroke="#000" '
                           'stroke-width="1.6" stroke-dasharray="6 3"/>', "leader"))
        else:
            out.append(_marker("+", *mp.xy(*lp[0]), 15, "#000", filled=False, width=2.0))
            legend.append((_marker("+", 0, 0, 12, "#000", filled=False, width=2.0), "centre"))

    shape, final = (_final_shape(traj, t_end, final_ids, has_leader) if times.size
                    else (None, None))
    centre = None
    if shape is not None and np.all(np.isfinite(shape.centre)):
        centre = shape.centre
    if centre is None and len(traj):
        centre = traj.pos[traj.t == t_end].mean(axis=0)
    ends = []
    for rid in paths.robots():
        rt, rp, rs = paths.by_id[rid]
        c = robot_hex(rid)
        out.append(_polyline(mp, _thin(rp), stroke=c, stroke_width="1.7"))
        out.append(_marker("o", *mp.xy(*rp[0]), 9, c, filled=False, width=1.6))
        stopped = rs[-1] == FROZEN or rt[-1] < t_end
        x, y = mp.xy(*rp[-1])
        out.append(_marker("x" if stopped else "s", x, y, 13 if stopped else 9, c,
                           filled=not stopped, width=3.0 if stopped else 1.0))
        dx, dy = _outward(rp[-1], centre if centre is not None else rp[0], 11.0)
        ends.append(_text(x + dx, y - dy + 3.5, str(rid), 10, "middle", fill=c,
                          id=f"end-{rid}"))
    if shape is not None and shape.ids.size >= 2:
        out.append(_polyline(mp, _closed(shape.pos), stroke="#262626", stroke_width="1.3",
                             stroke_opacity="0.8"))
    out += ends

    # the events where and when they happened
    seen: set = set()
    for k, ev in enumerate(marks):
        pos = paths.position(ev.robot, ev.t) if ev.robot else None
        if pos is None:
            pos = paths.team_position(ev.t)
        if pos is None:
            continue
        kind, cname = EVENT_STYLE.get(ev.action, ("o", "C3"))
        c = _color(cname)
        x, y = mp.xy(*pos)
        out.append(f'<g id="event-{k}">' + _marker(kind, x, y, 16, c, filled=False, width=2.0)
                   + _text(x + 9, y + 13, f"{ev.text} (t = {ev.t:g})", 10, fill=c) + "</g>")
        if ev.action and ev.action not in seen:
            seen.add(ev.action)
            legend.append((_marker(kind, 0, 0, 13, c, filled=False, width=2.0), ev.action))

    closeup = None
    if inset and shape is not None:
        ids_f, pos_f, st_f = final
        cc = shape.centre if np.all(np.isfinite(shape.centre)) else (
            pos_f[ids_f >= 1].mean(axis=0) if np.any(ids_f >= 1) else np.zeros(2))
        r = float(np.max(shape.radii)) if shape.radii.size and np.all(
            np.isfinite(shape.radii)) else 1.0
        half = 1.35 * max(r, 0.5)
        closeup = (ids_f, pos_f, st_f, cc, half)
        a0, b0 = mp.xy(cc[0] - half, cc[1] + half)
        a1, b1 = mp.xy(cc[0] + half, cc[1] - half)
        out.append(f'<rect x="{a0:.1f}" y="{b0:.1f}" width="{a1 - a0:.1f}" '
                   f'height="{b1 - b0:.1f}" fill="none" stroke="#4d4d4d" stroke-width="0.8" '
                   'stroke-dasharray="4 2"/>')
    out.append("</g></g>")

    # the legend, at the top of the right-hand column
    lx, ly = 640, 48
    rows = len(legend)
    if rows:
        out.append(f'<rect x="{lx:.1f}" y="{ly - 4:.1f}" width="200" height="{15 * rows + 6}" '
                   'fill="#ffffff" fill-opacity="0.85" stroke="#cccccc" rx="3"/>')
        for j, (sample, label) in enumerate(legend):
            y = ly + 8 + 15 * j
            out.append(f'<g transform="translate({lx + 16} {y})">{sample}</g>')
            out.append(_text(lx + 32, y + 3.5, label, 9.5))

    # the final polygon, close up
    if closeup is not None:
        ids_f, pos_f, st_f, cc, half = closeup
        top = max(ly + 15 * rows + 50, 250)
        cp = _Panel(665, top, 165, 165, (cc[0] - half, cc[0] + half),
                    (cc[1] - half, cc[1] + half))
        size = ""
        if shape.sides.size:
            size = f"mean side {float(np.mean(shape.sides)):.3g}"
        if shape.radii.size and np.all(np.isfinite(shape.radii)):
            size += (f", radius {float(np.mean(shape.radii)):.3g}" if size else
                     f"mean radius {float(np.mean(shape.radii)):.3g}")
        out.append(_text(cp.left + cp.w / 2, top - (20 if size else 7),
                         f"final formation, t = {t_end:g}", 10, "middle"))
        if size:
            out.append(_text(cp.left + cp.w / 2, top - 7, size, 10, "middle"))
        out.append(f'<g id="closeup" {_limits(cp)}>')
        _clip(out, "clip-closeup", cp)
        out.append('<g clip-path="url(#clip-closeup)">')
        _obstacles(cp, obstacles, None, out, lw=0.8, ids=False)
        if shape.ids.size >= 2:
            out.append(_polyline(cp, _closed(shape.pos), stroke="#262626",
                                 stroke_width="1.3", stroke_opacity="0.8"))
        lead = np.flatnonzero(ids_f == LEADER_ID)
        if lead.size:
            out.append(_marker("+", *cp.xy(*pos_f[lead[0]]), 14, "#000", filled=False,
                               width=2.0))
        for rid, p, s in zip(ids_f.tolist(), pos_f, st_f):
            if rid < 1:
                continue
            c = robot_hex(rid)
            x, y = cp.xy(*p)
            out.append(_marker("s" if s != FROZEN else "x", x, y, 9, c, filled=True,
                               width=1.0 if s != FROZEN else 3.0))
            dx, dy = _outward(p, cc, 12.0)
            out.append(_text(x + dx, y - dy + 3.5, str(rid), 10, "middle", fill=c))
        out.append("</g>")
        _axes(cp, out, xticks=False, yticks=False, grid=False)
        out.append("</g>")

    # e(t) on a log axis
    if with_error:
        te, e = error_series if error_series is not None else formation_error_series(
            traj, has_leader)
        ok = np.isfinite(np.asarray(e, dtype=float))
        t0 = float(times[0])
        xl = (t0, max(t_end, t0 + 1e-9))
        if np.any(ok):
            te_d, e_d = _envelope(np.asarray(te)[ok], np.maximum(np.asarray(e)[ok], _E_FLOOR))
            lo, hi = float(e_d.min()), float(e_d.max())
            if band is not None and band > 0:
                lo, hi = min(lo, band), max(hi, band)
            # matplotlib's margins: 5 % of the (log) span on each side
            d = max(math.log10(hi) - math.log10(lo), 0.5)
            yl = (10 ** (math.log10(lo) - 0.05 * d), 10 ** (math.log10(hi) + 0.05 * d))
        else:
            te_d = e_d = None
            yl = (1e-3, 1.0)
        ep = _Panel(70, 488, 790, 117, xl, yl, logy=True)
        out.append(f'<g id="error" {_limits(ep, yl)}>')
        _clip(out, "clip-error", ep)
        _axes(ep, out, xlabel="t (nondimensional)", ylabel="formation error e")
        out.append('<g clip-path="url(#clip-error)">')
        if te_d is not None:
            out.append(f'<polyline points="{_points(ep.px(te_d), ep.py(e_d))}" fill="none" '
                       'stroke="#000" stroke-width="1.2"/>')
        green, red = TAB10[2], TAB10[3]
        if band is not None and band > 0:
            y = float(ep.py(band))
            out.append(_line(ep.left, y, ep.left + ep.w, y, green, 1,
                             stroke_dasharray="1.5 2"))
            if formed_at is not None:
                x = float(ep.px(formed_at))
                out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3" fill="{green}"/>')
                out.append(_text(x + 5, y - 4, f"formed (e within {100 * band:.3g} %)", 10,
                                 fill=green))
        for ev in marks:
            x = float(ep.px(ev.t))
            out.append(_line(x, ep.top, x, ep.top + ep.h, red, 1, stroke_dasharray="4 2"))
            if ev.text:
                out.append(_text(x + 3, ep.top + 11, ev.text, 10, fill=red))
        out.append("</g></g>")

    head = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
            f'viewBox="0 0 {W} {H}" font-family="{_FONT}">\n'
            f'<rect width="{W}" height="{H}" fill="#ffffff"/>\n')
    return head + "\n".join(out) + "\n</svg>\n"


def plot_svg(traj: Trajectory, path: str | os.PathLike, **kw: Any) -> str:
    """:func:`svg_text` written to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(svg_text(traj, **kw))
    return os.fspath(path)
