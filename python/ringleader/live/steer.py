"""Steering from the page: an action the user asks for becomes an event of the scenario's own
kind, checked by the scenario checker itself (docs/live.md, "Steering").

The check is the one a scenario file gets: the scenario's document with the events done so far
and the asked-for one appended is validated again by :func:`parse_scenario`, so that "freeze
robot 3" after a kill of robot 3 is refused with the very message the file would have got
("cannot freeze robot 3 at t = 12.5: it was killed"), and the event it yields is the
:class:`EventCfg` a scripted one would be (an ``impair`` with its spec, a ``partition`` with its
groups). It is then added to the orchestrator's timeline (``events.Timeline.add``: refused if it
would make a scripted event still to come impossible, a kill of a robot the file freezes later),
and the orchestrator applies it from there exactly as a scripted one.
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from typing import Any

from ..scenario.errors import ScenarioError
from ..scenario.parse import ACTIONS, NO_BURST, ROBOT_ACTIONS, parse_scenario

__all__ = ["LiveChecker", "Refused", "request_table", "steer"]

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
    """Makes a page's request an event: its values and what it does to the robots checked as a
    scenario file's events are (the document with the events done so far and this one appended,
    validated again by :func:`parse_scenario`), giving the :class:`EventCfg` a scripted event
    would be."""

    def __init__(self, scn) -> None:
        with open(scn.path, "rb") as f:
            self._doc = tomllib.load(f)
        self._path = scn.path

    def check(self, table: dict, done=()):
        """(the EventCfg of ``table``, the table) if it makes sense after the events ``done``
        (EventCfg, in the order applied), else :class:`Refused` with the checker's message."""
        applied = [_event_table(e) for e in done]
        t_last = max((e["t"] for e in applied), default=0.0)
        table = dict(table, t=max(float(table["t"]), t_last))
        doc = copy.copy(self._doc)
        doc["events"] = [*applied, table]
        try:
            scn = parse_scenario(doc, self._path)
        except ScenarioError as e:
            raise Refused(_message(e)) from None
        except (ValueError, TypeError, OverflowError) as e:  # (the parser's own bound checks)
            raise Refused(str(e)[:200]) from None
        return scn.events[-1], table


def _message(e: ScenarioError) -> str:
    """The checker's message; with the key it names when that is not just the robot
    ("loss: must be a probability in [0, 1], got 1.5")."""
    key = re.sub(r"^events?(\[\d+\])?\.?", "", e.key)
    return e.message if key in ("", "robot") else f"{key}: {e.message}"


def steer(checker: LiveChecker, timeline, req: dict, t: float, *, alive: list[int],
          ids: list[int], launched: set) -> "object":
    """A page's request at mission time ``t`` made an event and added to ``timeline``
    (events.Timeline: the orchestrator applies it from there as a scripted one); returns it.
    Refused (the scenario checker's message) if it makes no sense after what is done, or if it
    would make an event still to come impossible (Timeline.add); an ``add`` only for an id the
    robots listen for (the scenario's robots and add events: docs/live.md)."""
    table = request_table(req, round(t, 3), alive)
    if table["action"] == "add" and table["robot"] not in ids:
        free = ", ".join(str(r) for r in ids if r not in launched) or "none"
        raise Refused(f"cannot add robot {table['robot']}: the robots listen for the ids of the "
                      f"scenario's robots and add events only (free: {free})")
    ev, _table = checker.check(table, list(timeline.done))
    try:
        timeline.add(ev, now=ev.t)
    except ScenarioError as e:
        raise Refused(_message(e)) from None
    return ev
