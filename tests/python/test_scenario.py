"""Scenario files: the six paper scenarios load as the paper says; every bad input is a
ScenarioError naming the right file and key."""

import json
import math
import pathlib

import pytest

from ringleader.scenario.errors import ScenarioError
from ringleader.scenario.expr import CONST, Expr
from ringleader.scenario import (
    AvoidanceCfg,
    EventCfg,
    FormationCfg,
    LeaderCfg,
    ObstacleCfg,
    RobotModelCfg,
    RobotSpec,
    RunCfg,
    Scenario,
    load_scenario,
    parse_scenario,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper"
PAPER_FILES = ["example1", "example2", "example2_traditional", "scenario1", "scenario2",
               "scenario3"]


# --- a tiny TOML writer for the tests -----------------------------------------------------


def _scalar(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    raise TypeError(v)


def _is_table_array(v):
    return isinstance(v, list) and v and all(isinstance(x, dict) for x in v)


def to_toml(d, prefix=""):
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict) or _is_table_array(v):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_scalar(v)}")
    for k, v in tables:
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            lines.append(f"\n[{name}]")
            lines.append(to_toml(v, name + "."))
        else:
            for item in v:
                lines.append(f"\n[[{name}]]")
                lines.append(to_toml(item, name + "."))
    return "\n".join(lines)


def base():
    """A valid scenario using every section."""
    return {
        "name": "base",
        "robot": {"mass": 1.0, "damping": 1.0, "kd": 9.0, "max_force": 20.0},
        "formation": {"radius": 3.0, "ks": 100.0, "kr": 10.0, "charge": 10.0},
        "leader": {"position": [4.0, 5.0], "velocity": [0.0, 0.0], "force": ["8", "8*sin(x/4)"]},
        "avoidance": {"ra": 1.0, "kp": 10.0, "tau": 4.0, "field": "rotational"},
        "obstacles": [{"center": [25.0, 25.0], "half_size": [4.0, 3.0]}],
        "robots": [
            {"position": [5.0, 5.0]},
            {"position": [2.0, 4.0]},
            {"position": [4.0, 4.0]},
            {"position": [5.0, 1.0]},
        ],
        "events": [
            {"t": 10.0, "action": "freeze", "robot": 4},
            {"t": 20.0, "action": "kill", "robot": 3},
            {"t": 30.0, "action": "add", "robot": 5, "position": [0.0, 0.0]},
        ],
        "run": {"t_end": 50.0, "dt": 0.001, "sample": 0.01},
    }


def write(tmp_path, data, name="s.toml"):
    p = tmp_path / name
    p.write_text(to_toml(data) + "\n")
    return p


def load(tmp_path, data):
    return load_scenario(write(tmp_path, data))


# path helpers for the mutation table: path is a tuple of keys / indices


def _parent(d, path):
    for k in path[:-1]:
        d = d[k]
    return d


def SET(path, value):
    def f(d):
        _parent(d, path)[path[-1]] = value
    return f


def DEL(path):
    def f(d):
        del _parent(d, path)[path[-1]]
    return f


def DO(*fs):
    def f(d):
        for g in fs:
            g(d)
    return f


def APPEND(path, value):
    def f(d):
        _get(d, path).append(value)
    return f


def _get(d, path):
    for k in path:
        d = d[k]
    return d


def OWN_FORCE(d):
    """Every robot follows its own force: formation and leader become optional."""
    for r in d["robots"]:
        r["force"] = ["8", "8"]
    d["events"] = [e for e in d["events"] if e["action"] != "add"]


# --- the paper scenarios ------------------------------------------------------------------


@pytest.mark.parametrize("name", PAPER_FILES)
def test_paper_scenario_loads(name):
    s = load_scenario(PAPER / f"{name}.toml")
    assert isinstance(s, Scenario)
    assert s.name == name
    assert s.path == str(PAPER / f"{name}.toml")
    assert s.robot.mass == 1.0 and s.robot.damping == 1.0 and s.robot.kd == 9.0
    assert s.run.dt == 0.001 and s.run.sample == 0.01


def _c(e: Expr, **state):
    st = {"x": 0.0, "y": 0.0, "vx": 0.0, "vy": 0.0, "t": 0.0, **state}
    return e.evaluate(st["x"], st["y"], st["vx"], st["vy"], st["t"])


def test_example1_values():
    s = load_scenario(PAPER / "example1.toml")
    assert s.robot == RobotModelCfg(mass=1.0, damping=1.0, kd=9.0, max_force=None)
    assert s.formation == FormationCfg(radius=3.0, ks=1.0, kr=0.15, charge=10.0)
    assert s.leader.position == (0.0, 0.0) and s.leader.velocity == (0.0, 0.0)
    assert s.leader.fixed is True
    assert all(_c(f, x=7, t=3) == 0.0 for f in s.leader.force)
    assert s.avoidance is None and s.obstacles == () and s.events == ()
    assert [r.position for r in s.robots] == [(-3.0, 3.0), (1.0, 1.0), (5.0, 2.0), (5.0, 5.0)]
    assert [r.id for r in s.robots] == [1, 2, 3, 4]
    assert all(r.charge == 10.0 and r.ks == 1.0 and r.force is None
               and r.velocity == (0.0, 0.0) for r in s.robots)
    assert s.run.t_end == 150.0  # long enough to converge to the closed form (docs/reproduction.md)


@pytest.mark.parametrize("name,field", [("example2", "rotational"),
                                        ("example2_traditional", "traditional")])
def test_example2_values(name, field):
    s = load_scenario(PAPER / f"{name}.toml")
    assert s.formation is None and s.leader is None
    assert s.robot.max_force is None
    assert s.avoidance == AvoidanceCfg(ra=1.0, kp=0.0, tau=4.0, field=field)
    assert s.obstacles == (ObstacleCfg(center=(20.0, 20.0), half_size=(3.0, 2.0)),)
    assert [r.position for r in s.robots] == [(14.0, 12.0), (14.0, 14.0)]
    for r in s.robots:
        assert r.charge == 0.0 and r.ks == 0.0  # no formation: no charge, no pull
        assert [_c(f, x=3, y=-2, t=1) for f in r.force] == [8.0, 8.0]
    assert s.run.t_end == 10.0


def _check_scenario1_common(s):
    assert s.robot == RobotModelCfg(mass=1.0, damping=1.0, kd=9.0, max_force=20.0)
    assert s.formation == FormationCfg(radius=3.0, ks=100.0, kr=10.0, charge=10.0)
    assert s.leader.position == (4.0, 5.0) and s.leader.fixed is False
    assert [r.position for r in s.robots] == [(5.0, 5.0), (2.0, 4.0), (4.0, 4.0), (5.0, 1.0)]
    assert all(r.force is None and r.charge == 10.0 and r.ks == 100.0 for r in s.robots)


def test_scenario1_values():
    s = load_scenario(PAPER / "scenario1.toml")
    _check_scenario1_common(s)
    fx, fy = s.leader.force
    assert _c(fx, x=2.0) == 8.0
    assert _c(fy, x=2.0) == pytest.approx(8 * math.sin(0.5))
    assert _c(fy, x=2 * math.pi) == pytest.approx(8.0)
    assert s.avoidance is None and s.obstacles == () and s.events == ()
    assert s.run.t_end == 50.0


def test_scenario2_values():
    s = load_scenario(PAPER / "scenario2.toml")
    _check_scenario1_common(s)
    assert s.leader.force == load_scenario(PAPER / "scenario1.toml").leader.force
    assert s.events == (EventCfg(t=10.0, action="freeze", robot=4, position=None),)
    assert s.robots[3].id == 4 and s.robots[3].position == (5.0, 1.0)
    assert s.run.t_end == 50.0


def test_scenario3_values():
    s = load_scenario(PAPER / "scenario3.toml")
    _check_scenario1_common(s)
    assert [f.code for f in s.leader.force] == [((CONST, 8.0),), ((CONST, 8.0),)]
    assert s.avoidance == AvoidanceCfg(ra=1.0, kp=10.0, tau=4.0, field="rotational")
    assert s.obstacles == (ObstacleCfg(center=(25.0, 25.0), half_size=(4.0, 3.0)),)
    assert s.run.t_end == 120.0


# --- the base scenario and defaults -------------------------------------------------------


def test_base_loads(tmp_path):
    s = load(tmp_path, base())
    assert s.name == "base"
    assert [e.action for e in s.events] == ["freeze", "kill", "add"]
    assert s.events[2].position == (0.0, 0.0)


def test_defaults(tmp_path):
    d = base()
    del d["run"]["dt"], d["run"]["sample"], d["leader"]["velocity"], d["avoidance"]["field"]
    del d["leader"]["force"], d["robot"]["max_force"]
    d["robots"][1]["charge"] = 0.0  # zero charge allowed
    d["robots"][2]["ks"] = 5
    s = load(tmp_path, d)
    assert s.run == RunCfg(t_end=50.0, dt=0.001, sample=0.01)
    assert s.leader.velocity == (0.0, 0.0) and s.leader.fixed is False
    assert [_c(f, x=5, t=5) for f in s.leader.force] == [0.0, 0.0]
    assert s.avoidance.field == "rotational"
    assert s.robot.max_force is None
    assert [r.charge for r in s.robots] == [10.0, 0.0, 10.0, 10.0]
    assert [r.ks for r in s.robots] == [100.0, 100.0, 5.0, 100.0]
    assert isinstance(s.robots[2].ks, float)


def test_ints_are_accepted_where_floats_are_wanted(tmp_path):
    d = base()
    d["robot"] = {"mass": 1, "damping": 0, "kd": 0}
    d["formation"]["radius"] = 3
    d["robots"][0]["position"] = [5, 6]
    d["leader"]["force"] = [8, 2.5]
    d["run"] = {"t_end": 50, "dt": 0.5, "sample": 1}
    s = load(tmp_path, d)
    assert s.robot == RobotModelCfg(mass=1.0, damping=0.0, kd=0.0, max_force=None)
    assert type(s.robot.mass) is float and type(s.robots[0].position[0]) is float
    assert s.robots[0].position == (5.0, 6.0)
    assert [_c(f) for f in s.leader.force] == [8.0, 2.5]
    assert s.run == RunCfg(t_end=50.0, dt=0.5, sample=1.0)


def test_explicit_ids_and_velocity(tmp_path):
    d = base()
    d["robots"][0]["id"] = 7
    d["robots"][0]["velocity"] = [1.0, -2]
    d["events"][0]["robot"] = 7
    s = load(tmp_path, d)
    assert [r.id for r in s.robots] == [7, 2, 3, 4]
    assert s.robots[0].velocity == (1.0, -2.0)


def test_robot_with_own_force(tmp_path):
    d = base()
    d["robots"][0]["force"] = ["8", "x - t"]
    s = load(tmp_path, d)
    assert _c(s.robots[0].force[1], x=3.0, t=1.0) == 2.0
    assert s.robots[1].force is None


def test_formation_and_leader_optional_when_every_robot_has_its_own_force(tmp_path):
    d = base()
    OWN_FORCE(d)
    del d["formation"], d["leader"]
    s = load(tmp_path, d)
    assert s.formation is None and s.leader is None
    assert all(r.charge == 0.0 and r.ks == 0.0 for r in s.robots)


def test_avoidance_allowed_without_obstacles(tmp_path):
    d = base()
    del d["obstacles"]
    assert load(tmp_path, d).obstacles == ()


def test_several_obstacles(tmp_path):
    d = base()
    d["obstacles"].append({"center": [-20, 3], "half_size": [1, 1]})
    assert len(load(tmp_path, d).obstacles) == 2


def test_events_are_sorted_by_time_stably(tmp_path):
    d = base()
    d["robots"].append({"position": [8.0, 8.0]})  # id 5
    d["events"] = [
        {"t": 30.0, "action": "kill", "robot": 2},
        {"t": 5.0, "action": "freeze", "robot": 1},
        {"t": 30.0, "action": "freeze", "robot": 3},
        {"t": 5.0, "action": "kill", "robot": 1},  # same t: after the freeze (file order)
        {"t": 0.0, "action": "add", "robot": 9, "position": [1.0, 9.0]},
    ]
    s = load(tmp_path, d)
    assert [(e.t, e.action, e.robot) for e in s.events] == [
        (0.0, "add", 9), (5.0, "freeze", 1), (5.0, "kill", 1),
        (30.0, "kill", 2), (30.0, "freeze", 3)]


def test_event_at_t_end_and_kill_of_frozen_robot_allowed(tmp_path):
    d = base()
    d["events"] = [{"t": 1.0, "action": "freeze", "robot": 2},
                   {"t": 50.0, "action": "kill", "robot": 2}]
    assert len(load(tmp_path, d).events) == 2


def test_added_robot_can_then_be_frozen(tmp_path):
    d = base()
    d["events"].append({"t": 40.0, "action": "freeze", "robot": 5})
    assert load(tmp_path, d).events[-1] == EventCfg(40.0, "freeze", 5, None)


def test_parse_scenario_on_a_dict():
    s = parse_scenario(base(), "mem.toml")
    assert s.path == "mem.toml"
    with pytest.raises(ScenarioError) as info:
        parse_scenario({**base(), "network": 5}, "mem.toml")
    assert (info.value.file, info.value.key) == ("mem.toml", "network")


def test_dataclasses_are_frozen(tmp_path):
    s = load(tmp_path, base())
    for obj in (s, s.robot, s.formation, s.leader, s.avoidance, s.obstacles[0], s.robots[0],
                s.events[0], s.run):
        with pytest.raises(Exception):
            setattr(obj, next(iter(obj.__dataclass_fields__)), None)
    assert isinstance(s.robots, tuple) and isinstance(s.events, tuple)
    assert isinstance(s.obstacles, tuple)
    assert isinstance(s.leader, LeaderCfg) and isinstance(s.robots[0], RobotSpec)


# --- bad input: ScenarioError with the right file and key --------------------------------

BAD = [
    # unknown keys at every level
    ("unknown-top", SET(("network",), {"mode": "udp"}), "network.mode"),
    ("unknown-top-scalar", SET(("seed",), 1), "seed"),
    ("unknown-robot", SET(("robot", "inertia"), 1.0), "robot.inertia"),
    ("unknown-formation", SET(("formation", "alpha"), 3.0), "formation.alpha"),
    ("unknown-leader", SET(("leader", "mass"), 1.0), "leader.mass"),
    ("unknown-avoidance", SET(("avoidance", "g"), 1.0), "avoidance.g"),
    ("unknown-obstacle", SET(("obstacles", 0, "angle"), 0.0), "obstacles[0].angle"),
    ("unknown-robots", SET(("robots", 2, "mass"), 1.0), "robots[2].mass"),
    ("unknown-event", SET(("events", 1, "when"), 1.0), "events[1].when"),
    ("unknown-run", SET(("run", "method"), "rk4"), "run.method"),
    ("velocity-on-add", SET(("events", 2, "velocity"), [1.0, 0.0]), "events[2].velocity"),
    # missing required keys
    ("missing-name", DEL(("name",)), "name"),
    ("missing-robot", DEL(("robot",)), "robot"),
    ("missing-robots", DEL(("robots",)), "robots"),
    ("missing-run", DEL(("run",)), "run"),
    ("missing-mass", DEL(("robot", "mass")), "robot.mass"),
    ("missing-damping", DEL(("robot", "damping")), "robot.damping"),
    ("missing-kd", DEL(("robot", "kd")), "robot.kd"),
    ("missing-radius", DEL(("formation", "radius")), "formation.radius"),
    ("missing-ks", DEL(("formation", "ks")), "formation.ks"),
    ("missing-kr", DEL(("formation", "kr")), "formation.kr"),
    ("missing-charge", DEL(("formation", "charge")), "formation.charge"),
    ("missing-leader-position", DEL(("leader", "position")), "leader.position"),
    ("missing-ra", DEL(("avoidance", "ra")), "avoidance.ra"),
    ("missing-kp", DEL(("avoidance", "kp")), "avoidance.kp"),
    ("missing-tau", DEL(("avoidance", "tau")), "avoidance.tau"),
    ("missing-center", DEL(("obstacles", 0, "center")), "obstacles[0].center"),
    ("missing-half-size", DEL(("obstacles", 0, "half_size")), "obstacles[0].half_size"),
    ("missing-robot-position", DEL(("robots", 1, "position")), "robots[1].position"),
    ("missing-event-t", DEL(("events", 0, "t")), "events[0].t"),
    ("missing-event-action", DEL(("events", 0, "action")), "events[0].action"),
    ("missing-event-robot", DEL(("events", 0, "robot")), "events[0].robot"),
    ("missing-t-end", DEL(("run", "t_end")), "run.t_end"),
    ("missing-formation", DEL(("formation",)), "formation"),
    ("missing-leader", DEL(("leader",)), "leader"),
    ("missing-formation-for-add", DO(OWN_FORCE, SET(("events",), [
        {"t": 1.0, "action": "add", "robot": 9, "position": [0.0, 0.0]}]), DEL(("formation",))),
     "formation"),
    ("missing-avoidance", DEL(("avoidance",)), "avoidance"),
    ("add-without-position", DEL(("events", 2, "position")), "events[2].position"),
    # wrong types
    ("name-not-string", SET(("name",), 5), "name"),
    ("name-bad-chars", SET(("name",), "my scenario"), "name"),
    ("name-slash", SET(("name",), "a/b"), "name"),
    ("name-dots", SET(("name",), ".."), "name"),
    ("name-empty", SET(("name",), ""), "name"),
    ("robot-not-table", SET(("robot",), 5), "robot"),
    ("robots-not-array", SET(("robots",), {"position": [1, 2]}), "robots"),
    ("robots-scalars", SET(("robots",), [1, 2]), "robots"),
    ("obstacles-table", SET(("obstacles",), {"center": [1, 2], "half_size": [1, 1]}),
     "obstacles"),
    ("events-table", SET(("events",), {"t": 1.0}), "events"),
    ("mass-bool", SET(("robot", "mass"), True), "robot.mass"),
    ("mass-string", SET(("robot", "mass"), "1.0"), "robot.mass"),
    ("kr-array", SET(("formation", "kr"), [1.0]), "formation.kr"),
    ("max-force-bool", SET(("robot", "max_force"), False), "robot.max_force"),
    ("t-end-string", SET(("run", "t_end"), "50"), "run.t_end"),
    ("dt-bool", SET(("run", "dt"), True), "run.dt"),
    ("fixed-int", SET(("leader", "fixed"), 1), "leader.fixed"),
    ("field-int", SET(("avoidance", "field"), 1), "avoidance.field"),
    ("position-1", SET(("robots", 0, "position"), [1.0]), "robots[0].position"),
    ("position-3", SET(("robots", 0, "position"), [1.0, 2.0, 3.0]), "robots[0].position"),
    ("position-scalar", SET(("robots", 0, "position"), 1.0), "robots[0].position"),
    ("position-string", SET(("robots", 0, "position"), [1.0, "2"]), "robots[0].position"),
    ("position-bool", SET(("robots", 0, "position"), [True, 2.0]), "robots[0].position"),
    ("velocity-bad", SET(("robots", 3, "velocity"), [0.0]), "robots[3].velocity"),
    ("leader-velocity-bad", SET(("leader", "velocity"), "0,0"), "leader.velocity"),
    ("center-bad", SET(("obstacles", 0, "center"), [25.0]), "obstacles[0].center"),
    ("event-position-bad", SET(("events", 2, "position"), [0.0, 0.0, 0.0]),
     "events[2].position"),
    ("id-float", SET(("robots", 0, "id"), 1.0), "robots[0].id"),
    ("id-bool", SET(("robots", 0, "id"), True), "robots[0].id"),
    ("event-robot-float", SET(("events", 0, "robot"), 4.0), "events[0].robot"),
    ("event-t-string", SET(("events", 0, "t"), "10"), "events[0].t"),
    ("event-action-int", SET(("events", 0, "action"), 1), "events[0].action"),
    # NaN / Inf anywhere numeric
    ("mass-nan", SET(("robot", "mass"), math.nan), "robot.mass"),
    ("damping-inf", SET(("robot", "damping"), math.inf), "robot.damping"),
    ("max-force-inf", SET(("robot", "max_force"), math.inf), "robot.max_force"),
    ("radius-inf", SET(("formation", "radius"), math.inf), "formation.radius"),
    ("charge-nan", SET(("formation", "charge"), math.nan), "formation.charge"),
    ("ra-nan", SET(("avoidance", "ra"), math.nan), "avoidance.ra"),
    ("position-nan", SET(("robots", 0, "position"), [math.nan, 0.0]), "robots[0].position"),
    ("velocity-inf", SET(("robots", 1, "velocity"), [0.0, -math.inf]), "robots[1].velocity"),
    ("robot-charge-nan", SET(("robots", 1, "charge"), math.nan), "robots[1].charge"),
    ("leader-position-inf", SET(("leader", "position"), [math.inf, 0.0]), "leader.position"),
    ("leader-velocity-nan", SET(("leader", "velocity"), [0.0, math.nan]), "leader.velocity"),
    ("leader-force-nan", SET(("leader", "force"), [math.nan, "0"]), "leader.force[0]"),
    ("robot-force-inf", SET(("robots", 0, "force"), ["0", -math.inf]), "robots[0].force[1]"),
    ("center-nan", SET(("obstacles", 0, "center"), [math.nan, 1.0]), "obstacles[0].center"),
    ("half-size-inf", SET(("obstacles", 0, "half_size"), [math.inf, 1.0]),
     "obstacles[0].half_size"),
    ("event-t-nan", SET(("events", 0, "t"), math.nan), "events[0].t"),
    ("event-position-inf", SET(("events", 2, "position"), [math.inf, 0.0]),
     "events[2].position"),
    ("t-end-inf", SET(("run", "t_end"), math.inf), "run.t_end"),
    ("dt-nan", SET(("run", "dt"), math.nan), "run.dt"),
    ("sample-nan", SET(("run", "sample"), math.nan), "run.sample"),
    # ranges
    ("mass-zero", SET(("robot", "mass"), 0.0), "robot.mass"),
    ("mass-negative", SET(("robot", "mass"), -1.0), "robot.mass"),
    ("damping-negative", SET(("robot", "damping"), -0.1), "robot.damping"),
    ("kd-negative", SET(("robot", "kd"), -1), "robot.kd"),
    ("max-force-zero", SET(("robot", "max_force"), 0.0), "robot.max_force"),
    ("max-force-negative", SET(("robot", "max_force"), -20.0), "robot.max_force"),
    ("radius-zero", SET(("formation", "radius"), 0.0), "formation.radius"),
    ("radius-negative", SET(("formation", "radius"), -3.0), "formation.radius"),
    ("ks-negative", SET(("formation", "ks"), -1.0), "formation.ks"),
    ("kr-negative", SET(("formation", "kr"), -1.0), "formation.kr"),
    ("charge-negative", SET(("formation", "charge"), -10.0), "formation.charge"),
    ("robot-charge-negative", SET(("robots", 2, "charge"), -1.0), "robots[2].charge"),
    ("robot-ks-negative", SET(("robots", 2, "ks"), -1.0), "robots[2].ks"),
    ("t-end-zero", SET(("run", "t_end"), 0.0), "run.t_end"),
    ("t-end-negative", SET(("run", "t_end"), -5.0), "run.t_end"),
    ("dt-zero", SET(("run", "dt"), 0.0), "run.dt"),
    ("dt-negative", SET(("run", "dt"), -0.001), "run.dt"),
    ("sample-zero", SET(("run", "sample"), 0.0), "run.sample"),
    ("sample-not-multiple", SET(("run", "sample"), 0.0015), "run.sample"),
    ("sample-below-dt", SET(("run", "sample"), 0.0004), "run.sample"),
    ("t-end-not-multiple", SET(("run", "t_end"), 50.0005), "run.t_end"),
    ("sample-above-t-end", DO(SET(("run", "t_end"), 0.5), SET(("run", "sample"), 1.0),
                              SET(("events",), [])), "run.sample"),
    ("half-size-zero", SET(("obstacles", 0, "half_size"), [0.0, 3.0]), "obstacles[0].half_size"),
    ("half-size-negative", SET(("obstacles", 0, "half_size"), [4.0, -3.0]),
     "obstacles[0].half_size"),
    ("ra-zero", SET(("avoidance", "ra"), 0.0), "avoidance.ra"),
    ("tau-zero", SET(("avoidance", "tau"), 0.0), "avoidance.tau"),
    ("tau-negative", SET(("avoidance", "tau"), -4.0), "avoidance.tau"),
    ("kp-negative", SET(("avoidance", "kp"), -10.0), "avoidance.kp"),
    ("field-unknown", SET(("avoidance", "field"), "radial"), "avoidance.field"),
    # robots
    ("no-robots", SET(("robots",), []), "robots"),
    ("duplicate-id", DO(SET(("robots", 0, "id"), 3)), "robots[2].id"),
    ("duplicate-explicit-id", DO(SET(("robots", 0, "id"), 9), SET(("robots", 1, "id"), 9)),
     "robots[1].id"),
    ("id-zero", SET(("robots", 1, "id"), 0), "robots[1].id"),
    ("id-negative", SET(("robots", 1, "id"), -2), "robots[1].id"),
    ("same-position", SET(("robots", 2, "position"), [5.0, 5.0]), "robots[2].position"),
    ("inside-obstacle", SET(("robots", 1, "position"), [26.0, 24.0]), "robots[1].position"),
    ("add-inside-obstacle", SET(("events", 2, "position"), [25.0, 25.0]), "events[2].position"),
    # events
    ("action-unknown", SET(("events", 0, "action"), "explode"), "events[0].action"),
    ("event-t-negative", SET(("events", 0, "t"), -1.0), "events[0].t"),
    ("event-t-after-end", SET(("events", 1, "t"), 50.5), "events[1].t"),
    ("freeze-unknown", SET(("events", 0, "robot"), 9), "events[0].robot"),
    ("kill-unknown", SET(("events", 1, "robot"), 0), "events[1].robot"),
    ("freeze-killed", APPEND(("events",), {"t": 25.0, "action": "freeze", "robot": 3}),
     "events[3].robot"),
    ("kill-killed", APPEND(("events",), {"t": 20.0, "action": "kill", "robot": 3}),
     "events[3].robot"),
    ("freeze-frozen", APPEND(("events",), {"t": 11.0, "action": "freeze", "robot": 4}),
     "events[3].robot"),
    ("add-existing", SET(("events", 2, "robot"), 1), "events[2].robot"),
    ("add-frozen", SET(("events", 2, "robot"), 4), "events[2].robot"),
    ("add-killed-id", SET(("events", 2, "robot"), 3), "events[2].robot"),
    ("add-twice", APPEND(("events",), {"t": 31.0, "action": "add", "robot": 5,
                                       "position": [1.0, 1.0]}), "events[3].robot"),
    ("add-id-zero", SET(("events", 2, "robot"), 0), "events[2].robot"),
    ("freeze-before-add", APPEND(("events",), {"t": 29.0, "action": "freeze", "robot": 5}),
     "events[3].robot"),
    ("freeze-with-position", SET(("events", 0, "position"), [1.0, 1.0]), "events[0].position"),
    ("kill-with-position", SET(("events", 1, "position"), [1.0, 1.0]), "events[1].position"),
    # force expressions
    ("leader-force-import", SET(("leader", "force"), ["8", "__import__('os')"]),
     "leader.force[1]"),
    ("leader-force-syntax", SET(("leader", "force"), ["8 +", "0"]), "leader.force[0]"),
    ("leader-force-name", SET(("leader", "force"), ["8", "z"]), "leader.force[1]"),
    ("leader-force-bool", SET(("leader", "force"), [True, "0"]), "leader.force[0]"),
    ("leader-force-len", SET(("leader", "force"), ["8", "8", "8"]), "leader.force"),
    ("leader-force-scalar", SET(("leader", "force"), "8"), "leader.force"),
    ("robot-force-attr", SET(("robots", 1, "force"), ["x.real", "0"]), "robots[1].force[0]"),
    ("robot-force-too-long", SET(("robots", 1, "force"), ["0", "+".join(["x"] * 40)]),
     "robots[1].force[1]"),
    ("fixed-with-force", SET(("leader", "fixed"), True), "leader.force"),
    ("fixed-with-velocity", DO(SET(("leader", "fixed"), True), DEL(("leader", "force")),
                               SET(("leader", "velocity"), [1.0, 0.0])), "leader.velocity"),
]


@pytest.mark.parametrize("mutate,key", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_input_names_file_and_key(tmp_path, mutate, key):
    d = base()
    mutate(d)
    path = write(tmp_path, d)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    e = info.value
    assert e.file == str(path)
    assert e.key == key, e.message
    assert e.message
    assert str(e) == f"{path}: {key}: {e.message}"
    assert "\n" not in str(e)


def test_bad_cases_are_valid_toml(tmp_path):
    # the table above must test the validator, not the TOML parser
    import tomllib
    for name, mutate, _ in BAD:
        d = base()
        mutate(d)
        tomllib.loads(to_toml(d))


@pytest.mark.parametrize("text", [
    "name = \n",
    "name = \"a\"\nname = \"b\"\n",
    "[robot\nmass = 1\n",
    "x = [1, 2",
])
def test_malformed_toml(tmp_path, text):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    e = info.value
    assert (e.file, e.key) == (str(p), "")
    assert e.message.startswith("invalid TOML: ")
    assert str(e) == f"{p}: {e.message}"


def test_non_utf8_file(tmp_path):
    p = tmp_path / "bin.toml"
    p.write_bytes(b"name = \"\xff\"\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert info.value.key == ""


def test_missing_file(tmp_path):
    p = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert (info.value.file, info.value.key) == (str(p), "")
    assert "cannot read" in info.value.message


def test_load_accepts_str_path(tmp_path):
    p = write(tmp_path, base())
    assert load_scenario(str(p)).path == str(p)


# --- ScenarioError ----------------------------------------------------------------------------


def test_scenario_error_format_and_attributes():
    e = ScenarioError("a.toml", "robots[2].position", "must be an array")
    assert (e.file, e.key, e.message) == ("a.toml", "robots[2].position", "must be an array")
    assert str(e) == "a.toml: robots[2].position: must be an array"
    assert str(ScenarioError("a.toml", "", "invalid TOML: x")) == "a.toml: invalid TOML: x"
    assert isinstance(e, Exception)


def test_scenario_error_pickles():
    import pickle
    e = pickle.loads(pickle.dumps(ScenarioError("f", "k", "m")))
    assert (e.file, e.key, e.message, str(e)) == ("f", "k", "m", "f: k: m")


# --- with_run (CLI overrides) -------------------------------------------------------------


def test_with_run_overrides_and_revalidates(tmp_path):
    s = load(tmp_path, base())
    s2 = s.with_run(t_end=25.0)
    assert s2.run == RunCfg(t_end=25.0, dt=0.001, sample=0.01)
    assert s.run.t_end == 50.0  # a copy
    assert [e.action for e in s2.events] == ["freeze", "kill"]  # the add at 30 is past the end
    s3 = s.with_run(dt=0.0005)
    assert s3.run == RunCfg(t_end=50.0, dt=0.0005, sample=0.01)
    assert s3.events == s.events
    assert s.with_run() == s
    assert s.with_run(t_end=20, dt=0.01).run == RunCfg(20.0, 0.01, 0.01)


@pytest.mark.parametrize("kwargs,key", [
    ({"t_end": 0.0}, "--t-end"),
    ({"t_end": -1.0}, "--t-end"),
    ({"t_end": math.inf}, "--t-end"),
    ({"t_end": math.nan}, "--t-end"),
    ({"t_end": True}, "--t-end"),
    ({"t_end": "10"}, "--t-end"),
    ({"t_end": 10.0005}, "--t-end"),  # not a multiple of dt
    ({"t_end": 0.005}, "--t-end"),    # below sample
    ({"dt": 0.0}, "--dt"),
    ({"dt": -0.001}, "--dt"),
    ({"dt": math.nan}, "--dt"),
    ({"dt": 0.003}, "--dt"),          # sample 0.01 not a multiple
    ({"dt": 0.02}, "--dt"),           # larger than sample
    ({"t_end": 10.0, "dt": 0.003}, "--dt"),
])
def test_with_run_errors_name_the_option(tmp_path, kwargs, key):
    p = write(tmp_path, base())
    s = load_scenario(p)
    with pytest.raises(ScenarioError) as info:
        s.with_run(**kwargs)
    assert (info.value.file, info.value.key) == (str(p), key)



def test_example_in_docs_loads(tmp_path):
    text = (ROOT / "docs" / "scenarios.md").read_text()
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    p = tmp_path / "doc.toml"
    p.write_text(block)
    s = load_scenario(p)
    assert s.name == "scenario1" and len(s.robots) == 4 and len(s.events) == 1


# --- [network]: the decentralized runtime -------------------------------------------------

from ringleader.scenario import (  # noqa: E402
    ACTIONS,
    NO_BURST,
    BurstCfg,
    LinkOverrideCfg,
    LinkSpecCfg,
    NetworkCfg,
)


def net_base():
    """base() with a [network] section using every key."""
    d = base()
    d["network"] = {
        "control_period": 0.02,
        "silent_timeout": 1.0,
        "seed": 7,
        "leader_consensus": 0.2,
        "loss": 0.1,
        "latency": "20ms",
        "jitter": "5ms",
        "duplicate": 0.01,
        "reorder": 0.02,
        "burst": {"p_enter": 0.05, "p_exit": 0.3, "loss_bad": 1.0, "loss_good": 0.0},
        "skew": {"3": 0.05, "1": -0.01, "5": 0.5},  # 5 is added by an event
        "links": [
            {"from": [1], "to": [2, 3], "loss": 0.5},
            {"from": [2, 5], "to": [1], "latency": 0.1, "burst": False},
        ],
    }
    return d


def test_network_absent_is_none(tmp_path):
    assert load(tmp_path, base()).network is None


def test_network_full_section(tmp_path):
    s = load(tmp_path, net_base())
    n = s.network
    assert isinstance(n, NetworkCfg)
    assert (n.control_period, n.silent_timeout, n.seed, n.leader_consensus) == (0.02, 1.0, 7, 0.2)
    burst = BurstCfg(p_enter=0.05, p_exit=0.3, loss_bad=1.0, loss_good=0.0)
    assert n.default == LinkSpecCfg(loss=0.1, latency=0.02, jitter=0.005, duplicate=0.01,
                                    reorder=0.02, burst=burst)
    assert n.skew == ((1, -0.01), (3, 0.05), (5, 0.5))
    assert n.links == (
        LinkOverrideCfg(senders=(1,), receivers=(2, 3),
                        spec=LinkSpecCfg(0.5, 0.02, 0.005, 0.01, 0.02, burst), keys=("loss",)),
        LinkOverrideCfg(senders=(2, 5), receivers=(1,),
                        spec=LinkSpecCfg(0.1, 0.1, 0.005, 0.01, 0.02, None),
                        keys=("latency", "burst")),
    )
    assert n.spec_for(1, 3).loss == 0.5 and n.spec_for(3, 1) == n.default
    assert n.spec_for(5, 1).burst is None and n.spec_for(5, 1).latency == 0.1
    assert n.skew_of(3) == 0.05 and n.skew_of(2) == 0.0
    for obj in (n, n.default, n.default.burst, n.links[0]):
        with pytest.raises(Exception):
            setattr(obj, next(iter(obj.__dataclass_fields__)), None)


def test_network_defaults(tmp_path):
    d = base()
    d["network"] = {}
    n = load(tmp_path, d).network
    assert n == NetworkCfg(control_period=0.02, silent_timeout=1.0, seed=0, leader_consensus=0.1,
                           default=LinkSpecCfg(0.0, 0.0, 0.0, 0.0, 0.0, None), links=(), skew=())
    assert type(n.default.latency) is float


def test_burst_defaults_and_false(tmp_path):
    d = base()
    d["network"] = {"burst": {"p_enter": 1, "p_exit": 0.5}}
    assert load(tmp_path, d).network.default.burst == BurstCfg(1.0, 0.5, 1.0, 0.0)
    d["network"] = {"burst": False}
    assert load(tmp_path, d).network.default.burst is None


def test_last_matching_link_override_wins(tmp_path):
    d = base()
    d["network"] = {"links": [{"from": [1, 2], "to": [3], "loss": 0.5},
                              {"from": [2], "to": [3, 4], "loss": 0.7}]}
    n = load(tmp_path, d).network
    assert [n.spec_for(a, 3).loss for a in (1, 2, 4)] == [0.5, 0.7, 0.0]


@pytest.mark.parametrize("text,seconds", [
    ("20ms", 0.02), ("250us", 250e-6), ("1s", 1.0), ("1.5s", 1.5), (" 20 ms ", 0.02),
    ("0ms", 0.0), ("0s", 0.0), ("1e-3s", 1e-3), (".5s", 0.5), ("5.ms", 0.005), ("+2ms", 0.002),
    (0, 0.0), (0.02, 0.02), (1, 1.0),
])
def test_durations(tmp_path, text, seconds):
    d = base()
    d["network"] = {"latency": text, "jitter": text}
    n = load(tmp_path, d).network
    assert n.default.latency == pytest.approx(seconds, rel=1e-15)
    assert type(n.default.jitter) is float


def test_control_period_multiple_of_dt(tmp_path):
    d = base()
    d["network"] = {"control_period": 0.05}
    d["run"]["dt"] = 0.01
    assert load(tmp_path, d).network.control_period == 0.05
    d["network"]["control_period"] = 0.01  # one step
    assert load(tmp_path, d).network.control_period == 0.01


def test_with_run_keeps_network_and_checks_control_period(tmp_path):
    p = write(tmp_path, net_base())
    s = load_scenario(p)
    assert s.with_run(t_end=25.0).network == s.network
    assert s.with_run(dt=0.0005).network == s.network
    with pytest.raises(ScenarioError) as info:
        s.with_run(dt=0.003)  # 0.02 is not a multiple (and sample 0.01 neither)
    assert info.value.key == "--dt"
    d = net_base()
    d["run"]["sample"] = 0.05
    s = load(tmp_path, d)
    assert s.with_run(dt=0.005).network == s.network
    with pytest.raises(ScenarioError) as info:
        s.with_run(dt=0.025)  # t_end and sample ok, control_period 0.02 not a multiple
    assert info.value.key == "--dt" and "control_period" in info.value.message


def test_existing_constructors_still_work():
    ev = EventCfg(1.0, "freeze", 2, None)
    assert ev.groups is None and ev.oneway is False and ev.spec is None
    assert ev.senders is None and ev.receivers is None
    assert "network" in Scenario.__dataclass_fields__
    assert list(Scenario.__dataclass_fields__)[-1] == "network"


def test_link_spec_merge():
    base_spec = LinkSpecCfg(0.1, 0.02, 0.0, 0.0, 0.0, BurstCfg(0.1, 0.2, 1.0, 0.0))
    assert LinkSpecCfg(loss=0.5).merged_over(base_spec) == LinkSpecCfg(
        0.5, 0.02, 0.0, 0.0, 0.0, BurstCfg(0.1, 0.2, 1.0, 0.0))
    assert LinkSpecCfg(burst=NO_BURST).merged_over(base_spec).burst is None
    assert LinkSpecCfg().given() == () and LinkSpecCfg(jitter=0.0).given() == ("jitter",)


NET_BAD = [
    ("network-not-table", SET(("network",), [1, 2]), "network"),
    ("network-unknown", SET(("network", "mode"), "udp"), "network.mode"),
    ("control-period-zero", SET(("network", "control_period"), 0.0), "network.control_period"),
    ("control-period-negative", SET(("network", "control_period"), -0.02),
     "network.control_period"),
    ("control-period-string", SET(("network", "control_period"), "20ms"),
     "network.control_period"),
    ("control-period-not-multiple", SET(("network", "control_period"), 0.0205),
     "network.control_period"),
    ("control-period-below-dt", SET(("network", "control_period"), 0.0004),
     "network.control_period"),
    ("control-period-nan", SET(("network", "control_period"), math.nan),
     "network.control_period"),
    ("silent-timeout-equal", SET(("network", "silent_timeout"), 0.02), "network.silent_timeout"),
    ("silent-timeout-below", SET(("network", "silent_timeout"), 0.01), "network.silent_timeout"),
    ("silent-timeout-vs-default-period", DO(DEL(("network", "control_period")),
                                            SET(("network", "silent_timeout"), 0.015)),
     "network.silent_timeout"),
    ("silent-timeout-bool", SET(("network", "silent_timeout"), True), "network.silent_timeout"),
    ("silent-timeout-inf", SET(("network", "silent_timeout"), math.inf),
     "network.silent_timeout"),
    ("seed-negative", SET(("network", "seed"), -1), "network.seed"),
    ("seed-float", SET(("network", "seed"), 1.0), "network.seed"),
    ("seed-bool", SET(("network", "seed"), True), "network.seed"),
    ("consensus-above-1", SET(("network", "leader_consensus"), 1.5), "network.leader_consensus"),
    ("consensus-negative", SET(("network", "leader_consensus"), -0.1),
     "network.leader_consensus"),
    ("consensus-string", SET(("network", "leader_consensus"), "0.1"),
     "network.leader_consensus"),
    ("loss-above-1", SET(("network", "loss"), 1.01), "network.loss"),
    ("loss-negative", SET(("network", "loss"), -0.1), "network.loss"),
    ("loss-string", SET(("network", "loss"), "10%"), "network.loss"),
    ("loss-nan", SET(("network", "loss"), math.nan), "network.loss"),
    ("duplicate-above-1", SET(("network", "duplicate"), 2), "network.duplicate"),
    ("reorder-negative", SET(("network", "reorder"), -1e-9), "network.reorder"),
    ("latency-parsecs", SET(("network", "latency"), "5 parsecs"), "network.latency"),
    ("latency-no-unit", SET(("network", "latency"), "20"), "network.latency"),
    ("latency-minutes", SET(("network", "latency"), "1min"), "network.latency"),
    ("latency-upper-unit", SET(("network", "latency"), "20MS"), "network.latency"),
    ("latency-empty", SET(("network", "latency"), ""), "network.latency"),
    ("latency-negative-string", SET(("network", "latency"), "-5ms"), "network.latency"),
    ("latency-negative-number", SET(("network", "latency"), -0.01), "network.latency"),
    ("latency-inf", SET(("network", "latency"), math.inf), "network.latency"),
    ("latency-bool", SET(("network", "latency"), True), "network.latency"),
    ("latency-array", SET(("network", "latency"), [20, "ms"]), "network.latency"),
    ("latency-huge", SET(("network", "latency"), "1e400s"), "network.latency"),
    ("jitter-bad", SET(("network", "jitter"), "5 ms ms"), "network.jitter"),
    ("jitter-negative", SET(("network", "jitter"), "-1us"), "network.jitter"),
    # burst
    ("burst-not-table", SET(("network", "burst"), 0.05), "network.burst"),
    ("burst-true", SET(("network", "burst"), True), "network.burst"),
    ("burst-unknown", SET(("network", "burst", "p_stay"), 0.5), "network.burst.p_stay"),
    ("burst-missing-p-enter", DEL(("network", "burst", "p_enter")), "network.burst.p_enter"),
    ("burst-missing-p-exit", DEL(("network", "burst", "p_exit")), "network.burst.p_exit"),
    ("burst-p-enter-zero", SET(("network", "burst", "p_enter"), 0.0), "network.burst.p_enter"),
    ("burst-p-exit-above-1", SET(("network", "burst", "p_exit"), 1.1), "network.burst.p_exit"),
    ("burst-p-exit-string", SET(("network", "burst", "p_exit"), "0.3"), "network.burst.p_exit"),
    ("burst-loss-bad-above-1", SET(("network", "burst", "loss_bad"), 1.5),
     "network.burst.loss_bad"),
    ("burst-loss-good-negative", SET(("network", "burst", "loss_good"), -0.5),
     "network.burst.loss_good"),
    # skew
    ("skew-not-table", SET(("network", "skew"), [0.05]), "network.skew"),
    ("skew-unknown-robot", SET(("network", "skew", "9"), 0.1), "network.skew.9"),
    ("skew-leader", SET(("network", "skew", "0"), 0.1), "network.skew.0"),
    ("skew-not-int", SET(("network", "skew", "abc"), 0.1), "network.skew.abc"),
    ("skew-leading-zero", SET(("network", "skew", "03"), 0.1), "network.skew.03"),
    ("skew-negative-id", SET(("network", "skew", "-1"), 0.1), "network.skew.-1"),
    ("skew-string-value", SET(("network", "skew", "3"), "50ms"), "network.skew.3"),
    ("skew-nan", SET(("network", "skew", "3"), math.nan), "network.skew.3"),
    # links
    ("links-table", SET(("network", "links"), {"from": [1], "to": [2], "loss": 1.0}),
     "network.links"),
    ("links-unknown", SET(("network", "links", 0, "delay"), 0.1), "network.links[0].delay"),
    ("links-missing-from", DEL(("network", "links", 1, "from")), "network.links[1].from"),
    ("links-missing-to", DEL(("network", "links", 0, "to")), "network.links[0].to"),
    ("links-no-impairment", DEL(("network", "links", 0, "loss")), "network.links[0]"),
    ("links-from-empty", SET(("network", "links", 0, "from"), []), "network.links[0].from"),
    ("links-from-int", SET(("network", "links", 0, "from"), 1), "network.links[0].from"),
    ("links-to-unknown", SET(("network", "links", 0, "to"), [2, 9]), "network.links[0].to[1]"),
    ("links-from-unknown", SET(("network", "links", 1, "from"), [6]), "network.links[1].from[0]"),
    ("links-to-zero", SET(("network", "links", 0, "to"), [0]), "network.links[0].to[0]"),
    ("links-to-float", SET(("network", "links", 0, "to"), [2.0]), "network.links[0].to[0]"),
    ("links-to-duplicate", SET(("network", "links", 0, "to"), [2, 3, 2]),
     "network.links[0].to[2]"),
    ("links-loss-bad", SET(("network", "links", 0, "loss"), 1.5), "network.links[0].loss"),
    ("links-latency-bad", SET(("network", "links", 1, "latency"), "fast"),
     "network.links[1].latency"),
    ("links-burst-bad", SET(("network", "links", 1, "burst"), {"p_enter": 0.1}),
     "network.links[1].burst.p_exit"),
]


@pytest.mark.parametrize("mutate,key", [b[1:] for b in NET_BAD], ids=[b[0] for b in NET_BAD])
def test_bad_network_names_file_and_key(tmp_path, mutate, key):
    d = net_base()
    mutate(d)
    path = write(tmp_path, d)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    e = info.value
    assert (e.file, e.key) == (str(path), key), e.message
    assert e.message and "\n" not in str(e)


def test_bad_duration_message(tmp_path):
    d = base()
    d["network"] = {"latency": "5 parsecs"}
    with pytest.raises(ScenarioError) as info:
        load(tmp_path, d)
    assert str(info.value).endswith(
        "network.latency: not a duration: '5 parsecs' (use e.g. \"20ms\", \"1s\" or a number of "
        "seconds)")


# --- the new event actions ------------------------------------------------------------------


def ev_base():
    """base() without the add, and five robots; events are appended by the tests."""
    d = base()
    d["robots"].append({"position": [8.0, 8.0]})  # id 5
    d["events"] = []
    return d


def _events(tmp_path, *events, network=None):
    d = ev_base()
    d["events"] = list(events)
    if network is not None:
        d["network"] = network
    return load(tmp_path, d).events


def test_all_actions_listed():
    assert set(ACTIONS) == {"freeze", "kill", "add", "stop", "resume", "restart", "partition",
                            "heal", "impair", "unfreeze"}


def test_stop_resume(tmp_path):
    evs = _events(tmp_path,
                  {"t": 1.0, "action": "stop", "robot": 2},
                  {"t": 2.0, "action": "resume", "robot": 2},
                  {"t": 3.0, "action": "stop", "robot": 2},   # again, after the resume
                  {"t": 4.0, "action": "kill", "robot": 2})   # a stopped robot can be killed
    assert evs == (EventCfg(1.0, "stop", 2, None), EventCfg(2.0, "resume", 2, None),
                   EventCfg(3.0, "stop", 2, None), EventCfg(4.0, "kill", 2, None))


def test_stop_of_a_frozen_robot_and_resume_keeps_it_frozen(tmp_path):
    evs = _events(tmp_path,
                  {"t": 1.0, "action": "freeze", "robot": 2},
                  {"t": 2.0, "action": "stop", "robot": 2},
                  {"t": 3.0, "action": "resume", "robot": 2},
                  {"t": 4.0, "action": "unfreeze", "robot": 2})
    assert [e.action for e in evs] == ["freeze", "stop", "resume", "unfreeze"]


def test_freeze_unfreeze_freeze(tmp_path):
    evs = _events(tmp_path,
                  {"t": 1.0, "action": "freeze", "robot": 1},
                  {"t": 2.0, "action": "unfreeze", "robot": 1},
                  {"t": 3.0, "action": "freeze", "robot": 1})
    assert evs[1] == EventCfg(2.0, "unfreeze", 1, None)


def test_restart(tmp_path):
    evs = _events(tmp_path,
                  {"t": 1.0, "action": "restart", "robot": 1},
                  {"t": 2.0, "action": "restart", "robot": 2, "position": [0, -3]},
                  {"t": 3.0, "action": "stop", "robot": 3},
                  {"t": 4.0, "action": "restart", "robot": 3},  # a stopped robot: runs again
                  {"t": 5.0, "action": "stop", "robot": 3},
                  {"t": 6.0, "action": "freeze", "robot": 4},
                  {"t": 7.0, "action": "restart", "robot": 4},  # a frozen robot: follows again
                  {"t": 8.0, "action": "freeze", "robot": 4},
                  {"t": 9.0, "action": "kill", "robot": 1})     # the id stayed alive
    assert evs[0] == EventCfg(1.0, "restart", 1, None)
    assert evs[1] == EventCfg(2.0, "restart", 2, (0.0, -3.0))


def test_partition_and_heal(tmp_path):
    evs = _events(tmp_path,
                  {"t": 1.0, "action": "partition", "groups": [[1, 2], [3, 4]]},
                  {"t": 2.0, "action": "heal"},
                  {"t": 3.0, "action": "partition", "groups": [[5], [1], [2, 3]],
                   "oneway": True},
                  {"t": 4.0, "action": "heal"},
                  {"t": 5.0, "action": "heal"})  # no partition: nothing to end, accepted
    assert evs[0] == EventCfg(1.0, "partition", 0, None, groups=((1, 2), (3, 4)), oneway=False)
    assert evs[1] == EventCfg(2.0, "heal", 0, None)
    assert evs[2].groups == ((5,), (1,), (2, 3)) and evs[2].oneway is True


def test_partition_of_frozen_stopped_and_added_robots(tmp_path):
    evs = _events(tmp_path,
                  {"t": 1.0, "action": "freeze", "robot": 1},
                  {"t": 1.0, "action": "stop", "robot": 2},
                  {"t": 1.5, "action": "add", "robot": 9, "position": [1.0, 9.0]},
                  {"t": 2.0, "action": "partition", "groups": [[1, 9], [2]]})
    assert evs[-1].groups == ((1, 9), (2,))


def test_impair(tmp_path):
    evs = _events(tmp_path,
                  {"t": 1.0, "action": "impair", "loss": 0.3, "latency": "50ms"},
                  {"t": 2.0, "action": "impair", "from": [1], "to": [2, 3], "jitter": 0.01,
                   "burst": {"p_enter": 0.1, "p_exit": 0.5}},
                  {"t": 3.0, "action": "impair", "to": [4], "duplicate": 0.5, "reorder": 0.25},
                  {"t": 4.0, "action": "impair", "burst": False},
                  {"t": 5.0, "action": "impair", "from": [9], "loss": 0.0},
                  {"t": 6.0, "action": "add", "robot": 9, "position": [1.0, 9.0]})
    assert evs[0] == EventCfg(1.0, "impair", 0, None, spec=LinkSpecCfg(loss=0.3, latency=0.05))
    assert evs[1].spec == LinkSpecCfg(jitter=0.01, burst=BurstCfg(0.1, 0.5, 1.0, 0.0))
    assert (evs[1].senders, evs[1].receivers) == ((1,), (2, 3))
    assert evs[2].spec.given() == ("duplicate", "reorder")
    assert (evs[2].senders, evs[2].receivers) == (None, (4,))
    assert evs[3].spec == LinkSpecCfg(burst=NO_BURST)
    assert evs[4].senders == (9,)  # robot 9 exists later in the run


def test_new_events_valid_with_or_without_network(tmp_path):
    evs = [{"t": 1.0, "action": "partition", "groups": [[1], [2]]},
           {"t": 2.0, "action": "stop", "robot": 3}]
    assert _events(tmp_path, *evs) == _events(tmp_path, *evs, network={})


def test_with_run_drops_late_new_events(tmp_path):
    d = ev_base()
    d["events"] = [{"t": 10.0, "action": "stop", "robot": 1},
                   {"t": 30.0, "action": "resume", "robot": 1}]
    s = load(tmp_path, d).with_run(t_end=20.0)
    assert [e.action for e in s.events] == ["stop"]


def _ev(*events):
    def f(d):
        d["events"] = list(events)
    return f


E = lambda t, action, **kw: {"t": t, "action": action, **kw}  # noqa: E731

EVENT_BAD = [
    # robot actions on the timeline
    ("resume-without-stop", _ev(E(1.0, "resume", robot=2)), "events[0].robot"),
    ("resume-after-resume", _ev(E(1.0, "stop", robot=2), E(2.0, "resume", robot=2),
                                E(3.0, "resume", robot=2)), "events[2].robot"),
    ("resume-of-other-robot", _ev(E(1.0, "stop", robot=2), E(2.0, "resume", robot=3)),
     "events[1].robot"),
    ("resume-before-stop", _ev(E(2.0, "stop", robot=2), E(1.0, "resume", robot=2)),
     "events[1].robot"),
    ("stop-twice", _ev(E(1.0, "stop", robot=2), E(2.0, "stop", robot=2)), "events[1].robot"),
    ("freeze-stopped", _ev(E(1.0, "stop", robot=2), E(2.0, "freeze", robot=2)),
     "events[1].robot"),
    ("unfreeze-stopped", _ev(E(0.5, "freeze", robot=2), E(1.0, "stop", robot=2),
                             E(2.0, "unfreeze", robot=2)), "events[2].robot"),
    ("unfreeze-not-frozen", _ev(E(1.0, "unfreeze", robot=2)), "events[0].robot"),
    ("unfreeze-twice", _ev(E(1.0, "freeze", robot=2), E(2.0, "unfreeze", robot=2),
                           E(3.0, "unfreeze", robot=2)), "events[2].robot"),
    ("stop-unknown", _ev(E(1.0, "stop", robot=9)), "events[0].robot"),
    ("stop-killed", _ev(E(1.0, "kill", robot=2), E(2.0, "stop", robot=2)), "events[1].robot"),
    ("resume-killed", _ev(E(1.0, "stop", robot=2), E(2.0, "kill", robot=2),
                          E(3.0, "resume", robot=2)), "events[2].robot"),
    ("restart-killed", _ev(E(1.0, "kill", robot=2), E(2.0, "restart", robot=2)),
     "events[1].robot"),
    ("restart-unknown", _ev(E(1.0, "restart", robot=0)), "events[0].robot"),
    ("add-restarted", _ev(E(1.0, "restart", robot=2), E(2.0, "add", robot=2, position=[0, 0])),
     "events[1].robot"),
    ("add-stopped", _ev(E(1.0, "stop", robot=2), E(2.0, "add", robot=2, position=[0, 0])),
     "events[1].robot"),
    ("stop-missing-robot", _ev(E(1.0, "stop")), "events[0].robot"),
    ("resume-missing-robot", _ev(E(1.0, "resume")), "events[0].robot"),
    ("restart-missing-robot", _ev(E(1.0, "restart", position=[0, 0])), "events[0].robot"),
    ("unfreeze-missing-robot", _ev(E(1.0, "unfreeze")), "events[0].robot"),
    ("stop-with-position", _ev(E(1.0, "stop", robot=2, position=[0, 0])), "events[0].position"),
    ("stop-with-groups", _ev(E(1.0, "stop", robot=2, groups=[[1], [2]])), "events[0].groups"),
    ("resume-with-loss", _ev(E(1.0, "stop", robot=2), E(2.0, "resume", robot=2, loss=0.5)),
     "events[1].loss"),
    ("restart-position-bad", _ev(E(1.0, "restart", robot=2, position=[0])),
     "events[0].position"),
    ("restart-inside-obstacle", _ev(E(1.0, "restart", robot=2, position=[25.0, 25.0])),
     "events[0].position"),
    ("restart-robot-float", _ev(E(1.0, "restart", robot=2.0)), "events[0].robot"),
    ("freeze-with-oneway", _ev(E(1.0, "freeze", robot=2, oneway=True)), "events[0].oneway"),
    # partition
    ("partition-missing-groups", _ev(E(1.0, "partition")), "events[0].groups"),
    ("partition-one-group", _ev(E(1.0, "partition", groups=[[1, 2]])), "events[0].groups"),
    ("partition-no-groups", _ev(E(1.0, "partition", groups=[])), "events[0].groups"),
    ("partition-groups-table", _ev(E(1.0, "partition", groups={"a": [1]})), "events[0].groups"),
    ("partition-flat", _ev(E(1.0, "partition", groups=[1, 2])), "events[0].groups[0]"),
    ("partition-empty-group", _ev(E(1.0, "partition", groups=[[1], []])), "events[0].groups[1]"),
    ("partition-overlap", _ev(E(1.0, "partition", groups=[[1, 2], [3, 2]])),
     "events[0].groups[1][1]"),
    ("partition-duplicate-in-group", _ev(E(1.0, "partition", groups=[[1, 1], [2]])),
     "events[0].groups[0][1]"),
    ("partition-unknown-robot", _ev(E(1.0, "partition", groups=[[1], [2, 9]])),
     "events[0].groups[1][1]"),
    ("partition-killed-robot", _ev(E(1.0, "kill", robot=3), E(2.0, "partition",
                                                              groups=[[1], [3]])),
     "events[1].groups[1][0]"),
    ("partition-not-yet-added", _ev(E(1.0, "partition", groups=[[1], [9]]),
                                    E(2.0, "add", robot=9, position=[1, 9])),
     "events[0].groups[1][0]"),
    ("partition-same-t-after-kill", _ev(E(1.0, "kill", robot=3), E(1.0, "partition",
                                                                   groups=[[1], [3]])),
     "events[1].groups[1][0]"),
    ("partition-leader", _ev(E(1.0, "partition", groups=[[0], [1]])), "events[0].groups[0][0]"),
    ("partition-id-string", _ev(E(1.0, "partition", groups=[[1], ["2"]])),
     "events[0].groups[1][0]"),
    ("partition-oneway-int", _ev(E(1.0, "partition", groups=[[1], [2]], oneway=1)),
     "events[0].oneway"),
    ("partition-robot-key", _ev(E(1.0, "partition", robot=1, groups=[[1], [2]])),
     "events[0].robot"),
    ("partition-loss", _ev(E(1.0, "partition", groups=[[1], [2]], loss=1.0)), "events[0].loss"),
    # heal
    ("heal-robot-key", _ev(E(1.0, "heal", robot=1)), "events[0].robot"),
    ("heal-groups", _ev(E(1.0, "heal", groups=[[1], [2]])), "events[0].groups"),
    ("heal-oneway", _ev(E(1.0, "heal", oneway=False)), "events[0].oneway"),
    ("heal-position", _ev(E(1.0, "heal", position=[0, 0])), "events[0].position"),
    ("heal-unknown-key", _ev(E(1.0, "heal", everything=True)), "events[0].everything"),
    # impair
    ("impair-nothing", _ev(E(1.0, "impair")), "events[0]"),
    ("impair-only-links", _ev(E(1.0, "impair", to=[2])), "events[0]"),
    ("impair-robot-key", _ev(E(1.0, "impair", robot=1, loss=0.5)), "events[0].robot"),
    ("impair-groups", _ev(E(1.0, "impair", loss=0.5, groups=[[1], [2]])), "events[0].groups"),
    ("impair-loss-bad", _ev(E(1.0, "impair", loss=2.0)), "events[0].loss"),
    ("impair-latency-bad", _ev(E(1.0, "impair", latency="soon")), "events[0].latency"),
    ("impair-jitter-negative", _ev(E(1.0, "impair", jitter=-0.001)), "events[0].jitter"),
    ("impair-duplicate-bool", _ev(E(1.0, "impair", duplicate=True)), "events[0].duplicate"),
    ("impair-reorder-nan", _ev(E(1.0, "impair", reorder=math.nan)), "events[0].reorder"),
    ("impair-burst-unknown", _ev(E(1.0, "impair", burst={"p_enter": 0.1, "p_exit": 0.1,
                                                         "rate": 1})), "events[0].burst.rate"),
    ("impair-burst-p-enter", _ev(E(1.0, "impair", burst={"p_enter": -0.1, "p_exit": 0.1})),
     "events[0].burst.p_enter"),
    ("impair-from-unknown", _ev(E(1.0, "impair", loss=0.5, **{"from": [1, 8]})),
     "events[0].from[1]"),
    ("impair-to-empty", _ev(E(1.0, "impair", loss=0.5, to=[])), "events[0].to"),
    ("impair-to-scalar", _ev(E(1.0, "impair", loss=0.5, to=2)), "events[0].to"),
    ("impair-to-zero", _ev(E(1.0, "impair", loss=0.5, to=[0])), "events[0].to[0]"),
    ("impair-to-duplicate", _ev(E(1.0, "impair", loss=0.5, to=[2, 2])), "events[0].to[1]"),
    ("impair-t-after-end", _ev(E(51.0, "impair", loss=0.5)), "events[0].t"),
    ("action-typo", _ev(E(1.0, "pause", robot=1)), "events[0].action"),
]


@pytest.mark.parametrize("mutate,key", [b[1:] for b in EVENT_BAD],
                         ids=[b[0] for b in EVENT_BAD])
def test_bad_new_events_name_file_and_key(tmp_path, mutate, key):
    d = ev_base()
    mutate(d)
    path = write(tmp_path, d)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    e = info.value
    assert (e.file, e.key) == (str(path), key), e.message
    assert e.message and "\n" not in str(e)


def test_new_bad_cases_are_valid_toml():
    import tomllib
    for cases, make in ((NET_BAD, net_base), (EVENT_BAD, ev_base)):
        for name, mutate, _ in cases:
            d = make()
            mutate(d)
            tomllib.loads(to_toml(d))


def test_resume_without_stop_message(tmp_path):
    d = ev_base()
    d["events"] = [E(1.0, "resume", robot=2)]
    with pytest.raises(ScenarioError) as info:
        load(tmp_path, d)
    assert "not stopped" in info.value.message


def test_every_toml_example_in_docs_loads(tmp_path):
    text = (ROOT / "docs" / "scenarios.md").read_text()
    blocks = [b.split("```", 1)[0] for b in text.split("```toml\n")[1:]]
    full = [b for b in blocks if b.lstrip().startswith(("name =", "# "))]
    assert len(full) >= 2
    for i, block in enumerate(full):
        p = tmp_path / f"doc{i}.toml"
        p.write_text(block)
        load_scenario(p)
    net = [b for b in full if "[network]" in b]
    assert net and load_scenario(tmp_path / f"doc{full.index(net[0])}.toml").network is not None


# --- bounds: values the code that runs a scenario cannot take ----------------------------------
# (each of these ended in a traceback or a MemoryError in simulate or swarm before it was bounded)

from ringleader.scenario import (  # noqa: E402
    MAX_OBSTACLES,
    MAX_ROBOT_ID,
    MAX_SAMPLES,
    ONE_DAY,
)


def _many_robots(n):
    def f(d):
        d["robots"] = [{"position": [float(i), -10.0]} for i in range(n)]
    return f


BOUND_BAD = [
    ("id-above-u16", SET(("robots", 1, "id"), 70000), "robots[1].id"),
    ("id-int64", SET(("robots", 1, "id"), 2 ** 63), "robots[1].id"),
    ("add-id-above-u16", SET(("events", 2, "robot"), 65536), "events[2].robot"),
    ("kill-id-above-u16", SET(("events", 1, "robot"), 70000), "events[1].robot"),
    ("mass-tiny", SET(("robot", "mass"), 1e-308), "robot.mass"),
    ("mass-below-bound", SET(("robot", "mass"), 1e-13), "robot.mass"),
    ("half-size-tiny", SET(("obstacles", 0, "half_size"), [1e-308, 3.0]),
     "obstacles[0].half_size"),
    ("half-size-huge", SET(("obstacles", 0, "half_size"), [4.0, 1e200]), "obstacles[0].half_size"),
    ("too-many-obstacles", SET(("obstacles",), [{"center": [25.0, 25.0 + 10 * i],
                                                 "half_size": [1.0, 1.0]} for i in range(17)]),
     "obstacles[16]"),
    ("position-huge", SET(("robots", 0, "position"), [1e13, 0.0]), "robots[0].position"),
    ("position-int-huge", SET(("robots", 0, "position"), [0, 2 ** 64]), "robots[0].position"),
    ("charge-huge", SET(("formation", "charge"), 1e300), "formation.charge"),
    ("damping-huge", SET(("robot", "damping"), 1e308), "robot.damping"),
    ("leader-velocity-huge", SET(("leader", "velocity"), [-1e13, 0.0]), "leader.velocity"),
    ("force-number-huge", SET(("leader", "force"), [1e300, "0"]), "leader.force[0]"),
    ("t-end-1e12", SET(("run", "t_end"), 1e12), "run.t_end"),
    ("t-end-above-bound", SET(("run", "t_end"), 2e9), "run.t_end"),
    ("samples-above-bound", SET(("run", "t_end"), 1e6), "run.sample"),
    ("dt-subnormal", SET(("run", "dt"), 5e-324), "run.dt"),
    ("steps-above-bound", DO(SET(("run", "dt"), 1e-12), SET(("run", "sample"), 0.01)),
     "run.dt"),
    ("rows-above-bound", DO(_many_robots(16), SET(("run", "t_end"), 1e5), SET(("events",), [])),
     "run.sample"),
    ("group-id-above-u16", SET(("events",), [{"t": 1.0, "action": "partition",
                                              "groups": [[1], [2, 70000]]}]),
     "events[0].groups[1][1]"),
    ("impair-from-above-u16", SET(("events",), [{"t": 1.0, "action": "impair", "loss": 0.1,
                                                 "from": [70000]}]), "events[0].from[0]"),
    ("partition-groups-above-bound", DO(_many_robots(1025), SET(("events",), [
        {"t": 1.0, "action": "partition", "groups": [[i] for i in range(1, 1026)]}])),
     "events[0].groups"),
]


@pytest.mark.parametrize("mutate,key", [b[1:] for b in BOUND_BAD], ids=[b[0] for b in BOUND_BAD])
def test_values_beyond_the_bounds_name_file_and_key(tmp_path, mutate, key):
    d = base()
    mutate(d)
    path = write(tmp_path, d)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    e = info.value
    assert (e.file, e.key) == (str(path), key), e.message
    assert e.message and "\n" not in str(e)


NET_BOUND_BAD = [
    ("silent-timeout-1e308", SET(("network", "silent_timeout"), 1e308), "network.silent_timeout"),
    ("silent-timeout-above-a-day", SET(("network", "silent_timeout"), 86401.0),
     "network.silent_timeout"),
    ("skew-1e308", SET(("network", "skew", "3"), 1e308), "network.skew.3"),
    ("skew-above-a-day", SET(("network", "skew", "1"), -86400.5), "network.skew.1"),
    ("skew-id-above-u16", SET(("network", "skew", "70000"), 0.1), "network.skew.70000"),
    ("skew-id-long", SET(("network", "skew", "1" * 5000), 0.1), "network.skew." + "1" * 5000),
    ("latency-above-a-day", SET(("network", "latency"), 86401), "network.latency"),
    ("latency-string-above-a-day", SET(("network", "latency"), "86401s"), "network.latency"),
    ("jitter-1e300", SET(("network", "jitter"), "1e300s"), "network.jitter"),
    ("link-latency-above-a-day", SET(("network", "links", 1, "latency"), 1e6),
     "network.links[1].latency"),
    ("link-from-above-u16", SET(("network", "links", 0, "from"), [1, 65536]),
     "network.links[0].from[1]"),
    ("period-steps-above-bound", DO(SET(("run", "dt"), 1e-11), SET(("run", "t_end"), 0.5),
                                    SET(("events",), [])), "network.control_period"),
    ("ticks-above-bound", DO(SET(("run", "t_end"), 1e6), SET(("run", "sample"), 1.0)),
     "network.control_period"),
    ("workspace-zero", SET(("network", "workspace"), 0.0), "network.workspace"),
    ("workspace-negative", SET(("network", "workspace"), -5.0), "network.workspace"),
    ("workspace-inf", SET(("network", "workspace"), math.inf), "network.workspace"),
    ("workspace-string", SET(("network", "workspace"), "100"), "network.workspace"),
    ("max-speed-zero", SET(("network", "max_speed"), 0), "network.max_speed"),
    ("max-speed-nan", SET(("network", "max_speed"), math.nan), "network.max_speed"),
    ("stamp-tolerance-negative", SET(("network", "stamp_tolerance"), -0.1),
     "network.stamp_tolerance"),
    ("stamp-tolerance-above-a-day", SET(("network", "stamp_tolerance"), 86401.0),
     "network.stamp_tolerance"),
    ("stamp-tolerance-string", SET(("network", "stamp_tolerance"), "500ms"),
     "network.stamp_tolerance"),
    ("leader-tolerance-zero", SET(("network", "leader_tolerance"), 0.0),
     "network.leader_tolerance"),
    ("max-peers-zero", SET(("network", "max_peers"), 0), "network.max_peers"),
    ("max-peers-above-bound", SET(("network", "max_peers"), 1025), "network.max_peers"),
    ("max-peers-float", SET(("network", "max_peers"), 64.0), "network.max_peers"),
    ("max-peers-bool", SET(("network", "max_peers"), True), "network.max_peers"),
]


@pytest.mark.parametrize("mutate,key", [b[1:] for b in NET_BOUND_BAD],
                         ids=[b[0] for b in NET_BOUND_BAD])
def test_network_values_beyond_the_bounds_name_file_and_key(tmp_path, mutate, key):
    d = net_base()
    mutate(d)
    path = write(tmp_path, d)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    e = info.value
    assert (e.file, e.key) == (str(path), key), e.message
    assert e.message and "\n" not in str(e)


def test_values_at_the_bounds_are_accepted(tmp_path):
    d = net_base()
    d["robots"][0]["id"] = MAX_ROBOT_ID
    d["events"] = [{"t": 1.0, "action": "add", "robot": 5, "position": [0.0, 0.0]}]
    d["robot"]["mass"] = 1e-12
    d["obstacles"] = [{"center": [25.0 + 3 * i, 25.0], "half_size": [1e-12, 1e12 if i else 1.0]}
                      for i in range(MAX_OBSTACLES)]
    d["robots"] = [{"id": MAX_ROBOT_ID, "position": [5.0, 5.0]}, {"position": [2.0, 4.0]},
                   {"position": [4.0, 1e12]}, {"position": [-1e12, 1.0]}]
    d["network"].update(silent_timeout=ONE_DAY, latency="86400s", jitter=ONE_DAY,
                        skew={"3": ONE_DAY, "5": -ONE_DAY}, stamp_tolerance=ONE_DAY,
                        max_peers=1024, workspace=1e12)
    d["network"]["links"] = [{"from": [MAX_ROBOT_ID], "to": [2], "latency": ONE_DAY}]
    d["run"] = {"t_end": MAX_SAMPLES * 0.02, "dt": 0.01, "sample": 0.02}  # 1e7 samples, ticks
    s = load(tmp_path, d)
    assert s.robots[0].id == MAX_ROBOT_ID and len(s.obstacles) == MAX_OBSTACLES
    assert s.network.silent_timeout == ONE_DAY and s.network.skew == ((3, ONE_DAY),
                                                                      (5, -ONE_DAY))
    assert s.network.default.latency == ONE_DAY and s.network.max_peers == 1024
    d["network"]["max_peers"] = 1
    d["network"]["stamp_tolerance"] = 0
    assert load(tmp_path, d).network.stamp_tolerance == 0.0


def test_plausibility_bounds_parse_with_their_defaults(tmp_path):
    d = net_base()
    n = load(tmp_path, d).network
    assert (n.workspace, n.max_speed, n.stamp_tolerance, n.leader_tolerance, n.max_peers) == \
        (None, None, 0.5, None, None)
    d["network"].update(workspace=50, max_speed=12.5, stamp_tolerance=0.25,
                        leader_tolerance=3, max_peers=32)
    n = load(tmp_path, d).network
    assert (n.workspace, n.max_speed, n.stamp_tolerance, n.leader_tolerance, n.max_peers) == \
        (50.0, 12.5, 0.25, 3.0, 32)
    assert type(n.workspace) is float and type(n.leader_tolerance) is float


@pytest.mark.parametrize("kwargs,key", [
    ({"t_end": 1e12}, "--t-end"),
    ({"t_end": 1e6}, "--t-end"),      # 1e8 samples
    ({"dt": 1e-13}, "--dt"),          # 5e14 steps
    ({"dt": 5e-324}, "--dt"),
])
def test_with_run_bounds_name_the_option(tmp_path, kwargs, key):
    p = write(tmp_path, base())
    with pytest.raises(ScenarioError) as info:
        load_scenario(p).with_run(**kwargs)
    assert (info.value.file, info.value.key) == (str(p), key), info.value.message


def test_huge_integers_given_as_a_dict_are_errors_not_overflows():
    for path, key in ((("robots", 0, "position"), "robots[0].position"),
                      (("formation", "charge"), "formation.charge"),
                      (("robots", 1, "id"), "robots[1].id"),
                      (("leader", "force"), "leader.force[1]")):
        d = base()
        _parent(d, path)[path[-1]] = ["0", 10 ** 5000] if key.startswith("leader") else \
            [1.0, 10 ** 5000] if key.endswith("position") else 10 ** 5000
        with pytest.raises(ScenarioError) as info:
            parse_scenario(d, "d.toml")
        assert info.value.key == key and "64-bit" in info.value.message


@pytest.mark.parametrize("text,what", [
    ("name = 'x'\nn = " + "1" * 5000 + "\n", "4300 digits"),            # tomllib: ValueError
    ("name = 'x'\na = " + "[" * 100000 + "]" * 100000 + "\n", "nested"),  # RecursionError
    ("a." * 200000 + "b = 1\n", "dotted key"),                         # quadratic in tomllib
    ("[" + "a." * 100 + "b]\n", "dotted key"),
])
def test_pathological_toml_is_an_error_of_the_file(tmp_path, text, what):
    p = tmp_path / "p.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    e = info.value
    assert (e.file, e.key) == (str(p), "") and what in e.message, e.message
    assert e.message.startswith("invalid TOML")


def test_a_file_beyond_16_mib_is_refused_unread(tmp_path):
    p = tmp_path / "big.toml"
    p.write_bytes(b"# " + b"x" * (16 * 1024 * 1024) + b"\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert info.value.key == "" and "16 MiB" in info.value.message


def test_error_text_is_one_line_whatever_the_key_or_the_file_name_holds(tmp_path):
    p = tmp_path / "k.toml"
    p.write_text('name = "x"\n"a\\nb\\u001b[31m" = 1\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    e = info.value
    assert e.key == '"a\\nb\\u001b[31m"'  # a key that is not bare is quoted, as in TOML
    assert str(e) == f"{p}: {e.key}: {e.message}"
    d = base()
    d["network"] = {"skew": {"1.5": 0.1}}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(d, "a\nb.toml")
    e = info.value
    assert e.key == 'network.skew."1.5"' and e.file == "a\nb.toml"
    assert str(e) == f"a\\nb.toml: {e.key}: {e.message}"  # one line: the newline escaped


def test_a_partition_at_the_bound_makes_a_control_message_robots_take(tmp_path):
    from ringleader.scenario import MAX_GROUPS
    from ringleader.transport import codec

    d = base()
    _many_robots(MAX_GROUPS)(d)
    d["events"] = [{"t": 1.0, "action": "partition",
                    "groups": [[i] for i in range(1, MAX_GROUPS + 1)]}]
    e = load(tmp_path, d).events[0]
    msg = {"cmd": "partition", "groups": [list(g) for g in e.groups], "oneway": e.oneway}
    assert len(e.groups) == MAX_GROUPS and codec.check_control(msg) is None
