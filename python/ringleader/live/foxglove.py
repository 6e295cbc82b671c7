"""``--foxglove [HOST:]PORT``: the live run served to Foxglove through its WebSocket protocol
(``foxglove-sdk`` from PyPI, its own server thread; nothing fetched: docs/live.md "Foxglove").

The same frames as the live page (live.feed: what the observer holds, built in the orchestrator's
loop), turned into messages on run.mcap's topics and schemas (report/mcap.py), so that a layout
made for the file works live: ``/robots`` (foxglove.PosesInFrame), ``/tf``
(foxglove.FrameTransforms: each robot's frame ``robot-<id>`` where it is), ``/robots/scene``
(foxglove.SceneUpdate: a sphere and its id per robot locked to its frame, status in the
metadata; every frame, so a client that joins late has them), ``/leader``
(foxglove.PoseInFrame), ``/obstacles`` (foxglove.SceneUpdate, every second), ``/events``
(foxglove.Log), ``/formation_error`` (ringleader.FormationError) and ``/links`` (the measured
per-link figures, live.links, JSON without a schema). Log time: mission time in ns, as in
run.mcap. A channel's messages are built only while a Foxglove client subscribes to it.
"""

from __future__ import annotations

import json
import time
from typing import Any, Optional

__all__ = ["FoxgloveBridge", "start_foxglove"]

LINKS_SCHEMA = {"type": "object", "properties": {
    "t": {"type": "number", "description": "mission time, s"},
    "window_s": {"type": "number", "description": "wall seconds the figures are measured over"},
    "links": {"type": "array", "items": {"type": "object", "properties": {
        "from": {"type": "integer"}, "to": {"type": "integer"},
        "got": {"type": "integer", "description": "states of 'from' that 'to' accepted"},
        "said": {"type": "integer", "description": "states 'from' said"},
        "delivery": {"type": ["number", "null"], "description": "got / said"}}}}}}
OBSTACLES_EVERY_S = 1.0  # wall seconds between two /obstacles messages (a client joins any time)


def start_foxglove(listen: str, scn) -> "FoxgloveBridge":
    """Start the server on ``listen`` (``[HOST:]PORT``); ValueError naming ``--foxglove`` when the
    address is bad, the port taken, or the foxglove-sdk package missing."""
    from .server import parse_listen

    host, port = parse_listen(listen, "--foxglove")
    try:
        import foxglove
    except ImportError:
        raise ValueError("--foxglove: needs the foxglove-sdk package "
                         "(pip install foxglove-sdk)") from None
    return FoxgloveBridge(foxglove, host, port, scn)


class FoxgloveBridge:
    def __init__(self, foxglove, host: str, port: int, scn) -> None:
        from ..report.mcap import SCHEMAS, TOPICS

        self._fg = foxglove
        self.ctx = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=f"ringleader: {scn.name}", host=host,
                                                port=port, context=self.ctx)
        except Exception as e:  # noqa: BLE001 - (a RuntimeError from the SDK: port taken, ...)
            from .server import ListenError

            raise ListenError(f"--foxglove: cannot listen on {host}:{port}: {e}") from None
        self.host = host
        self.port = self.server.port
        self.ch = {}
        for topic in ("/robots", "/tf", "/robots/scene", "/leader", "/obstacles", "/events",
                      "/formation_error"):
            name = TOPICS[topic]
            schema = foxglove.Schema(name=name, encoding="jsonschema",
                                     data=json.dumps(SCHEMAS[name]).encode())
            self.ch[topic] = foxglove.Channel(topic, schema=schema, message_encoding="json",
                                              context=self.ctx,
                                              metadata={"scenario": scn.name})
        self.ch["/links"] = foxglove.Channel(
            "/links", schema=foxglove.Schema(name="ringleader.LinkDelivery",
                                             encoding="jsonschema",
                                             data=json.dumps(LINKS_SCHEMA).encode()),
            message_encoding="json", context=self.ctx, metadata={"scenario": scn.name})
        self._obstacles = None
        ra = scn.avoidance.ra if scn.avoidance else None
        self._obstacle_args = (list(scn.obstacles), ra)  # (a polygon drawn as one, as run.mcap)
        self._next_obstacles = 0.0
        self._events = 0
        self.messages = 0

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def _log(self, topic: str, ns: int, msg: Any) -> None:
        self.ch[topic].log(json.dumps(msg, separators=(",", ":"), allow_nan=False).encode(),
                           log_time=ns)
        self.messages += 1

    def publish(self, frame: dict) -> None:
        """A live frame (live.feed.LiveFeed.frame) as Foxglove messages; never raises."""
        try:
            self._publish(frame)
        except (ValueError, TypeError, KeyError, IndexError, OverflowError):
            pass  # (a value that is not finite: that message is skipped, not the run)

    def _publish(self, frame: dict) -> None:
        from ..report.mcap import (_entity, _event_text, _obstacles_update, _pose, _stamp,
                                   mission_ns)

        t = frame.get("t")
        if t is None or t < 0:
            return
        ns = mission_ns(t)
        ch = self.ch
        now = time.time()
        if now >= self._next_obstacles and ch["/obstacles"].has_sinks():
            self._next_obstacles = now + OBSTACLES_EVERY_S
            if self._obstacles is None:
                self._obstacles = _obstacles_update(*self._obstacle_args)
            self._log("/obstacles", ns, self._obstacles)
        robots = [r for r in frame.get("robots", []) if r[5] != "gone"]
        if ch["/robots"].has_sinks():
            self._log("/robots", ns, {"timestamp": _stamp(ns), "frame_id": "world",
                                      "poses": [_pose(r[1], r[2], *r[7:8]) for r in robots]})
        if ch["/tf"].has_sinks():
            self._log("/tf", ns, {"transforms": [
                {"timestamp": _stamp(ns), "parent_frame_id": "world",
                 "child_frame_id": f"robot-{r[0]}",
                 "translation": {"x": r[1], "y": r[2], "z": 0.0},
                 "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}} for r in robots]})
        if ch["/robots/scene"].has_sinks():
            from ..report.mcap import ROBOT_DIAMETER, _color

            d = ROBOT_DIAMETER
            ents = []
            for rid, _x, _y, _lx, _ly, status, _inc, *_theta in robots:
                c = _color(rid, status == "frozen")
                ents.append(_entity(
                    f"robot-{rid}", ns, frame_id=f"robot-{rid}", frame_locked=True,
                    metadata=[{"key": "status", "value": status}],
                    spheres=[{"pose": _pose(0.0, 0.0), "size": {"x": d, "y": d, "z": d},
                              "color": c}],
                    texts=[{"pose": _pose(0.0, d), "billboard": True, "font_size": 14.0,
                            "scale_invariant": True, "color": c, "text": str(rid)}]))
            gone = [{"timestamp": _stamp(ns), "type": 0, "id": f"robot-{r[0]}"}
                    for r in frame.get("robots", []) if r[5] == "gone"]
            self._log("/robots/scene", ns, {"deletions": gone, "entities": ents})
        lead = frame.get("leader")
        if lead is not None and ch["/leader"].has_sinks():
            self._log("/leader", ns, {"timestamp": _stamp(ns), "frame_id": "world",
                                      "pose": _pose(lead[0], lead[1])})
        if ch["/formation_error"].has_sinks():
            self._log("/formation_error", ns, {"t": t, "error": frame.get("error"),
                                               "robots": len(robots)})
        n, evs = frame.get("n_events", 0), frame.get("events", [])
        new = evs[max(0, len(evs) - (n - self._events)):] if n > self._events else []
        self._events = n
        for e in new:
            ens = mission_ns(float(e.get("t", 0.0)))
            self._log("/events", ens, {"timestamp": _stamp(ens), "level": 3 if e.get("action") in
                                       ("kill", "stop", "restart", "partition") else 2,
                                       "message": _event_text(e), "name": "ringleader",
                                       "file": "", "line": 0})
        links = frame.get("links")
        if links is not None and ch["/links"].has_sinks():
            self._log("/links", ns, {"t": t, "window_s": links.get("window_s"),
                                     "links": [{"from": j, "to": i, "got": g, "said": s,
                                                "delivery": (g / s) if s else None}
                                               for j, i, g, s, _span in links.get("cells", [])]})

    def stop(self) -> None:
        try:
            self.server.stop()
        except Exception:  # noqa: BLE001 - already stopped
            pass


class Tee:
    """The orchestrator's ``live``: the page's server (or None) and the Foxglove bridge (or None)
    as one: the page's requests; every frame to both."""

    def __init__(self, page: Optional[Any], bridge: Optional[FoxgloveBridge]) -> None:
        self.page, self.bridge = page, bridge

    def take_requests(self) -> list:
        return self.page.take_requests() if self.page is not None else []

    def publish(self, frame: dict) -> None:
        if self.bridge is not None:
            self.bridge.publish(frame)
        if self.page is not None:
            self.page.publish(frame)

    def stop(self) -> None:
        for s in (self.page, self.bridge):
            if s is not None:
                s.stop()
