"""run.mcap (report/mcap.py): written by every `simulate` run (and every `swarm` run:
test_live.py), read back with the mcap package's reader; its messages agree with
trajectory.csv sample for sample."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

import mcap.reader as mcap_reader
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def read_mcap(path: Path):
    """(messages per topic, {topic: [(log_time ns, decoded JSON)]}, {topic: schema name})."""
    msgs: dict = defaultdict(list)
    schemas = {}
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        counts = {summary.channels[c].topic: n
                  for c, n in summary.statistics.channel_message_counts.items()}
        for schema, channel, message in reader.iter_messages():
            schemas[channel.topic] = schema.name
            assert channel.message_encoding == "json"
            msgs[channel.topic].append((message.log_time, json.loads(message.data)))
    return counts, msgs, schemas


def read_csv(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def check_against_trajectory(out: Path) -> dict:
    """The assertions shared by the simulate and swarm tests; returns the messages."""
    counts, msgs, schemas = read_mcap(out / "run.mcap")
    rows = read_csv(out / "trajectory.csv")
    t, ids = rows[:, 0], rows[:, 1].astype(int)
    times = np.unique(t)
    robot_times = np.unique(t[ids >= 1])
    leader_times = np.unique(t[ids == 0])
    assert schemas["/robots"] == "foxglove.PosesInFrame"
    assert schemas["/tf"] == "foxglove.FrameTransforms"
    assert schemas["/robots/scene"] == "foxglove.SceneUpdate"
    assert schemas["/leader"] == "foxglove.PoseInFrame"
    assert schemas["/obstacles"] == "foxglove.SceneUpdate"
    assert counts["/robots"] == robot_times.size
    assert counts["/tf"] == robot_times.size
    assert counts["/leader"] == leader_times.size
    assert counts["/formation_error"] == times.size
    assert counts["/obstacles"] == 1
    # every sample: the same robots at the same places, in increasing id order, in /robots and
    # as the frames of /tf; and the scene in force then (its latest message at or before the
    # sample: what a player shows, after a seek too) has each of them, with its status, drawn
    # in its own frame, and no other
    by_t = {}
    for k in range(rows.shape[0]):
        by_t.setdefault(round(t[k] * 1e9), []).append(rows[k])
    scenes = msgs["/robots/scene"]
    scene_ns = [ns for ns, _ in scenes]
    assert scene_ns[0] == round(robot_times[0] * 1e9)
    # written again at least once a mission second, and only when needed (here: far fewer
    # than the samples)
    assert max(np.diff(scene_ns), default=0) <= 1_000_000_000
    assert len(scenes) < robot_times.size / 10
    for (ns, poses), (ns2, tf) in zip(msgs["/robots"], msgs["/tf"]):
        assert ns == ns2
        want = [r for r in by_t[ns] if r[1] >= 1]
        got = [(p["position"]["x"], p["position"]["y"]) for p in poses["poses"]]
        assert got == [(r[2], r[3]) for r in want]  # trajectory.csv's numbers, exactly
        frames = [(f["parent_frame_id"], f["child_frame_id"]) for f in tf["transforms"]]
        assert frames == [("world", f"robot-{int(r[1])}") for r in want]
        got = [(f["translation"]["x"], f["translation"]["y"]) for f in tf["transforms"]]
        assert got == [(r[2], r[3]) for r in want]
        scene = scenes[int(np.searchsorted(scene_ns, ns, side="right")) - 1][1]
        assert [e["id"] for e in scene["entities"]] == [f"robot-{int(r[1])}" for r in want]
        assert [(e["frame_id"], e["frame_locked"]) for e in scene["entities"]] == [
            (f"robot-{int(r[1])}", True) for r in want]
        assert [e["metadata"][0]["value"] for e in scene["entities"]] == [
            "frozen" if r[6] == 1 else "active" for r in want]
    for ns, lead in msgs["/leader"]:
        r = [r for r in by_t[ns] if r[1] == 0][0]
        assert (lead["pose"]["position"]["x"], lead["pose"]["position"]["y"]) == (r[2], r[3])
    return msgs


def test_simulate_writes_an_mcap_whose_channels_match_the_trajectory(tmp_path):
    out = tmp_path / "demo"
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "simulate",
                        str(ROOT / "scenarios" / "demo.toml"), "--out", str(out), "--no-plot",
                        "--t-end", "85"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "run.mcap" in r.stdout
    msgs = check_against_trajectory(out)
    # a robot that is killed is deleted from the scene when it leaves the record
    rows = read_csv(out / "trajectory.csv")
    last6 = rows[rows[:, 1] == 6][-1, 0]
    dels = [(ns, d["id"]) for ns, m in msgs["/robots/scene"] for d in m["deletions"]]
    assert ("robot-6" in [i for _, i in dels])
    assert min(ns for ns, i in dels if i == "robot-6") > round(last6 * 1e9)
    # the scenario's two events (kill 6 at 62, add 7 at 80), at their times
    ev = [(ns, m["message"]) for ns, m in msgs["/events"]]
    assert ev == [(62_000_000_000, "kill robot 6"), (80_000_000_000, "add robot 7")]
    # the obstacle with its rectangle, ellipse and active region
    (_, obst), = msgs["/obstacles"]
    (ent,) = obst["entities"]
    assert ent["cubes"][0]["size"]["x"] == pytest.approx(6.0)
    assert len(ent["lines"]) == 2
    # the network mode's delivery (10 % loss in the demo's [network])
    (_, net), = msgs["/network"]
    assert 0.85 < net["delivery_ratio"] < 0.95
    # e(t): finite numbers once the robots are in formation
    errs = [m["error"] for _, m in msgs["/formation_error"]]
    assert Counter(type(e) for e in errs[-10:]) == Counter({float: 10})


def test_a_polygon_obstacle_is_its_polygon_in_the_mcap(tmp_path):
    """A polygon obstacle is written as its polygon (a closed line through its vertices and a
    filled fan), not its bounding box; its ellipse is the polygon's, turned by its angle."""
    import math

    from ringleader.scenario import load_scenario

    src = ROOT / "scenarios" / "robots" / "hexagon.toml"
    out = tmp_path / "hex"
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "simulate", str(src), "--out",
                        str(out), "--no-plot", "--t-end", "2"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    (ob,) = load_scenario(src).obstacles
    _counts, msgs, _schemas = read_mcap(out / "run.mcap")
    (_, obst), = msgs["/obstacles"]
    (ent,) = obst["entities"]
    assert ent["cubes"] == []  # no bounding box
    outline, ellipse, active = ent["lines"]
    assert outline["type"] == 1  # LINE_LOOP: closed
    assert [(p["x"], p["y"]) for p in outline["points"]] == [tuple(v) for v in ob.polygon]
    (fan,) = ent["triangles"]
    assert len(fan["points"]) == 3 * (len(ob.polygon) - 2)
    # every point of the ellipse line on the polygon's ellipse A^2 u^2 + B^2 w^2 = 1 (level 1),
    # of the active region on level 1 + ra^2 = 2; the hexagon's is all but a circle: a
    # triangle's, turned, too
    from ringleader import _core
    from ringleader.report.mcap import write_mcap
    from ringleader.results import Trajectory

    tri = [(0.0, 0.0), (4.0, 1.0), (1.0, 3.0)]
    fit = _core.polygon_ellipse([list(v) for v in tri])
    assert abs(math.sin(fit["angle"])) > 0.1
    z = np.zeros((1, 2))
    write_mcap(tmp_path / "tri.mcap", Trajectory(t=np.zeros(1), ids=np.ones(1, np.int64),
                                                 pos=z + 9.0, vel=z, status=np.zeros(1, np.int8)),
               scenario_name="tri", obstacles=[{"polygon": tri}], ra=1.0)
    (_, tri_obst), = read_mcap(tmp_path / "tri.mcap")[1]["/obstacles"]
    (tri_ent,) = tri_obst["entities"]
    assert [(p["x"], p["y"]) for p in tri_ent["lines"][0]["points"]] == tri
    for ell, lines in ((ob.ellipse, (ellipse, active)),
                       ((*fit["center"], fit["a2"], fit["b2"], fit["angle"]),
                        tri_ent["lines"][1:])):
        cx, cy, a2, b2, ang = ell
        for line, level in zip(lines, (1.0, 2.0)):
            for p in line["points"]:
                dx, dy = p["x"] - cx, p["y"] - cy
                u = math.cos(ang) * dx + math.sin(ang) * dy
                w = -math.sin(ang) * dx + math.cos(ang) * dy
                assert a2 * u * u + b2 * w * w == pytest.approx(level, rel=1e-9)


def _records(path: Path):
    """Everything a reader gets from the file: header, schemas, channels, every message
    (channel topic, log and publish time, sequence, data bytes) in file order, the summary's
    statistics and chunk indexes (times, compression; offsets compared as a layout)."""
    from mcap.records import Header

    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        msgs = [(channel.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _s, channel, m in reader.iter_messages(log_time_order=False)]
    assert isinstance(header, Header)
    st = summary.statistics
    schemas = {k: (s.name, s.encoding, s.data) for k, s in summary.schemas.items()}
    channels = {k: (c.topic, c.message_encoding, c.schema_id, c.metadata)
                for k, c in summary.channels.items()}
    stats = (st.message_count, st.schema_count, st.channel_count, st.chunk_count,
             st.message_start_time, st.message_end_time, dict(st.channel_message_counts))
    chunks = [(c.message_start_time, c.message_end_time, c.compression, c.chunk_start_offset,
               c.chunk_length, dict(c.message_index_offsets), c.uncompressed_size)
              for c in summary.chunk_indexes]
    return (header.profile, header.library), schemas, channels, msgs, stats, chunks


@pytest.mark.parametrize("case", ["centralized", "unicycle+polygon"])
def test_the_bulk_writer_writes_what_the_mcap_package_writer_wrote(tmp_path, case):
    """write_mcap's bulk writer (report/mcap_writer.py) against the mcap package's Writer fed
    the same run one message at a time (writer="package", the writer before): the same
    records through the reader, the same statistics per channel, the same chunks (zstd,
    indexed), and in the end the same bytes."""
    from ringleader.report.mcap import write_mcap
    from ringleader.scenario import load_scenario
    from ringleader.sim.central import simulate

    if case == "centralized":
        scn = load_scenario(ROOT / "scenarios" / "paper" / "scenario3.toml").with_run(t_end=30.0)
        obstacles = scn.obstacles
        # events: one at t = 0, one between samples, a kill (level 3), one after the end
        events = [{"t": 0.0, "action": "freeze", "robot": 2},
                  {"t": 10.0005, "action": "kill", "robot": 3, "source": "live"},
                  {"t": 12.0, "action": "add", "robot": 7, "position": [1.0, 2.0]},
                  {"t": 99.0, "action": "partition", "groups": [[1, 2], [3, 4]]}]
        network = {"delivery_ratio": 0.9, "offered": 10, "delivered": 9,
                   "state_age_s": {"p99": float("nan")}}
    else:
        scn = load_scenario(ROOT / "scenarios" / "robots" / "scenario3_unicycle.toml"
                            ).with_run(t_end=20.0)
        obstacles = load_scenario(ROOT / "scenarios" / "robots" / "hexagon.toml").obstacles
        assert any(o.polygon is not None for o in obstacles)
        events, network = [], None
    res = simulate(scn)
    assert res.traj.pose is not None or case == "centralized"  # the unicycle run has poses
    kw = dict(scenario_name=scn.name, obstacles=obstacles,
              ra=scn.avoidance.ra if scn.avoidance else 1.0, events=events + list(res.events),
              network=network, has_leader=scn.leader is not None)
    counts_new = write_mcap(tmp_path / "bulk.mcap", res.traj, **kw)
    counts_old = write_mcap(tmp_path / "package.mcap", res.traj, writer="package", **kw)
    assert counts_new == counts_old
    new, old = _records(tmp_path / "bulk.mcap"), _records(tmp_path / "package.mcap")
    for part_new, part_old in zip(new, old):
        assert part_new == part_old
    header, _schemas, channels, msgs, stats, chunks = new
    assert header == ("", "ringleader")
    assert len(msgs) == stats[0] == sum(counts_new.values())
    assert len(chunks) > (1 if case == "centralized" else 0)  # several chunks, each indexed
    topic_of = {k: c[0] for k, c in channels.items()}
    assert {topic_of[k]: n for k, n in stats[6].items()} == {
        t: n for t, n in counts_new.items() if n}
    assert stats[4] == min(m[1] for m in msgs) and stats[5] == max(m[1] for m in msgs)
    if case == "centralized":
        assert counts_new["/events"] == 4 + len(res.events) and counts_new["/network"] == 1
    assert (tmp_path / "bulk.mcap").read_bytes() == (tmp_path / "package.mcap").read_bytes()


def _scene_trajectory():
    """Samples every 0.25 s from 0 to 3.5: robots 1-3; robot 2 frozen at 0.5 .. 1.0, thawed at
    1.25; robot 3 gone at 2.25; robot 4 comes at 2.5; the leader alone at 3.25 (no robot)."""
    from ringleader.results import Trajectory

    rows = []
    for k in range(15):
        t = 0.25 * k
        rows.append((t, 0, 0))
        if k == 13:
            continue
        for rid in (1, 2, 3, 4):
            if (rid == 3 and k >= 9) or (rid == 4 and k < 10):
                continue
            rows.append((t, rid, 1 if rid == 2 and 2 <= k <= 4 else 0))
    t, ids, st = (np.array(c) for c in zip(*rows))
    pos = np.column_stack([ids + t, ids * 2.0])
    return Trajectory(t=t, ids=ids, pos=pos, vel=np.ones_like(pos), status=st)


def _part(tr, k0: int, k1: int):
    """Samples k0 .. k1 - 1 of ``tr`` as a trajectory of their own."""
    from ringleader.results import Trajectory

    a, b = int(tr._starts[k0]), int(tr._starts[k1])
    return Trajectory(t=tr.t[a:b], ids=tr.ids[a:b], pos=tr.pos[a:b], vel=tr.vel[a:b],
                      status=tr.status[a:b], pose=None if tr.pose is None else tr.pose[a:b])


@pytest.mark.parametrize("case", ["scene", "centralized", "unicycle"])
def test_a_stream_fed_in_parts_writes_the_file_of_the_whole_run(tmp_path, case):
    """McapStream (what simulate's run.mcap child writes while the run goes on) fed the
    samples in parts, cut anywhere (one sample, an event's sample, a robot's coming, going,
    freezing), each event added before the part that holds its sample: the file write_mcap
    writes of the whole trajectory, byte for byte, scene, deletions and events included."""
    from ringleader.report.mcap import McapStream, write_mcap
    from ringleader.report.metrics import formation_error_series
    from ringleader.scenario import load_scenario
    from ringleader.sim.central import simulate

    events: list = []
    network = None
    if case == "scene":
        tr, name, obstacles, ra, lead = _scene_trajectory(), "s", [], None, None
        events = [{"t": 0.5, "action": "freeze", "robot": 2},
                  {"t": 2.2, "action": "kill", "robot": 3}, {"t": 9.0, "action": "stop"}]
        cuts = [[1, 2, 3, 9, 10, 11, 13, 14], [5], [2, 10], list(range(1, 15))]
    else:
        path = ("paper/scenario3.toml" if case == "centralized"
                else "robots/scenario3_unicycle.toml")
        scn = load_scenario(ROOT / "scenarios" / path).with_run(t_end=12.0)
        res = simulate(scn)
        tr, name, obstacles = res.traj, scn.name, scn.obstacles
        ra, lead = (scn.avoidance.ra if scn.avoidance else None), scn.leader is not None
        events = [{"t": 0.0, "action": "freeze", "robot": 2},
                  {"t": 5.0005, "action": "kill", "robot": 3},
                  {"t": 6.0, "action": "add", "robot": 7, "position": [1.0, 2.0]},
                  {"t": 99.0, "action": "partition", "groups": [[1, 2], [3, 4]]}]
        network = {"delivery_ratio": 0.9, "offered": 10, "delivered": 9}
        rng = np.random.default_rng(5)
        n = tr.n_samples
        cuts = [sorted(set(rng.integers(1, n, 6).tolist()) | {1, 500, 501, 601}),
                list(range(1, n, 97))]
    kw = dict(scenario_name=name, obstacles=obstacles, ra=ra)
    write_mcap(tmp_path / "whole.mcap", tr, events=events, network=network, has_leader=lead,
               **kw)
    want = (tmp_path / "whole.mcap").read_bytes()
    for j, cut in enumerate(cuts):
        bounds = [0] + cut + [tr.n_samples]
        with open(tmp_path / f"parts{j}.mcap", "wb") as f:
            s = McapStream(f, **kw)
            known = 0
            for k0, k1 in zip(bounds, bounds[1:]):
                last = float(tr.t[int(tr._starts[k1]) - 1])
                while known < len(events) and events[known]["t"] <= last:
                    s.add_events([events[known]])
                    known += 1
                s.add(_part(tr, k0, k1))
            s.add_events(events[known:])
            s.finish(formation_error_series(tr, lead)[1], network)
        assert (tmp_path / f"parts{j}.mcap").read_bytes() == want, cut


def test_write_mcap_refuses_an_unknown_writer(tmp_path):
    from ringleader.report.mcap import write_mcap
    from ringleader.results import Trajectory

    z = np.zeros((1, 2))
    with pytest.raises(ValueError, match="writer must be 'bulk' or 'package'"):
        write_mcap(tmp_path / "x.mcap", Trajectory(t=np.zeros(1), ids=np.ones(1, np.int64),
                                                   pos=z, vel=z, status=np.zeros(1, np.int8)),
                   scenario_name="x", writer="fast")


def test_a_unicycle_is_turned_by_its_heading_in_the_mcap(tmp_path):
    """/robots of a unicycle run carries each robot's heading theta (trajectory.csv's), not the
    direction of its velocity."""
    import math

    from ringleader.report.mcap import write_mcap
    from ringleader.scenario import load_scenario
    from ringleader.sim.central import simulate

    scn = load_scenario(ROOT / "scenarios" / "robots" / "scenario3_unicycle.toml").with_run(t_end=5.0)
    res = simulate(scn)
    tr = res.traj
    write_mcap(tmp_path / "u.mcap", tr, scenario_name=scn.name, obstacles=scn.obstacles)
    _counts, by_topic, _schemas = read_mcap(tmp_path / "u.mcap")
    msgs = by_topic["/robots"]
    assert len(msgs) == tr.times().size
    checked = 0
    for k, (_t, data) in enumerate(msgs):
        r0, r1 = int(tr._starts[k]), int(tr._starts[k + 1])
        rows = [r for r in range(r0, r1) if tr.ids[r] >= 1]
        for pose, r in zip(data["poses"], rows):
            q = pose["orientation"]
            yaw = 2.0 * math.atan2(q["z"], q["w"])
            d = (yaw - float(tr.pose[r, 0]) + math.pi) % (2 * math.pi) - math.pi
            assert abs(d) < 1e-9, (k, r, yaw, tr.pose[r, 0])
            checked += 1
    assert checked > 100


@pytest.mark.parametrize("writer", ["bulk", "package"])
def test_the_scene_is_written_when_a_robot_comes_goes_or_freezes_and_once_a_second(
        tmp_path, writer):
    """/robots/scene holds every robot there each time it is written, and is written in the
    first sample with robots, in every sample where a robot came, went, froze or thawed, and in
    the first sample of every mission second, and at no other sample; deletions name the robots
    gone since the sample before. Both writers alike (and the same bytes)."""
    from ringleader.report.mcap import write_mcap

    tr = _scene_trajectory()
    counts = write_mcap(tmp_path / "s.mcap", tr, scenario_name="s", writer=writer)
    _c, msgs, _s = read_mcap(tmp_path / "s.mcap")
    got = [(round(ns / 1e9, 2), [(e["id"], e["metadata"][0]["value"]) for e in m["entities"]],
            [d["id"] for d in m["deletions"]]) for ns, m in msgs["/robots/scene"]]
    a, f = "active", "frozen"
    assert got == [
        (0.0, [("robot-1", a), ("robot-2", a), ("robot-3", a)], []),
        (0.5, [("robot-1", a), ("robot-2", f), ("robot-3", a)], []),    # 2 frozen
        (1.0, [("robot-1", a), ("robot-2", f), ("robot-3", a)], []),    # a new second
        (1.25, [("robot-1", a), ("robot-2", a), ("robot-3", a)], []),   # 2 thawed
        (2.0, [("robot-1", a), ("robot-2", a), ("robot-3", a)], []),    # a new second
        (2.25, [("robot-1", a), ("robot-2", a)], ["robot-3"]),          # 3 gone
        (2.5, [("robot-1", a), ("robot-2", a), ("robot-4", a)], []),    # 4 came
        (3.0, [("robot-1", a), ("robot-2", a), ("robot-4", a)], []),    # a new second
    ]
    assert counts["/robots/scene"] == len(got) and counts["/tf"] == 14
    if writer == "bulk":
        write_mcap(tmp_path / "p.mcap", tr, scenario_name="s", writer="package")
        assert (tmp_path / "s.mcap").read_bytes() == (tmp_path / "p.mcap").read_bytes()


def test_the_chunker_merges_streams_into_records_and_cuts_chunks_by_the_package_rule():
    """_core.McapChunker (bindings/mcap.cpp): the streams' messages as Message records in key
    order (a tie to the stream given first), each with its 31-byte fixed part (op 5, length,
    channel, sequence, log and publish time), sequences counting on per channel from one add to
    the next; the first chunk opens with the prefix; a chunk closes after the record that takes
    it past chunk_size; each chunk's MessageIndex records (one per channel, in first-message
    order) give each message's time and offset; what is out of range is a ValueError, never a
    read out of bounds."""
    import struct

    from ringleader import _core

    def rec(ch, seq, t, data):
        return struct.pack("<BQHIQQ", 5, 22 + len(data), ch, seq, t, t) + data

    prefix = b"PREFIX"
    ck = _core.McapChunker(prefix, 3, 100)
    # stream A (channel 1): keys 0, 2, 2; stream B (channel 3): keys 2, 5
    closed = ck.add([(1, [0, 2, 2], [10, 30, 31], b"aabbbc", np.array([0, 2, 5, 6])),
                     (3, np.array([2, 5]), [20, 50], b"XYZ", [0, 2, 3])])
    want = [rec(1, 0, 10, b"aa"), rec(1, 1, 30, b"bbb"), rec(1, 2, 31, b"c"),
            rec(3, 0, 20, b"XY"), rec(3, 1, 50, b"Z")]
    # 6 + 33 + 34 + 32 = 105 > 100 after the third record: the first chunk holds three
    assert len(closed) == 1
    c = closed[0]
    assert bytes(c) == prefix + b"".join(want[:3]) and len(c) == 6 + 33 + 34 + 32
    assert (c.t0, c.t1) == (10, 31)
    idx = struct.pack("<BQHI", 7, 6 + 48, 1, 48) + struct.pack("<6Q", 10, 6, 30, 39, 31, 73)
    assert c.indexes == idx and c.index_at == [(1, 0)]
    # the rest, and more on channel 3: its sequence counts on
    assert ck.add([(3, [9], [60], b"W", [0, 1])]) == []
    last = ck.close()
    assert bytes(last) == want[3] + want[4] + rec(3, 2, 60, b"W")
    assert (last.t0, last.t1) == (20, 60) and last.index_at == [(3, 0)]
    assert ck.close() is None
    assert (ck.messages, ck.t_start, ck.t_end) == (6, 10, 60)
    assert ck.channel_counts == [(1, 3), (3, 3)]
    ok = (1, [0], [0], b"ab", [0, 2])
    for bad in ((0, [0], [0], b"ab", [0, 2]), (4, [0], [0], b"ab", [0, 2]),
                (1, [0], [-1], b"ab", [0, 2]), (1, [1, 0], [0, 0], b"ab", [0, 1, 2]),
                (1, [0], [0], b"ab", [0, 3]), (1, [0, 1], [0, 0], b"ab", [0, 2, 1]),
                (1, [0], [0, 0], b"ab", [0, 2]), (1, [0], [0], b"ab", [0])):
        with pytest.raises(ValueError, match="McapChunker"):
            ck.add([ok, bad])
    with pytest.raises(TypeError, match="bytes"):
        ck.add([(1, [0], [0], "ab", [0, 2])])
    with pytest.raises(TypeError, match="channel id"):
        ck.add([(1, [0], [0], b"ab")])
    assert ck.messages == 6  # (a refused add writes nothing)


def test_a_writer_dropped_half_way_leaves_no_thread_behind():
    """ChunkedMcapWriter packs chunks on a thread of its own; a writer dropped on an error,
    before finish, is collected and its thread ends (a long-running orchestrator that fails
    to write run.mcap keeps no thread a failure)."""
    import gc
    import io
    import threading
    import time

    from ringleader.report.mcap_writer import ChunkedMcapWriter

    def packers():
        return [t for t in threading.enumerate() if t.name == "mcap-pack"]

    for _ in range(3):
        w = ChunkedMcapWriter(io.BytesIO(), schemas=[], channels=[("/a", "json", 0, {})])
        assert packers()
        del w
    gc.collect()
    deadline = time.monotonic() + 10.0
    while packers() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert packers() == []


def test_the_colour_codes_are_np_uniques():
    """mcap._codes (a table of the keys present) gives what np.unique(keys,
    return_inverse=True) gives, for small keys, large ones (np.unique itself) and none."""
    from ringleader.report.mcap import _codes

    rng = np.random.default_rng(3)
    for keys in (rng.integers(0, 300, 5000), rng.integers(0, 1 << 40, 500),
                 np.array([7, 7, 2]), np.zeros(0, np.int64)):
        got, want = _codes(keys), np.unique(keys, return_inverse=True)
        assert got[0].tolist() == want[0].tolist()
        assert got[1].reshape(-1).tolist() == want[1].reshape(-1).tolist()
