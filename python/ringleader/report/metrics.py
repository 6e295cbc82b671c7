"""Metrics of a simulated run: formation shape, distances, clearances, convergence time.

Everything here is pure NumPy (but for a polygon given without its ellipse: the core fits it) and
reads only what the simulator recorded (a `Trajectory` plus the core's whole-run `run_stats`); it
computes no control forces. All quantities are nondimensional,
as in the paper. Exact definitions: docs/metrics.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..results import ACTIVE, FROZEN, LEADER_ID, Trajectory
from .geometry import (ObstacleShape, ellipse_semi_axes, min_clearances, obstacle_clearance,
                       obstacle_shapes, parse_obstacles, polygon_distance)
from .trajectory import trajectory_from_messages  # noqa: F401 (its old place)

__all__ = [
    "Trajectory",
    "compute_metrics",
    "formation_error_series",
    "time_to_formation",
    "formation_verdict",
    "FormationVerdict",
    "closed_form_radius",
    "formation_shape",
    "parse_obstacles",
    "ObstacleShape",
    "obstacle_shapes",
    "obstacle_clearance",
    "min_clearances",
    "polygon_distance",
    "ellipse_semi_axes",
    "ACTIVE",
    "FROZEN",
    "LogHistogram",
    "trajectory_from_messages",
]



# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def _f(x: Any) -> float | None:
    """Plain float, or None when undefined / non-finite (JSON has no NaN or Inf)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _flist(xs: Any) -> list[float | None]:
    return [_f(x) for x in xs]


def _spread(x: np.ndarray) -> float:
    """(max - min) / mean of lengths (x >= 0); 0 for one value; nan when empty, mean <= 0 or a
    value not finite. Computed on x / max(x), so that lengths near the float range's end do not
    overflow the sum into inf (the same quotient otherwise)."""
    if x.size == 0:
        return math.nan
    if x.size == 1:
        return 0.0
    hi = float(np.max(x))
    if not (math.isfinite(hi) and hi > 0.0) or not np.all(np.isfinite(x)):
        return math.nan
    y = x / hi
    m = float(np.mean(y))
    if not (m > 0.0):
        return math.nan
    return float((1.0 - float(np.min(y))) / m)


def _min_pair_distance(p: np.ndarray) -> float:
    if p.shape[0] < 2:
        return math.inf
    d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
    iu = np.triu_indices(p.shape[0], 1)
    return float(np.min(d[iu]))


@dataclass(frozen=True)
class Shape:
    """Polygon of the active robots at one sample, in angular order about `centre`."""

    centre: np.ndarray  # (2,)
    ids: np.ndarray  # (N,) active robot ids in angular order
    pos: np.ndarray  # (N, 2) same order
    sides: np.ndarray  # (N,) for N >= 3, (1,) for N = 2, (0,) for N <= 1
    radii: np.ndarray  # (N,)

    @property
    def side_spread(self) -> float:
        return _spread(self.sides)

    @property
    def radius_spread(self) -> float:
        return _spread(self.radii)

    @property
    def error(self) -> float:
        """e = max(side_spread, radius_spread); side spread ignored when there are no sides."""
        r = self.radius_spread
        if self.sides.size == 0:
            return r
        s = self.side_spread
        if math.isnan(s) or math.isnan(r):
            return math.nan
        return max(s, r)


def formation_shape(ids: np.ndarray, pos: np.ndarray, status: np.ndarray,
                    has_leader: bool | None = None) -> Shape:
    """Shape of one sample's ACTIVE robots (ids >= 1, status 0).

    Centre: the leader (id 0) if has_leader is True or None (used if present); otherwise the
    centroid of the active robots. With has_leader True and no leader at this sample (no robot
    could say where it is: all frozen, or a record without it) the centre is undefined (nan),
    and so are the radii and the error. Order: increasing atan2 angle about the centre, mapped
    to [-pi, pi), ties broken by id.
    """
    ids = np.asarray(ids)
    pos = np.asarray(pos, dtype=np.float64)
    status = np.asarray(status)
    lead = np.flatnonzero(ids == LEADER_ID)
    robots = (ids >= 1) & (status == ACTIVE)
    rid, rpos = ids[robots], pos[robots]
    use_leader = bool(lead.size) if has_leader is None else bool(has_leader)
    if use_leader:
        centre = pos[lead[0]].copy() if lead.size else np.full(2, np.nan)
    elif rid.size:
        centre = rpos.mean(axis=0)
    else:
        centre = np.full(2, np.nan)
    d = rpos - centre
    ang = np.arctan2(d[:, 1], d[:, 0])
    ang = np.where(ang >= math.pi, ang - 2.0 * math.pi, ang)
    order = np.lexsort((rid, ang))
    rid, rpos, d = rid[order], rpos[order], d[order]
    radii = np.hypot(d[:, 0], d[:, 1])
    n = rid.size
    if n >= 3:
        nxt = np.roll(rpos, -1, axis=0)
        sides = np.hypot(nxt[:, 0] - rpos[:, 0], nxt[:, 1] - rpos[:, 1])
    elif n == 2:
        sides = np.array([float(np.hypot(*(rpos[1] - rpos[0])))])
    else:
        sides = np.zeros(0)
    return Shape(centre=centre, ids=rid, pos=rpos, sides=sides, radii=radii)


# --------------------------------------------------------------------------------------------
# Time series
# --------------------------------------------------------------------------------------------


def formation_error_series(traj: Trajectory, has_leader: bool | None = None
                           ) -> tuple[np.ndarray, np.ndarray]:
    """(times, e) with e(t) = max(side_spread(t), radius_spread(t)) of the active robots.

    e is nan at samples where it is undefined (no active robot, or all radii zero). The same
    numbers as :func:`formation_shape` sample by sample (a test holds them equal), computed in
    arrays: the samples are taken in blocks of consecutive samples with the same bodies and
    statuses (between two events), each block at once.
    """
    times = traj.times()
    e = np.full(times.shape[0], np.nan)
    starts = traj._starts
    if times.size == 0:
        return times, e
    counts = np.diff(starts)
    n_s = times.shape[0]
    cut = np.flatnonzero(counts[1:] != counts[:-1]) + 1  # runs of samples with as many rows
    for k, j in zip(np.r_[0, cut].tolist(), np.r_[cut, n_s].tolist()):
        c = int(counts[k])
        r0, r1 = int(starts[k]), int(starts[j])
        ids = traj.ids[r0:r1].reshape(j - k, c)
        st = traj.status[r0:r1].reshape(j - k, c)
        change = np.flatnonzero(_rows_differ(ids) | _rows_differ(st)) + 1
        bounds = np.r_[0, change, j - k]
        pos = traj.pos[r0:r1].reshape(j - k, c, 2)
        for a, b in zip(bounds[:-1], bounds[1:]):
            e[k + a:k + b] = _block_error(ids[a], st[a], pos[a:b], has_leader)
    return times, e


def _rows_differ(x: np.ndarray) -> np.ndarray:
    """Row k + 1 of x (S, c) differs from row k, for each k (the rows compared as bytes)."""
    x = np.ascontiguousarray(x)
    v = x.view(np.dtype((np.void, x.dtype.itemsize * x.shape[1]))).reshape(-1)
    return v[1:] != v[:-1]


def _fold(op, x: np.ndarray) -> np.ndarray:
    """op over each row of x (S, n), column by column (exact for max, min, and, or)."""
    out = x[:, 0].copy()
    for j in range(1, x.shape[1]):
        out = op(out, x[:, j])
    return out


def _row_sums(x: np.ndarray) -> np.ndarray:
    """Each row's sum as ``np.sum(x, axis=1)`` gives it, to the bit: NumPy's pairwise
    summation (8 partial sums over blocks of up to 128, halves beyond), column by column, which
    is much faster than NumPy's own for short rows (a row of 4 per sample here)."""
    n = x.shape[1]
    if n < 8:
        out = x[:, 0].copy()
        for j in range(1, n):
            out += x[:, j]
        return out
    if n <= 128:
        r = x[:, 0:8].copy()
        i = 8
        while i < n - n % 8:
            r += x[:, i:i + 8]
            i += 8
        out = ((r[:, 0] + r[:, 1]) + (r[:, 2] + r[:, 3])) + ((r[:, 4] + r[:, 5])
                                                             + (r[:, 6] + r[:, 7]))
        for j in range(i, n):
            out += x[:, j]
        return out
    half = n // 2
    half -= half % 8
    return _row_sums(x[:, :half]) + _row_sums(x[:, half:])


def _spread_rows(x: np.ndarray) -> np.ndarray:
    """:func:`_spread` of each row of x (S, n), the same operations row-wise (to the bit: max,
    min and the pairwise sum of np.mean, column by column)."""
    s = x.shape[0]
    if x.shape[1] == 0:
        return np.full(s, np.nan)
    if x.shape[1] == 1:
        return np.zeros(s)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        hi = _fold(np.maximum, x)
        ok = np.isfinite(hi) & (hi > 0.0) & _fold(np.logical_and, np.isfinite(x))
        y = x / np.where(ok, hi, 1.0)[:, None]
        m = _row_sums(y) / x.shape[1]
        ok &= m > 0.0
        out = (1.0 - _fold(np.minimum, y)) / np.where(ok, m, 1.0)
    return np.where(ok, out, np.nan)


def _block_error(ids: np.ndarray, st: np.ndarray, pos: np.ndarray,
                 has_leader: bool | None) -> np.ndarray:
    """e of S samples with the same bodies ``ids`` (n,), statuses ``st`` (n,) and positions
    ``pos`` (S, n, 2): formation_shape(...).error of each, in arrays."""
    s = pos.shape[0]
    lead = np.flatnonzero(ids == LEADER_ID)
    robots = (ids >= 1) & (st == ACTIVE)
    rid = ids[robots]
    rpos = pos[:, robots, :]
    use_leader = bool(lead.size) if has_leader is None else bool(has_leader)
    if use_leader:
        centre = pos[:, lead[0], :] if lead.size else np.full((s, 2), np.nan)
    elif rid.size:
        centre = rpos.mean(axis=1)
    else:
        centre = np.full((s, 2), np.nan)
    n = rid.size
    if n == 0:
        return np.full(s, np.nan)
    d = rpos - centre[:, None, :]
    ang = np.arctan2(d[:, :, 1], d[:, :, 0])
    ang = np.where(ang >= math.pi, ang - 2.0 * math.pi, ang)
    # rid is increasing (rows are sorted by id): a stable sort by angle breaks ties by id, as
    # formation_shape's lexsort((rid, ang)) does. (Reordered through flat indices: faster than
    # take_along_axis.)
    order = np.argsort(ang, axis=1, kind="stable")
    flat = (order + (np.arange(s) * n)[:, None]).reshape(-1)
    rpos = rpos.reshape(-1, 2)[flat].reshape(s, n, 2)
    d = d.reshape(-1, 2)[flat].reshape(s, n, 2)
    radii = np.hypot(d[:, :, 0], d[:, :, 1])
    r_spread = _spread_rows(radii)
    if n == 1:
        return r_spread
    if n >= 3:
        nxt = np.roll(rpos, -1, axis=1)
        sides = np.hypot(nxt[:, :, 0] - rpos[:, :, 0], nxt[:, :, 1] - rpos[:, :, 1])
    else:
        diff = rpos[:, 1] - rpos[:, 0]
        sides = np.hypot(diff[:, 0], diff[:, 1])[:, None]
    s_spread = _spread_rows(sides)
    out = np.maximum(s_spread, r_spread)
    return np.where(np.isnan(s_spread) | np.isnan(r_spread), np.nan, out)


def _settle_time(times: np.ndarray, e: np.ndarray, tol: float) -> float | None:
    if times.size == 0:
        return None
    ok = e <= tol  # nan compares False
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    k = 0 if bad.size == 0 else int(bad[-1]) + 1
    return float(times[k])


def time_to_formation(traj: Trajectory, since: float = -math.inf, tol: float = 0.02,
                      has_leader: bool | None = None) -> float | None:
    """Earliest sample time t* >= since with e(t) <= tol at every sample from t* to the end.

    None if e at the final sample exceeds tol (or is undefined) or no sample is >= since.
    Use since = time of the last event (fault, obstacle exit, ...) to time a re-formation.
    """
    times, e = formation_error_series(traj, has_leader)
    m = times >= since
    return _settle_time(times[m], e[m], tol)


# --------------------------------------------------------------------------------------------
# Did it form? (one criterion for every summary and metrics.json: docs/metrics.md)
# --------------------------------------------------------------------------------------------

#: The band's floor: a formation at rest (its error falls to ~0) must come within 2 %.
FORMED_FLOOR = 0.02
#: The band about the formation's own steady level: within 25 % of it.
FORMED_MARGIN = 1.25
#: A steady level above 20 % is no polygon: the team never formed.
FORMED_MAX = 0.20
#: The steady level is read over the interval's last 10 mission seconds (at most its last quarter).
STEADY_WINDOW = 10.0


@dataclass(frozen=True)
class FormationVerdict:
    """Whether, and when, the formation formed in an interval of samples (docs/metrics.md, "Did
    it form?"). ``formed`` is None when it cannot be said (no sample in the interval)."""

    formed: bool | None
    at: float | None  # the earliest sample time from which e stays within the band
    steady_error: float | None  # the largest e over the interval's steady window
    band: float | None  # max(FORMED_FLOOR, FORMED_MARGIN * steady_error)

    def as_json(self) -> dict:
        return {"formed": self.formed, "at": _f(self.at), "steady_error": _f(self.steady_error),
                "band": _f(self.band)}


def formation_verdict(times: np.ndarray, e: np.ndarray, since: float = -math.inf,
                      until: float = math.inf, floor: float = FORMED_FLOOR) -> FormationVerdict:
    """Did it form in the samples ``since <= t < until`` (the whole run by default; for a fault,
    from the event to the next one)? ``times``, ``e``: :func:`formation_error_series`.

    The formation's *steady level* is the largest e over the interval's last STEADY_WINDOW
    mission seconds (at most its last quarter); its *band* is max(floor, FORMED_MARGIN x the
    steady level), so a formation at rest is held to ``floor`` and a moving one, which its motion
    shears (docs/reproduction.md), to its own steady shape. It formed if the steady level is at
    most FORMED_MAX, at the earliest sample from which e stays within the band to the interval's
    end. An undefined e (no active robot) in the steady window: not formed."""
    m = (times >= since) & (times < until)
    t, x = times[m], e[m]
    if t.size == 0:
        return FormationVerdict(None, None, None, None)
    w = min(STEADY_WINDOW, 0.25 * float(t[-1] - t[0]))
    tail = x[t >= t[-1] - w]
    if np.any(np.isnan(tail)):
        return FormationVerdict(False, None, None, None)
    steady = float(np.max(tail))
    band = max(float(floor), FORMED_MARGIN * steady)
    if not steady <= FORMED_MAX:
        return FormationVerdict(False, None, steady, band)
    return FormationVerdict(True, _settle_time(t, x, band), steady, band)


# --------------------------------------------------------------------------------------------
# Closed form
# --------------------------------------------------------------------------------------------


def closed_form_radius(n: int, alpha: float, ks: float, kr: float, q: float) -> float:
    """Radius R > alpha of the regular n-gon at rest about a fixed centre.

    Solves ks R (R^2 - alpha^2) = kr q^2 / (4 R^2) * sum_{j=1}^{n-1} 1/sin(pi j/n)
    (docs/paper-notes.md, "A closed form"). n = 1 returns alpha.
    """
    n = int(n)
    alpha, ks, kr, q = float(alpha), float(ks), float(kr), float(q)
    if n < 1:
        raise ValueError("n must be >= 1")
    if not (alpha >= 0 and ks > 0 and kr >= 0):
        raise ValueError("need alpha >= 0, ks > 0, kr >= 0")
    if n == 1:
        return alpha
    s = math.fsum(1.0 / math.sin(math.pi * j / n) for j in range(1, n))
    c = kr * q * q * s / 4.0  # ks R^3 (R^2 - alpha^2) = c
    if c == 0.0:
        return alpha
    a2 = alpha * alpha

    def g(r: float) -> float:
        return ks * r ** 3 * (r * r - a2) - c

    lo = alpha
    hi = max(alpha, 1.0)
    while g(hi) <= 0.0:
        hi *= 2.0
    for _ in range(200):  # bisection: g is increasing on (alpha, inf)
        mid = 0.5 * (lo + hi)
        if g(mid) > 0.0:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-15 * hi:
            break
    r = 0.5 * (lo + hi)
    for _ in range(3):  # Newton polish
        dg = ks * (5.0 * r ** 4 - 3.0 * a2 * r * r)
        if dg <= 0:
            break
        r_new = r - g(r) / dg
        if not (lo <= r_new <= hi):
            break
        r = r_new
    return float(r)


# --------------------------------------------------------------------------------------------
# compute_metrics
# --------------------------------------------------------------------------------------------


def compute_metrics(traj: Trajectory, run_stats: dict | None, *, radius_alpha: float | None,
                    obstacles: Any, has_leader: bool, tol: float = FORMED_FLOOR,
                    series: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
    """Whole-run and final-sample metrics as a JSON-serialisable dict (null where undefined).
    ``tol``: the band's floor (:func:`formation_verdict`); ``series``: the formation error
    series, if the caller has it already (:func:`formation_error_series` of ``traj``)."""
    run_stats = dict(run_stats or {})
    obs = obstacle_shapes(obstacles)
    times = traj.times()
    out: dict[str, Any] = {"n_samples": int(times.size), "formation_floor": float(tol)}
    if times.size == 0:
        raise ValueError("compute_metrics: empty trajectory")
    t_end = float(times[-1])
    ids, pos, _vel, st = traj.at(t_end)
    robots = ids >= 1
    shape = formation_shape(ids, pos, st, has_leader)
    n_active = int(shape.ids.size)

    out["final_time"] = t_end
    out["final_robot_ids"] = [int(i) for i in ids[robots]]
    out["final_active_ids"] = [int(i) for i in shape.ids]
    out["final_frozen_ids"] = [int(i) for i in ids[robots & (st == FROZEN)]]
    out["final_sides"] = _flist(shape.sides)
    out["final_radii"] = _flist(shape.radii)
    out["final_side_mean"] = _f(np.mean(shape.sides)) if shape.sides.size else None
    out["final_side_spread"] = _f(shape.side_spread) if shape.sides.size else None
    out["final_radius_mean"] = _f(np.mean(shape.radii)) if n_active else None
    out["final_radius_spread"] = _f(shape.radius_spread) if n_active else None
    out["final_formation_error"] = _f(shape.error) if n_active else None

    out["final_min_pair_distance"] = _f(_min_pair_distance(pos[robots]))
    out["min_pair_distance"] = _f(run_stats.get("min_pair_distance"))
    mc = run_stats.get("min_clearance")
    out["min_clearance"] = None if mc is None else _flist(mc)
    out["collided"] = bool(mc is not None and any(float(c) <= 0.0 for c in mc))
    out["n_obstacles"] = len(obs)
    # Cross-check from the samples only (coarser than run_stats, which sees every step).
    rpos_all = traj.pos[traj.ids >= 1]
    out["sampled_min_clearance"] = [_f(c) for c in min_clearances(rpos_all, obs)]

    t_times, e = series if series is not None else formation_error_series(traj, has_leader)
    v = formation_verdict(t_times, e, floor=tol)
    out["formed"] = v.formed
    out["time_to_formation"] = v.at
    out["steady_formation_error"] = _f(v.steady_error)
    out["formation_band"] = _f(v.band)

    lead = np.flatnonzero(ids == LEADER_ID)
    out["leader_final_position"] = (
        _flist(pos[lead[0]]) if has_leader and lead.size else None
    )
    rmean = out["final_radius_mean"]
    out["expected_regular_side"] = (
        _f(2.0 * rmean * math.sin(math.pi / n_active)) if n_active >= 2 and rmean is not None
        else None
    )
    out["radius_alpha"] = _f(radius_alpha)
    out["final_radius_excess"] = (
        _f(rmean - float(radius_alpha)) if radius_alpha is not None and rmean is not None else None
    )
    out["inside_ellipse_steps"] = int(run_stats.get("inside_ellipse_steps", 0))
    out["nonfinite_steps"] = int(run_stats.get("nonfinite_steps", 0))
    return out


# --------------------------------------------------------------------------------------------
# A trajectory from observed state messages
# --------------------------------------------------------------------------------------------


_log10 = math.log10


class LogHistogram:
    """Percentiles of a stream of durations in fixed memory: bins of equal width in log10 from
    ``lo`` to ``hi`` (``per_decade`` per decade, so a percentile is within half a bin, 0.6 %
    at 200, of the exact one), values in [0, lo) in bin 0; a value that is not finite,
    negative or above ``hi`` is counted in ``out_of_range`` and left out."""

    def __init__(self, lo: float = 1e-6, hi: float = 1e3, per_decade: int = 200) -> None:
        if not (0.0 < lo < hi and math.isfinite(hi)) or per_decade < 1:
            raise ValueError("LogHistogram: need 0 < lo < hi (finite), per_decade >= 1")
        self.lo, self.hi, self.per_decade = float(lo), float(hi), int(per_decade)
        self._l0 = math.log10(self.lo)
        self.bins = int(math.ceil((math.log10(self.hi) - self._l0) * self.per_decade)) + 1
        self.counts = [0] * self.bins  # (a list: adding to a NumPy element costs ~1 us)
        self.n = 0
        self.out_of_range = 0

    def add(self, x: float) -> None:
        if not (0.0 <= x <= self.hi):  # NaN too
            self.out_of_range += 1
            return
        if x < self.lo:
            self.counts[0] += 1
        else:
            self.counts[min(self.bins - 1, 1 + int((_log10(x) - self._l0) * self.per_decade))] += 1
        self.n += 1

    def percentile(self, q: float) -> float | None:
        """The q-th percentile (0..100) of what was added, None if nothing was: the geometric
        centre of the bin holding it (bin 0: lo / 2)."""
        if self.n == 0:
            return None
        rank = min(self.n - 1, max(0, int(math.ceil(q / 100.0 * self.n)) - 1))
        k = int(np.searchsorted(np.cumsum(np.asarray(self.counts, dtype=np.int64)), rank + 1))
        if k == 0:
            return self.lo / 2.0
        return float(10.0 ** (self._l0 + (k - 0.5) / self.per_decade))
