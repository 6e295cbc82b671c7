"""What the page shows of a running swarm, taken from the orchestrator's observer only
(docs/live.md, "What the page shows"): a frame is built in the orchestrator's own loop from what
its observer already keeps (each robot's latest accepted message, the processes it started, the
events it applied), so the page reads no robot and sends nothing on the swarm's keys.
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any, Optional

import numpy as np

from ..transport.codec import STATUS_FROZEN, STATUS_JOINING, STATUS_LEAVING

__all__ = ["LiveFeed", "STATUSES", "scene_info"]

STATUSES = ("active", "frozen", "hung", "joining", "leaving", "gone")
WINDOW_S = 1.0  # wall seconds over which the observer's reception and the speed are measured


def scene_info(scn, ids, *, mode: str, speed: float, control_period: float) -> dict[str, Any]:
    """The page's fixed facts of a run: name, duration, obstacles, robot ids and start
    positions. An obstacle (scenario units): ``center``, ``half_size`` (a rectangle's, or a
    polygon's bounding box), ``ellipse`` (semi-axes of the minimum ellipse: Lemma 2's, or the
    polygon's), ``active`` (the active region's, with r_a > 0); a polygon's also ``polygon``
    (its vertices in order), ``ellipse_center`` and ``angle`` (rad) of its ellipse
    (report.metrics.obstacle_shapes, as run.mcap draws them)."""
    from ..report.metrics import obstacle_shapes

    ra = scn.avoidance.ra if scn.avoidance else None
    obstacles = [_obstacle(ob, ra) for ob in obstacle_shapes(scn.obstacles)]
    return {"type": "hello", "mode": mode, "name": scn.name, "t_end": scn.run.t_end,
            "speed_set": speed, "control_period": control_period, "ids": sorted(ids),
            "starts": {str(r.id): list(r.position) for r in scn.robots},
            "obstacles": obstacles, "has_leader": scn.leader is not None,
            "fixed_leader": bool(scn.leader is not None and getattr(scn.leader, "fixed", False))}


def _obstacle(ob, ra) -> dict[str, Any]:
    cx, cy, a, b, ang = ob.ellipse_at(1.0)
    d: dict[str, Any] = {"center": list(ob.center), "half_size": list(ob.half_size),
                         "ellipse": [a, b]}
    if ra is not None and ra > 0:
        d["active"] = list(ob.ellipse_at(1.0 + float(ra) ** 2)[2:4])
    if ob.polygon is not None:
        d.update(polygon=np.asarray(ob.polygon, dtype=float).tolist(), ellipse_center=[cx, cy],
                 angle=ang)
    return d


def _finite(v: float):
    return v if math.isfinite(v) else None


class LiveFeed:
    """Builds the page's frames from an :class:`~ringleader.swarm.orchestrator.Orchestrator`
    (read only: ``log.last``, ``log.count``, ``agents``, ``dead_agents``, ``launched``,
    ``event_log``, ``model.default``, ``mission_time()``, ``unicycle``)."""

    def __init__(self, orc) -> None:
        self.orc = orc
        self._counts: deque = deque()  # (wall, mission t, {rid: messages observed})
        self._groups = None
        self._oneway = False
        self._events_seen = 0
        from .links import LinkMeter

        self.links = LinkMeter(orc)  # per-link delivery, measured by the robots (links.py)
        self._links_seen = -1
        self._links_next = 0.0
        self._set_key = None
        self._set: list = []

    def _partition(self) -> None:
        ev = self.orc.event_log
        for e in ev[self._events_seen:]:
            if e["action"] == "partition":
                self._groups = e.get("groups")
                self._oneway = bool(e.get("oneway", False))
            elif e["action"] == "heal":
                self._groups, self._oneway = None, False
        self._events_seen = len(ev)

    def _link_loss(self) -> list:
        """[[j, i, loss], ...] for every link whose loss is set apart from the default (a
        ``[[network.links]]`` entry, an ``impair`` with from/to), recomputed when the model
        changes."""
        m = self.orc.model
        ids = sorted(self.orc.ids)
        key = (len(m.overrides), id(m.default), tuple(ids))
        if key != self._set_key:
            self._set_key = key
            d = float(m.default.loss or 0.0)
            self._set = []
            for i in ids if m.overrides else ():
                for (j, _), sp in sorted(m.config_for(i, ids).links.items()):
                    if float(sp.loss) != d:
                        self._set.append([j, i, float(sp.loss)])
        return self._set

    def _links_message(self, now: float, t: float) -> Optional[dict[str, Any]]:
        """The measured link figures (``links.LinkMeter.cells``), when new reports came in,
        at most every LINKS_PERIOD_S (the server sends each page the newest one)."""
        from .links import LINKS_PERIOD_S, LINKS_WINDOW_S

        self.links.drain(now)
        if self.links.version == self._links_seen or now < self._links_next:
            return None
        self._links_seen = self.links.version
        self._links_next = now + LINKS_PERIOD_S
        return {"type": "links", "t": _finite(t) if t > -math.inf else None,
                "window_s": LINKS_WINDOW_S, "cells": self.links.cells(now),
                "loss_set": self._link_loss()}

    def frame(self) -> dict[str, Any]:
        """The page's frame now. ``robots``: per robot with a message, [id, x, y, leader copy x,
        leader copy y, status, incarnation], in a unicycle mission with theta (rad) after them
        and x, y its axle centre (report.trajectory.unicycle_rows of the message's look-ahead
        point, theta and lookahead: where trajectory.csv will have it), else the point mass's
        position as it said it. e(t) is of those positions, as metrics.json's."""
        from ..report.metrics import formation_shape
        from ..report.trajectory import unicycle_rows

        orc = self.orc
        now = time.time()
        t = orc.mission_time()
        timeout = orc.net.silent_timeout
        last = orc.log.last
        counts = dict(orc.log.count)
        self._counts.append((now, t, counts))
        while len(self._counts) > 2 and now - self._counts[1][0] >= WINDOW_S:
            self._counts.popleft()
        w0, t0, c0 = self._counts[0]
        dwall = now - w0
        per_s = orc.speed / orc.net.control_period  # messages a robot says per wall second
        robots, heard = [], {}
        kept = []  # (rid, status, row) of every robot with a message
        for rid in sorted(orc.launched):
            a = orc.agents.get(rid)
            row = last.get(rid)
            if a is None:
                status = "gone"
            elif a.stopped:
                status = "hung"
            elif row is None:
                status = "joining"
            elif t - row[0] > timeout:
                status = "hung"  # silent for longer than the robots wait before forgetting it
            else:
                s = int(row[5])
                status = ("frozen" if s == STATUS_FROZEN else "leaving" if s == STATUS_LEAVING
                          else "joining" if s == STATUS_JOINING else "active")
            if row is not None:
                kept.append((rid, status, row))
        xy = [(row[1], row[2]) for _, _, row in kept]  # a point mass: where it is
        headings: list = []
        if kept and getattr(orc, "unicycle", False):
            # a unicycle's row is its message v2's: the look-ahead point, theta, lookahead;
            # drawn at its axle centre with its heading, as trajectory.csv has it (U2)
            axle, poses = unicycle_rows([row for _, _, row in kept])
            xy = [(float(x), float(y)) for x, y in axle[:, 1:3]]
            headings = [float(th) for th in poses[:, 1]]
        ids, pos, st, lead = [], [], [], []
        for k, (rid, status, row) in enumerate(kept):
            x, y = xy[k]
            r = [rid, x, y, row[6], row[7], status, int(row[10])]
            if headings:
                r.append(headings[k])  # theta (rad), unicycles only
            robots.append(r)
            if dwall > 0.2:
                heard[rid] = round(min(1.5, (counts.get(rid, 0) - c0.get(rid, 0))
                                       / (per_s * dwall)), 3)
            if status in ("active", "frozen"):
                ids.append(rid)
                pos.append((x, y))
                st.append(0 if status == "active" else 1)
                if status == "active":
                    lead.append((row[6], row[7]))
        leader = None
        err = None
        if lead:
            c = np.mean(np.array(lead), axis=0)
            leader = [float(c[0]), float(c[1])]
            if len(ids) >= 2:
                sh = formation_shape(np.array([0] + ids), np.vstack([c, np.array(pos)]),
                                     np.array([0] + st, dtype=np.int8), True)
                err = _finite(float(sh.error))
        alive = [r for r in heard if orc.agents.get(r) is not None]
        delivery = (round(sum(min(1.0, heard[r]) for r in alive) / len(alive), 4)
                    if alive else None)
        self._partition()
        d = orc.model.default
        evs = orc.event_log
        links = self._links_message(now, t)
        out = {"type": "frame", "t": _finite(t) if t > -math.inf else None, "wall": now,
                "speed": round((t - t0) / dwall, 3) if dwall > 0.2 and t0 > -math.inf else None,
                "speed_set": orc.speed, "robots": robots, "leader": leader, "error": err,
                "delivery": delivery, "heard": {str(k): v for k, v in heard.items()},
                "net": {"groups": self._groups, "oneway": self._oneway,
                        "loss": float(d.loss or 0.0), "latency": float(d.latency or 0.0)},
                "events": evs[-200:], "n_events": len(evs),
                "refused": getattr(orc, "live_refused", [])[-20:],
                "add_ids": [r for r in orc.ids if r not in orc.launched]}
        if links is not None:
            out["links"] = links  # (the server keeps it apart: every page gets the newest)
        return out
