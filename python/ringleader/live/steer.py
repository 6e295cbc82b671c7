"""Steering from the page: an action the user asks for becomes an event of the scenario's own
kind, checked by the scenario checker itself (docs/live.md, "Steering").

The check is the one a scenario file gets: the scenario's document with the events applied so
far and the asked-for one appended is validated again by :func:`parse_scenario`, so that "freeze
robot 3" after a kill of robot 3 is refused with the very message the file would have got
("cannot freeze robot 3 at t = 12.5: it was killed"), and the event it yields is the
:class:`EventCfg` a scripted one would be (an ``impair`` with its spec merged, a ``partition``
with its groups) for the orchestrator to apply as it applies a scripted one.
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from typing import Any, Optional

from ..scenario.errors import ScenarioError
from ..scenario.parse import ACTIONS, NO_BURST, ROBOT_ACTIONS, parse_scenario

__all__ = ["LiveChecker", "Refused", "request_table"]

MAX_REQUEST_IDS = 1024  # robot ids in one partition request (the scenario's own bound)


class Refused(Exception):
    """An action that cannot be applied now; ``str()`` is the message the page shows."""


def _event_table(ev) -> dict:
    """A scripted EventCfg as the TOML table it came from (the keys the checker reads)."""
    d: dict[str, Any] = {"t": float(ev.t), "action": ev.action}
    if ev.action in ROBOT_ACTIONS:
        d["robot"] = int(ev.robot)
    if ev.position is not None:
        d["position"] = [float(ev.position[0]), float(ev.position[1])]
    if ev.action == "partition":
        d["groups"] = [list(g) for g in ev.groups]
        if ev.oneway:
            d["oneway"] = True
    if ev.action == "impair":
        s = ev.spec
        for k in ("loss", "latency", "jitter", "duplicate", "reorder"):
            v = getattr(s, k, None)
            if v is not None:
                d[k] = float(v)
        b = getattr(s, "burst", None)
        if b is not None:
            d["burst"] = (False if b == NO_BURST else
                          {"p_enter": b.p_enter, "p_exit": b.p_exit, "loss_bad": b.loss_bad,
                           "loss_good": b.loss_good})
        if ev.senders is not None:
            d["from"] = list(ev.senders)
        if ev.receivers is not None:
            d["to"] = list(ev.receivers)
    return d


def _real(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise Refused(f"{what}: must be a finite number")
    return float(v)


def _rid(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 0xFFFF:
        raise Refused("robot: must be a robot id (an integer 1..65535)")
    return int(v)


def request_table(req: dict, t: float, alive: list[int]) -> dict:
    """The event table of one request from the page (JSON: ``action``, and ``robot``,
    ``position``, ``robots`` (a partition's selected robots; the others alive form the second
    group), ``loss``, ``latency`` as the action needs). Refused if it is not even an event."""
    if not isinstance(req, dict):
        raise Refused("not an action")
    action = req.get("action")
    if action not in ACTIONS:
        raise Refused(f"action: must be one of {', '.join(ACTIONS)}, got {str(action)[:40]!r}")
    d: dict[str, Any] = {"t": t, "action": action}
    if action in ROBOT_ACTIONS:
        d["robot"] = _rid(req.get("robot"))
    if action in ("add", "restart") and req.get("position") is not None:
        p = req.get("position")
        if not isinstance(p, list) or len(p) != 2:
            raise Refused("position: must be [x, y]")
        d["position"] = [_real(p[0], "position[0]"), _real(p[1], "position[1]")]
    if action == "partition":
        sel = req.get("robots")
        if not isinstance(sel, list) or len(sel) > MAX_REQUEST_IDS:
            raise Refused("robots: must be an array of robot ids (the selected robots)")
        sel = [_rid(r) for r in sel]
        rest = [r for r in alive if r not in sel]
        d["groups"] = [sel, rest] if rest else [sel]
    if action == "impair":
        for k in ("loss", "latency"):
            if req.get(k) is not None:
                d[k] = _real(req[k], k)
    return d


class LiveChecker:
    """The events applied so far (scripted and live, in the order applied) and the check of the
    next one. ``dirty``: a live event was applied, so that a scripted event still to come may no
    longer make sense and must be checked too before it is applied."""

    def __init__(self, scn) -> None:
        with open(scn.path, "rb") as f:
            self._doc = tomllib.load(f)
        self._path = scn.path
        self.applied: list[dict] = []
        self.dirty = False

    def check(self, table: dict):
        """The EventCfg of ``table`` if it makes sense after the events applied so far, else
        :class:`Refused` with the scenario checker's message."""
        t_last = max((e["t"] for e in self.applied), default=0.0)
        table = dict(table, t=max(float(table["t"]), t_last))
        doc = copy.copy(self._doc)
        doc["events"] = [*self.applied, table]
        try:
            scn = parse_scenario(doc, self._path)
        except ScenarioError as e:
            # the checker's message; with the key it names when that is not just the robot
            # ("loss: must be a probability in [0, 1], got 1.5")
            key = re.sub(r"^events\[\d+\]\.?", "", e.key)
            raise Refused(e.message if key in ("", "robot") else f"{key}: {e.message}") \
                from None
        except (ValueError, TypeError, OverflowError) as e:  # (the parser's own bound checks)
            raise Refused(str(e)[:200]) from None
        return scn.events[-1], table

    def applied_event(self, table: dict, *, live: bool) -> None:
        self.applied.append(table)
        self.dirty = self.dirty or live

    def scripted(self, ev) -> Optional[str]:
        """Before a scripted event is applied: None if it may be (and it is recorded), else the
        checker's message (after live steering made it senseless: a freeze of a robot killed
        from the page)."""
        table = _event_table(ev)
        if self.dirty:
            try:
                self.check(table)
            except Refused as e:
                return str(e)
        self.applied_event(table, live=False)
        return None
