"""A robot's life under the scenario's events: what each action needs of the robot it names and
what it does to it (present, frozen, stopped, killed).

One state machine, used where an event is checked: by the scenario's validation (every event of a
file, in time order) and by :class:`ringleader.events.Timeline` (an event added at run time).
"""

from __future__ import annotations

from typing import Iterable, Optional

__all__ = ["Lives"]


class _Life:
    __slots__ = ("killed", "frozen", "stopped")

    def __init__(self) -> None:
        self.killed = self.frozen = self.stopped = False


def _fmt(f: float) -> str:
    return f"{f:g}"


class Lives:
    """The robots' states while events are applied in time order, from the robots present at
    t = 0. ``why_not(ev)`` says why an event cannot happen now (or None); ``apply(ev)`` makes it
    happen. Network actions (partition, heal, impair) change no robot."""

    def __init__(self, ids: Iterable[int]) -> None:
        self._state = {int(i): _Life() for i in ids}

    def why_not(self, ev) -> Optional[tuple[str, str]]:
        """(the event's key at fault, relative: ``robot`` or ``groups[g][j]``; the message), or
        None when ``ev`` can happen now."""
        at = f"at t = {_fmt(ev.t)}"
        if ev.action == "partition":
            for gi, grp in enumerate(ev.groups or ()):
                for j, r in enumerate(grp):
                    life = self._state.get(r)
                    if life is None or life.killed:
                        return (f"groups[{gi}][{j}]", f"robot {r} does not exist {at} ("
                                + ("it was killed" if life else "no such robot") + ")")
            return None
        if ev.action in ("heal", "impair"):
            return None
        s = self._state.get(ev.robot)
        if ev.action == "add":
            if s is not None:
                return ("robot", f"cannot add robot {ev.robot} {at}: the id is "
                        + ("already in use" if not s.killed else "of a killed robot"))
            return None
        if s is None:
            return ("robot", f"cannot {ev.action} robot {ev.robot} {at}: no such robot")
        if s.killed:
            return ("robot", f"cannot {ev.action} robot {ev.robot} {at}: it was killed")
        why = None
        if ev.action in ("freeze", "unfreeze", "stop") and s.stopped:
            why = "it is stopped (resume it first)" if ev.action != "stop" else "already stopped"
        elif ev.action == "freeze" and s.frozen:
            why = "already frozen"
        elif ev.action == "unfreeze" and not s.frozen:
            why = "it is not frozen"
        elif ev.action == "resume" and not s.stopped:
            why = "it is not stopped (resume must follow a stop of that robot)"
        if why:
            return ("robot", f"cannot {ev.action} robot {ev.robot} {at}: {why}")
        return None

    def apply(self, ev) -> None:
        """Make ``ev`` happen (it is assumed possible: see :meth:`why_not`)."""
        if ev.action in ("partition", "heal", "impair"):
            return
        if ev.action == "add":
            self._state[ev.robot] = _Life()
            return
        s = self._state[ev.robot]
        if ev.action == "freeze":
            s.frozen = True
        elif ev.action == "unfreeze":
            s.frozen = False
        elif ev.action == "stop":
            s.stopped = True
        elif ev.action == "resume":
            s.stopped = False
        elif ev.action == "restart":  # a new process: running, following its law again
            s.frozen = s.stopped = False
        else:  # kill
            s.killed = True
