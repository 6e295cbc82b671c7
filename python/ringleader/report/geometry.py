"""Obstacle geometry for the metrics and the pictures: obstacles as shapes (a rectangle, or a
convex polygon with its minimum-area ellipse), and the distances of points to them.

Pure NumPy but for a polygon given without its ellipse (the core fits it: polygon.hpp). Lengths
are nondimensional, as in the paper. Shared by report/metrics.py (clearances in metrics.json),
report/trajectory.py (the sampled runtimes' clearances) and the figures; it imports neither.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

__all__ = ["parse_obstacles", "ellipse_semi_axes", "ObstacleShape", "obstacle_shapes",
           "polygon_distance", "obstacle_clearance", "min_clearances"]


def parse_obstacles(obstacles: Any) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Normalise obstacles to [((cx, cy), (v1, v2)), ...].

    Accepts pairs (center, half_size), or mappings with keys 'center' and 'half_size'.
    """
    out = []
    for ob in obstacles or ():
        if isinstance(ob, dict):
            c, h = ob["center"], ob["half_size"]
        else:
            c, h = ob
        cx, cy = (float(v) for v in c)
        v1, v2 = (float(v) for v in h)
        if not (v1 > 0 and v2 > 0):
            raise ValueError(f"obstacle half sizes must be > 0, got {(v1, v2)}")
        out.append(((cx, cy), (v1, v2)))
    return out


def ellipse_semi_axes(half_size: Sequence[float], level: float = 1.0) -> tuple[float, float]:
    """Semi-axes of A^2 dx^2 + B^2 dy^2 = level with A^2 = 1/(2 v1^2), B^2 = 1/(2 v2^2).

    level = 1 is the minimum-area ellipse (Lemma 2); level = 1 + r_a^2 the active-region boundary.
    """
    v1, v2 = float(half_size[0]), float(half_size[1])
    s = math.sqrt(level * 2.0)
    return s * v1, s * v2


def _rect_distance(p: np.ndarray, center: Sequence[float], half: Sequence[float]) -> np.ndarray:
    dx = np.maximum(np.abs(p[:, 0] - center[0]) - half[0], 0.0)
    dy = np.maximum(np.abs(p[:, 1] - center[1]) - half[1], 0.0)
    return np.hypot(dx, dy)


@dataclass(frozen=True)
class ObstacleShape:
    """One obstacle as the reports draw and measure it: its bounding box (``center``,
    ``half_size``: the rectangle itself for a rectangle), its ``polygon`` ((k, 2) vertices in
    order, or None for a rectangle) and its minimum-area ellipse ``ellipse`` = (cx, cy, a, b,
    angle): semi-axes a, b (nondimensional) at level 1, turned by ``angle`` (rad) about the
    centre (Lemma 2's ellipse for a rectangle, polygon.hpp's for a polygon)."""

    center: tuple[float, float]
    half_size: tuple[float, float]
    polygon: np.ndarray | None
    ellipse: tuple[float, float, float, float, float]

    def ellipse_at(self, level: float = 1.0) -> tuple[float, float, float, float, float]:
        """(cx, cy, a, b, angle) of the level set ``level`` (1: the ellipse; 1 + r_a^2: the
        active region's boundary)."""
        cx, cy, a, b, ang = self.ellipse
        s = math.sqrt(float(level))
        return cx, cy, s * a, s * b, ang

    def outline(self) -> np.ndarray:
        """The obstacle's vertices in order, (k, 2): the polygon, or the rectangle's corners."""
        if self.polygon is not None:
            return self.polygon
        (cx, cy), (v1, v2) = self.center, self.half_size
        return np.array([[cx - v1, cy - v2], [cx + v1, cy - v2], [cx + v1, cy + v2],
                         [cx - v1, cy + v2]])


def _field(ob: Any, name: str) -> Any:
    return ob.get(name) if isinstance(ob, dict) else getattr(ob, name, None)


def obstacle_shapes(obstacles: Any) -> list[ObstacleShape]:
    """Obstacles as :class:`ObstacleShape`. Accepts the scenario's ``ObstacleCfg`` (anything
    with ``center``, ``half_size`` and optionally ``polygon`` and ``ellipse`` = (cx, cy, A^2,
    B^2, angle): scenario/parse.py), mappings with those keys, or (center, half_size) pairs. A
    polygon given without its ellipse gets the core's (``_core.polygon_ellipse``)."""
    out = []
    for ob in obstacles or ():
        if isinstance(ob, (tuple, list)):
            (c, h), poly, ell = parse_obstacles([ob])[0], None, None
        else:
            poly, ell = _field(ob, "polygon"), _field(ob, "ellipse")
            c, h = _field(ob, "center"), _field(ob, "half_size")
        if poly is not None:
            verts = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
            lo, hi = verts.min(axis=0), verts.max(axis=0)
            if c is None or h is None:
                c, h = (lo + hi) / 2.0, (hi - lo) / 2.0
            if ell is None:
                from .. import _core

                fit = _core.polygon_ellipse(verts.tolist())
                ell = (*fit["center"], fit["a2"], fit["b2"], fit["angle"])
            cx, cy, a2, b2, ang = (float(x) for x in ell)
            e = (cx, cy, 1.0 / math.sqrt(a2), 1.0 / math.sqrt(b2), ang)
        else:
            (cx, cy), (v1, v2) = parse_obstacles([(c, h)])[0]
            a, b = ellipse_semi_axes((v1, v2), 1.0)
            verts, e = None, (cx, cy, a, b, 0.0)
        out.append(ObstacleShape(center=(float(c[0]), float(c[1])),
                                 half_size=(float(h[0]), float(h[1])), polygon=verts, ellipse=e))
    return out


def polygon_distance(p: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Distance (nondimensional) of each point p (n, 2) to the convex polygon ``verts`` (k, 2),
    vertices in order (either orientation): 0 inside or on it, else the distance to its nearest
    edge. The same quantity as ``_core.polygon_clearance`` (polygon.hpp), in arrays."""
    p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(verts, dtype=np.float64).reshape(-1, 2)
    a = v[None, :, :]
    e = np.roll(v, -1, axis=0)[None, :, :] - a  # (1, k, 2) edges
    d = p[:, None, :] - a  # (n, k, 2)
    ee = np.maximum(np.sum(e * e, axis=2), 1e-300)
    s = np.clip(np.sum(d * e, axis=2) / ee, 0.0, 1.0)
    q = d - s[:, :, None] * e
    dist = np.sqrt(np.min(np.sum(q * q, axis=2), axis=1))
    cross = e[:, :, 0] * d[:, :, 1] - e[:, :, 1] * d[:, :, 0]  # > 0: left of the edge
    inside = np.all(cross >= 0.0, axis=1) | np.all(cross <= 0.0, axis=1)
    return np.where(inside, 0.0, dist)


def obstacle_clearance(p: np.ndarray, ob: ObstacleShape) -> np.ndarray:
    """Distance of each point p (n, 2) to the obstacle itself (the rectangle, or the polygon:
    not its bounding box, not its ellipse); 0 inside or on it."""
    p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
    if ob.polygon is not None:
        return polygon_distance(p, ob.polygon)
    return _rect_distance(p, ob.center, ob.half_size)


def min_clearances(p: np.ndarray, obstacles: Any) -> list[float]:
    """The least :func:`obstacle_clearance` of the points p (n, 2) to each obstacle (inf when
    there is no point): what the sampled runtimes (network mode, ``swarm``) report as
    ``min_clearance`` and every run as ``sampled_min_clearance``."""
    p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
    out = []
    for ob in obstacle_shapes(obstacles):
        if not len(p):
            out.append(math.inf)
            continue
        best = math.inf
        for k in range(0, len(p), 65536):  # bounded memory: (chunk, k, 2) at a time
            best = min(best, float(np.min(obstacle_clearance(p[k:k + 65536], ob))))
        out.append(best)
    return out
