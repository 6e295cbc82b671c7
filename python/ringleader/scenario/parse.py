"""Scenario files: TOML -> validated, frozen dataclasses.

The schema is documented in ``docs/scenarios.md``. Every problem raises
:class:`~ringleader.scenario.errors.ScenarioError` naming the file and the key (dotted path, 0-based array
indices: ``robots[2].position``, ``leader.force[1]``, ``events[0].t``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass
from typing import Any, Optional, Union

from .errors import ExprError, ScenarioError
from .expr import Expr, compile_expr
from .life import Lives
from .units import parse_duration

__all__ = [
    "RobotModelCfg",
    "SafetyCfg",
    "ROBOT_MODELS",
    "MAX_POLYGON_VERTICES",
    "FormationCfg",
    "LeaderCfg",
    "AvoidanceCfg",
    "ObstacleCfg",
    "RobotSpec",
    "EventCfg",
    "RunCfg",
    "BurstCfg",
    "LinkSpecCfg",
    "LinkOverrideCfg",
    "NetworkCfg",
    "NO_BURST",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "FIELDS",
    "ACTIONS",
    "DEFAULT_DT",
    "DEFAULT_SAMPLE",
    "ROBOT_ACTIONS",
    "NETWORK_ACTIONS",
    "LINK_SPEC_KEYS",
    "DEFAULT_CONTROL_PERIOD",
    "DEFAULT_SILENT_TIMEOUT",
    "DEFAULT_LEADER_CONSENSUS",
    "DEFAULT_STAMP_TOLERANCE",
    "MAX_ROBOT_ID",
    "MAX_OBSTACLES",
    "MAX_MAGNITUDE",
    "MIN_DIVISOR",
    "ONE_DAY",
    "MAX_T_END",
    "MAX_STEPS",
    "MAX_STEPS_PER_PERIOD",
    "MAX_SAMPLES",
    "MAX_ROWS",
    "MAX_PEERS",
    "MAX_GROUPS",
    "MAX_FILE_BYTES",
]

Vec2 = tuple[float, float]

FIELDS = ("rotational", "traditional")
ROBOT_MODELS = ("point", "unicycle")
_UNICYCLE_KEYS = ("lookahead", "max_speed", "max_turn_rate", "wheel_base", "max_wheel_speed")
MAX_POLYGON_VERTICES = 16  # the core's ConvexPolygon capacity (polygon.hpp)
# actions on one robot (key `robot`), then actions on the network (no `robot`; EventCfg.robot = 0)
ROBOT_ACTIONS = ("freeze", "kill", "add", "stop", "resume", "restart", "unfreeze")
NETWORK_ACTIONS = ("partition", "heal", "impair")
ACTIONS = ROBOT_ACTIONS + NETWORK_ACTIONS
LINK_SPEC_KEYS = ("loss", "latency", "jitter", "duplicate", "reorder", "burst")
DEFAULT_CONTROL_PERIOD = 0.02
DEFAULT_SILENT_TIMEOUT = 1.0
DEFAULT_LEADER_CONSENSUS = 0.1
DEFAULT_DT = 0.001
DEFAULT_SAMPLE = 0.01
DEFAULT_STAMP_TOLERANCE = 0.5
MULTIPLE_RTOL = 1e-9
_NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")

# Bounds (docs/scenarios.md, "Bounds"): generous, but finite where the code that runs a scenario
# needs a bound (an id in a u16, a count of samples to allocate, a time a clock can sleep, ...).
MAX_ROBOT_ID = 0xFFFF  # the state message's id is a u16 (docs/protocol.md)
MAX_OBSTACLES = 16  # the core's capacity (bindings: kMaxObs)
MAX_MAGNITUDE = 1e12  # every number of a file (expression strings apart)
MIN_DIVISOR = 1e-12  # robot.mass and obstacle half sizes, which the law divides by
ONE_DAY = 86400.0  # mission s: silent_timeout, skews, latency, jitter, stamp_tolerance
MAX_T_END = 1e9  # mission s (about 32 years): a clock sleeps until then
MAX_STEPS = 10 ** 12  # t_end / dt: integration steps of a run
MAX_STEPS_PER_PERIOD = 10 ** 9  # control_period / dt: physics sub-steps per tick (a C int)
MAX_SAMPLES = 10 ** 7  # t_end / sample, and t_end / control_period (ticks) with [network]
MAX_ROWS = 10 ** 8  # samples x bodies: trajectory rows the simulator allocates (40 B each)
MAX_PEERS = 1024  # network.max_peers
MAX_GROUPS = 1024  # groups of a partition (codec.check_control takes at most as many)
MAX_FILE_BYTES = 16 * 1024 * 1024
MAX_KEY_PARTS = 64  # parts of one dotted TOML key (tomllib's cost grows with their square)
_INT64 = 2 ** 63


# --------------------------------------------------------------------------------------------
# dataclasses (field names are a contract)


@dataclass(frozen=True)
class RobotModelCfg:
    """Eq. (1): M x'' + B x' = f - kd x'. Shared by the robots and the virtual leader.

    ``model = "unicycle"``: each robot is a differential-drive robot driven through its
    look-ahead point, ``lookahead`` ahead of its axle (docs/design.md, "Unicycle robots and the
    safety filter"); its limits (None = unbounded; wheel_base None = no wheel-speed limit)."""

    mass: float
    damping: float
    kd: float
    max_force: Optional[float]  # None = no saturation
    model: str = "point"
    lookahead: Optional[float] = None  # unicycle only (required then)
    max_speed: Optional[float] = None
    max_turn_rate: Optional[float] = None
    wheel_base: Optional[float] = None  # with max_wheel_speed
    max_wheel_speed: Optional[float] = None

    @property
    def unicycle(self) -> bool:
        return self.model == "unicycle"


@dataclass(frozen=True)
class SafetyCfg:
    """``[safety]``: the control-barrier-function filter (off when both distances are 0)."""

    min_separation: float = 0.0  # between robots' controlled points
    obstacle_margin: float = 0.0  # outside each obstacle's ellipse
    gain: Optional[float] = None  # gamma (1 / mission s); None = the core's default (4)

    @property
    def enabled(self) -> bool:
        return self.min_separation > 0.0 or self.obstacle_margin > 0.0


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
    """A rectangle with vertices (xo +- v1, yo +- v2), or a convex polygon (``polygon``, its
    vertices as given; then ``center`` and ``half_size`` are its bounding box, for what only
    needs a box, and ``ellipse`` = (cx, cy, a2, b2, angle) its minimum-area ellipse, the one the
    law uses: polygon.hpp)."""

    center: Vec2
    half_size: Vec2
    polygon: Optional[tuple[Vec2, ...]] = None
    ellipse: Optional[tuple[float, float, float, float, float]] = None

    def core_shape(self) -> dict:
        """The obstacle as ``_core`` takes it (Node.set_obstacles' dicts)."""
        if self.polygon is not None:
            return {"polygon": [list(v) for v in self.polygon]}
        return {"center": list(self.center), "half_size": list(self.half_size)}


@dataclass(frozen=True)
class RobotSpec:
    id: int
    position: Vec2
    velocity: Vec2
    charge: float
    ks: float
    force: Optional[tuple[Expr, Expr]]  # None = follows the formation
    heading: float = 0.0  # rad; a unicycle's heading at t = 0


@dataclass(frozen=True)
class BurstCfg:
    """Gilbert-Elliott two-state loss: per message the channel goes good -> bad with probability
    ``p_enter`` and bad -> good with ``p_exit``; a message is lost with ``loss_bad`` in the bad
    state and ``loss_good`` in the good state."""

    p_enter: float
    p_exit: float
    loss_bad: float
    loss_good: float


# ``burst = false`` in a link override or an ``impair`` event: "no burst model on these links".
# In a *resolved* LinkSpecCfg (NetworkCfg.default, LinkOverrideCfg.spec) it is stored as
# burst = None; in a *partial* one (EventCfg.spec) it is this sentinel, so that None can keep
# meaning "not given". As a Gilbert-Elliott model it is harmless: it never enters the bad state
# and the good state loses nothing.
NO_BURST = BurstCfg(p_enter=0.0, p_exit=1.0, loss_bad=0.0, loss_good=0.0)


@dataclass(frozen=True)
class LinkSpecCfg:
    """Impairments of a (sender -> receiver) link; durations in mission seconds.

    Resolved (``NetworkCfg.default``, ``LinkOverrideCfg.spec``): every field set, ``burst`` None
    = no burst model. Partial (``EventCfg.spec`` of ``impair``): None = not given (keep the
    current value); ``burst`` may be :data:`NO_BURST` = turn bursts off.
    """

    loss: Optional[float] = None
    latency: Optional[float] = None
    jitter: Optional[float] = None
    duplicate: Optional[float] = None
    reorder: Optional[float] = None
    burst: Optional[BurstCfg] = None

    def given(self) -> tuple[str, ...]:
        """The names of the fields that are set (not None), in LINK_SPEC_KEYS order."""
        return tuple(k for k in LINK_SPEC_KEYS if getattr(self, k) is not None)

    def merged_over(self, base: "LinkSpecCfg") -> "LinkSpecCfg":
        """``base`` with this (partial) spec's set fields replacing its own; NO_BURST -> None."""
        out = dataclasses.replace(base, **{k: getattr(self, k) for k in self.given()})
        if out.burst == NO_BURST:
            out = dataclasses.replace(out, burst=None)
        return out


@dataclass(frozen=True)
class LinkOverrideCfg:
    """One ``[[network.links]]``: ``spec`` applies to every link from a sender to a receiver.

    ``spec`` is resolved: the keys given in the file (``keys``) replace the ``[network]``
    defaults, the others are those defaults.
    """

    senders: tuple[int, ...]
    receivers: tuple[int, ...]
    spec: LinkSpecCfg
    keys: tuple[str, ...] = ()  # the LINK_SPEC_KEYS given in this [[network.links]] table

    def matches(self, sender: int, receiver: int) -> bool:
        return sender in self.senders and receiver in self.receivers


@dataclass(frozen=True)
class NetworkCfg:
    """``[network]``: the decentralized runtime (times in mission seconds)."""

    control_period: float
    silent_timeout: float
    seed: int
    leader_consensus: float
    default: LinkSpecCfg
    links: tuple[LinkOverrideCfg, ...]
    skew: tuple[tuple[int, float], ...]  # (robot id, clock offset), sorted by id
    # Plausibility bounds: what a peer's message may claim (None: the robot node derives one).
    workspace: Optional[float] = None  # half-width of the box a peer's position must lie in
    max_speed: Optional[float] = None  # a peer's (and leader copy's) speed bound
    stamp_tolerance: float = DEFAULT_STAMP_TOLERANCE  # s a stamp may be ahead of our clock
    leader_tolerance: Optional[float] = None  # a leader copy farther than this: not averaged
    max_peers: Optional[int] = None  # peers one robot keeps

    def spec_for(self, sender: int, receiver: int) -> LinkSpecCfg:
        """The link's impairments at t = 0: the last matching override (file order), else the
        default."""
        for o in reversed(self.links):
            if o.matches(sender, receiver):
                return o.spec
        return self.default

    def skew_of(self, robot: int) -> float:
        return dict(self.skew).get(robot, 0.0)


@dataclass(frozen=True)
class EventCfg:
    t: float
    action: str
    robot: int  # 0 for partition, heal, impair
    position: Optional[Vec2]  # add (required), restart (optional)
    groups: Optional[tuple[tuple[int, ...], ...]] = None  # partition
    oneway: bool = False  # partition
    spec: Optional[LinkSpecCfg] = None  # impair: partial (None = not given)
    senders: Optional[tuple[int, ...]] = None  # impair: `from`; None = every robot
    receivers: Optional[tuple[int, ...]] = None  # impair: `to`; None = every robot


@dataclass(frozen=True)
class RunCfg:
    t_end: float
    dt: float
    sample: float
    # what each robot knows of the others in the centralized stepper: "fresh" (every state, every
    # step) or "held" (the others' states of the previous step, as the robot nodes over an ideal
    # network with control period dt: docs/design.md, "Held knowledge")
    knowledge: str = "fresh"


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
    network: Optional[NetworkCfg] = None  # None: the centralized stepper
    safety: SafetyCfg = SafetyCfg()  # [safety]; off by default

    def core_robot(self) -> Optional[dict]:
        """The ``robot`` keyword of ``_core.World`` / ``_core.Node`` (RobotParams): None for
        the paper's point mass without the safety filter."""
        r, sf = self.robot, self.safety
        if not r.unicycle and not sf.enabled:
            return None
        out: dict[str, Any] = {"model": r.model}
        if r.unicycle:
            out["lookahead"] = r.lookahead
            for k in ("max_speed", "max_turn_rate", "wheel_base", "max_wheel_speed"):
                if getattr(r, k) is not None:
                    out[k] = getattr(r, k)
        if sf.enabled:
            out["min_separation"] = sf.min_separation
            out["obstacle_margin"] = sf.obstacle_margin
            if sf.gain is not None:
                out["safety_gain"] = sf.gain
        return out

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
        bodies = len({r.id for r in self.robots} | {e.robot for e in events if e.action == "add"})
        _check_rows(v, run, bodies + (self.leader is not None), self.network,
                    t_key if t_end is not None else None)
        if self.network is not None:
            _check_control_period(v, self.network.control_period, run,
                                  dt_key if dt is not None else "network.control_period",
                                  t_key if t_end is not None else "network.control_period")
        run = dataclasses.replace(run, knowledge=self.run.knowledge)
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

    def number(self, value: Any, key: str, what: str = "") -> float:
        """A finite number of magnitude <= MAX_MAGNITUDE (``what``: "element 0 " and the like,
        for a message about a part of the value)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.err(key, f"{what}must be a number, got {_typename(value)}")
        if isinstance(value, int):
            if not -_INT64 <= value < _INT64:
                raise self.err(key, f"{what}is out of range (TOML integers are 64-bit)")
            f = float(value)
        else:
            f = value
            if not math.isfinite(f):
                raise self.err(key, f"{what}must be finite, got {value!r}")
        if not abs(f) <= MAX_MAGNITUDE:
            raise self.err(key, f"{what}must be at most {MAX_MAGNITUDE:g} in magnitude, "
                           f"got {_fmt(f)}")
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

    def probability(self, value: Any, key: str) -> float:
        f = self.number(value, key)
        if not 0.0 <= f <= 1.0:
            raise self.err(key, f"must be a probability in [0, 1], got {_fmt(f)}")
        return f

    def duration(self, value: Any, key: str) -> float:
        """A duration in mission seconds (scenario/units.py: a number of seconds, or a string
        with a unit: ``"250us"``, ``"20ms"``, ``"1.5s"``); must be >= 0 and at most one day."""
        if isinstance(value, str):
            try:
                f = parse_duration(value)
            except ValueError as e:
                raise self.err(key, str(e)) from None
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.err(key, f"must be a duration (a string such as \"20ms\" or a number of "
                           f"seconds), got {_typename(value)}")
        else:
            f = self.number(value, key)
        if not f >= 0.0:
            raise self.err(key, f"must be >= 0, got {_short(value)}")
        if not f <= ONE_DAY:
            raise self.err(key, f"must be at most one day ({ONE_DAY:g} s), got {_short(value)}")
        return f

    def at_least(self, value: Any, key: str, low: float) -> float:
        """A number >= ``low`` > 0 (something the law divides by)."""
        f = self.positive(value, key)
        if not f >= low:
            raise self.err(key, f"must be at least {low:g}, got {_fmt(f)}")
        return f

    def robot_id(self, value: Any, key: str) -> int:
        """A robot id: an integer in 1..65535 (the wire format's u16; 0 is the leader)."""
        rid = self.integer(value, key)
        if rid < 1:
            raise self.err(key, f"must be >= 1 (0 is the leader), got {rid}")
        if rid > MAX_ROBOT_ID:
            raise self.err(key, f"must be <= {MAX_ROBOT_ID} (robot ids are 16-bit on the "
                           f"wire), got {rid}")
        return rid

    def integer(self, value: Any, key: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.err(key, f"must be an integer, got {_typename(value)}")
        if not -_INT64 <= value < _INT64:
            raise self.err(key, "is out of range (TOML integers are 64-bit)")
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
        x, y = (self.number(c, key, f"element {i} ") for i, c in enumerate(value))
        return (x, y)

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
            if not isinstance(src, str):
                src = self.number(src, k)
            try:
                out.append(compile_expr(src))
            except ExprError as e:
                raise self.err(k, f"bad expression {str(src)[:60]!r}: {e.message}") from None
        return (out[0], out[1])


def _join(prefix: str, key: str) -> str:
    """The dotted path of ``key`` in table ``prefix``; a key that is not a bare TOML key (empty,
    or with a dot, a space, ...) is written quoted, as in TOML (``network.skew."a.b"``)."""
    if not (isinstance(key, str) and _BARE_KEY_RE.fullmatch(key)):
        key = json.dumps(str(key), ensure_ascii=False)
    return f"{prefix}.{key}" if prefix else key


_BARE_KEY_RE = re.compile(r"[A-Za-z0-9_-]+")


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


def _short(v: Any, n: int = 40) -> str:
    """repr(v), cut to about n characters (a value from the file in a one-line message)."""
    r = repr(v) if not isinstance(v, int) or abs(v) < 10 ** 30 else f"{float(v):g}" \
        if abs(v) < 10 ** 300 else "a huge integer"
    return r if len(r) <= n else r[:n] + "..."


def _ids_text(ids, n: int = 12) -> str:
    """Sorted ids, comma-separated, at most n of them (and how many more)."""
    s = sorted(ids)
    more = f", ... ({len(s) - n} more)" if len(s) > n else ""
    return ", ".join(str(i) for i in s[:n]) + more


def _is_multiple(value: float, step: float) -> bool:
    q = value / step
    if not math.isfinite(q):
        return False
    n = round(q)
    return n >= 1 and abs(value - n * step) <= MULTIPLE_RTOL * abs(value)


def _check_run(v: _V, t_end: float, dt: float, sample: float,
               t_key: str, dt_key: str, sample_key: str,
               sample_tend_key: Optional[str] = None,
               sample_dt_key: Optional[str] = None) -> RunCfg:
    if not t_end > 0.0:
        raise v.err(t_key, f"t_end must be > 0, got {_fmt(t_end)}")
    if not t_end <= MAX_T_END:
        raise v.err(t_key, f"t_end must be at most {MAX_T_END:g} (mission seconds), got "
                    f"{_fmt(t_end)}")
    if not dt > 0.0:
        raise v.err(dt_key, f"dt must be > 0, got {_fmt(dt)}")
    if not sample > 0.0:
        raise v.err(sample_key, f"sample must be > 0, got {_fmt(sample)}")
    if not t_end / dt <= MAX_STEPS:
        # (a command-line override is to blame if there is one; --dt first)
        raise v.err(t_key if t_key.startswith("--") and not dt_key.startswith("--") else dt_key,
                    f"t_end / dt = {_fmt(t_end / dt)} integration steps, at most "
                    f"{MAX_STEPS:.0e} (raise dt or lower t_end)")
    if not t_end / sample <= MAX_SAMPLES:
        raise v.err(sample_tend_key or sample_key,
                    f"t_end / sample = {_fmt(t_end / sample)} samples, at most {MAX_SAMPLES} "
                    "(raise sample or lower t_end)")
    if sample > t_end:
        raise v.err(sample_tend_key or sample_key, f"sample ({_fmt(sample)}) must be <= t_end ({_fmt(t_end)})")
    if not _is_multiple(sample, dt):
        raise v.err(sample_dt_key or sample_key, f"sample ({_fmt(sample)}) must be an integer multiple of "
                    f"dt ({_fmt(dt)})")
    if not _is_multiple(t_end, dt):
        raise v.err(t_key, f"t_end ({_fmt(t_end)}) must be an integer multiple of "
                    f"dt ({_fmt(dt)})")
    return RunCfg(t_end=t_end, dt=dt, sample=sample)


def _check_control_period(v: _V, period: float, run: RunCfg, key: str,
                          t_key: str = "network.control_period") -> None:
    dt = run.dt
    if not period / dt <= MAX_STEPS_PER_PERIOD:
        raise v.err(key, f"network.control_period / run.dt = {_fmt(period / dt)} steps per "
                    f"control period, at most {MAX_STEPS_PER_PERIOD:.0e}")
    if not _is_multiple(period, dt):
        raise v.err(key, f"network.control_period ({_fmt(period)}) must be an integer multiple "
                    f"of run.dt ({_fmt(dt)})")
    if not run.t_end / period <= MAX_SAMPLES:
        raise v.err(t_key, f"run.t_end / network.control_period = {_fmt(run.t_end / period)} "
                    f"control ticks, at most {MAX_SAMPLES} (raise control_period or lower t_end)")


def _check_rows(v: _V, run: RunCfg, bodies: int, network: Any,
                key: Optional[str] = None) -> None:
    """The trajectory a run records: (t_end / sample + 1) x bodies rows, or per control tick
    with [network] (the runtimes record every state message). ``key``: default run.sample or
    network.control_period."""
    key = key or ("run.sample" if network is None else "network.control_period")
    every, what = (run.sample, "sample") if network is None else \
        (network.control_period, "network.control_period")
    rows = (run.t_end / every + 1.0) * max(1, bodies)
    if not rows <= MAX_ROWS:
        raise v.err(key, f"the run would record {_fmt(rows)} trajectory rows ((t_end / {what} "
                    f"+ 1) x {bodies} bodies), at most {MAX_ROWS:.0e}")


def _burst(v: _V, value: Any, key: str) -> BurstCfg:
    if value is False:
        return NO_BURST
    if not isinstance(value, dict):
        raise v.err(key, "must be a table { p_enter, p_exit, loss_bad, loss_good } or false, "
                    f"got {_typename(value)}")
    v.keys(value, key, ("p_enter", "p_exit"), ("loss_bad", "loss_good"))
    out = []
    for k in ("p_enter", "p_exit"):
        f = v.number(value[k], f"{key}.{k}")
        if not 0.0 < f <= 1.0:
            raise v.err(f"{key}.{k}", f"must be in (0, 1], got {_fmt(f)}")
        out.append(f)
    return BurstCfg(p_enter=out[0], p_exit=out[1],
                    loss_bad=v.probability(value.get("loss_bad", 1.0), f"{key}.loss_bad"),
                    loss_good=v.probability(value.get("loss_good", 0.0), f"{key}.loss_good"))


def _partial_spec(v: _V, d: dict, prefix: str) -> LinkSpecCfg:
    """The LINK_SPEC_KEYS present in table ``d`` (others None)."""
    vals: dict[str, Any] = {}
    for k in ("loss", "duplicate", "reorder"):
        if k in d:
            vals[k] = v.probability(d[k], _join(prefix, k))
    for k in ("latency", "jitter"):
        if k in d:
            vals[k] = v.duration(d[k], _join(prefix, k))
    if "burst" in d:
        vals["burst"] = _burst(v, d["burst"], _join(prefix, "burst"))
    return LinkSpecCfg(**vals)


def _id_list(v: _V, value: Any, key: str, known: set[int]) -> tuple[int, ...]:
    """A non-empty array of distinct robot ids, each one of ``known``."""
    if not isinstance(value, list) or not value:
        raise v.err(key, "must be a non-empty array of robot ids, got "
                    + ("an empty array" if isinstance(value, list) else _typename(value)))
    out: dict[int, int] = {}  # id -> its index
    for j, x in enumerate(value):
        k = f"{key}[{j}]"
        rid = v.robot_id(x, k)
        if rid in out:
            raise v.err(k, f"duplicate robot id {rid} (also {key}[{out[rid]}])")
        if rid not in known:
            raise v.err(k, f"robot {rid} never exists in this scenario (robots: "
                        + _ids_text(known) + ")")
        out[rid] = j
    return tuple(out)


def _inside_ellipse(p: Vec2, ob: ObstacleCfg) -> bool:
    """True if p is inside or on the minimum-area ellipse of the rectangle (Lemma 2,
    A^2 = 1/(2 v1^2), B^2 = 1/(2 v2^2)) or of the polygon, where r_k of eq. (14) is not real."""
    if ob.ellipse is not None:
        cx, cy, a2, b2, angle = ob.ellipse
        c, s = math.cos(angle), math.sin(angle)
        dx, dy = p[0] - cx, p[1] - cy
        u, w = c * dx + s * dy, -s * dx + c * dy
        return a2 * u * u + b2 * w * w <= 1.0
    dx = p[0] - ob.center[0]
    dy = p[1] - ob.center[1]
    v1, v2 = ob.half_size
    return dx * dx / (2.0 * v1 * v1) + dy * dy / (2.0 * v2 * v2) <= 1.0


def _polygon(v: _V, value: Any, key: str) -> ObstacleCfg:
    """``[[obstacles]] polygon``: 3..MAX_POLYGON_VERTICES vertices [x, y] of a convex polygon in
    order (either orientation); refused by the core's check (polygon.hpp) with its reason."""
    if not isinstance(value, list):
        raise v.err(key, f"must be an array of vertices [[x, y], ...], got {_typename(value)}")
    if not 3 <= len(value) <= MAX_POLYGON_VERTICES:
        raise v.err(key, f"must have 3 to {MAX_POLYGON_VERTICES} vertices (the core's "
                    f"capacity), got {len(value)}")
    verts = tuple(v.vec2(x, f"{key}[{j}]") for j, x in enumerate(value))
    from .. import _core  # (the core's own check and ellipse: one rule, polygon.hpp)

    try:
        fit = _core.polygon_ellipse([list(x) for x in verts])
    except ValueError as e:
        why = str(e).split(": not a valid convex polygon: ", 1)[-1]
        raise v.err(key, f"must be a convex polygon with its vertices in order around it "
                    f"(either orientation), no vertex repeated and no three consecutive ones "
                    f"collinear: {why}") from None
    xs, ys = [x for x, _ in verts], [y for _, y in verts]
    center = ((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2)
    half = ((max(xs) - min(xs)) / 2, (max(ys) - min(ys)) / 2)
    cx, cy = fit["center"]
    return ObstacleCfg(center=center, half_size=half, polygon=verts,
                       ellipse=(cx, cy, fit["a2"], fit["b2"], fit["angle"]))


# --------------------------------------------------------------------------------------------
# parsing


def load_scenario(path: Union[str, os.PathLike]) -> Scenario:
    """Read and validate a scenario file."""
    file = os.fspath(path)
    try:
        with open(file, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise ScenarioError(file, "", f"cannot read file: {e.strerror or e}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(file, "", f"file is larger than {MAX_FILE_BYTES // 2 ** 20} MiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(file, "", f"invalid TOML: not UTF-8 ({e.reason} at byte {e.start})")\
            from None
    m = _LONG_KEY_RE.search(text)
    if m is not None:
        line = text.count("\n", 0, m.start()) + 1
        raise ScenarioError(file, "", f"invalid TOML: a dotted key of more than {MAX_KEY_PARTS} "
                            f"parts (at line {line})")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(file, "", f"invalid TOML: {e}") from None
    except RecursionError:
        raise ScenarioError(file, "", "invalid TOML: arrays or tables nested too deeply") \
            from None
    except ValueError as e:  # an integer of more than 4300 digits
        raise ScenarioError(file, "", f"invalid TOML: {e}") from None
    return parse_scenario(data, file)


# A key of MAX_KEY_PARTS dotted parts where a key may start (line start, after [ { or ,).
# tomllib's time and memory grow with the square of a key's parts (a 200 kB line of "a.a.a..."
# takes tens of GB), and no key of the schema has more than 4.
_KEY_PART = r"""(?:[A-Za-z0-9_-]+|"[^"\n]*"|'[^'\n]*')"""
_LONG_KEY_RE = re.compile(r"(?m)(?:^|[\[{,])[ \t]*(?:" + _KEY_PART + r"[ \t]*\.[ \t]*){"
                          + str(MAX_KEY_PARTS) + "}")


_TOP_REQUIRED = ("name", "robot", "robots", "run")
_TOP_OPTIONAL = ("formation", "leader", "avoidance", "obstacles", "events", "network", "safety")


def parse_scenario(data: dict, file: str) -> Scenario:
    """Validate an already-parsed TOML document (``file`` is used in error messages and
    becomes ``Scenario.path``). One function per section, called in the order below (which
    decides the error reported when a file has several): the document's keys, name, [robot],
    [safety], [run] (early: event times are checked against t_end), [formation], [leader],
    [avoidance], [[obstacles]], [[robots]], [[events]] (on the robots' lives), the sections
    the robots need, [network], the size of the run."""
    file = os.fspath(file)
    v = _V(file)
    v.table(data, "")
    v.keys(data, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    name = _parse_name(v, data["name"])
    robot = _parse_robot(v, v.table(data["robot"], "robot"))
    safety = _parse_safety(v, v.table(data["safety"], "safety")) if "safety" in data \
        else SafetyCfg()
    run = _parse_run(v, v.table(data["run"], "run"))
    formation = _parse_formation(v, v.table(data["formation"], "formation")) \
        if "formation" in data else None
    leader = _parse_leader(v, v.table(data["leader"], "leader")) if "leader" in data else None
    avoidance = _parse_avoidance(v, v.table(data["avoidance"], "avoidance")) \
        if "avoidance" in data else None
    obstacles = _parse_obstacles(v, v.table_array(data.get("obstacles", []), "obstacles"))
    if obstacles and avoidance is None:
        raise v.err("avoidance", "missing required section [avoidance] (there are obstacles)")
    robots = _parse_robots(v, v.table_array(data["robots"], "robots"), robot, formation,
                           obstacles)
    events, adds = _parse_events(v, v.table_array(data.get("events", []), "events"), run,
                                 robots, obstacles)
    # every robot id that exists at some time (for skew, [[network.links]], impair from/to)
    ever = {r.id for r in robots} | {e.robot for e in events if e.action == "add"}

    # formation and leader: needed by any robot that follows the formation
    followers = [i for i, r in enumerate(robots) if r.force is None]
    for section in ("formation", "leader"):
        if section not in data and (followers or adds):
            why = (f"robots[{followers[0]}] has no force of its own" if followers
                   else f"events[{adds[0]}] adds a robot that follows the formation")
            raise v.err(section, f"missing required section [{section}] ({why})")

    network: Optional[NetworkCfg] = None
    if "network" in data:
        network = _parse_network(v, v.table(data["network"], "network"), run, ever)
    _check_rows(v, run, len(ever) + ("leader" in data), network)
    return Scenario(name=name, path=file, robot=robot, formation=formation, leader=leader,
                    avoidance=avoidance, obstacles=tuple(obstacles), robots=tuple(robots),
                    events=events, run=run, network=network, safety=safety)


def _parse_name(v: _V, value: Any) -> str:
    name = v.string(value, "name")
    if not _NAME_RE.fullmatch(name) or set(name) == {"."}:
        raise v.err("name", f"must match [A-Za-z0-9_.-]+ and not be only dots, got {name!r}")
    return name


def _parse_robot(v: _V, d: dict) -> RobotModelCfg:
    """[robot]: the robots' common model (a point mass, or a unicycle and its limits)."""
    v.keys(d, "robot", ("mass", "damping", "kd"), ("max_force", "model") + _UNICYCLE_KEYS)
    model = v.string(d.get("model", "point"), "robot.model")
    if model not in ROBOT_MODELS:
        raise v.err("robot.model", f"must be one of {', '.join(ROBOT_MODELS)}, got {_short(model)}")
    uni: dict[str, Any] = {}
    if model != "unicycle":
        for k in _UNICYCLE_KEYS:
            if k in d:
                raise v.err(f"robot.{k}", 'only allowed with robot.model = "unicycle"')
    else:
        if "lookahead" not in d:
            raise v.err("robot.lookahead", 'missing required key (required with robot.model = '
                        '"unicycle": the distance of the controlled point ahead of the axle)')
        uni["lookahead"] = v.at_least(d["lookahead"], "robot.lookahead", MIN_DIVISOR)
        for k in ("max_speed", "max_turn_rate"):
            if k in d:
                uni[k] = v.positive(d[k], f"robot.{k}")
        if ("wheel_base" in d) != ("max_wheel_speed" in d):
            given, other = ("wheel_base", "max_wheel_speed") if "wheel_base" in d else \
                ("max_wheel_speed", "wheel_base")
            raise v.err(f"robot.{other}", f"missing required key (robot.{given} and "
                        f"robot.{other} go together: the wheel-speed limit)")
        if "wheel_base" in d:
            uni["wheel_base"] = v.positive(d["wheel_base"], "robot.wheel_base")
            uni["max_wheel_speed"] = v.positive(d["max_wheel_speed"], "robot.max_wheel_speed")
    return RobotModelCfg(
        mass=v.at_least(d["mass"], "robot.mass", MIN_DIVISOR),
        damping=v.nonneg(d["damping"], "robot.damping"),
        kd=v.nonneg(d["kd"], "robot.kd"),
        max_force=v.positive(d["max_force"], "robot.max_force") if "max_force" in d else None,
        model=model,
        **uni,
    )


def _parse_safety(v: _V, d: dict) -> SafetyCfg:
    """[safety]: the safety filter's margins and gain (unicycles)."""
    v.keys(d, "safety", (), ("min_separation", "obstacle_margin", "gain"))
    return SafetyCfg(
        min_separation=v.nonneg(d.get("min_separation", 0.0), "safety.min_separation"),
        obstacle_margin=v.nonneg(d.get("obstacle_margin", 0.0), "safety.obstacle_margin"),
        gain=v.positive(d["gain"], "safety.gain") if "gain" in d else None,
    )


def _parse_run(v: _V, d: dict) -> RunCfg:
    """[run]: t_end, dt, sample (checked together: _check_run) and knowledge."""
    v.keys(d, "run", ("t_end",), ("dt", "sample", "knowledge"))
    run = _check_run(
        v,
        v.number(d["t_end"], "run.t_end"),
        v.number(d.get("dt", DEFAULT_DT), "run.dt"),
        v.number(d.get("sample", DEFAULT_SAMPLE), "run.sample"),
        "run.t_end", "run.dt", "run.sample",
    )
    if "knowledge" in d:
        knowledge = v.string(d["knowledge"], "run.knowledge")
        if knowledge not in ("fresh", "held"):
            raise v.err("run.knowledge", f"must be one of fresh, held, got {knowledge!r}")
        run = dataclasses.replace(run, knowledge=knowledge)
    return run


def _parse_formation(v: _V, d: dict) -> FormationCfg:
    v.keys(d, "formation", ("radius", "ks", "kr", "charge"), ())
    return FormationCfg(
        radius=v.positive(d["radius"], "formation.radius"),
        ks=v.nonneg(d["ks"], "formation.ks"),
        kr=v.nonneg(d["kr"], "formation.kr"),
        charge=v.nonneg(d["charge"], "formation.charge"),
    )


def _parse_leader(v: _V, d: dict) -> LeaderCfg:
    v.keys(d, "leader", ("position",), ("velocity", "fixed", "force"))
    fixed = v.boolean(d.get("fixed", False), "leader.fixed")
    velocity = v.vec2(d["velocity"], "leader.velocity") if "velocity" in d else (0.0, 0.0)
    if fixed and "force" in d:
        raise v.err("leader.force", "not allowed when leader.fixed = true")
    if fixed and velocity != (0.0, 0.0):
        raise v.err("leader.velocity", "must be [0, 0] (or absent) when leader.fixed = true")
    force = v.force(d["force"], "leader.force") if "force" in d else \
        (compile_expr("0"), compile_expr("0"))
    return LeaderCfg(
        position=v.vec2(d["position"], "leader.position"),
        velocity=velocity,
        fixed=fixed,
        force=force,
    )


def _parse_avoidance(v: _V, d: dict) -> AvoidanceCfg:
    v.keys(d, "avoidance", ("ra", "kp", "tau"), ("field",))
    field = v.string(d.get("field", "rotational"), "avoidance.field")
    if field not in FIELDS:
        raise v.err("avoidance.field", f"must be one of {', '.join(FIELDS)}, got {field!r}")
    return AvoidanceCfg(
        ra=v.positive(d["ra"], "avoidance.ra"),
        kp=v.nonneg(d["kp"], "avoidance.kp"),
        tau=v.positive(d["tau"], "avoidance.tau"),
        field=field,
    )


def _parse_obstacles(v: _V, raw: list) -> list[ObstacleCfg]:
    """[[obstacles]]: each a rectangle (center, half_size) or a convex polygon."""
    if len(raw) > MAX_OBSTACLES:
        raise v.err(f"obstacles[{MAX_OBSTACLES}]", f"at most {MAX_OBSTACLES} obstacles (the "
                    f"core's capacity), got {len(raw)}")
    obstacles: list[ObstacleCfg] = []
    for i, d in enumerate(raw):
        p = f"obstacles[{i}]"
        if "polygon" in d:
            for k in d:
                if k != "polygon":
                    raise v.err(f"{p}.{k}", "not allowed with polygon (an obstacle is either "
                                "a rectangle, center and half_size, or a polygon)")
            obstacles.append(_polygon(v, d["polygon"], f"{p}.polygon"))
            continue
        v.keys(d, p, ("center", "half_size"), ("polygon",))
        center = v.vec2(d["center"], f"{p}.center")
        half = v.vec2(d["half_size"], f"{p}.half_size")
        if not (half[0] > 0.0 and half[1] > 0.0):
            raise v.err(f"{p}.half_size", f"both components must be > 0, got "
                        f"[{_fmt(half[0])}, {_fmt(half[1])}]")
        if not (half[0] >= MIN_DIVISOR and half[1] >= MIN_DIVISOR):
            raise v.err(f"{p}.half_size", f"both components must be at least {MIN_DIVISOR:g}, "
                        f"got [{_fmt(half[0])}, {_fmt(half[1])}]")
        obstacles.append(ObstacleCfg(center=center, half_size=half))
    return obstacles


def _parse_robots(v: _V, robot_list: list, robot: RobotModelCfg,
                  formation: Optional[FormationCfg],
                  obstacles: list[ObstacleCfg]) -> list[RobotSpec]:
    """[[robots]]: distinct ids and positions, none inside an obstacle's ellipse; charge and ks
    default to the formation's."""
    default_charge = formation.charge if formation is not None else 0.0
    default_ks = formation.ks if formation is not None else 0.0
    if not robot_list:
        raise v.err("robots", "at least one robot is required")
    robots: list[RobotSpec] = []
    seen: dict[int, int] = {}
    seen_at: dict[Vec2, int] = {}
    for i, d in enumerate(robot_list):
        p = f"robots[{i}]"
        v.keys(d, p, ("position",), ("id", "velocity", "charge", "ks", "force", "heading"))
        rid = v.robot_id(d["id"] if "id" in d else i + 1, f"{p}.id")
        if rid in seen:
            raise v.err(f"{p}.id", f"duplicate robot id {rid} (also robots[{seen[rid]}])")
        seen[rid] = i
        pos = v.vec2(d["position"], f"{p}.position")
        if pos in seen_at:  # (-0.0 == 0.0: the same point, as before)
            raise v.err(f"{p}.position", f"same position as robots[{seen_at[pos]}]")
        seen_at[pos] = i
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
            heading=_heading(v, d, p, robot),
        ))
        if robot.unicycle and robots[-1].velocity != (0.0, 0.0):
            raise v.err(f"{p}.velocity", 'must be [0, 0] (or absent) with robot.model = '
                        '"unicycle": a unicycle starts at rest (it cannot move sideways)')
    return robots


def _parse_events(v: _V, raw: list, run: RunCfg, robots: list[RobotSpec],
                  obstacles: list[ObstacleCfg]) -> tuple[tuple[EventCfg, ...], list[int]]:
    """[[events]]: each table on its own (:func:`_parse_event`), then all in time order on the
    robots' lives (scenario/life.py: each must make sense when it happens). Returns the events
    in time order and the file indices of the add events, in time order."""
    raw_events: list[tuple[int, EventCfg]] = []
    for i, d in enumerate(raw):
        raw_events.append((i, _parse_event(v, d, f"events[{i}]", run, obstacles)))
    raw_events.sort(key=lambda ie: ie[1].t)  # stable: same t keeps file order
    ever = {r.id for r in robots} | {e.robot for _, e in raw_events if e.action == "add"}
    lives = Lives(r.id for r in robots)
    for n, (i, e) in enumerate(raw_events):
        if e.action == "impair":
            d = raw[i]
            senders = _id_list(v, d["from"], f"events[{i}].from", ever) if "from" in d else None
            receivers = _id_list(v, d["to"], f"events[{i}].to", ever) if "to" in d else None
            raw_events[n] = (i, dataclasses.replace(e, senders=senders, receivers=receivers))
        why = lives.why_not(e)
        if why is not None:
            raise v.err(f"events[{i}].{why[0]}", why[1])
        lives.apply(e)
    return (tuple(e for _, e in raw_events), [i for i, e in raw_events if e.action == "add"])


def _parse_event(v: _V, d: dict, p: str, run: RunCfg, obstacles: list[ObstacleCfg]) -> EventCfg:
    """One [[events]] table (``p``: its key, ``events[i]``): t, action and the keys of that
    action (_EVENT_KEYS); partition groups in shape (the ids are checked on the lives later),
    impair's link spec."""
    v.keys(d, p, ("t", "action"), _EVENT_ANY_KEYS)
    t = v.number(d["t"], f"{p}.t")
    if t < 0.0 or t > run.t_end:
        raise v.err(f"{p}.t", f"must be in [0, run.t_end = {_fmt(run.t_end)}], got {_fmt(t)}")
    action = v.string(d["action"], f"{p}.action")
    if action not in ACTIONS:
        raise v.err(f"{p}.action", f"must be one of {', '.join(ACTIONS)}, got {action!r}")
    required, optional = _EVENT_KEYS[action]
    for k in d:
        if k not in ("t", "action") and k not in required and k not in optional:
            if k == "position":  # (the historical message)
                raise v.err(f"{p}.position", f"only allowed for add and restart, not {action}")
            allowed = ", ".join(("t", "action") + required + optional)
            raise v.err(f"{p}.{k}", f"not allowed for {action} (allowed: {allowed})")
    for k in required:
        if k not in d:
            raise v.err(f"{p}.{k}", f"missing required key (required for {action})")
    rid = v.robot_id(d["robot"], f"{p}.robot") if "robot" in d else 0
    position = None
    if "position" in d:
        position = v.vec2(d["position"], f"{p}.position")
        for j, ob in enumerate(obstacles):
            if _inside_ellipse(position, ob):
                raise v.err(f"{p}.position",
                            f"inside the avoidance ellipse of obstacles[{j}]")
    extra: dict[str, Any] = {}
    if action == "partition":
        extra["oneway"] = v.boolean(d.get("oneway", False), f"{p}.oneway")
        extra["groups"] = _partition_groups(v, d["groups"], f"{p}.groups")
    elif action == "impair":
        spec = _partial_spec(v, d, p)
        if not spec.given():
            raise v.err(p, "impair needs at least one of " + ", ".join(LINK_SPEC_KEYS))
        extra["spec"] = spec
    return EventCfg(t=t, action=action, robot=rid, position=position, **extra)


def _partition_groups(v: _V, g: Any, key: str) -> tuple[tuple[int, ...], ...]:
    """A partition's groups, in shape: at least 2 disjoint non-empty arrays of robot ids."""
    if not isinstance(g, list) or len(g) < 2:
        raise v.err(key, "must be an array of at least 2 groups (arrays of "
                    "robot ids), got " + (f"{len(g)} group{'s' * (len(g) != 1)}"
                                          if isinstance(g, list) else _typename(g)))
    if len(g) > MAX_GROUPS:
        raise v.err(key, f"at most {MAX_GROUPS} groups (what a robot takes in "
                    f"a partition message), got {len(g)}")
    groups = []
    group_of: dict[int, int] = {}  # robot id -> its group
    for gi, grp in enumerate(g):
        gk = f"{key}[{gi}]"
        if not isinstance(grp, list) or not grp:
            raise v.err(gk, "must be a non-empty array of robot ids, got "
                        + ("an empty array" if isinstance(grp, list) else _typename(grp)))
        ids = []
        for j, x in enumerate(grp):
            k = f"{gk}[{j}]"
            r = v.robot_id(x, k)
            if group_of.get(r) == gi:
                raise v.err(k, f"robot {r} is listed twice in {gk}")
            if r in group_of:
                raise v.err(k, f"robot {r} is already in {key}[{group_of[r]}] "
                            "(groups must be disjoint)")
            group_of[r] = gi
            ids.append(r)
        groups.append(tuple(ids))
    return tuple(groups)


def _heading(v: _V, d: dict, p: str, robot: RobotModelCfg) -> float:
    """``[[robots]] heading`` (rad, any finite number; only for a unicycle)."""
    if "heading" not in d:
        return 0.0
    if not robot.unicycle:
        raise v.err(f"{p}.heading", 'only allowed with robot.model = "unicycle" (a point '
                    'mass has no heading)')
    return v.number(d["heading"], f"{p}.heading")


_PLAUSIBILITY_KEYS = ("workspace", "max_speed", "stamp_tolerance", "leader_tolerance",
                      "max_peers")
_NETWORK_KEYS = ("control_period", "silent_timeout", "seed", "leader_consensus", "links",
                 "skew") + LINK_SPEC_KEYS + _PLAUSIBILITY_KEYS


def _parse_network(v: _V, d: dict, run: RunCfg, ever: set[int]) -> NetworkCfg:
    v.keys(d, "network", (), _NETWORK_KEYS)
    period = v.positive(d.get("control_period", DEFAULT_CONTROL_PERIOD),
                        "network.control_period")
    _check_control_period(v, period, run, "network.control_period")
    timeout = v.number(d.get("silent_timeout", DEFAULT_SILENT_TIMEOUT), "network.silent_timeout")
    if not timeout > period:
        raise v.err("network.silent_timeout", f"must be > network.control_period "
                    f"({_fmt(period)}), got {_fmt(timeout)}")
    if not timeout <= ONE_DAY:
        raise v.err("network.silent_timeout", f"must be at most one day ({ONE_DAY:g} s), got "
                    f"{_fmt(timeout)}")
    seed = v.integer(d.get("seed", 0), "network.seed")
    if not 0 <= seed < 2 ** 63:
        raise v.err("network.seed", f"must be in [0, 2^63), got {seed}")
    consensus = v.probability(d.get("leader_consensus", DEFAULT_LEADER_CONSENSUS),
                              "network.leader_consensus")
    default = _partial_spec(v, d, "network").merged_over(
        LinkSpecCfg(loss=0.0, latency=0.0, jitter=0.0, duplicate=0.0, reorder=0.0, burst=None))

    links = []
    for i, ld in enumerate(v.table_array(d.get("links", []), "network.links")):
        p = f"network.links[{i}]"
        v.keys(ld, p, ("from", "to"), LINK_SPEC_KEYS)
        senders = _id_list(v, ld["from"], f"{p}.from", ever)
        receivers = _id_list(v, ld["to"], f"{p}.to", ever)
        part = _partial_spec(v, ld, p)
        if not part.given():
            raise v.err(p, "needs at least one of " + ", ".join(LINK_SPEC_KEYS))
        links.append(LinkOverrideCfg(senders=senders, receivers=receivers,
                                     spec=part.merged_over(default), keys=part.given()))

    skew = []
    raw_skew = v.table(d.get("skew", {}), "network.skew")
    for k, val in raw_skew.items():
        key = _join("network.skew", k)
        if not (isinstance(k, str) and re.fullmatch(r"[1-9][0-9]*", k)):
            raise v.err(key, "must be a robot id (a decimal integer >= 1, as a string key: "
                        '"3" = 0.05)')
        if len(k) > 5:
            raise v.err(key, f"must be <= {MAX_ROBOT_ID} (robot ids are 16-bit on the wire)")
        rid = v.robot_id(int(k), key)
        if rid not in ever:
            raise v.err(key, f"robot {rid} never exists in this scenario (robots: "
                        + _ids_text(ever) + ")")
        off = v.number(val, key)
        if not abs(off) <= ONE_DAY:
            raise v.err(key, f"a clock offset must be at most one day ({ONE_DAY:g} s) either "
                        f"way, got {_fmt(off)}")
        skew.append((rid, off))

    # plausibility bounds: what a peer's message may claim (the robot node uses them)
    plaus: dict[str, Any] = {}
    for k in ("workspace", "max_speed", "leader_tolerance"):
        if k in d:
            plaus[k] = v.positive(d[k], f"network.{k}")
    if "stamp_tolerance" in d:
        tol = v.nonneg(d["stamp_tolerance"], "network.stamp_tolerance")
        if not tol <= ONE_DAY:
            raise v.err("network.stamp_tolerance", f"must be at most one day ({ONE_DAY:g} s), "
                        f"got {_fmt(tol)}")
        plaus["stamp_tolerance"] = tol
    if "max_peers" in d:
        n = v.integer(d["max_peers"], "network.max_peers")
        if not 1 <= n <= MAX_PEERS:
            raise v.err("network.max_peers", f"must be in 1..{MAX_PEERS}, got {n}")
        plaus["max_peers"] = n
    return NetworkCfg(control_period=period, silent_timeout=timeout, seed=seed,
                      leader_consensus=consensus, default=default, links=tuple(links),
                      skew=tuple(sorted(skew)), **plaus)


# per action: (required, optional) keys besides t and action
_EVENT_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "freeze": (("robot",), ()),
    "kill": (("robot",), ()),
    "add": (("robot", "position"), ()),
    "stop": (("robot",), ()),
    "resume": (("robot",), ()),
    "restart": (("robot",), ("position",)),
    "unfreeze": (("robot",), ()),
    "partition": (("groups",), ("oneway",)),
    "heal": ((), ()),
    "impair": ((), LINK_SPEC_KEYS + ("from", "to")),
}
_EVENT_ANY_KEYS = tuple(dict.fromkeys(k for r, o in _EVENT_KEYS.values() for k in r + o))
