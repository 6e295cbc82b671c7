"""Tests of ringleader.report.metrics and ringleader.report.plot on hand-built trajectories."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ringleader.report.metrics import (
    Trajectory,
    closed_form_radius,
    compute_metrics,
    formation_error_series,
    time_to_formation,
)
from ringleader.report.plot import plot_run, plot_small

PNG_SIG = b"\x89PNG\r\n\x1a\n"
STATS0 = {"min_pair_distance": 1.0, "min_clearance": [], "inside_ellipse_steps": 0,
          "nonfinite_steps": 0}


def make_traj(samples):
    """samples: list of (t, {id: (x, y)} or {id: (x, y, status)})."""
    t, ids, pos, status = [], [], [], []
    for ts, bodies in samples:
        for bid in sorted(bodies):
            v = bodies[bid]
            t.append(ts)
            ids.append(bid)
            pos.append(v[:2])
            status.append(v[2] if len(v) > 2 else 0)
    n = len(t)
    return Trajectory(t=np.array(t, float), ids=np.array(ids, np.int64),
                      pos=np.array(pos, float).reshape(n, 2), vel=np.zeros((n, 2)),
                      status=np.array(status, np.int8))


def polygon(centre, radius, n, phase=0.0, first_id=1):
    return {first_id + k: (centre[0] + radius * math.cos(phase + 2 * math.pi * k / n),
                           centre[1] + radius * math.sin(phase + 2 * math.pi * k / n))
            for k in range(n)}


def metrics(traj, has_leader=True, stats=None, **kw):
    kw.setdefault("radius_alpha", 3.0)
    kw.setdefault("obstacles", [])
    m = compute_metrics(traj, STATS0 if stats is None else stats, has_leader=has_leader, **kw)
    json.dumps(m, allow_nan=False)  # JSON-serialisable, no NaN/Inf
    return m


# ---------------------------------------------------------------------------- Trajectory


def test_trajectory_times_and_at():
    tr = make_traj([(0.0, {0: (0, 0), 1: (1, 0)}), (0.5, {0: (0, 0), 1: (2, 0), 2: (0, 3, 1)})])
    assert tr.times().tolist() == [0.0, 0.5]
    ids, pos, vel, st = tr.at(0.5)
    assert ids.tolist() == [0, 1, 2]
    assert pos[2].tolist() == [0.0, 3.0]
    assert st.tolist() == [0, 0, 1]
    assert vel.shape == (3, 2)
    with pytest.raises(KeyError):
        tr.at(0.25)


def test_trajectory_rejects_unsorted_rows():
    with pytest.raises(ValueError):
        Trajectory(t=np.array([0.0, 0.0]), ids=np.array([2, 1]), pos=np.zeros((2, 2)),
                   vel=np.zeros((2, 2)), status=np.zeros(2, np.int8))
    with pytest.raises(ValueError):
        Trajectory(t=np.array([1.0, 0.0]), ids=np.array([1, 1]), pos=np.zeros((2, 2)),
                   vel=np.zeros((2, 2)), status=np.zeros(2, np.int8))


# ---------------------------------------------------------------------------- final shape


def test_perfect_square_about_leader():
    s = 4.36
    r = s / math.sqrt(2)
    bodies = {0: (10.0, -2.0), **polygon((10.0, -2.0), r, 4, phase=math.pi / 4)}
    m = metrics(make_traj([(0.0, bodies), (1.0, bodies)]))
    assert m["final_robot_ids"] == [1, 2, 3, 4]
    assert len(m["final_sides"]) == 4
    assert m["final_sides"] == pytest.approx([s] * 4, rel=1e-12)
    assert m["final_side_spread"] == pytest.approx(0.0, abs=1e-12)
    assert m["final_radius_spread"] == pytest.approx(0.0, abs=1e-12)
    assert m["final_radius_mean"] == pytest.approx(r, rel=1e-12)
    assert m["final_side_mean"] == pytest.approx(s, rel=1e-12)
    assert m["expected_regular_side"] == pytest.approx(s, rel=1e-12)
    assert m["final_min_pair_distance"] == pytest.approx(s, rel=1e-12)
    assert m["leader_final_position"] == [10.0, -2.0]
    assert m["final_time"] == 1.0
    assert m["n_samples"] == 2
    assert m["time_to_formation"] == 0.0
    assert m["final_radius_excess"] == pytest.approx(r - 3.0)


def test_rectangle_has_spread():
    # Rectangle 6 x 2 centred on the leader: sides 2, 6, 2, 6 (in angular order), equal radii.
    bodies = {0: (0, 0), 1: (3, 1), 2: (-3, 1), 3: (-3, -1), 4: (3, -1)}
    m = metrics(make_traj([(0.0, bodies)]))
    assert m["final_side_spread"] == pytest.approx((6 - 2) / 4)
    assert m["final_radius_spread"] == pytest.approx(0.0, abs=1e-12)
    assert sorted(m["final_sides"]) == pytest.approx([2, 2, 6, 6])
    assert m["time_to_formation"] is None  # e = 1 > tol


def test_angular_order_starts_at_smallest_angle():
    # Ids deliberately not in angular order. Angles: id 3 at -170 deg, id 1 at -20, id 4 at 80,
    # id 2 at 180 (atan2 gives +pi; mapped to -pi so it comes first).
    deg = math.radians
    pts = {3: deg(-170), 1: deg(-20), 4: deg(80), 2: deg(180)}
    bodies = {0: (0, 0), **{k: (2 * math.cos(a), 2 * math.sin(a)) for k, a in pts.items()}}
    bodies[2] = (-2.0, 0.0)  # exactly on the negative x axis
    m = metrics(make_traj([(0.0, bodies)]))
    assert m["final_active_ids"] == [2, 3, 1, 4]
    p = {k: np.array(v) for k, v in bodies.items()}
    exp = [np.linalg.norm(p[a] - p[b]) for a, b in [(2, 3), (3, 1), (1, 4), (4, 2)]]
    assert m["final_sides"] == pytest.approx(exp)
    assert m["final_radii"] == pytest.approx([2, 2, 2, 2])


def test_frozen_robot_excluded_from_polygon_but_counted_in_ids_and_distances():
    tri = polygon((0, 0), 3.0, 3, phase=0.3)
    bodies = {0: (0, 0), **tri, 4: (0.5, 0.0, 1)}  # robot 4 frozen near the centre
    m = metrics(make_traj([(0.0, bodies)]))
    assert m["final_robot_ids"] == [1, 2, 3, 4]
    assert m["final_active_ids"] == [3, 1, 2]  # angles 4.49 -> -1.79, 0.3, 2.39
    assert m["final_frozen_ids"] == [4]
    assert len(m["final_sides"]) == 3
    assert m["final_side_spread"] == pytest.approx(0.0, abs=1e-12)
    assert m["expected_regular_side"] == pytest.approx(2 * 3.0 * math.sin(math.pi / 3))
    d_frozen = min(math.dist(tri[k], (0.5, 0.0)) for k in tri)
    assert m["final_min_pair_distance"] == pytest.approx(d_frozen)


def test_two_robots():
    bodies = {0: (1, 1), 1: (1 + 2.0, 1), 2: (1 - 1.0, 1)}
    m = metrics(make_traj([(0.0, bodies)]))
    assert m["final_sides"] == pytest.approx([3.0])
    assert m["final_side_spread"] == 0.0
    assert m["final_radii"] == pytest.approx([2.0, 1.0]) or m["final_radii"] == pytest.approx(
        [1.0, 2.0])
    assert m["final_radius_spread"] == pytest.approx(1.0 / 1.5)
    assert m["expected_regular_side"] == pytest.approx(2 * 1.5 * 1.0)


def test_one_robot():
    m = metrics(make_traj([(0.0, {0: (0, 0), 1: (3, 4)})]),
                stats={"min_pair_distance": math.inf, "min_clearance": [],
                       "inside_ellipse_steps": 0, "nonfinite_steps": 0})
    assert m["final_sides"] == []
    assert m["final_side_mean"] is None and m["final_side_spread"] is None
    assert m["final_radii"] == pytest.approx([5.0])
    assert m["final_radius_spread"] == 0.0
    assert m["final_min_pair_distance"] is None
    assert m["min_pair_distance"] is None  # inf -> null
    assert m["expected_regular_side"] is None


def test_no_leader_uses_centroid():
    sq = polygon((7.0, 5.0), 2.0, 4, phase=0.1)
    m = metrics(make_traj([(0.0, sq)]), has_leader=False)
    assert m["leader_final_position"] is None
    assert m["final_radii"] == pytest.approx([2.0] * 4)
    assert m["final_side_spread"] == pytest.approx(0.0, abs=1e-12)
    # Angular order about the centroid (7, 5): phase 0.1 is id 1, the smallest angle is id 3.
    assert m["final_active_ids"] == [3, 4, 1, 2]


def test_run_stats_passthrough_and_collision():
    bodies = {0: (0, 0), **polygon((0, 0), 3, 4)}
    stats = {"min_pair_distance": 2.5, "min_clearance": [1.2, 0.0], "inside_ellipse_steps": 7,
             "nonfinite_steps": 1}
    obs = [((20, 20), (3, 2)), ((0, 0), (0.5, 0.5))]
    m = metrics(make_traj([(0.0, bodies)]), stats=stats, obstacles=obs)
    assert m["min_pair_distance"] == 2.5
    assert m["min_clearance"] == [1.2, 0.0]
    assert m["collided"] is True
    assert m["inside_ellipse_steps"] == 7 and m["nonfinite_steps"] == 1
    assert m["n_obstacles"] == 2
    # Sampled clearance: robots at radius 3 on the axes; box [17, 23] x [18, 22]; robot at (0, 3)
    # is nearest.
    assert m["sampled_min_clearance"][0] == pytest.approx(math.hypot(17 - 0, 18 - 3))
    assert m["sampled_min_clearance"][1] == pytest.approx(2.5)
    stats["min_clearance"] = [1.2, 0.3]
    assert metrics(make_traj([(0.0, bodies)]), stats=stats, obstacles=obs)["collided"] is False


# ---------------------------------------------------------------------------- convergence


def converging_traj(lam=0.5, dt=0.25, t_end=20.0, a0=0.5):
    """Square whose robot 1 is displaced radially by a0 exp(-lam t): e(t) ~ a0 exp(-lam t)/R."""
    samples = []
    for k in range(int(round(t_end / dt)) + 1):
        t = k * dt
        b = {0: (1.0, 2.0), **polygon((1.0, 2.0), 3.0, 4)}
        x, y = b[1]
        b[1] = (x + a0 * math.exp(-lam * t), y)
        samples.append((t, b))
    return make_traj(samples)


def test_time_to_formation_exponential():
    tr = converging_traj()
    times, e = formation_error_series(tr)
    assert np.all(np.diff(e) < 0)  # monotone decay
    tol = 0.02
    k = int(np.argmax(e <= tol))
    assert e[k] <= tol < e[k - 1]
    m = metrics(tr, tol=tol)
    assert m["time_to_formation"] == times[k]
    assert time_to_formation(tr, since=0.0, tol=tol) == times[k]
    # since after t*: the first sample >= since
    assert time_to_formation(tr, since=times[k] + 1.1, tol=tol) == times[k + 5]
    # tolerance never reached at the end
    assert time_to_formation(tr, tol=1e-9) is None
    assert time_to_formation(tr, since=100.0, tol=tol) is None


def test_time_to_formation_requires_staying_formed():
    good = {0: (0, 0), **polygon((0, 0), 3, 4)}
    bad = {0: (0, 0), 1: (3.5, 0), 2: (0, 3), 3: (-3, 0), 4: (0, -3)}
    tr = make_traj([(0.0, good), (1.0, bad), (2.0, good), (3.0, good)])
    assert time_to_formation(tr, tol=0.02) == 2.0
    assert metrics(tr)["time_to_formation"] == 2.0
    # Broken at the end, beyond what any formation's steady shape is (docs/metrics.md, "Did it
    # form?": a steady error above 20 % is no formation): not formed.
    broken = {**bad, 1: (6.0, 0.0)}
    tr2 = make_traj([(0.0, good), (1.0, broken)])
    m2 = metrics(tr2)
    assert m2["time_to_formation"] is None and m2["formed"] is False


# ---------------------------------------------------------------------------- closed form


def _lhs_rhs(r, n, alpha, ks, kr, q):
    s = sum(1.0 / math.sin(math.pi * j / n) for j in range(1, n))
    return ks * r * (r * r - alpha * alpha), kr * q * q / (4 * r * r) * s


@pytest.mark.parametrize("n", range(2, 31))
@pytest.mark.parametrize("gains", [(3.0, 1.0, 0.15, 10.0), (3.0, 100.0, 10.0, 10.0),
                                   (1.0, 2.0, 0.01, 1.0)])
def test_closed_form_radius_solves_balance(n, gains):
    alpha, ks, kr, q = gains
    r = closed_form_radius(n, alpha, ks, kr, q)
    assert r > alpha
    lhs, rhs = _lhs_rhs(r, n, alpha, ks, kr, q)
    assert abs(lhs - rhs) <= 1e-10 * rhs


def test_closed_form_radius_example1_and_n1():
    r = closed_form_radius(4, 3.0, 1.0, 0.15, 10.0)
    assert r == pytest.approx(3.08, abs=0.005)
    assert 2 * r * math.sin(math.pi / 4) == pytest.approx(4.36, abs=0.01)
    assert closed_form_radius(1, 3.0, 1.0, 0.15, 10.0) == 3.0


# ---------------------------------------------------------------------------- plots


def scenario_like_traj():
    """Leader moving along x with a square around it; robot 4 frozen half way; one obstacle."""
    samples = []
    frozen_at = None
    for k in range(201):
        t = 0.25 * k
        c = (4.0 + 0.8 * t, 5.0 + 2.0 * math.sin(0.1 * t))
        r = 3.0 + 1.5 * math.exp(-0.3 * t)
        b = {0: c, **polygon(c, r, 4, phase=0.2 + 0.5 * math.exp(-0.2 * t))}
        if t >= 25.0:
            frozen_at = frozen_at or b[4]
            b[4] = (*frozen_at, 1)  # frozen at its t=25 position
        samples.append((t, b))
    return make_traj(samples)


def test_plot_run_png_deterministic(tmp_path):
    tr = scenario_like_traj()
    obs = [((25.0, 25.0), (4.0, 3.0))]
    p1, p2 = tmp_path / "a.png", tmp_path / "b.png"
    kw = dict(title="synthetic scenario", obstacles=obs, ra=1.0, events=[(25.0, "robot 4 fails")])
    plot_run(tr, p1, **kw)
    plot_run(tr, p2, **kw)
    b1, b2 = p1.read_bytes(), p2.read_bytes()
    assert b1[:8] == PNG_SIG
    assert 5_000 < len(b1) < 300_000
    assert b1 == b2


def test_plot_small_and_no_leader(tmp_path):
    tr = make_traj([(0.1 * k, polygon((0, 0), 3 + math.exp(-k / 10), 3)) for k in range(50)])
    p = tmp_path / "s.png"
    plot_small(tr, p, title="no leader", obstacles=[], ra=None)
    b = p.read_bytes()
    assert b[:8] == PNG_SIG
    assert len(b) < 80_000
    p3 = tmp_path / "f.png"
    plot_run(tr, p3, title="ids", obstacles=[], ra=None, final_ids=[1, 2], show_error=False)
    assert p3.read_bytes()[:8] == PNG_SIG


# ---------------------------------------------------------------------- polygon obstacles

HEX = [(28.5, 25.0), (26.75, 28.0311), (23.25, 28.0311), (21.5, 25.0), (23.25, 21.9689),
       (26.75, 21.9689)]


def _oracle_polygon_distance(p, verts):
    """Distance of p to a convex polygon, the long way: 0 if p is on the inner side of every
    edge (the polygon's own orientation), else the least distance to an edge segment."""
    n = len(verts)
    area2 = sum(verts[k][0] * verts[(k + 1) % n][1] - verts[(k + 1) % n][0] * verts[k][1]
                for k in range(n))
    sides, best = [], math.inf
    for k in range(n):
        (ax, ay), (bx, by) = verts[k], verts[(k + 1) % n]
        ex, ey, dx, dy = bx - ax, by - ay, p[0] - ax, p[1] - ay
        sides.append((ex * dy - ey * dx) * area2 >= 0.0)
        s = min(1.0, max(0.0, (dx * ex + dy * ey) / (ex * ex + ey * ey)))
        best = min(best, math.hypot(dx - s * ex, dy - s * ey))
    return 0.0 if all(sides) else best


def test_a_polygon_obstacles_clearance_is_the_distance_to_the_polygon():
    from ringleader.report.metrics import min_clearances, obstacle_shapes, polygon_distance

    rng = np.random.default_rng(7)
    pts = rng.uniform([15.0, 18.0], [35.0, 32.0], size=(2000, 2))
    for verts in (HEX, HEX[::-1]):  # either orientation
        got = polygon_distance(pts, np.array(verts))
        want = np.array([_oracle_polygon_distance(p, verts) for p in pts])
        assert np.max(np.abs(got - want)) < 1e-12
        assert np.sum(want == 0.0) > 100 and np.sum(want > 0.0) > 100  # both kinds met
    # inside the bounding box but outside the polygon (its corner): the box would say 0
    corner = np.array([[28.4, 27.9]])
    (ob,) = obstacle_shapes([{"polygon": HEX}])
    assert ob.center == pytest.approx((25.0, 25.0)) and ob.half_size == pytest.approx(
        (3.5, 3.0311))
    assert min_clearances(corner, [ob])[0] == pytest.approx(
        _oracle_polygon_distance(corner[0], HEX)) and _oracle_polygon_distance(
        corner[0], HEX) > 0.5
    # the metrics of a run and the sampled runtimes' statistics measure the same
    samples = [(0.1 * k, {1: (28.4 + 0.01 * k, 27.9), 2: (10.0, 10.0)}) for k in range(5)]
    tr = make_traj(samples)
    want = min(_oracle_polygon_distance((28.4 + 0.01 * k, 27.9), HEX) for k in range(5))
    m = metrics(tr, has_leader=False, obstacles=[{"polygon": HEX}],
                stats=dict(STATS0, min_clearance=[want]))
    assert m["sampled_min_clearance"] == [pytest.approx(want)]
    from conftest import ROOT
    from ringleader.report.trajectory import sampled_stats
    from ringleader.scenario import load_scenario

    scn = load_scenario(ROOT / "scenarios" / "robots" / "hexagon.toml")
    assert sampled_stats(tr, scn)["min_clearance"] == [pytest.approx(want)]
    # ... which is what the core says of every point (polygon.hpp)
    from ringleader import _core

    assert want == pytest.approx(min(_core.polygon_clearance([list(v) for v in HEX], p)
                                     for p in tr.pos[tr.ids == 1]), abs=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3, 7, 8, 9, 16, 17, 64, 127, 128, 129, 300])
def test_row_reductions_column_by_column_are_numpys_to_the_bit(n):
    """formation_error_series reduces each sample's row column by column (fast for short rows):
    its sums are np.sum's (NumPy's pairwise order), its max/min np.max's/np.min's, bit for bit,
    so the series stays formation_shape's sample by sample for a team of any size."""
    from ringleader.report.metrics import _fold, _row_sums

    rng = np.random.default_rng(n)
    x = rng.random((500, n)) * 10.0 ** rng.integers(-3, 4, (500, n))
    np.testing.assert_array_equal(_row_sums(x), np.sum(x, axis=1))
    np.testing.assert_array_equal(_fold(np.maximum, x), np.max(x, axis=1))
    np.testing.assert_array_equal(_fold(np.minimum, x), np.min(x, axis=1))
