"""Scenario files: the six paper scenarios load as the paper says; every bad input is a
ScenarioError naming the right file and key."""

import json
import math
import pathlib

import pytest

from ringleader.errors import ScenarioError
from ringleader.expr import CONST, Expr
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
        parse_scenario({**base(), "network": {}}, "mem.toml")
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
    # unknown keys at every level ([network] is reserved for later: unknown for now)
    ("unknown-top", SET(("network",), {"mode": "udp"}), "network"),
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
