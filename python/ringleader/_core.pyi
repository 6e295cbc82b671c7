"""Typed stubs for ringleader._core (bindings/module.cpp). Arrays are float64 unless noted."""

from typing import Any, Optional, Sequence

import numpy as np
import numpy.typing as npt

Program = Sequence[tuple[int, float]]  # ringleader.expr bytecode: (opcode, operand) pairs
ForceProgram = Sequence[Program]       # two programs: x and y components

STATUS_FLAGS: dict[str, int]
PAIRS_KERNEL: str  # "avx512-symmetric" or "portable": what this CPU runs (chosen at import)

#: The body and the safety filter (RobotParams, onboard.hpp), the `robot` keyword of World and
#: Node: model ("point" | "unicycle"), lookahead, max_speed, max_turn_rate, wheel_base,
#: max_wheel_speed, min_separation, obstacle_margin, safety_gain. None: the paper's point mass,
#: unfiltered. An unknown key or a refused value: ValueError naming it.
RobotDict = dict[str, Any]
#: An obstacle: {"center", "half_size"} (rectangle, Lemma 2), {"polygon": [[x, y], ...]}
#: (convex, either orientation: its minimum-area ellipse), {"center", "a2", "b2", "angle"}.
ObstacleDict = dict[str, Any]

class World:
    """The centralized N-robot stepper (double). Bodies: the leader (id 0, if any) then robots."""

    def __init__(self, *, mass: float = 1.0, damping: float = 1.0, kd: float = 9.0,
                 alpha: float = 3.0, kr: float = 10.0, max_force: float = 0.0, ra: float = 1.0,
                 tau: float = 4.0, kp: float = 0.0, r_floor: float = 1e-2,
                 min_distance: float = 1e-3, field: str = "rotational", has_leader: bool = True,
                 leader_fixed: bool = False, leader_force: Optional[ForceProgram] = None,
                 dt: float = 1e-3, robot: Optional[RobotDict] = None) -> None: ...
    def add_robot(self, id: int, position: Sequence[float], velocity: Sequence[float] = ...,
                  charge: float = 10.0, ks: float = 100.0,
                  force: Optional[ForceProgram] = None, heading: float = 0.0) -> None:
        """In a unicycle world: position = axle centre, heading in rad, velocity must be 0."""
    def remove_robot(self, id: int) -> None: ...
    def freeze_robot(self, id: int) -> None: ...
    def add_obstacle(self, center: Sequence[float], half_size: Sequence[float]) -> None: ...
    def add_polygon(self, vertices: Sequence[Sequence[float]]) -> None:
        """A convex polygon (ValueError naming why not); its own distance in min_clearance."""
    def add_ellipse(self, center: Sequence[float], a2: float, b2: float,
                    angle: float = 0.0) -> None: ...
    @property
    def columns(self) -> int:
        """Numbers per body in a sample: 5, or 8 in a unicycle world (+ theta, v, omega)."""
    def set_leader(self, position: Sequence[float], velocity: Sequence[float] = ...) -> None: ...
    def ids(self) -> npt.NDArray[np.int64]: ...
    def snapshot(self) -> npt.NDArray[np.float64]:
        """(n_bodies, columns): x, y, vx, vy, status (0 active, 1 frozen); a unicycle world
        adds theta, v, omega, with x, y the axle centre and vx, vy = v (cos, sin)(theta)."""
    def run(self, n_steps: int, sample_every: int,
            out: Optional[npt.NDArray[np.float64]] = None) -> npt.NDArray[np.float64]:
        """(n_samples, n_bodies, columns), a sample after every sample_every-th global step."""
    def step(self, n: int = 1) -> int: ...
    def positions(self) -> npt.NDArray[np.float64]: ...
    def forces(self) -> npt.NDArray[np.float64]: ...
    def rotations(self) -> npt.NDArray[np.int8]: ...
    def stats(self) -> dict:
        """The whole-run figures since reset_stats(): min_pair_distance, min_clearance (list per
        obstacle), inside_ellipse_steps, nonfinite_steps, saturated_steps, coincident_steps (steps
        of dt), safety_active_steps, safety_infeasible_steps (robot-steps: one robot, one step of
        dt, summed over the robots) and safety_by_robot {id: {"active", "infeasible"}} (every id
        ever added, a removed robot's included)."""
    def set_held_knowledge(self, period_steps: int) -> None:
        """0: every robot knows the others' states now (fresh); P >= 1: as said at the last
        control tick of P steps (the network mode's ideal network; docs/design.md)."""
    @property
    def held_knowledge(self) -> int: ...
    def leader_copies(self) -> npt.NDArray[np.float64]: ...
    def reset_stats(self) -> None: ...
    def sum_repulsion(self, repeat: int = 1) -> None: ...
    @property
    def time(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def size(self) -> int: ...
    @property
    def n_bodies(self) -> int: ...
    @property
    def dt(self) -> float: ...

class WorldF32(World):
    """The same stepper in single precision (inputs and outputs stay float64 arrays)."""

class Controller:
    """One robot's controller (double)."""

    def __init__(self, *, alpha: float = 3.0, kr: float = 10.0, ks: float = 100.0,
                 charge: float = 10.0, max_force: float = 0.0, ra: float = 1.0, tau: float = 4.0,
                 r_floor: float = 1e-2, min_distance: float = 1e-3, field: str = "rotational",
                 force: Optional[ForceProgram] = None) -> None: ...
    def set_obstacles(self, obstacles: npt.ArrayLike) -> None:
        """(m, 4) [cx, cy, v1, v2], m <= 16."""
    def update(self, position: Sequence[float], velocity: Sequence[float], t: float,
               leader: Sequence[float],
               neighbours: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], int]:
        """neighbours (n, 3) [x, y, q]; returns (force (2,), status flags)."""
    def reset(self) -> None: ...
    def rotation(self, j: int) -> int: ...
    @property
    def inside_active_region(self) -> bool: ...

class Node:
    """One robot node (ringleader/node.hpp): bytes in, force and state message out."""

    def __init__(self, *, id: int, incarnation: int = 1, mass: float = 1.0, damping: float = 1.0,
                 kd: float = 9.0, alpha: float = 3.0, kr: float = 10.0, ks: float = 100.0,
                 charge: float = 10.0, max_force: float = 0.0, ra: float = 1.0,
                 tau: float = 4.0, kp: float = 0.0, r_floor: float = 1e-2,
                 min_distance: float = 1e-3, field: str = "rotational",
                 force: Optional[ForceProgram] = None, has_leader: bool = True,
                 leader_fixed: bool = False, leader_force: Optional[ForceProgram] = None,
                 dt: float = 1e-3, period: float = 0.02, silent_timeout: float = 1.0,
                 consensus: float = 0.1, max_id: int = 65535, max_peers: int = 0,
                 bounds: dict[str, float] = ..., outside: Sequence[int] = (),
                 robot: Optional[RobotDict] = None, state_version: int = 0) -> None:
        """state_version 0: the message its body calls for (a unicycle v2 with its heading,
        a point mass v1); 1: v1 always (docs/protocol.md)."""
    @property
    def message_size(self) -> int: ...
    def set_obstacles(self, obstacles: npt.ArrayLike | Sequence[ObstacleDict]) -> None:
        """A (m, 4) array [cx, cy, v1, v2] of rectangles, or a list of ObstacleDict."""
    def start(self, position: Sequence[float], velocity: Sequence[float],
              leader_position: Sequence[float], leader_velocity: Sequence[float],
              joining: bool = False, heading: float = 0.0) -> None:
        """A unicycle: at rest (velocity 0) with its axle centre at position, heading in rad."""
    @property
    def unicycle(self) -> bool: ...
    @property
    def pose(self) -> tuple[float, float, float, float, float]:
        """A unicycle's (axle x, axle y, heading, v, omega); zeros for a point mass."""
    def reset(self) -> None: ...
    def receive(self, payload: bytes, key_id: int, now: float) -> int:
        """The verdict code (0 accepted; VERDICTS names them)."""
    def take(self, batches: list[bytes], states: list[tuple[Optional[int], bytes]],
             now: float) -> tuple[int, int]:
        """A tick's arrivals in one call; (batches, malformed batches)."""
    def presence(self, id: int, alive: bool, now: float) -> bool: ...
    def tick(self, now: float, advance: bool = True, wall: float = 0.0) -> tuple[bytes, int]:
        """(our state message, status flags)."""
    def lagging(self, now: float, max_age: float, window: float) -> int: ...
    def set_frozen(self, frozen: bool) -> None: ...
    def leave(self) -> None: ...
    def stand_still(self) -> None: ...
    def catch_up_leader(self, t: float) -> None: ...
    def fresh(self, now: float) -> npt.NDArray[np.float64]: ...
    def counters(self) -> dict[str, Any]: ...
    def peers(self) -> dict[int, tuple]: ...
    def forgotten(self) -> list[tuple[float, int, str]]: ...
    def stats(self) -> dict[str, Any]: ...
    @property
    def state4(self) -> tuple[float, float, float, float]: ...
    @property
    def leader4(self) -> tuple[float, float, float, float]: ...
    @property
    def force(self) -> tuple[float, float]: ...
    @property
    def frozen(self) -> bool: ...
    @property
    def status(self) -> int: ...
    @property
    def seq(self) -> int: ...
    @property
    def awaiting_leader(self) -> bool: ...
    @property
    def sub_steps(self) -> int: ...
    @property
    def live(self) -> int: ...

class Onboard:
    """One robot's onboard loop: its dynamics, its controller and its copy of the leader."""

    def __init__(self, *, mass: float = 1.0, damping: float = 1.0, kd: float = 9.0,
                 alpha: float = 3.0, kr: float = 10.0, ks: float = 100.0, charge: float = 10.0,
                 max_force: float = 0.0, ra: float = 1.0, tau: float = 4.0, kp: float = 0.0,
                 r_floor: float = 1e-2, min_distance: float = 1e-3, field: str = "rotational",
                 force: Optional[ForceProgram] = None, has_leader: bool = True,
                 leader_fixed: bool = False, leader_force: Optional[ForceProgram] = None,
                 dt: float = 1e-3) -> None: ...
    def set_state(self, position: Sequence[float], velocity: Sequence[float]) -> None: ...
    def set_leader(self, position: Sequence[float], velocity: Sequence[float]) -> None: ...
    def set_obstacles(self, obstacles: npt.ArrayLike) -> None: ...
    def set_neighbours(self, neighbours: npt.NDArray[np.float64]) -> int:
        """(n, 5) [x, y, q, r_min, active]; returns status flags."""
    def advance(self, n_sub: int, t0: float) -> int: ...
    def set_frozen(self, frozen: bool) -> None: ...
    def reset(self) -> None: ...
    @property
    def frozen(self) -> bool: ...
    @property
    def state(self) -> npt.NDArray[np.float64]: ...
    @property
    def leader(self) -> npt.NDArray[np.float64]: ...
    @property
    def force(self) -> npt.NDArray[np.float64]: ...
    @property
    def obstacle_radius(self) -> float: ...
    @property
    def num_neighbours(self) -> int: ...
    @property
    def state4(self) -> tuple[float, float, float, float]:
        """(x, y, vx, vy) as floats."""
    @property
    def leader4(self) -> tuple[float, float, float, float]:
        """This robot's leader copy (x, y, vx, vy) as floats."""

#: Verdict names by code (0 "accepted", then the reject reasons; peers.hpp).
VERDICTS: list[str]
PEER_CAPACITY: int

class PeerTable:
    """What one robot knows of the others (cpp/include/ringleader/peers.hpp)."""
    def __init__(self, self_id: int, silent_timeout: float) -> None: ...
    def offer(self, payload: bytes, key_id: int, now: float) -> int:
        """Decode and take in one state message (key_id -1: no key check); the verdict code."""
    def ingest(self, batches: list[bytes], now: float) -> tuple[int, int]:
        """Every record of these relay batches, one ingest call: (batches, malformed)."""
    def count(self, verdict: int) -> None: ...
    def mark_dead(self, id: int, now: float) -> bool: ...
    def mark_alive(self, id: int) -> None: ...
    def forget(self, id: int, reason: str = "liveliness") -> bool: ...
    def expire(self, now: float) -> list[int]: ...
    def fresh(self, now: float) -> npt.NDArray[np.float64]:
        """(n, 16): id, incarnation, seq, status, t, x, y, vx, vy, q, r_min, lx, ly, lvx, lvy,
        received."""
    def neighbours(self, now: float) -> npt.NDArray[np.float64]:
        """(n, 5) [x, y, q, r_min, active] for Onboard.set_neighbours."""
    def forgotten(self) -> list[tuple[float, int, str]]:
        """The last forgettings (at most 64): (time, id, why)."""
    def lagging(self, now: float, max_age: float, window: float) -> int:
        """Fresh peers whose last state is older than max_age, no older than window."""
    def state(self, id: int) -> Optional[tuple]: ...
    def last_incarnation(self, id: int) -> Optional[int]: ...
    def received_at(self, id: int) -> Optional[float]: ...
    def live_ids(self) -> list[int]: ...
    def counters(self) -> dict: ...
    def peers(self) -> dict: ...
    @property
    def last_verdict(self) -> int: ...
    def __len__(self) -> int: ...

class LeaderHistory:
    """A robot's own leader copies at its last `depth` ticks (agreement.hpp)."""
    def __init__(self, depth: int) -> None: ...
    def reset(self) -> None: ...
    def record(self, tick: int, x: float, y: float, vx: float, vy: float) -> None: ...
    def at(self, tick: int) -> Optional[tuple[float, float, float, float]]: ...

def leader_disagreement(table: PeerTable, now: float, period: float, history: LeaderHistory,
                        x: float, y: float, vx: float, vy: float
                        ) -> tuple[int, float, float, float, float]:
    """(n, dx, dy, dvx, dvy): the active fresh peers' leader copies minus ours at their tick."""

def ellipse_of_rectangle(center: Sequence[float], half_size: Sequence[float]) -> tuple[float, float]: ...
def format_csv(columns: Sequence[npt.ArrayLike]) -> bytes:
    """Rows of equal-length 1-D columns as CSV (no header): floats as %.10g, integers and bools as integers."""
    ...

def format_messages(head: str, row: str = "", tail: str = "", *,
                    group_columns: Sequence[Any] = ..., row_columns: Sequence[Any] = ...,
                    row_starts: Optional[npt.ArrayLike] = None, separator: str = ","
                    ) -> tuple[bytes, npt.NDArray[np.int64]]:
    """Many messages from templates (text, offsets: message g is text[offsets[g]:offsets[g+1]]):
    head, the row template per row row_starts[g]..row_starts[g+1]-1 joined by separator, tail;
    '{$k}' group column k, '{@k}' row column k. Floats to ten significant digits, as
    repr(float('%.10g' % x)) writes them (null if not finite; trajectory.csv's numbers),
    integers as integers, (indices, strings) columns as the strings picked."""
    ...

def format_points(xs: npt.ArrayLike, ys: npt.ArrayLike) -> str:
    """'x,y x,y ...' with each number as Python's '%.1f' writes it (an SVG element's points)."""
    ...

def json_number(x: float) -> str:
    """repr(float('%.10g' % x)) for a finite float, 'null' otherwise (format_messages' floats)."""
    ...

class McapChunk:
    """A closed MCAP chunk: its records uncompressed (buffer protocol: bytes(chunk)), the
    earliest and latest log time of its messages (ns), its MessageIndex records (one per
    channel in it, in first-message order) and where each starts in them."""
    t0: int
    t1: int
    indexes: bytes
    index_at: list[tuple[int, int]]
    def __len__(self) -> int: ...
    def __buffer__(self, flags: int) -> memoryview: ...

class McapChunker:
    """MCAP Message records (op 0x05, publish time = log time) merged from per-channel streams
    and cut into chunks by the mcap package writer's rule (closed after the record that takes
    a chunk past chunk_size bytes; the first opens with ``prefix``)."""
    def __init__(self, prefix: bytes, n_channels: int, chunk_size: int) -> None: ...
    def add(self, streams: Sequence[tuple[int, npt.ArrayLike, npt.ArrayLike, bytes,
                                          npt.ArrayLike]]) -> list[McapChunk]:
        """streams: (channel id, keys, log times, text, offsets) each, message j its text's
        [offsets[j]:offsets[j+1]]; records in key order (a tie to the stream given first),
        sequences counting on per channel. Returns the chunks closed."""
        ...
    def close(self) -> Optional[McapChunk]:
        """The records not yet in a chunk as the last chunk (None if there are none)."""
        ...
    @property
    def messages(self) -> int: ...
    @property
    def t_start(self) -> int: ...
    @property
    def t_end(self) -> int: ...
    @property
    def channel_counts(self) -> list[tuple[int, int]]:
        """(channel id, messages) per channel with a message, in first-message order."""
        ...

def yaw_halves(vx: npt.ArrayLike, vy: npt.ArrayLike, moving: npt.ArrayLike,
               theta: Optional[npt.ArrayLike] = None
               ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(sin(yaw / 2), cos(yaw / 2)) per row: yaw = theta if given, else atan2(vy, vx) where
    moving, else 0 (the C library's functions, as Python's math module)."""
    ...

def polygon_ellipse(vertices: Sequence[Sequence[float]]) -> dict[str, Any]:
    """Minimum-area ellipse of a convex polygon: center, E (2x2), a2, b2, angle (rad), area,
    iterations, converged. Not convex or degenerate: ValueError naming why."""
def polygon_clearance(vertices: Sequence[Sequence[float]], point: Sequence[float]) -> float: ...
def obstacle_level(obstacle: ObstacleDict, point: Sequence[float]) -> float:
    """The obstacle's ellipse level at a point (<= 1: on or inside its ellipse)."""
