"""Scenario files: TOML -> validated, frozen dataclasses.

The schema is documented in ``docs/scenarios.md``. Every problem raises
:class:`~ringleader.errors.ScenarioError` naming the file and the key (dotted path, 0-based array
indices: ``robots[2].position``, ``leader.force[1]``, ``events[0].t``).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import tomllib
from dataclasses import dataclass
from typing import Any, Optional, Union

from .errors import ExprError, ScenarioError
from .expr import Expr, compile_expr

__all__ = [
    "RobotModelCfg",
    "FormationCfg",
    "LeaderCfg",
    "AvoidanceCfg",
    "ObstacleCfg",
    "RobotSpec",
    "EventCfg",
    "RunCfg",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "FIELDS",
    "ACTIONS",
    "DEFAULT_DT",
    "DEFAULT_SAMPLE",
]

Vec2 = tuple[float, float]

FIELDS = ("rotational", "traditional")
ACTIONS = ("freeze", "kill", "add")
DEFAULT_DT = 0.001
DEFAULT_SAMPLE = 0.01
MULTIPLE_RTOL = 1e-9
_NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")


# --------------------------------------------------------------------------------------------
# dataclasses (field names are a contract)


@dataclass(frozen=True)
class RobotModelCfg:
    """Eq. (1): M x'' + B x' = f - kd x'. Shared by the robots and the virtual leader."""

    mass: float
    damping: float
    kd: float
    max_force: Optional[float]  # None = no saturation


@dataclass(frozen=True)
class FormationCfg:
    """Eq. (5), (6), (9)."""

    radius: float
    ks: float
    kr: float
    charge: float


@dataclass(frozen=True)
class LeaderCfg:
    """Eq. (10): the virtual leader (or, with fixed=True, the fixed centre of eq. (7)-(8))."""

    position: Vec2
    velocity: Vec2
    fixed: bool
    force: tuple[Expr, Expr]


@dataclass(frozen=True)
class AvoidanceCfg:
    """Eq. (21)-(23) and the leader feedback of section IV-B."""

    ra: float
    kp: float
    tau: float
    field: str


@dataclass(frozen=True)
class ObstacleCfg:
    """A rectangle with vertices (xo +- v1, yo +- v2)."""

    center: Vec2
    half_size: Vec2


@dataclass(frozen=True)
class RobotSpec:
    id: int
    position: Vec2
    velocity: Vec2
    charge: float
    ks: float
    force: Optional[tuple[Expr, Expr]]  # None = follows the formation


@dataclass(frozen=True)
class EventCfg:
    t: float
    action: str
    robot: int
    position: Optional[Vec2]  # add only


@dataclass(frozen=True)
class RunCfg:
    t_end: float
    dt: float
    sample: float


@dataclass(frozen=True)
class Scenario:
    name: str
    path: str
    robot: RobotModelCfg
    formation: Optional[FormationCfg]
    leader: Optional[LeaderCfg]
    avoidance: Optional[AvoidanceCfg]
    obstacles: tuple[ObstacleCfg, ...]
    robots: tuple[RobotSpec, ...]
    events: tuple[EventCfg, ...]
    run: RunCfg

    def with_run(self, t_end: Optional[float] = None, dt: Optional[float] = None) -> "Scenario":
        """A re-validated copy with ``run.t_end`` and/or ``run.dt`` replaced (CLI overrides).

        Errors name the key ``--t-end`` or ``--dt``. Events after a shortened ``t_end`` are
        dropped (the run is a prefix of the full one, so they would never happen).
        """
        v = _V(self.path)
        new_t_end = self.run.t_end
        new_dt = self.run.dt
        if t_end is not None:
            new_t_end = v.number(t_end, "--t-end")
        if dt is not None:
            new_dt = v.number(dt, "--dt")
        # a problem caused by an override is reported on the override
        t_key = "--t-end" if t_end is not None else "run.t_end"
        dt_key = "--dt" if dt is not None else "run.dt"
        run = _check_run(v, new_t_end, new_dt, self.run.sample, t_key, dt_key, "run.sample",
                         sample_tend_key=t_key if t_end is not None else "run.sample",
                         sample_dt_key=dt_key if dt is not None else "run.sample")
        events = tuple(e for e in self.events if e.t <= run.t_end)
        return dataclasses.replace(self, run=run, events=events)


# --------------------------------------------------------------------------------------------
# validation helpers


class _V:
    """Validation helpers bound to one file name."""

    def __init__(self, file: str) -> None:
        self.file = file

    def err(self, key: str, message: str) -> ScenarioError:
        return ScenarioError(self.file, key, message)

    # --- structure

    def table(self, value: Any, key: str) -> dict:
        if not isinstance(value, dict):
            raise self.err(key, f"must be a table, got {_typename(value)}")
        return value

    def table_array(self, value: Any, key: str) -> list:
        if not isinstance(value, list) or not all(isinstance(x, dict) for x in value):
            raise self.err(key, f"must be an array of tables ([[{key}]]), got {_typename(value)}")
        return value

    def keys(self, d: dict, prefix: str, required: tuple[str, ...], optional: tuple[str, ...]):
        allowed = set(required) | set(optional)
        for k in d:
            if k not in allowed:
                raise self.err(_join(prefix, k), "unknown key (allowed: "
                               + ", ".join(sorted(allowed)) + ")")
        for k in required:
            if k not in d:
                raise self.err(_join(prefix, k), "missing required key")

    # --- values

    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.err(key, f"must be a number, got {_typename(value)}")
        try:
            f = float(value)
        except OverflowError:
            raise self.err(key, f"number {value} is too large") from None
        if not math.isfinite(f):
            raise self.err(key, f"must be finite, got {value!r}")
        return f

    def positive(self, value: Any, key: str) -> float:
        f = self.number(value, key)
        if not f > 0.0:
            raise self.err(key, f"must be > 0, got {_fmt(f)}")
        return f

    def nonneg(self, value: Any, key: str) -> float:
        f = self.number(value, key)
        if not f >= 0.0:
            raise self.err(key, f"must be >= 0, got {_fmt(f)}")
        return f

    def integer(self, value: Any, key: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.err(key, f"must be an integer, got {_typename(value)}")
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.err(key, f"must be true or false, got {_typename(value)}")
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise self.err(key, f"must be a string, got {_typename(value)}")
        return value

    def vec2(self, value: Any, key: str) -> Vec2:
        if not isinstance(value, list) or len(value) != 2:
            raise self.err(key, f"must be an array of 2 numbers [x, y], got {_typename(value)}"
                           + (f" of length {len(value)}" if isinstance(value, list) else ""))
        for i, c in enumerate(value):
            if isinstance(c, bool) or not isinstance(c, (int, float)):
                raise self.err(key, f"element {i} must be a number, got {_typename(c)}")
            if not math.isfinite(float(c)):
                raise self.err(key, f"element {i} must be finite, got {c!r}")
        return (float(value[0]), float(value[1]))

    def force(self, value: Any, key: str) -> tuple[Expr, Expr]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.err(key, "must be an array of 2 expressions [fx, fy] (strings or numbers)"
                           f", got {_typename(value)}"
                           + (f" of length {len(value)}" if isinstance(value, list) else ""))
        out = []
        for i, src in enumerate(value):
            k = f"{key}[{i}]"
            if isinstance(src, bool) or not isinstance(src, (str, int, float)):
                raise self.err(k, f"must be an expression string or a number, got {_typename(src)}")
            if isinstance(src, float) and not math.isfinite(src):
                raise self.err(k, f"must be finite, got {src!r}")
            try:
                out.append(compile_expr(src))
            except ExprError as e:
                raise self.err(k, f"bad expression {str(src)[:60]!r}: {e.message}") from None
        return (out[0], out[1])


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _typename(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list):
        return "array"
    if isinstance(v, dict):
        return "table"
    return type(v).__name__


def _fmt(f: float) -> str:
    return f"{f:g}"


def _is_multiple(value: float, step: float) -> bool:
    n = round(value / step)
    return n >= 1 and abs(value - n * step) <= MULTIPLE_RTOL * abs(value)


def _check_run(v: _V, t_end: float, dt: float, sample: float,
               t_key: str, dt_key: str, sample_key: str,
               sample_tend_key: Optional[str] = None,
               sample_dt_key: Optional[str] = None) -> RunCfg:
    if not t_end > 0.0:
        raise v.err(t_key, f"t_end must be > 0, got {_fmt(t_end)}")
    if not dt > 0.0:
        raise v.err(dt_key, f"dt must be > 0, got {_fmt(dt)}")
    if not sample > 0.0:
        raise v.err(sample_key, f"sample must be > 0, got {_fmt(sample)}")
    if sample > t_end:
        raise v.err(sample_tend_key or sample_key, f"sample ({_fmt(sample)}) must be <= t_end ({_fmt(t_end)})")
    if not _is_multiple(sample, dt):
        raise v.err(sample_dt_key or sample_key, f"sample ({_fmt(sample)}) must be an integer multiple of "
                    f"dt ({_fmt(dt)})")
    if not _is_multiple(t_end, dt):
        raise v.err(t_key, f"t_end ({_fmt(t_end)}) must be an integer multiple of "
                    f"dt ({_fmt(dt)})")
    return RunCfg(t_end=t_end, dt=dt, sample=sample)


def _inside_ellipse(p: Vec2, ob: ObstacleCfg) -> bool:
    """True if p is inside or on the minimum-area ellipse of the rectangle (Lemma 2,
    A^2 = 1/(2 v1^2), B^2 = 1/(2 v2^2)), where r_k of eq. (14) is not real."""
    dx = p[0] - ob.center[0]
    dy = p[1] - ob.center[1]
    v1, v2 = ob.half_size
    return dx * dx / (2.0 * v1 * v1) + dy * dy / (2.0 * v2 * v2) <= 1.0


# --------------------------------------------------------------------------------------------
# parsing


def load_scenario(path: Union[str, os.PathLike]) -> Scenario:
    """Read and validate a scenario file."""
    file = os.fspath(path)
    try:
        with open(file, "rb") as fh:
            raw = fh.read()
    except OSError as e:
        raise ScenarioError(file, "", f"cannot read file: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(file, "", f"invalid TOML: not UTF-8 ({e.reason} at byte {e.start})")\
            from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(file, "", f"invalid TOML: {e}") from None
    return parse_scenario(data, file)


_TOP_REQUIRED = ("name", "robot", "robots", "run")
_TOP_OPTIONAL = ("formation", "leader", "avoidance", "obstacles", "events")


def parse_scenario(data: dict, file: str) -> Scenario:
    """Validate an already-parsed TOML document (``file`` is used in error messages and
    becomes ``Scenario.path``)."""
    file = os.fspath(file)
    v = _V(file)
    v.table(data, "")
    v.keys(data, "", _TOP_REQUIRED, _TOP_OPTIONAL)

    # name
    name = v.string(data["name"], "name")
    if not _NAME_RE.fullmatch(name) or set(name) == {"."}:
        raise v.err("name", f"must match [A-Za-z0-9_.-]+ and not be only dots, got {name!r}")

    # [robot]
    d = v.table(data["robot"], "robot")
    v.keys(d, "robot", ("mass", "damping", "kd"), ("max_force",))
    robot = RobotModelCfg(
        mass=v.positive(d["mass"], "robot.mass"),
        damping=v.nonneg(d["damping"], "robot.damping"),
        kd=v.nonneg(d["kd"], "robot.kd"),
        max_force=v.positive(d["max_force"], "robot.max_force") if "max_force" in d else None,
    )

    # [run] (early: event times are checked against t_end)
    d = v.table(data["run"], "run")
    v.keys(d, "run", ("t_end",), ("dt", "sample"))
    run = _check_run(
        v,
        v.number(d["t_end"], "run.t_end"),
        v.number(d.get("dt", DEFAULT_DT), "run.dt"),
        v.number(d.get("sample", DEFAULT_SAMPLE), "run.sample"),
        "run.t_end", "run.dt", "run.sample",
    )

    # [formation]
    formation: Optional[FormationCfg] = None
    if "formation" in data:
        d = v.table(data["formation"], "formation")
        v.keys(d, "formation", ("radius", "ks", "kr", "charge"), ())
        formation = FormationCfg(
            radius=v.positive(d["radius"], "formation.radius"),
            ks=v.nonneg(d["ks"], "formation.ks"),
            kr=v.nonneg(d["kr"], "formation.kr"),
            charge=v.nonneg(d["charge"], "formation.charge"),
        )

    # [leader]
    leader: Optional[LeaderCfg] = None
    if "leader" in data:
        d = v.table(data["leader"], "leader")
        v.keys(d, "leader", ("position",), ("velocity", "fixed", "force"))
        fixed = v.boolean(d.get("fixed", False), "leader.fixed")
        velocity = v.vec2(d["velocity"], "leader.velocity") if "velocity" in d else (0.0, 0.0)
        if fixed and "force" in d:
            raise v.err("leader.force", "not allowed when leader.fixed = true")
        if fixed and velocity != (0.0, 0.0):
            raise v.err("leader.velocity", "must be [0, 0] (or absent) when leader.fixed = true")
        force = v.force(d["force"], "leader.force") if "force" in d else \
            (compile_expr("0"), compile_expr("0"))
        leader = LeaderCfg(
            position=v.vec2(d["position"], "leader.position"),
            velocity=velocity,
            fixed=fixed,
            force=force,
        )

    # [avoidance]
    avoidance: Optional[AvoidanceCfg] = None
    if "avoidance" in data:
        d = v.table(data["avoidance"], "avoidance")
        v.keys(d, "avoidance", ("ra", "kp", "tau"), ("field",))
        field = v.string(d.get("field", "rotational"), "avoidance.field")
        if field not in FIELDS:
            raise v.err("avoidance.field", f"must be one of {', '.join(FIELDS)}, got {field!r}")
        avoidance = AvoidanceCfg(
            ra=v.positive(d["ra"], "avoidance.ra"),
            kp=v.nonneg(d["kp"], "avoidance.kp"),
            tau=v.positive(d["tau"], "avoidance.tau"),
            field=field,
        )

    # [[obstacles]]
    obstacles: list[ObstacleCfg] = []
    for i, d in enumerate(v.table_array(data.get("obstacles", []), "obstacles")):
        p = f"obstacles[{i}]"
        v.keys(d, p, ("center", "half_size"), ())
        center = v.vec2(d["center"], f"{p}.center")
        half = v.vec2(d["half_size"], f"{p}.half_size")
        if not (half[0] > 0.0 and half[1] > 0.0):
            raise v.err(f"{p}.half_size", f"both components must be > 0, got "
                        f"[{_fmt(half[0])}, {_fmt(half[1])}]")
        obstacles.append(ObstacleCfg(center=center, half_size=half))
    if obstacles and avoidance is None:
        raise v.err("avoidance", "missing required section [avoidance] (there are obstacles)")

    # [[robots]]
    default_charge = formation.charge if formation is not None else 0.0
    default_ks = formation.ks if formation is not None else 0.0
    robot_list = v.table_array(data["robots"], "robots")
    if not robot_list:
        raise v.err("robots", "at least one robot is required")
    robots: list[RobotSpec] = []
    seen: dict[int, int] = {}
    for i, d in enumerate(robot_list):
        p = f"robots[{i}]"
        v.keys(d, p, ("position",), ("id", "velocity", "charge", "ks", "force"))
        rid = v.integer(d["id"], f"{p}.id") if "id" in d else i + 1
        if rid < 1:
            raise v.err(f"{p}.id", f"must be >= 1 (0 is the leader), got {rid}")
        if rid in seen:
            raise v.err(f"{p}.id", f"duplicate robot id {rid} (also robots[{seen[rid]}])")
        seen[rid] = i
        pos = v.vec2(d["position"], f"{p}.position")
        for j, other in enumerate(robots):
            if other.position == pos:
                raise v.err(f"{p}.position", f"same position as robots[{j}]")
        for j, ob in enumerate(obstacles):
            if _inside_ellipse(pos, ob):
                raise v.err(f"{p}.position", f"inside the avoidance ellipse of obstacles[{j}]")
        robots.append(RobotSpec(
            id=rid,
            position=pos,
            velocity=v.vec2(d["velocity"], f"{p}.velocity") if "velocity" in d else (0.0, 0.0),
            charge=v.nonneg(d["charge"], f"{p}.charge") if "charge" in d else default_charge,
            ks=v.nonneg(d["ks"], f"{p}.ks") if "ks" in d else default_ks,
            force=v.force(d["force"], f"{p}.force") if "force" in d else None,
        ))

    # [[events]]
    raw_events: list[tuple[int, EventCfg]] = []
    for i, d in enumerate(v.table_array(data.get("events", []), "events")):
        p = f"events[{i}]"
        v.keys(d, p, ("t", "action", "robot"), ("position",))
        t = v.number(d["t"], f"{p}.t")
        if t < 0.0 or t > run.t_end:
            raise v.err(f"{p}.t", f"must be in [0, run.t_end = {_fmt(run.t_end)}], got {_fmt(t)}")
        action = v.string(d["action"], f"{p}.action")
        if action not in ACTIONS:
            raise v.err(f"{p}.action", f"must be one of {', '.join(ACTIONS)}, got {action!r}")
        rid = v.integer(d["robot"], f"{p}.robot")
        position = None
        if action == "add":
            if "position" not in d:
                raise v.err(f"{p}.position", "missing required key (required for add)")
            position = v.vec2(d["position"], f"{p}.position")
            for j, ob in enumerate(obstacles):
                if _inside_ellipse(position, ob):
                    raise v.err(f"{p}.position",
                                f"inside the avoidance ellipse of obstacles[{j}]")
        elif "position" in d:
            raise v.err(f"{p}.position", f"only allowed for add, not {action}")
        raw_events.append((i, EventCfg(t=t, action=action, robot=rid, position=position)))
    raw_events.sort(key=lambda ie: ie[1].t)  # stable: same t keeps file order

    # replay the events on the set of robots to check that each one makes sense then
    state = {r.id: "active" for r in robots}  # id -> active | frozen | killed
    for i, e in raw_events:
        k = f"events[{i}].robot"
        s = state.get(e.robot)
        if e.action == "add":
            if e.robot < 1:
                raise v.err(k, f"must be >= 1 (0 is the leader), got {e.robot}")
            if s is not None:
                raise v.err(k, f"cannot add robot {e.robot} at t = {_fmt(e.t)}: the id is "
                            + ("already in use" if s != "killed" else "of a killed robot"))
            state[e.robot] = "active"
        else:
            if s is None:
                raise v.err(k, f"cannot {e.action} robot {e.robot} at t = {_fmt(e.t)}: "
                            "no such robot")
            if s == "killed":
                raise v.err(k, f"cannot {e.action} robot {e.robot} at t = {_fmt(e.t)}: "
                            "it was killed")
            if e.action == "freeze" and s == "frozen":
                raise v.err(k, f"cannot freeze robot {e.robot} at t = {_fmt(e.t)}: "
                            "already frozen")
            state[e.robot] = "frozen" if e.action == "freeze" else "killed"
    events = tuple(e for _, e in raw_events)

    # formation and leader: needed by any robot that follows the formation
    followers = [i for i, r in enumerate(robots) if r.force is None]
    adds = [i for i, e in raw_events if e.action == "add"]
    for section in ("formation", "leader"):
        if section not in data and (followers or adds):
            why = (f"robots[{followers[0]}] has no force of its own" if followers
                   else f"events[{adds[0]}] adds a robot that follows the formation")
            raise v.err(section, f"missing required section [{section}] ({why})")

    return Scenario(
        name=name,
        path=file,
        robot=robot,
        formation=formation,
        leader=leader,
        avoidance=avoidance,
        obstacles=tuple(obstacles),
        robots=tuple(robots),
        events=events,
        run=run,
    )
