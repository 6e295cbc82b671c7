"""The scenario's events as one timeline, which every runtime dispatches from: ``simulate``'s
centralized stepper (``sim/central.py``), its network mode (``sim/netsim.py``) and the
orchestrator of ``ringleader swarm`` (``swarm/orchestrator.py``).

A :class:`Timeline` holds the events still to come in time order (same time: the order given)
and the ones done. A runtime takes the next due event with :meth:`Timeline.pop_due` and hands it
to :func:`dispatch`, which calls its handler's ``on_<action>(ev, t)`` (an :class:`EventHandler`:
one method per action the runtime can do). An event can be added while a run goes on
(:meth:`Timeline.add`: a live view, another thread): it is checked against the robots' lives
(``scenario/life.py``, the rules the scenario file's events are checked with) over everything
done and still to come, and refused with a :class:`~ringleader.scenario.ScenarioError` if it
cannot happen or would make a later event impossible.
"""

from __future__ import annotations

import bisect
import math
import threading
from typing import Iterable, Iterator, Optional

from .scenario import ACTIONS, EventCfg, Scenario, ScenarioError
from .scenario.life import Lives

__all__ = ["EventHandler", "Timeline", "dispatch"]


class EventHandler:
    """A runtime's handling of events: a method ``on_<action>(self, ev, t)`` per action it can
    do (``t``: the runtime's time at which the event is applied). An action without a method is
    one the runtime cannot do (:meth:`handles`)."""

    @classmethod
    def handles(cls, action: str) -> bool:
        return callable(getattr(cls, f"on_{action}", None))


def dispatch(handler: EventHandler, ev: EventCfg, t: float) -> None:
    """Apply ``ev`` at time ``t`` through the handler's ``on_<action>``."""
    method = getattr(handler, f"on_{ev.action}", None)
    if method is None:
        raise ValueError(f"{type(handler).__name__} cannot do '{ev.action}'")
    method(ev, t)


class Timeline:
    """Events to come, in time order, and the events done (thread-safe)."""

    def __init__(self, events: Iterable[EventCfg] = (), robots: Iterable[int] = (), *,
                 source: str = "") -> None:
        self._robots = tuple(robots)
        self._source = source
        self._lock = threading.Lock()
        evs = list(events)
        # (t, order of arrival) keeps equal times in the order given (the file's order)
        self._keys: list[tuple[float, int]] = []
        self._todo: list[EventCfg] = []
        self._n = 0
        for ev in sorted(evs, key=lambda e: e.t):
            self._insert(ev)
        self.done: list[EventCfg] = []

    @classmethod
    def of(cls, scn: Scenario) -> "Timeline":
        """The scenario's events (already checked against its robots when it was loaded)."""
        return cls(scn.events, (r.id for r in scn.robots), source=scn.path)

    def _insert(self, ev: EventCfg) -> None:
        key = (float(ev.t), self._n)
        self._n += 1
        i = bisect.bisect_right(self._keys, key)
        self._keys.insert(i, key)
        self._todo.insert(i, ev)

    # -- what is to come ------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._todo)

    def __bool__(self) -> bool:
        return bool(self._todo)

    def __iter__(self) -> Iterator[EventCfg]:
        """The events to come, in order (a copy: the timeline may change meanwhile)."""
        with self._lock:
            return iter(list(self._todo))

    def next_t(self) -> Optional[float]:
        """The time of the next event, or None."""
        with self._lock:
            return self._todo[0].t if self._todo else None

    def count(self, *actions: str, since: float = -math.inf) -> int:
        """How many events to come have one of ``actions`` and a time >= ``since``."""
        with self._lock:
            return sum(1 for e in self._todo if e.action in actions and e.t >= since)

    def ids(self) -> list[int]:
        """Every robot id that exists at some time: the robots at t = 0 and every add."""
        with self._lock:
            return sorted(set(self._robots) | {e.robot for e in self.done + self._todo
                                               if e.action == "add"})

    # -- taking events ----------------------------------------------------------------------

    def pop(self) -> Optional[EventCfg]:
        """The next event (now done), or None when none is left."""
        with self._lock:
            if not self._todo:
                return None
            self._keys.pop(0)
            ev = self._todo.pop(0)
            self.done.append(ev)
            return ev

    def pop_due(self, t: float, tol: float = 0.0) -> Optional[EventCfg]:
        """The next event if it is due at ``t`` (its time <= t + tol), else None."""
        with self._lock:
            if not self._todo or not self._todo[0].t <= t + tol:
                return None
            self._keys.pop(0)
            ev = self._todo.pop(0)
            self.done.append(ev)
            return ev

    # -- adding events at run time ------------------------------------------------------------

    def add(self, ev: EventCfg, *, now: float = -math.inf) -> None:
        """Add an event while the run goes on (after the events already there at the same
        time). Refused (ScenarioError naming the source and ``event``) if it is in the past
        (before ``now``, or before an event done), names an unknown action, or cannot happen
        given what is done and still to come (a robot killed, not stopped, ...)."""
        key = "event"
        if ev.action not in ACTIONS:
            raise ScenarioError(self._source, f"{key}.action",
                                f"must be one of {', '.join(ACTIONS)}, got {ev.action!r}")
        with self._lock:
            last = self.done[-1].t if self.done else -math.inf
            if not (ev.t >= now and ev.t >= last and math.isfinite(ev.t)):
                raise ScenarioError(self._source, f"{key}.t", f"t = {ev.t:g} is in the past "
                                    f"(now {max(now, last):g})")
            lives = Lives(self._robots)
            for e in self.done:
                lives.apply(e)
            after = [e for k, e in zip(self._keys, self._todo) if k[0] <= ev.t]
            later = self._todo[len(after):]
            for e in after + [ev] + later:
                why = lives.why_not(e)
                if why is not None:
                    part, msg = why
                    if e is ev:
                        raise ScenarioError(self._source, f"{key}.{part}", msg)
                    raise ScenarioError(self._source, key, f"would make a later event "
                                        f"impossible: {msg}")
                lives.apply(e)
            self._insert(ev)
