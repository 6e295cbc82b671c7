"""Robots as teams have them (issue 13): unicycles, the safety filter, convex polygon obstacles,
through ``simulate`` (both modes) and the bindings. Each check has an oracle of its own: the
samples' own pair distances, a point-in-polygon test written here, the closed-form Lemma 2,
the unicycle's kinematics (velocity along the heading, limits)."""

from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pytest

from conftest import PAPER
from ringleader import _core
from ringleader.report.output import write_trajectory_csv
from ringleader.scenario import ScenarioError, parse_scenario
from ringleader.sim.central import simulate

SCN3 = tomllib.loads((PAPER / "scenario3.toml").read_text())
RECT_AS_POLYGON = [[29.0, 28.0], [21.0, 28.0], [21.0, 22.0], [29.0, 22.0]]  # (25 +- 4, 25 +- 3)
HEXAGON = [[25.0 + 3.5 * math.cos(k * math.pi / 3), 25.0 + 3.5 * math.sin(k * math.pi / 3)]
           for k in range(6)]


def scenario3(*, robot=None, safety=None, obstacles=None, network=None, t_end=None):
    d = copy.deepcopy(SCN3)
    d["robot"].update(robot or {})
    if safety is not None:
        d["safety"] = safety
    if obstacles is not None:
        d["obstacles"] = obstacles
    if network is not None:
        d["network"] = network
    if t_end is not None:
        d["run"]["t_end"] = t_end
    return parse_scenario(d, "scenario3-variant.toml")


def robot_samples(traj):
    """[(t, (n, 2) positions of the robots)] over the samples."""
    return [(t, pos[ids > 0]) for t, ids, pos, _v, _s in traj.samples()]


def least_pair_distance(traj, lookahead=None):
    """The least distance between two robots over the samples (of their look-ahead points when
    ``lookahead`` is given: the axle centre moved l along the heading)."""
    best = math.inf
    for t, ids, pos, _v, _s in traj.samples():
        m = ids > 0
        p = pos[m]
        if lookahead is not None:
            rows = np.flatnonzero(np.abs(traj.t - t) < 1e-12)
            th = traj.pose[rows][m, 0]
            p = p + lookahead * np.column_stack([np.cos(th), np.sin(th)])
        d = np.linalg.norm(p[:, None] - p[None, :], axis=-1)
        d[np.diag_indices(len(p))] = math.inf
        best = min(best, float(d.min()))
    return best


def sides(pos):
    """Side lengths of the polygon of the robots in angular order about their mean."""
    c = pos.mean(axis=0)
    order = np.argsort(np.arctan2(pos[:, 1] - c[1], pos[:, 0] - c[0]))
    p = pos[order]
    return np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1)


def inside_convex(p, verts):
    """Whether point p is strictly inside the convex polygon (either orientation)."""
    v = np.asarray(verts)
    e = np.roll(v, -1, axis=0) - v
    cross = e[:, 0] * (p[1] - v[:, 1]) - e[:, 1] * (p[0] - v[:, 0])
    return bool(np.all(cross > 0) or np.all(cross < 0))


# --- polygons --------------------------------------------------------------------------------


def test_a_rectangle_given_as_a_polygon_is_lemma_2s_ellipse():
    fit = _core.polygon_ellipse(RECT_AS_POLYGON)
    a2, b2 = 1.0 / (2 * 4.0 ** 2), 1.0 / (2 * 3.0 ** 2)  # Lemma 2: A^2 = 1/(2 v1^2)
    assert fit["a2"] == pytest.approx(a2, abs=1e-9) and fit["b2"] == pytest.approx(b2, abs=1e-9)
    assert fit["center"] == pytest.approx((25.0, 25.0), abs=1e-9) and fit["angle"] == 0.0
    assert fit["converged"]


def test_a_rectangle_given_as_a_polygon_gives_the_same_run():
    rect = simulate(scenario3(t_end=60.0))
    poly = simulate(scenario3(t_end=60.0, obstacles=[{"polygon": RECT_AS_POLYGON}]))
    assert np.array_equal(rect.traj.ids, poly.traj.ids)
    assert np.max(np.abs(rect.traj.pos - poly.traj.pos)) <= 1e-9
    # the clearance of the polygon is its own distance: the rectangle's
    assert poly.stats["min_clearance"] == pytest.approx(rect.stats["min_clearance"], abs=1e-9)


@pytest.mark.parametrize("verts,why", [
    ([[0, 0], [1, 0]], "fewer than 3"),
    ([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]], "not convex"),
    ([[0, 0], [1, 0], [2, 0], [1, 1]], "collinear"),
    ([[0, 0], [1, 0], [1, float("nan")]], "not finite"),
])
def test_the_bindings_refuse_a_bad_polygon_naming_why(verts, why):
    with pytest.raises(ValueError, match=why):
        _core.polygon_ellipse(verts)
    w = _core.World()
    with pytest.raises(ValueError, match=why):
        w.add_polygon(verts)
    n = _core.Node(id=1)
    with pytest.raises(ValueError, match=why):
        n.set_obstacles([{"polygon": verts}])


def test_a_team_passes_a_hexagon_without_entering_it():
    res = simulate(scenario3(obstacles=[{"polygon": HEXAGON}], t_end=80.0))
    for _t, p in robot_samples(res.traj):
        assert not any(inside_convex(q, HEXAGON) for q in p)
    # the leader got past it and the square was rebuilt there
    ids, pos, _v, _s = res.traj.at(80.0)
    assert pos[ids == 0][0][0] > 30 and pos[ids == 0][0][1] > 30
    s = sides(pos[ids > 0])
    assert np.ptp(s) / s.mean() < 0.15
    assert res.stats["min_clearance"][0] > 0.0


# --- the safety filter -----------------------------------------------------------------------


def test_scenario3_with_min_separation_keeps_every_pair_apart_and_rebuilds():
    plain = simulate(scenario3())
    safe = simulate(scenario3(safety={"min_separation": 0.5}))
    assert least_pair_distance(plain.traj) < 0.1  # the paper's law lets two robots touch
    assert least_pair_distance(safe.traj) >= 0.5 - 1e-3
    assert safe.stats["min_pair_distance"] >= 0.5 - 1e-3  # every step, not only the samples
    assert safe.stats["safety_active_steps"] > 0
    # the square still gets past the obstacle and is rebuilt as well as without the filter
    ids, pos, _v, _s = safe.traj.at(120.0)
    pids, ppos, _v, _s = plain.traj.at(120.0)
    assert np.all(pos[ids == 0][0] > 29.0 + 10.0) and np.all(pos[ids > 0] > 29.0)
    s, sp = sides(pos[ids > 0]), sides(ppos[pids > 0])
    assert np.ptp(s) / s.mean() <= np.ptp(sp) / sp.mean() + 0.02
    assert safe.stats["min_clearance"][0] > 0.0


def test_scenario3_with_min_separation_in_the_network_mode():
    res = simulate(scenario3(safety={"min_separation": 0.5}, network={}))
    assert least_pair_distance(res.traj) >= 0.5 - 1e-3


# --- unicycles -------------------------------------------------------------------------------


UNI = {"model": "unicycle", "lookahead": 0.2, "max_speed": 3.0, "max_turn_rate": 6.0}


@pytest.mark.parametrize("network", [None, {}])
def test_a_unicycle_team_moves_along_its_headings_within_its_limits(network, tmp_path):
    res = simulate(scenario3(robot=UNI, t_end=30.0, network=network))
    tr = res.traj
    assert tr.pose is not None
    rob = tr.ids > 0
    th, v, om = tr.pose[rob].T
    vel = tr.vel[rob]
    # the axle centre moves along its heading: no sideways velocity
    assert np.max(np.abs(vel[:, 0] * np.sin(th) - vel[:, 1] * np.cos(th))) <= 1e-9
    assert np.allclose(np.hypot(vel[:, 0], vel[:, 1]), np.abs(v), atol=1e-9)
    assert np.max(np.abs(v)) <= 3.0 + 1e-9 and np.max(np.abs(om)) <= 6.0 + 1e-9
    assert np.max(np.abs(v)) > 1.0  # it did move
    # headings as the scenario gives them at t = 0, wrapped into [-pi, pi]
    assert np.all(np.abs(th) <= math.pi + 1e-12)
    # the axle centre's path: each step of a robot is at most max_speed x the sample period
    for rid in (1, 2, 3, 4):
        t, p, _s = tr.path(rid)
        step = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert np.all(step <= 3.0 * np.diff(t) + 1e-9)
    path = tmp_path / "trajectory.csv"
    write_trajectory_csv(res, path)
    header = path.read_text().splitlines()[0]
    assert header == "t,id,x,y,vx,vy,status,theta,v,omega"


def test_a_unicycle_team_through_scenario3_with_the_filter():
    s = scenario3(robot={"model": "unicycle", "lookahead": 0.2},
                  safety={"min_separation": 0.5, "obstacle_margin": 0.3})
    res = simulate(s)
    # the look-ahead points (what the filter keeps apart) from the axle centres and headings
    assert least_pair_distance(res.traj, lookahead=0.2) >= 0.5 - 1e-3
    ids, pos, _v, _s = res.traj.at(120.0)
    assert pos[ids == 0][0][0] > 30  # past the obstacle
    sd = sides(pos[ids > 0])
    assert np.ptp(sd) / sd.mean() < 0.15


def test_the_point_robots_run_is_unchanged_by_an_explicit_point_model():
    a = simulate(scenario3(t_end=40.0))
    b = simulate(scenario3(t_end=40.0, robot={"model": "point"},
                           safety={"min_separation": 0.0, "obstacle_margin": 0.0}))
    assert np.array_equal(a.traj.pos, b.traj.pos) and b.traj.pose is None


def test_a_unicycle_cannot_start_moving_sideways():
    d = copy.deepcopy(SCN3)
    d["robot"].update(UNI)
    d["robots"][0]["velocity"] = [1.0, 0.0]
    with pytest.raises(ScenarioError, match="at rest"):
        parse_scenario(d, "x.toml")
    with pytest.raises(ValueError, match="at rest"):
        _core.World(robot=UNI).add_robot(1, (0, 0), (1.0, 0.0))


@pytest.mark.parametrize("name", ["scenario3_safety", "scenario3_unicycle", "hexagon"])
def test_the_example_files_load_and_run(name):
    from ringleader.scenario import load_scenario

    s = load_scenario(PAPER.parent / "robots" / f"{name}.toml")
    assert s.safety.min_separation == 0.5
    res = simulate(s, t_end=2.0)
    assert res.traj.n_samples == 201 and (res.traj.pose is not None) == s.robot.unicycle
