"""What a run returns, whichever runtime ran it (the centralized stepper, ``simulate``'s network
mode or ``ringleader swarm``): the sampled :class:`Trajectory` and a :class:`SimResult` around it.

Plain data (NumPy arrays and dicts); the runtimes fill it in, ``ringleader.report`` turns it into
files and numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterator, Optional

import numpy as np

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["ACTIVE", "FROZEN", "LEADER_ID", "RUNTIMES", "SimResult", "Trajectory", "distinct"]

ACTIVE = 0
FROZEN = 1
LEADER_ID = 0


def distinct(a: np.ndarray) -> np.ndarray:
    """The distinct values of ``a``, increasing: ``np.unique(a)`` without its import of
    ``numpy.ma`` (NumPy 2.x's ``np.unique`` asks ``np.ma.is_masked``: 0.02-0.05 s here, more
    than the plot that needs it; a test holds ``simulate`` to not importing it)."""
    a = np.sort(np.asarray(a).reshape(-1))
    return a[np.r_[True, a[1:] != a[:-1]]] if a.size else a


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Sampled run, one row per present body per sample, rows sorted by (t, id).

    id 0 is the virtual leader / fixed centre (absent when the scenario has none); ids >= 1 are
    robots. status: 0 active, 1 frozen. pose (unicycle runs only, else None): per row theta
    (rad), v, omega; pos is then the axle centre and vel = v (cos theta, sin theta) (the leader's
    row: zeros).
    """

    t: np.ndarray
    ids: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    status: np.ndarray
    pose: Optional[np.ndarray] = None
    _starts: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.t, dtype=np.float64).reshape(-1)
        ids = np.ascontiguousarray(self.ids, dtype=np.int64).reshape(-1)
        pos = np.ascontiguousarray(self.pos, dtype=np.float64)
        vel = np.ascontiguousarray(self.vel, dtype=np.float64)
        status = np.ascontiguousarray(self.status, dtype=np.int8).reshape(-1)
        r = t.shape[0]
        if pos.shape != (r, 2) or vel.shape != (r, 2) or ids.shape != (r,) or status.shape != (r,):
            raise ValueError(
                f"Trajectory: inconsistent shapes t{t.shape} ids{ids.shape} pos{pos.shape} "
                f"vel{vel.shape} status{status.shape}"
            )
        if r and not np.all(np.isfinite(t)):
            raise ValueError("Trajectory: non-finite sample time")
        if r > 1:
            dt = np.diff(t)
            same = dt == 0
            if np.any(dt < 0) or np.any(np.diff(ids)[same] <= 0):
                raise ValueError("Trajectory: rows must be sorted by (t, id) without duplicates")
        if np.any(ids < 0):
            raise ValueError("Trajectory: negative id")
        if np.any((status != ACTIVE) & (status != FROZEN)):
            raise ValueError("Trajectory: status must be 0 (active) or 1 (frozen)")
        pose = None
        if self.pose is not None:
            pose = np.ascontiguousarray(self.pose, dtype=np.float64)
            if pose.shape != (r, 3):
                raise ValueError(f"Trajectory: pose must be ({r}, 3) [theta, v, omega], got "
                                 f"{pose.shape}")
            pose.setflags(write=False)
            object.__setattr__(self, "pose", pose)
        for a in (t, ids, pos, vel, status):
            a.setflags(write=False)
        starts = np.flatnonzero(np.r_[True, t[1:] != t[:-1]]) if r else np.zeros(0, np.int64)
        starts = np.r_[starts, r].astype(np.int64)
        starts.setflags(write=False)
        for name, val in (("t", t), ("ids", ids), ("pos", pos), ("vel", vel), ("status", status),
                          ("_starts", starts)):
            object.__setattr__(self, name, val)

    # -- access ---------------------------------------------------------------------------

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_samples(self) -> int:
        return int(self._starts.shape[0] - 1)

    def times(self) -> np.ndarray:
        """Unique sample times, increasing."""
        return self.t[self._starts[:-1]]

    def _sample_index(self, t: float) -> int:
        times = self.times()
        if times.size == 0:
            raise KeyError("Trajectory is empty")
        k = int(np.searchsorted(times, t))
        best = None
        for j in (k - 1, k):
            if 0 <= j < times.size and (best is None or abs(times[j] - t) < abs(times[best] - t)):
                best = j
        assert best is not None
        if abs(times[best] - t) > 1e-9 * max(1.0, abs(t)):
            raise KeyError(f"no sample at t={t!r}")
        return best

    def _rows(self, k: int) -> slice:
        return slice(int(self._starts[k]), int(self._starts[k + 1]))

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ids, pos, vel, status) at sample time t (matched to within 1e-9 relative)."""
        s = self._rows(self._sample_index(t))
        return self.ids[s], self.pos[s], self.vel[s], self.status[s]

    def samples(self) -> Iterator[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """Iterate (t, ids, pos, vel, status) over samples in time order."""
        for k in range(self.n_samples):
            s = self._rows(k)
            yield float(self.t[s.start]), self.ids[s], self.pos[s], self.vel[s], self.status[s]

    def body_ids(self) -> np.ndarray:
        """All ids that ever appear, increasing."""
        return distinct(self.ids)

    def path(self, body_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, pos, status) of one body over the samples where it is present."""
        m = self.ids == body_id
        return self.t[m], self.pos[m], self.status[m]


#: Which runtime produced a :class:`SimResult`: ``simulate``'s centralized stepper, its network
#: mode (a ``[network]`` section) or ``ringleader swarm`` (one process per robot over Zenoh).
RUNTIMES = ("central", "network", "swarm")


@dataclass
class SimResult:
    """What one run produced, whichever runtime ran it (``runtime``, one of :data:`RUNTIMES`);
    ``ringleader.report.output`` writes a run's files from this alone.

    ``t_end`` (also :attr:`time_reached`): the mission time the run reached, s: the scenario's
    t_end unless ``interrupted`` (a run stopped early, by a signal, keeps what it recorded up to
    then; t_end is then its last sample's time). ``dt``: the step (central) or the control
    period (swarm), s. ``stats``: the core's (or the sampled) whole-run figures. ``events``: the
    events applied, in order, each a dict with at least ``t`` (s), ``action``, ``robot``
    (``swarm``'s also carry ``applied_at``, ``source``, ...; metrics.json keeps the three).
    ``wall_s``: the compute time of the run, s (0 for ``swarm``, which runs in real time).

    ``network`` (None for the centralized stepper): the network's figures. Network mode:
    ``robots`` (each robot process's statistics), ``leader_copy_spread`` ((t, spread) pairs),
    ``unusable_messages`` (robot id -> its messages the codec refused); swarm: network.json's
    contents (delivery_ratio, state_age_s, leader_copy_spread {max, p99}, kept_up, ...).
    ``warnings`` and ``verdict_extra``: what the runtime adds to metrics.json's warnings and to
    the verdict line (swarm: whether the machine kept up)."""

    scenario: Scenario
    traj: Trajectory
    stats: dict[str, Any]
    dt: float
    t_end: float
    events: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0
    interrupted: bool = False
    runtime: str = "central"
    network: Optional[dict[str, Any]] = None
    warnings: list[str] = field(default_factory=list)
    verdict_extra: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.runtime not in RUNTIMES:
            raise ValueError(f"SimResult: runtime must be one of {', '.join(RUNTIMES)}, got "
                             f"{self.runtime!r}")

    @property
    def time_reached(self) -> float:
        """The mission time the run reached, s (= t_end; below the scenario's if interrupted)."""
        return self.t_end

    @property
    def mission_t_end(self) -> float:
        """The scenario's t_end, s: where the run was to end."""
        return float(self.scenario.run.t_end)
