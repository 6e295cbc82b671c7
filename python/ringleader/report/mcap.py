"""``run.mcap``: a run as an MCAP file that Foxglove opens as it is (docs/live.md, "MCAP").

Written by every ``ringleader simulate`` and ``ringleader swarm`` run beside trajectory.csv, from
the same trajectory (the same samples, so the two agree row for row), with JSON messages under
Foxglove's schema names (``foxglove.PosesInFrame``, ``foxglove.SceneUpdate``, ``foxglove.Log``,
...) and two schemas of our own for the numbers Foxglove has no schema for. Channels (topics):

==========================  ===========================  ======================================
topic                       schema                       messages
==========================  ===========================  ======================================
``/robots``                 foxglove.PosesInFrame        one per sample with a robot (ids >= 1,
                                                         in increasing id order, heading = v;
                                                         a unicycle's: its theta)
``/tf``                     foxglove.FrameTransforms     one per sample with a robot: frame
                                                         ``robot-<id>`` of each robot at its
                                                         position (no rotation), in ``world``
``/robots/scene``           foxglove.SceneUpdate         when the robots or a status change, and
                                                         in the first sample of every mission
                                                         second: a sphere and its id per robot
                                                         (its colour; grey when frozen), locked
                                                         to its frame, deletions of robots gone
``/leader``                 foxglove.PoseInFrame         one per sample with id 0 (the virtual
                                                         leader, or the fixed centre)
``/obstacles``              foxglove.SceneUpdate         one, at t = 0: each obstacle's
                                                         rectangle (a cube) or polygon (its
                                                         outline, a closed line, and a filled
                                                         fan), minimum ellipse (Lemma 2's, or
                                                         the polygon's) and active region (r_a)
``/events``                 foxglove.Log                 one per event applied (faults, steering
                                                         from the page: ``source`` in the text)
``/formation_error``        ringleader.FormationError    one per sample: e(t) (nondimensional;
                                                         null where undefined), after the
                                                         samples' messages (see below)
``/network``                ringleader.NetworkStats      one at the end, if the run had a network
                                                         (network.json's summary figures)
==========================  ===========================  ======================================

Time: mission time in nanoseconds from the mission's start (log and publish time alike), so that
a ``simulate`` run and a ``swarm`` run of one scenario line up; positions in the scenario's
(nondimensional) units, z = 0, frame ``world``. The numbers of the per-sample messages are
trajectory.csv's: ten significant digits (``%.10g``), so the two files agree number for number.

In the file, each sample's messages come in time order (events, /robots, /tf, /robots/scene,
/leader); then /formation_error's, one per sample in time order, then the events after the last
sample and /network. e(t) is written once the run is over: metrics.json's e(t) of the whole
trajectory (``formation_error_series``), computed once per run instead of a second time, part by
part, by the process that streams run.mcap (docs/live.md, "MCAP"). A reader sorts the messages
by log time, as for any MCAP file whose chunks overlap in time.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from typing import Any, Iterable, Optional

import numpy as np

from ..results import FROZEN, LEADER_ID, Trajectory
from .files import atomic_path, finite_json

__all__ = ["McapStream", "TOPICS", "SCHEMAS", "write_mcap", "mission_ns"]

FRAME = "world"
#: /robots/scene is written again at least once per this much mission time (ns), besides when a
#: robot comes, goes or changes status: a player that seeks shows a topic's latest message
#: before the new time, and that message holds every robot there (docs/live.md, "MCAP").
SCENE_PERIOD_NS = 1_000_000_000
ROBOT_DIAMETER = 0.4  # drawn size of a robot in Foxglove's 3D panel (scenario units)

# JSON schemas: the fields we write, under Foxglove's names (its panels go by the schema name and
# read the fields; the schemas are descriptions, written here for what we fill in).
_TIME = {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
                                          "nsec": {"type": "integer", "minimum": 0}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_ARR = {"type": "array", "items": {"type": "object"}}
_ENTITY = {"type": "object", "properties": {
    "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
    "lifetime": _TIME, "frame_locked": {"type": "boolean"},
    "metadata": {"type": "array", "items": {"type": "object", "properties": {
        "key": {"type": "string"}, "value": {"type": "string"}}}},
    "arrows": _ARR, "cubes": _ARR, "spheres": _ARR, "cylinders": _ARR, "lines": _ARR,
    "triangles": _ARR, "texts": _ARR, "models": _ARR}}

SCHEMAS: dict[str, dict] = {
    "foxglove.FrameTransforms": {"type": "object", "properties": {
        "transforms": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": _TIME, "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"}, "translation": _VEC3,
            "rotation": _QUAT}}}}},
    "foxglove.PosesInFrame": {"type": "object", "properties": {
        "timestamp": _TIME, "frame_id": {"type": "string"},
        "poses": {"type": "array", "items": _POSE}}},
    "foxglove.PoseInFrame": {"type": "object", "properties": {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}},
    "foxglove.SceneUpdate": {"type": "object", "properties": {
        "deletions": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": _TIME, "type": {"type": "integer"}, "id": {"type": "string"}}}},
        "entities": {"type": "array", "items": _ENTITY}}},
    "foxglove.Log": {"type": "object", "properties": {
        "timestamp": _TIME, "level": {"type": "integer", "minimum": 0, "maximum": 5},
        "message": {"type": "string"}, "name": {"type": "string"},
        "file": {"type": "string"}, "line": {"type": "integer"}}},
    "ringleader.FormationError": {"type": "object", "properties": {
        "t": {"type": "number", "description": "mission time, s"},
        "error": {"type": ["number", "null"],
                  "description": "max(side spread, radius spread) of the active robots, "
                  "nondimensional (docs/metrics.md)"},
        "robots": {"type": "integer"}}},
    "ringleader.NetworkStats": {"type": "object", "properties": {
        "delivery_ratio": {"type": ["number", "null"]},
        "offered": {"type": ["integer", "null"]}, "delivered": {"type": ["integer", "null"]},
        "state_age_s": {"type": "object"}, "leader_copy_spread": {"type": "object"},
        "observer_latency_wall_s": {"type": "object"}, "rejected": {"type": "object"}}},
}

TOPICS: dict[str, str] = {  # topic -> schema name
    "/robots": "foxglove.PosesInFrame",
    "/tf": "foxglove.FrameTransforms",
    "/robots/scene": "foxglove.SceneUpdate",
    "/leader": "foxglove.PoseInFrame",
    "/obstacles": "foxglove.SceneUpdate",
    "/events": "foxglove.Log",
    "/formation_error": "ringleader.FormationError",
    "/network": "ringleader.NetworkStats",
}

_NETWORK_KEYS = ("delivery_ratio", "offered", "delivered", "state_age_s", "leader_copy_spread",
                 "observer_latency_wall_s", "rejected")


def mission_ns(t: float) -> int:
    """Mission time (s, >= 0) as the file's nanoseconds."""
    return max(0, int(round(float(t) * 1e9)))


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _pose(x: float, y: float, yaw: float = 0.0) -> dict:
    return {"position": {"x": x, "y": y, "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0),
                            "w": math.cos(yaw / 2.0)}}


def _yaw(vx: float, vy: float) -> float:
    return math.atan2(vy, vx) if vx * vx + vy * vy > 1e-18 else 0.0


def _num(v: Any) -> Any:
    """A finite float, or None (strict JSON)."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _ten(v: float) -> float:
    """``v`` to ten significant digits: trajectory.csv's ``%.10g``, the numbers of every
    per-sample message (the bulk writer's, ``_core.format_messages``; docs/live.md, "MCAP")."""
    return float("%.10g" % v)


def _entity(eid: str, ns: int, **prims) -> dict:
    e = {"timestamp": _stamp(ns), "frame_id": FRAME, "id": eid,
         "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": [],
         "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
         "triangles": [], "texts": [], "models": []}
    e.update(prims)
    return e


def _ellipse_points(cx: float, cy: float, a: float, b: float, angle: float = 0.0,
                    n: int = 48) -> list:
    c, s = math.cos(angle), math.sin(angle)
    out = []
    for k in range(n):
        u, w = a * math.cos(2 * math.pi * k / n), b * math.sin(2 * math.pi * k / n)
        out.append({"x": cx + c * u - s * w, "y": cy + s * u + c * w, "z": 0.0})
    return out


def _obstacles_update(obstacles, ra: Optional[float]) -> dict:
    """One entity per obstacle: a rectangle as a cube, a polygon as its outline (a closed
    LinePrimitive through its vertices, in order) filled by a triangle fan; then its
    minimum-area ellipse and, with ra > 0, its active region (closed lines)."""
    from .metrics import obstacle_shapes

    ents = []
    grey = {"r": 0.55, "g": 0.55, "b": 0.55, "a": 1.0}
    dark = {"r": 0.2, "g": 0.2, "b": 0.2, "a": 1.0}
    for k, ob in enumerate(obstacle_shapes(obstacles)):
        cx, cy, a, b, ang = ob.ellipse_at(1.0)
        lines = []
        cubes, triangles = [], []
        if ob.polygon is not None:
            pts = [{"x": float(x), "y": float(y), "z": 0.0} for x, y in ob.polygon]
            lines.append({"type": 1, "pose": _pose(0.0, 0.0), "thickness": 2.0,
                          "scale_invariant": True, "points": pts, "color": dark, "colors": [],
                          "indices": []})
            fan = [p for j in range(1, len(pts) - 1) for p in (pts[0], pts[j], pts[j + 1])]
            triangles.append({"pose": _pose(0.0, 0.0), "points": fan, "color": grey,
                              "colors": [], "indices": []})
        else:
            (bx, by), (v1, v2) = ob.center, ob.half_size
            cubes.append({"pose": _pose(bx, by), "size": {"x": 2 * v1, "y": 2 * v2, "z": 0.2},
                          "color": grey})
        lines.append({"type": 1, "pose": _pose(0.0, 0.0), "thickness": 2.0,
                      "scale_invariant": True, "points": _ellipse_points(cx, cy, a, b, ang),
                      "color": dark, "colors": [], "indices": []})
        meta = [{"key": "ellipse_semi_axes", "value": f"{a:g}, {b:g}"}]
        if ob.polygon is not None:
            meta.append({"key": "ellipse_angle_rad", "value": f"{ang:g}"})
        if ra is not None and ra > 0:
            _, _, a2, b2, _ = ob.ellipse_at(1.0 + float(ra) ** 2)
            lines.append({"type": 1, "pose": _pose(0.0, 0.0), "thickness": 1.0,
                          "scale_invariant": True,
                          "points": _ellipse_points(cx, cy, a2, b2, ang),
                          "color": {"r": 0.2, "g": 0.2, "b": 0.2, "a": 0.5}, "colors": [],
                          "indices": []})
            meta.append({"key": "active_region_semi_axes", "value": f"{a2:g}, {b2:g}"})
        ents.append(_entity(f"obstacle-{k}", 0, metadata=meta, lines=lines, cubes=cubes,
                            triangles=triangles))
    return {"deletions": [], "entities": ents}


_GREY = {"r": 0.5, "g": 0.5, "b": 0.5, "a": 1.0}
_COLORS: dict[int, dict] = {}


def _color(rid: int, frozen: bool) -> dict:
    """plot.png's colour of the robot (grey when frozen)."""
    if frozen:
        return _GREY
    c = _COLORS.get(rid)
    if c is None:
        from .draw import robot_hex

        h = robot_hex(rid)
        r, g, b = (int(h[k:k + 2], 16) / 255.0 for k in (1, 3, 5))
        c = _COLORS[rid] = {"r": r, "g": g, "b": b, "a": 1.0}
    return c


# The per-robot messages, formatted directly (the bulk of the file: ~5x faster than building
# dicts for json.dumps; a test decodes them with json.loads). Positions are finite: the
# trajectory holds only what the observer or the stepper accepted.
_POSE_FMT = ('{"position":{"x":%r,"y":%r,"z":0.0},'
             '"orientation":{"x":0.0,"y":0.0,"z":%r,"w":%r}}')
_ROBOT_FMT = ('{"timestamp":%(ts)s,"frame_id":"robot-%(id)d","id":"robot-%(id)d",'
              '"lifetime":{"sec":0,"nsec":0},"frame_locked":true,'
              '"metadata":[{"key":"status","value":"%(status)s"}],"arrows":[],"cubes":[],'
              '"spheres":[{"pose":%(pose)s,"size":{"x":%(d)r,"y":%(d)r,"z":%(d)r},'
              '"color":%(color)s}],"cylinders":[],"lines":[],"triangles":[],'
              '"texts":[{"pose":%(tpose)s,"billboard":true,"font_size":14.0,'
              '"scale_invariant":true,"color":%(color)s,"text":"%(id)d"}],"models":[]}')
# A robot's frame in /tf: where it is, not turned (its heading is /robots'), so that its id
# stays above its sphere whichever way it goes.
_TF_FMT = ('{"timestamp":%(ts)s,"parent_frame_id":"world","child_frame_id":"robot-%(id)d",'
           '"translation":{"x":%(x)r,"y":%(y)r,"z":0.0},'
           '"rotation":{"x":0.0,"y":0.0,"z":0.0,"w":1.0}}')


_COLOR_JSON: dict = {}


def _color_json(rid: int, frozen: bool) -> str:
    c = _COLOR_JSON.get((rid, frozen))
    if c is None:
        c = _COLOR_JSON[(rid, frozen)] = json.dumps(_color(rid, frozen), separators=(",", ":"))
    return c


def _event_text(e: dict) -> str:
    parts = [str(e.get("action", "?"))]
    if e.get("robot"):
        parts.append(f"robot {e['robot']}")
    if e.get("position") is not None:
        p = e["position"]
        parts.append(f"at ({float(p[0]):g}, {float(p[1]):g})")
    if e.get("groups"):
        parts.append("groups " + " | ".join(",".join(str(i) for i in g) for g in e["groups"]))
    if e.get("source"):
        parts.append(f"(source {e['source']})")
    return " ".join(parts)


@contextlib.contextmanager
def _swapped(module, name: str, value):
    """``module.name`` is ``value`` inside the block (left as it is when ``value`` is None)."""
    old = getattr(module, name)
    if value is not None:
        setattr(module, name, value)
    try:
        yield
    finally:
        setattr(module, name, old)


def _write_mcap_package(path: str | os.PathLike, traj: Trajectory, *, scenario_name: str,
                        obstacles: Iterable = (), ra: Optional[float] = None,
                        events: Iterable[dict] = (), network: Optional[dict] = None,
                        has_leader: Optional[bool] = None,
                        error_series: Optional[tuple] = None) -> dict[str, int]:
    """The writer before :func:`_write_mcap_bulk`, kept as the reference it is checked and
    timed against (``write_mcap(..., writer="package")``): each message built in Python (dicts
    and ``json.dumps`` for the leader, e(t) and events) and handed to the ``mcap`` package's
    ``Writer`` one by one. Its chunks are compressed at mcap_writer's zstd level (the package
    calls ``zstandard.compress(chunk)``, at zstd's default level: that name is pointed at
    :func:`.mcap_writer.zstd_compress` while this runs), so that the two files can be compared
    byte for byte."""
    import mcap.writer as package_writer
    from mcap.writer import CompressionType, Writer

    from .mcap_writer import zstd_compress

    from .metrics import formation_error_series

    obstacles = list(obstacles)
    counts = {t: 0 for t in TOPICS}
    zstd = package_writer.zstandard

    class _AtOurLevel:  # (the package's one call: zstandard.compress(chunk_data))
        compress = staticmethod(zstd_compress)

    with atomic_path(path) as tmp, open(tmp, "wb") as f, _swapped(package_writer, "zstandard",
                                                                  _AtOurLevel if zstd else None):
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="ringleader")
        sid = {name: w.register_schema(name=name, encoding="jsonschema",
                                       data=json.dumps(s).encode())
               for name, s in SCHEMAS.items()}
        cid = {topic: w.register_channel(topic=topic, message_encoding="json",
                                         schema_id=sid[name],
                                         metadata={"scenario": scenario_name})
               for topic, name in TOPICS.items()}

        def put_raw(topic: str, ns: int, text: str) -> None:
            w.add_message(cid[topic], log_time=ns, publish_time=ns, data=text.encode(),
                          sequence=counts[topic])
            counts[topic] += 1

        def put(topic: str, ns: int, msg: dict) -> None:
            put_raw(topic, ns, json.dumps(msg, separators=(",", ":"), allow_nan=False))

        put("/obstacles", 0, _obstacles_update(obstacles, ra))
        # events interleaved in time order with the samples (MCAP readers sort anyway; in order
        # is cheaper for them)
        evs = sorted((dict(e) for e in events), key=lambda e: float(e.get("t", 0.0)))
        ei = 0
        times, err = (error_series if error_series is not None
                      else formation_error_series(traj, has_leader))
        n_robots: list[int] = []  # per sample, for /formation_error
        shown: set = set()
        scene_key: Optional[list] = None  # (id, frozen) of each robot at the last scene
        scene_sec = -1  # the mission second of the last scene
        origin = _POSE_FMT % (0.0, 0.0, 0.0, 1.0)
        above = _POSE_FMT % (0.0, ROBOT_DIAMETER, 0.0, 1.0)
        theta = _headings(traj)
        for k, (t, ids, pos, vel, st) in enumerate(traj.samples()):
            ns = mission_ns(t)
            th = None if theta is None else theta[int(traj._starts[k]):int(traj._starts[k + 1])]
            while ei < len(evs) and float(evs[ei].get("t", 0.0)) <= t:
                e = evs[ei]
                ens = mission_ns(float(e.get("t", 0.0)))
                put("/events", ens, {"timestamp": _stamp(ens), "level": 3 if e.get("action") in
                                     ("kill", "stop", "restart", "partition") else 2,
                                     "message": _event_text(e), "name": "ringleader",
                                     "file": "", "line": 0})
                ei += 1
            robots = ids >= 1
            if robots.any():
                st_json = json.dumps(_stamp(ns))
                poses, tfs, ents, now, key = [], [], [], set(), []
                yaws = None if th is None else th[robots].tolist()
                for j, (rid, p, v, s) in enumerate(zip(ids[robots].tolist(), pos[robots].tolist(),
                                                       vel[robots].tolist(), st[robots].tolist())):
                    x, y = _ten(p[0]), _ten(p[1])
                    yaw = _yaw(v[0], v[1]) if yaws is None else yaws[j]
                    poses.append(_POSE_FMT % (x, y, _ten(math.sin(yaw / 2.0)),
                                              _ten(math.cos(yaw / 2.0))))
                    tfs.append(_TF_FMT % {"ts": st_json, "id": rid, "x": x, "y": y})
                    now.add(rid)
                    frozen = s == FROZEN
                    key.append((rid, frozen))
                    ents.append(_ROBOT_FMT % {
                        "ts": st_json, "id": rid, "status": "frozen" if frozen else "active",
                        "pose": origin, "d": ROBOT_DIAMETER, "color": _color_json(rid, frozen),
                        "tpose": above})
                gone = sorted(shown - now)
                shown = now
                put_raw("/robots", ns, '{"timestamp":%s,"frame_id":"%s","poses":[%s]}'
                        % (st_json, FRAME, ",".join(poses)))
                put_raw("/tf", ns, '{"transforms":[%s]}' % ",".join(tfs))
                if key != scene_key or ns // SCENE_PERIOD_NS != scene_sec:
                    scene_key, scene_sec = key, ns // SCENE_PERIOD_NS
                    dels = ",".join('{"timestamp":%s,"type":0,"id":"robot-%d"}' % (st_json, r)
                                    for r in gone)
                    put_raw("/robots/scene", ns, '{"deletions":[%s],"entities":[%s]}'
                            % (dels, ",".join(ents)))
            lead = np.flatnonzero(ids == LEADER_ID)
            if lead.size:
                j = int(lead[0])
                pose = _pose(_ten(pos[j, 0]), _ten(pos[j, 1]),
                             _yaw(float(vel[j, 0]), float(vel[j, 1])))
                q = pose["orientation"]
                q["z"], q["w"] = _ten(q["z"]), _ten(q["w"])
                put("/leader", ns, {"timestamp": _stamp(ns), "frame_id": FRAME, "pose": pose})
            n_robots.append(int(robots.sum()))
        for k, t in enumerate(times.tolist()):  # e(t), after the samples
            e = _num(err[k])
            put("/formation_error", mission_ns(t), {"t": _ten(t),
                                                    "error": None if e is None else _ten(e),
                                                    "robots": n_robots[k]})
        t_last = float(times[-1]) if times.size else 0.0
        for e in evs[ei:]:
            ens = mission_ns(float(e.get("t", 0.0)))
            put("/events", ens, {"timestamp": _stamp(ens), "level": 2, "message": _event_text(e),
                                 "name": "ringleader", "file": "", "line": 0})
        if network is not None:
            summary, _n = finite_json({k: network.get(k) for k in _NETWORK_KEYS})
            put("/network", mission_ns(t_last), summary)
        w.finish()
    return counts


# The bulk writer's templates (``_core.format_messages``: "{$k}" a sample's column k, "{@k}" a
# row's): the same text as the package path's (a test compares the bytes of every message), the
# floats to ten significant digits (trajectory.csv's), written as repr writes them.
_STAMP_G = '{"sec": {$0}, "nsec": {$1}}'  # json.dumps(_stamp(ns)), the robots' stamps
_POSE_ROW = ('{"position":{"x":{@0},"y":{@1},"z":0.0},'
             '"orientation":{"x":0.0,"y":0.0,"z":{@2},"w":{@3}}}')
_ROBOTS_HEAD = '{"timestamp":' + _STAMP_G + ',"frame_id":"' + FRAME + '","poses":['
_TF_HEAD = '{"transforms":['
_TF_ROW = ('{"timestamp":' + _STAMP_G + ',"parent_frame_id":"world",'
           '"child_frame_id":"robot-{@4}","translation":{"x":{@0},"y":{@1},"z":0.0},'
           '"rotation":{"x":0.0,"y":0.0,"z":0.0,"w":1.0}}')
_SCENE_HEAD = '{"deletions":[{$2}],"entities":['
_ENTITY_ROW = ('{"timestamp":' + _STAMP_G + ',"frame_id":"robot-{@4}","id":"robot-{@4}",'
               '"lifetime":{"sec":0,"nsec":0},"frame_locked":true,'
               '"metadata":[{"key":"status","value":"{@5}"}],"arrows":[],"cubes":[],'
               '"spheres":[{"pose":' + _POSE_FMT % (0.0, 0.0, 0.0, 1.0) + ',"size":{"x":'
               + repr(ROBOT_DIAMETER) + ',"y":' + repr(ROBOT_DIAMETER) + ',"z":'
               + repr(ROBOT_DIAMETER) + '},'
               '"color":{@6}}],"cylinders":[],"lines":[],"triangles":[],'
               '"texts":[{"pose":' + _POSE_FMT % (0.0, ROBOT_DIAMETER, 0.0, 1.0)
               + ',"billboard":true,'
               '"font_size":14.0,"scale_invariant":true,"color":{@6},"text":"{@4}"}],'
               '"models":[]}')
_STAMP_SPACED_PY = '{"sec": %d, "nsec": %d}'  # the same, for the rare deletions
_DELETION = '{"timestamp":%s,"type":0,"id":"robot-%d"}'
_LEADER_MSG = ('{"timestamp":{"sec":{$0},"nsec":{$1}},"frame_id":"' + FRAME + '","pose":'
               '{"position":{"x":{$2},"y":{$3},"z":0.0},'
               '"orientation":{"x":0.0,"y":0.0,"z":{$4},"w":{$5}}}}')
_ERROR_MSG = '{"t":{$0},"error":{$1},"robots":{$2}}'
# Rows of the trajectory formatted per batch of messages: more than a part of simulate's
# (SINK_SAMPLES = 1000 samples of 5 bodies), so that a part is one batch. 8192 against 4096:
# `ringleader simulate` of Scenario 3 8.8 ms faster, median of 30 interleaved pairs (18 of 30).
_BLOCK_ROWS = 8192


def _joined(msgs: list) -> tuple[bytes, np.ndarray]:
    """A few messages (bytes each) as format_messages gives many: (text, offsets)."""
    return b"".join(msgs), np.r_[0, np.cumsum([len(m) for m in msgs], dtype=np.int64)]


def _headings(traj) -> Optional[np.ndarray]:
    """A unicycle run's headings theta (rad) per row (trajectory.csv's theta column), so that
    its robots are drawn turned as they are, not along their velocity (a robot backing up
    would show theta + pi); None for point masses."""
    pose = getattr(traj, "pose", None)
    return None if pose is None else np.asarray(pose[:, 0], dtype=float)


def _codes(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True)`` for non-negative integer keys: through a table
    of the keys present when they are small (a robot's id times two, plus frozen: a sort per
    batch saved), else np.unique itself."""
    if keys.size == 0 or int(keys.max()) >= 1 << 16:
        return np.unique(keys, return_inverse=True)
    present = np.flatnonzero(np.bincount(keys))
    table = np.zeros(int(present[-1]) + 1, np.int64)
    table[present] = np.arange(present.size)
    return present, table[keys]


def _orientations(vx: np.ndarray, vy: np.ndarray,
                  theta: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
    """(sin(yaw / 2), cos(yaw / 2)) per row, yaw = theta if given (unicycles), else
    atan2(vy, vx) (0 when at rest): the values :func:`_yaw` and ``math.sin``/``math.cos`` give
    row by row (the C library's functions, called by ``_core.yaw_halves``; not NumPy's, whose
    vectorized sin and atan2 may differ in the last bit)."""
    from .. import _core

    vx = np.ascontiguousarray(vx, dtype=np.float64)
    vy = np.ascontiguousarray(vy, dtype=np.float64)
    return _core.yaw_halves(vx, vy, vx * vx + vy * vy > 1e-18,
                            None if theta is None else np.asarray(theta, dtype=np.float64))


def _event_json(e: dict, level: int) -> str:
    ens = mission_ns(float(e.get("t", 0.0)))
    return json.dumps({"timestamp": _stamp(ens), "level": level, "message": _event_text(e),
                       "name": "ringleader", "file": "", "line": 0},
                      separators=(",", ":"), allow_nan=False)


class McapStream:
    """run.mcap written part by part, as a run records its samples (:meth:`add`: consecutive
    parts of one trajectory, in time order; :meth:`add_events` as they are applied), closed by
    :meth:`finish`: the file :func:`write_mcap` writes of the whole trajectory, byte for byte,
    however the samples were cut into parts (a test holds it). ``simulate``'s run.mcap child
    (:class:`~ringleader.report.output.McapWorker`) writes it this way while the run goes on.

    Each channel's messages are formatted in C++ from the trajectory's columns
    (``_core.format_messages``: one call per channel and block of samples, the floats to ten
    significant digits, as ``repr`` writes them: what ``json.dumps`` writes for the float of
    trajectory.csv's text), each block's records and chunks built from those texts by
    :class:`.mcap_writer.ChunkedMcapWriter` (in C++; it compresses a closed chunk on a second
    thread meanwhile). The same messages, in the same order, as :func:`_write_mcap_package`:
    the same file, byte for byte (tests/python/test_mcap.py).

    An event goes before the first sample at or after its time: a part takes the events added
    so far whose time is at most its last sample's (the caller adds an event before the part
    that holds a sample at or after it); the others go at the end (:meth:`finish`). e(t)
    (``/formation_error``) is given to :meth:`finish`, the run's series, and written after the
    samples' messages (the module's docstring)."""

    def __init__(self, f, *, scenario_name: str, obstacles: Iterable = (),
                 ra: Optional[float] = None) -> None:
        from .mcap_writer import ChunkedMcapWriter

        self._counts = {t: 0 for t in TOPICS}
        self._topic_ids = {topic: j + 1 for j, topic in enumerate(TOPICS)}
        self._events: list[dict] = []  # added, not yet written, in time order
        # the last sample with robots so far: its (id, frozen) keys, ids and mission second
        self._prev: Optional[tuple[np.ndarray, np.ndarray, int]] = None
        self._t_last = 0.0
        # per sample added: its time (s), mission ns and robots (ids >= 1), for /formation_error
        self._sample_t: list[np.ndarray] = []
        self._sample_ns: list[np.ndarray] = []
        self._sample_robots: list[np.ndarray] = []
        sid = {name: j + 1 for j, name in enumerate(SCHEMAS)}
        self._w = ChunkedMcapWriter(
            f, schemas=[(name, "jsonschema", json.dumps(s).encode())
                        for name, s in SCHEMAS.items()],
            channels=[(topic, "json", sid[name], {"scenario": scenario_name})
                      for topic, name in TOPICS.items()],
            profile="", library="ringleader", compression="zstd")
        self._put([("/obstacles", [-1], [0],
                    _joined([json.dumps(_obstacles_update(list(obstacles), ra),
                                        separators=(",", ":"), allow_nan=False).encode()]))])

    def add_events(self, events: Iterable[dict]) -> None:
        """Events applied (dicts with ``t``, ``action``, ``robot``, ...), in any order."""
        self._events = sorted(self._events + [dict(e) for e in events],
                              key=lambda e: float(e.get("t", 0.0)))

    def add(self, traj: Trajectory) -> None:
        """The next samples (a trajectory whose first sample comes after the last one added)."""
        from .. import _core

        r = len(traj)
        if r == 0:
            return
        theta = _headings(traj)
        t_rows = traj.t
        starts = traj._starts[:-1]
        n_samples = int(starts.size)
        sample_of_row = np.repeat(np.arange(n_samples), np.diff(traj._starts))
        ts_arr = t_rows[starts]
        self._t_last = float(ts_arr[-1])
        # mission_ns of each: rint rounds half to even, as round does, the same product
        ns_arr = np.maximum(0, np.rint(ts_arr * 1e9)).astype(np.int64)
        sec_arr, nsec_arr = np.divmod(ns_arr, 1_000_000_000)

        # the events up to this part's last sample, each before the first sample at or after it
        n_ev = 0
        while n_ev < len(self._events) and float(self._events[n_ev].get("t", 0.0)) <= ts_arr[-1]:
            n_ev += 1
        evs, self._events = self._events[:n_ev], self._events[n_ev:]
        ev_k = np.searchsorted(ts_arr, [float(e.get("t", 0.0)) for e in evs], "left").tolist()
        ev_msgs = [_event_json(e, 3 if e.get("action") in
                               ("kill", "stop", "restart", "partition") else 2).encode()
                   for e in evs]
        ev_ns = [mission_ns(float(e.get("t", 0.0))) for e in evs]

        # The robots (ids >= 1) of every sample; the samples where /robots/scene is written (the
        # first with robots, those whose robots or statuses differ from the last sample with
        # robots, the first of each mission second) and its deletions there: the robots that
        # were in the last sample with robots and are not in this one (a change between
        # consecutive samples with robots is rare: found with arrays, the deletions then by
        # sets). The last sample with robots of the parts before is carried over.
        rrows = np.flatnonzero(traj.ids >= 1)
        rids_all = traj.ids[rrows]
        ckey_all = rids_all.astype(np.int64) * 2 + (traj.status[rrows] == FROZEN)
        r_first = np.searchsorted(sample_of_row[rrows], np.arange(n_samples + 1), "left")
        n_rob = np.diff(r_first)
        with_robots = np.flatnonzero(n_rob > 0)
        deletions: dict[int, str] = {}
        scene_at = np.zeros(n_samples, dtype=bool)
        if with_robots.size:
            g_n = n_rob[with_robots]
            g_first = r_first[with_robots]
            changed = np.r_[True, g_n[1:] != g_n[:-1]]
            same_n = np.flatnonzero(~changed[1:]) + 1  # groups with the previous group's count
            if same_n.size:
                reps = g_n[same_n]
                here = np.repeat(g_first[same_n], reps) + (
                    np.arange(int(reps.sum())) - np.repeat(np.cumsum(reps) - reps, reps))
                there = here - (g_first[same_n] - g_first[same_n - 1]).repeat(reps)
                diff_rows = ckey_all[here] != ckey_all[there]
                if diff_rows.any():
                    changed[np.repeat(same_n, reps)[diff_rows]] = True
            sec = ns_arr[with_robots] // SCENE_PERIOD_NS
            new_sec = np.r_[True, sec[1:] != sec[:-1]]
            k0 = int(with_robots[0])
            first_ids = rids_all[r_first[k0]:r_first[k0 + 1]]
            if self._prev is not None:
                p_key, p_ids, p_sec = self._prev
                changed[0] = not np.array_equal(p_key, ckey_all[r_first[k0]:r_first[k0 + 1]])
                new_sec[0] = int(sec[0]) != p_sec
                gone = sorted(set(p_ids.tolist()) - set(first_ids.tolist()))
                if changed[0] and gone:
                    st = _STAMP_SPACED_PY % (int(sec_arr[k0]), int(nsec_arr[k0]))
                    deletions[k0] = ",".join(_DELETION % (st, g) for g in gone)
            scene_at[with_robots[changed | new_sec]] = True
            for gi in np.flatnonzero(changed[1:]).tolist():
                k, kp = int(with_robots[gi + 1]), int(with_robots[gi])
                now = set(rids_all[r_first[k]:r_first[k + 1]].tolist())
                gone = sorted(set(rids_all[r_first[kp]:r_first[kp + 1]].tolist()) - now)
                if gone:
                    st = _STAMP_SPACED_PY % (int(sec_arr[k]), int(nsec_arr[k]))
                    deletions[k] = ",".join(_DELETION % (st, g) for g in gone)
            kl = int(with_robots[-1])
            self._prev = (ckey_all[r_first[kl]:r_first[kl + 1]].copy(),
                          rids_all[r_first[kl]:r_first[kl + 1]].copy(), int(sec[-1]))

        def block(k0: int, k1: int) -> list:
            """(topic, order keys, log times, messages) of samples k0 .. k1 - 1 (and their
            events): a sample k's messages are keyed 5k + slot, so that merged by key they come
            in the package path's order (events, robots, tf, scene, leader)."""
            r0 = int(starts[k0]) if k0 < n_samples else r
            r1 = int(starts[k1]) if k1 < n_samples else r
            ids = traj.ids[r0:r1]
            # robots: one C++ call per channel for the block's samples with robots
            a, b = int(r_first[k0]), int(r_first[k1])
            rows = rrows[a:b]
            pos, vel = traj.pos[rows], traj.vel[rows]
            sins, coss = _orientations(vel[:, 0], vel[:, 1],
                                       None if theta is None else theta[rows])
            rids = rids_all[a:b]
            frozen = (traj.status[rows] == FROZEN).astype(np.int64)
            ckey = rids.astype(np.int64) * 2 + frozen
            ukeys, cidx = _codes(ckey)
            colors = [_color_json(int(c) // 2, bool(c % 2)) for c in ukeys.tolist()]
            ks = with_robots[(with_robots >= k0) & (with_robots < k1)]
            # the rows of the block's samples with robots (contiguous: the samples between have
            # none)
            rstarts = np.r_[r_first[ks] - a, b - a] if ks.size else np.zeros(1, np.int64)
            row_cols = [pos[:, 0], pos[:, 1], np.asarray(sins, np.float64),
                        np.asarray(coss, np.float64), rids,
                        (frozen, ["active", "frozen"]), (cidx.reshape(-1), colors)]
            g_sec, g_nsec = sec_arr[ks], nsec_arr[ks]
            robots_msgs = _core.format_messages(
                _ROBOTS_HEAD, _POSE_ROW, "]}", group_columns=[g_sec, g_nsec],
                row_columns=row_cols[:4], row_starts=rstarts)
            tf_msgs = _core.format_messages(
                _TF_HEAD, _TF_ROW, "]}", group_columns=[g_sec, g_nsec],
                row_columns=row_cols[:5], row_starts=rstarts)
            # the scene: at its samples only, of their rows
            sk = np.flatnonzero(scene_at[ks])
            scene_k = ks[sk].tolist()
            lens = np.diff(rstarts)[sk]
            srows = (np.repeat(rstarts[sk], lens)
                     + np.arange(int(lens.sum())) - np.repeat(np.cumsum(lens) - lens, lens))
            dels = [""] + [deletions[k] for k in scene_k if k in deletions]
            del_idx = np.zeros(len(scene_k), np.int64)
            if len(dels) > 1:
                del_idx[np.isin(scene_k, list(deletions))] = np.arange(1, len(dels))
            scene_msgs = _core.format_messages(
                _SCENE_HEAD, _ENTITY_ROW, "]}",
                group_columns=[g_sec[sk], g_nsec[sk], (del_idx, dels)],
                row_columns=[c[srows] if isinstance(c, np.ndarray) else (c[0][srows], c[1])
                             for c in row_cols],
                row_starts=np.r_[0, np.cumsum(lens)])
            # the leader (id 0): at most one row per sample
            lrows = np.flatnonzero(ids == LEADER_ID) + r0
            lk = sample_of_row[lrows]
            lsin, lcos = _orientations(traj.vel[lrows, 0], traj.vel[lrows, 1])
            leader_msgs = _core.format_messages(_LEADER_MSG, group_columns=[
                sec_arr[lk], nsec_arr[lk], traj.pos[lrows, 0], traj.pos[lrows, 1],
                np.asarray(lsin, np.float64), np.asarray(lcos, np.float64)])
            mine = [j for j, k in enumerate(ev_k) if k0 <= k < k1]
            return [
                ("/events", [5 * ev_k[j] for j in mine], [ev_ns[j] for j in mine],
                 _joined([ev_msgs[j] for j in mine])),
                ("/robots", 5 * ks + 1, ns_arr[ks], robots_msgs),
                ("/tf", 5 * ks + 2, ns_arr[ks], tf_msgs),
                ("/robots/scene", 5 * ks[sk] + 3, ns_arr[ks[sk]], scene_msgs),
                ("/leader", 5 * lk + 4, ns_arr[lk], leader_msgs),
            ]

        # blocks of about _BLOCK_ROWS rows: a closed chunk is compressed on the writer's thread
        # while the next block is formatted
        bounds = sorted(set(np.searchsorted(starts, np.arange(0, r, _BLOCK_ROWS),
                                            "left").tolist()) | {n_samples})
        for k0, k1 in zip(bounds, bounds[1:]):
            self._put(block(k0, k1))
        self._sample_t.append(ts_arr)
        self._sample_ns.append(ns_arr)
        self._sample_robots.append(n_rob)

    def _put(self, per_topic: list) -> None:
        """Each topic's (order keys, log times, (text, offsets)) as records in key order (a tie
        to the topic given first), written by the writer (records and chunks built in C++:
        ``_core.McapChunker``)."""
        streams = []
        for topic, keys, log, (text, offsets) in per_topic:
            if len(keys):
                self._counts[topic] += len(keys)
                streams.append((self._topic_ids[topic], keys, log, text, offsets))
        if streams:
            self._w.add_streams(streams)

    def finish(self, errors: np.ndarray, network: Optional[dict] = None) -> dict[str, int]:
        """e(t) of every sample added (``errors``: the run's series, nan where undefined; the
        second array of ``formation_error_series(traj, has_leader)``), the events after the last
        sample (level 2, as the package path writes them), the network's figures (``/network``,
        at the last sample's time), the summary; returns the messages written per topic."""
        from .. import _core

        def joined(parts: list, dtype) -> np.ndarray:
            return np.concatenate(parts) if parts else np.zeros(0, dtype)

        ts = joined(self._sample_t, np.float64)
        errors = np.asarray(errors, dtype=np.float64).reshape(-1)
        if errors.shape[0] != ts.shape[0]:
            raise ValueError(f"McapStream.finish: e(t) of {errors.shape[0]} samples for the "
                             f"{ts.shape[0]} samples added")
        n = ts.shape[0]
        end = [("/formation_error", np.arange(n), joined(self._sample_ns, np.int64),
                _core.format_messages(_ERROR_MSG, group_columns=[
                    ts, errors, joined(self._sample_robots, np.int64)]))]
        tail, self._events = self._events, []
        end.append(("/events", [n] * len(tail),
                    [mission_ns(float(e.get("t", 0.0))) for e in tail],
                    _joined([_event_json(e, 2).encode() for e in tail])))
        if network is not None:
            summary, _n = finite_json({k: network.get(k) for k in _NETWORK_KEYS})
            end.append(("/network", [n + 1], [mission_ns(self._t_last)],
                        _joined([json.dumps(summary, separators=(",", ":"),
                                            allow_nan=False).encode()])))
        self._put(end)
        self._w.finish()
        return dict(self._counts)


def _write_mcap_bulk(path: str | os.PathLike, traj: Trajectory, *, scenario_name: str,
                     obstacles: Iterable = (), ra: Optional[float] = None,
                     events: Iterable[dict] = (), network: Optional[dict] = None,
                     has_leader: Optional[bool] = None,
                     error_series: Optional[tuple] = None) -> dict[str, int]:
    """:func:`write_mcap`'s default: the whole trajectory as one part of a :class:`McapStream`."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        s = McapStream(f, scenario_name=scenario_name, obstacles=obstacles, ra=ra)
        s.add_events(events)
        s.add(traj)
        if error_series is None:
            from .metrics import formation_error_series

            error_series = formation_error_series(traj, has_leader)
        return s.finish(error_series[1], network)


def write_mcap(path: str | os.PathLike, traj: Trajectory, *, scenario_name: str,
               obstacles: Iterable = (), ra: Optional[float] = None,
               events: Iterable[dict] = (), network: Optional[dict] = None,
               has_leader: Optional[bool] = None, writer: str = "bulk",
               error_series: Optional[tuple] = None) -> dict[str, int]:
    """Write ``traj`` (and the obstacles, events and network figures) to ``path`` as MCAP
    (atomically: a reader never sees half a file). ``obstacles``: the scenario's (ObstacleCfg: a
    polygon is written as one) or (centre, half size) pairs;
    ``events``: dicts with ``t``, ``action``, ``robot`` (and ``position``, ``groups``, ``source``);
    ``network``: network.json's contents or None; ``error_series``: e(t) if the caller has it
    (``formation_error_series(traj, has_leader)``, else computed here). Returns the messages
    written per topic.

    ``writer``: ``"bulk"`` (the default: messages formatted per channel, records written from
    arrays by report/mcap_writer.py) or ``"package"`` (each message through the ``mcap``
    package's ``Writer``, the writer before; kept for the test that compares the two files and
    for benchmarks/bench_end_to_end.py). Both give the same records and message bytes."""
    if writer == "bulk":
        fn = _write_mcap_bulk
    elif writer == "package":
        fn = _write_mcap_package
    else:
        raise ValueError(f"write_mcap: writer must be 'bulk' or 'package', got {writer!r}")
    return fn(path, traj, scenario_name=scenario_name, obstacles=obstacles, ra=ra,
              events=events, network=network, has_leader=has_leader, error_series=error_series)
