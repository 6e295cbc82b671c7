"""The paper's six cases (section V), each with the outcome the paper reports.

A moving formation under this law is not an exact regular polygon: the circle's pull (9) has no
tangential stiffness, so the robots whose tangent lies along the motion get their share of the
drag (B + kd) |v| only from the charges, and the polygon shears by a few per cent (see
docs/reproduction.md). The tolerances below are set from that, not from the fixed-centre case,
which converges to the closed form.
"""

import math

import numpy as np
import pytest

from ringleader.report.metrics import closed_form_radius, formation_error_series, formation_shape


def _final(res):
    return res.traj.at(res.t_end)


def _shape(res, t=None, has_leader=True):
    ids, pos, vel, st = res.traj.at(res.t_end if t is None else t)
    return formation_shape(ids, pos, st, has_leader)


def _err_between(res, a, b):
    t, e = formation_error_series(res.traj)
    m = (t >= a) & (t <= b)
    return float(np.max(e[m]))


def test_example1_ends_a_square_at_the_closed_form_radius(paper_runs):
    res = paper_runs("example1")
    R = closed_form_radius(4, 3.0, 1.0, 0.15, 10.0)
    assert R == pytest.approx(3.0807, abs=1e-4)
    s = _shape(res)
    assert len(s.ids) == 4
    np.testing.assert_allclose(s.radii, R, rtol=1e-4)
    np.testing.assert_allclose(s.sides, 2 * R * math.sin(math.pi / 4), rtol=1e-4)


def _past(pos, center, half, direction=(1.0, 1.0)):
    """Beyond the obstacle along the desired direction (projection past the far corner)."""
    d = np.asarray(direction) / np.linalg.norm(direction)
    far = np.dot(np.asarray(center), d) + abs(half[0] * d[0]) + abs(half[1] * d[1])
    return float(np.dot(pos, d)) > far


def test_example2_rotational_field_takes_both_robots_past(paper_runs):
    res = paper_runs("example2")
    ids, pos, vel, st = _final(res)
    assert ids.tolist() == [1, 2]
    for p in pos:
        assert _past(p, (20.0, 20.0), (3.0, 2.0))
    assert min(res.stats["min_clearance"]) > 0.0  # never touched the rectangle
    # the head-on robot (the star of Fig. 4) went clockwise (docs/paper-notes.md item 2): it passes on the
    # side where x > y ... and keeps moving
    assert np.all(np.linalg.norm(vel, axis=1) > 0.5)


def test_example2_traditional_field_leaves_the_head_on_robot_stuck(paper_runs):
    res = paper_runs("example2_traditional")
    ids, pos, vel, st = _final(res)
    head_on = pos[list(ids).index(2)]
    v = vel[list(ids).index(2)]
    assert not _past(head_on, (20.0, 20.0), (3.0, 2.0))
    assert np.linalg.norm(v) < 1e-3  # at rest: the local minimum the paper describes
    assert head_on[0] == pytest.approx(head_on[1], abs=1e-9)  # still on the line to the centre
    assert res.stats["min_clearance"][0] > 0.0


def test_scenario1_holds_a_square_around_the_moving_leader(paper_runs):
    res = paper_runs("scenario1")
    s = _shape(res)
    assert len(s.ids) == 4
    assert _err_between(res, 10.0, 50.0) < 0.10  # sheared by the motion, never more
    R = closed_form_radius(4, 3.0, 100.0, 10.0, 10.0)
    assert np.mean(s.sides) == pytest.approx(2 * R * math.sin(math.pi / 4), rel=0.02)
    np.testing.assert_allclose(s.radii, R, rtol=0.02)
    lead = _final(res)[1][0]
    assert lead[0] > 40.0  # the leader moved on with f = (8, 8 sin(x/4))


def test_scenario2_turns_the_square_into_a_triangle(paper_runs):
    res = paper_runs("scenario2")
    ids, pos, vel, st = _final(res)
    assert st[list(ids).index(4)] == 1  # robot 4 frozen ...
    assert np.linalg.norm(vel[list(ids).index(4)]) == 0.0
    s = _shape(res)
    assert sorted(s.ids.tolist()) == [1, 2, 3]  # ... and the others form a triangle
    R3 = closed_form_radius(3, 3.0, 100.0, 10.0, 10.0)
    assert np.mean(s.sides) == pytest.approx(2 * R3 * math.sin(math.pi / 3), rel=0.03)
    assert s.side_spread < 0.15
    frozen = pos[list(ids).index(4)]
    assert np.linalg.norm(frozen - pos[0]) > 20.0  # left behind, its push faded


def test_scenario3_never_touches_the_obstacle_and_rebuilds_the_square(paper_runs):
    res = paper_runs("scenario3")
    assert res.stats["min_clearance"][0] > 0.1
    assert res.stats["inside_ellipse_steps"] == 0
    assert _err_between(res, 20.0, 50.0) > 0.3  # it really did break formation at the obstacle
    assert _err_between(res, 70.0, 120.0) < 0.12  # and rebuilt it after
    s = _shape(res)
    assert len(s.ids) == 4
    R = closed_form_radius(4, 3.0, 100.0, 10.0, 10.0)
    np.testing.assert_allclose(s.radii, R, rtol=0.02)
    lead = _final(res)[1][0]
    assert lead[0] > 60.0 and lead[1] > 60.0  # the leader got past it too


def test_halving_dt_does_not_change_the_outcomes():
    """Convergence of the ZOH integrator: dt = 1e-3 (default) vs 5e-4."""
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    from conftest import PAPER

    for name in ("scenario1", "scenario3"):
        scn = load_scenario(PAPER / f"{name}.toml")
        a = simulate(scn)
        b = simulate(scn, dt=5e-4)
        sa, sb = _shape(a), _shape(b)
        assert len(sa.sides) == len(sb.sides) == 4
        np.testing.assert_allclose(sa.sides, sb.sides, rtol=1e-3)
        pa, pb = a.traj.at(a.t_end)[1], b.traj.at(b.t_end)[1]
        assert pa.shape == pb.shape == (5, 2)  # the leader and the four robots
        np.testing.assert_allclose(pa, pb, atol=0.05)
