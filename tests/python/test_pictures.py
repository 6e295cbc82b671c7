"""The pictures a run leaves (report/plot.py, report/gif.py, report/draw.py): plot.png's map
fitted to where the robots went, an event marked where and when it happened, ids at the ends of
the paths, a close-up of the final polygon; swarm.gif's frames keep a robot that was killed, as
a grey x where it died; polygon obstacles drawn as their polygon. Checked on the matplotlib
artists of the figures built (build_figure, GifFrames.draw), not on pixels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from ringleader.report import plot
from ringleader.report.gif import GifFrames, write_gif
from ringleader.results import Trajectory

HEX = [(28.5, 25.0), (26.75, 28.0311), (23.25, 28.0311), (21.5, 25.0), (23.25, 21.9689),
       (26.75, 21.9689)]


def traj_of(rows):
    """rows: (t, id, x, y, status), in time order and by id within a time."""
    a = np.asarray(rows, dtype=float)
    return Trajectory(t=a[:, 0], ids=a[:, 1].astype(np.int64), pos=a[:, 2:4],
                      vel=np.zeros((len(a), 2)), status=a[:, 4].astype(np.int8))


def run_with_faults():
    """A leader along the diagonal 0..60 with four robots about it; robot 4 is killed at t = 20
    (absent from then on), robot 3 frozen at t = 30 (stays where it is), robot 5 added at t = 40
    near the team; a partition at t = 45 (no robot). Samples every 0.5."""
    rows = []
    frozen3 = None
    for k in range(121):
        t = 0.5 * k
        c = (t, t)
        rows.append((t, 0, *c, 0))
        for rid in (1, 2, 3, 4, 5):
            if rid == 4 and t >= 20.0 or rid == 5 and t < 40.0:
                continue
            ang = 2 * math.pi * rid / 5
            p = (c[0] + 3 * math.cos(ang), c[1] + 3 * math.sin(ang))
            st = 0
            if rid == 3 and t >= 30.0:
                frozen3 = frozen3 or p
                p, st = frozen3, 1
            rows.append((t, rid, *p, st))
    events = [{"t": 20.0, "action": "kill", "robot": 4},
              {"t": 30.0, "action": "freeze", "robot": 3},
              {"t": 40.0, "action": "add", "robot": 5},
              {"t": 45.0, "action": "partition", "robot": 0}]
    return traj_of(rows), events


def by_gid(ax, gid):
    return [a for a in [*ax.lines, *ax.texts, *ax.patches, *ax.collections]
            if a.get_gid() == gid]


def test_the_map_is_fitted_to_the_paths_and_holds_every_final_position():
    tr, events = run_with_faults()
    fig = plot.build_figure(tr, obstacles=[((25.0, 25.0), (4.0, 3.0))], ra=1.0, events=events,
                            has_leader=True)
    ax = fig.axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for rid in (0, 1, 2, 3, 4, 5):  # every body's last position (robot 4's: where it died)
        _t, p, _s = tr.path(rid)
        assert x0 < p[-1, 0] < x1 and y0 < p[-1, 1] < y1, rid
    # no wider than the paths' extent and the margin (the map used to span whatever the
    # figure's aspect asked: the demo's x from -50 to 125 for paths within 0 .. 100)
    lo, hi = tr.pos.min(axis=0), tr.pos.max(axis=0)
    span = hi - lo
    margin = plot.MAP_MARGIN * span.max() + plot.MAP_MARGIN_MIN
    for k, (a, b) in enumerate(((x0, x1), (y0, y1))):
        width = max(span[k], plot.MAP_MIN_RATIO * span.max()) + 2 * margin
        assert b - a <= width + 1e-9
        assert b - a >= span[k]
    # the drawn map keeps those limits (equal aspect by the box, not by the data limits)
    fig.canvas.draw()
    assert ax.get_xlim() == pytest.approx((x0, x1)) and ax.get_ylim() == pytest.approx((y0, y1))


def test_each_event_has_a_marker_where_and_when_it_happened():
    tr, events = run_with_faults()
    fig = plot.build_figure(tr, events=events, has_leader=True)
    ax = fig.axes[0]
    expect = {0: tr.path(4)[1][-1],  # kill: where robot 4 was last (t = 19.5)
              1: tr.path(3)[1][tr.path(3)[0] == 30.0][0],  # freeze: robot 3 at t = 30
              2: tr.path(5)[1][0],  # add: where robot 5 appeared (t = 40)
              3: tr.path(0)[1][tr.path(0)[0] == 45.0][0]}  # partition: the leader at t = 45
    for k, ev in enumerate(events):
        arts = by_gid(ax, f"event-{k}")
        (marker,) = [a for a in arts if hasattr(a, "get_xydata")]
        assert marker.get_xydata()[0] == pytest.approx(expect[k])
        (label,) = [a for a in arts if hasattr(a, "get_text")]
        assert ev["action"] in label.get_text() and f"t = {ev['t']:g}" in label.get_text()
    assert not by_gid(ax, f"event-{len(events)}")


def test_ids_at_path_ends_and_a_close_up_of_the_final_polygon():
    tr, events = run_with_faults()
    fig = plot.build_figure(tr, events=events, has_leader=True)
    ax, inset = fig.axes[0], fig.axes[-1]
    for rid in (1, 2, 3, 4, 5):
        (t,) = by_gid(ax, f"end-{rid}")
        assert t.get_text() == str(rid)
        assert t.xy == pytest.approx(tuple(tr.path(rid)[1][-1]))
    # the close-up: every member of the final polygon (the active robots 1, 2, 5) inside it,
    # with its id; the polygon drawn through them
    ids, pos, _v, st = tr.at(60.0)
    (x0, x1), (y0, y1) = inset.get_xlim(), inset.get_ylim()
    assert x1 - x0 < 0.5 * (ax.get_xlim()[1] - ax.get_xlim()[0])  # a close-up indeed
    texts = {t.get_text(): t.xy for t in inset.texts}
    members = [(rid, p) for rid, p, s in zip(ids.tolist(), pos, st) if rid >= 1 and s == 0]
    assert [rid for rid, _ in members] == [1, 2, 5]
    for rid, p in members:
        assert x0 < p[0] < x1 and y0 < p[1] < y1
        assert texts[str(rid)] == pytest.approx(tuple(p))
    poly = max(inset.lines, key=lambda ln: len(ln.get_xydata()))
    assert len(poly.get_xydata()) == 4  # the triangle, closed
    assert "4" not in texts  # killed: not in the final polygon
    assert len(fig.legends) == 1 and len(fig.legends[0].get_texts()) >= 8


def test_a_polygon_obstacle_is_drawn_as_its_polygon_with_its_ellipse():
    from ringleader import _core

    tr, _ = run_with_faults()
    fig = plot.build_figure(tr, obstacles=[{"polygon": HEX}], ra=1.0)
    (patch,) = by_gid(fig.axes[0], "obstacle-0")
    assert isinstance(patch, Polygon)
    assert patch.get_xy()[:len(HEX)] == pytest.approx(np.array(HEX))
    fit = _core.polygon_ellipse([list(v) for v in HEX])
    ells = [p for p in fig.axes[0].patches if type(p).__name__ == "Ellipse"]
    a = 1 / math.sqrt(fit["a2"])
    assert min(abs(e.width / 2 - a) for e in ells) < 1e-9  # the polygon's ellipse, level 1
    assert min(abs(e.width / 2 - a * math.sqrt(2.0)) for e in ells) < 1e-9  # ra = 1: level 2


def test_the_gif_keeps_a_killed_robot_as_a_grey_x_where_it_died():
    tr, events = run_with_faults()
    gf = GifFrames(tr, name="faults", events=events, half=40.0)
    fig = Figure(figsize=(5, 5), dpi=72)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(111)
    gf.draw(ax, 10.0)  # before the kill: robot 4 is there, nothing gone
    assert not by_gid(ax, "gone-4")
    gf.draw(ax, 60.0)  # the last frame (drawn over the first, as write_gif does)
    (x,) = by_gid(ax, "gone-4")
    assert x.get_xydata()[0] == pytest.approx(tr.path(4)[1][-1])
    assert x.get_marker() == "x" and x.get_color() == "0.55"
    assert not [a for a in ax.lines if (a.get_gid() or "").startswith("gone-")
                and a.get_gid() != "gone-4"]  # the frozen robot 3 is there, not gone
    assert "killed t = 20" in ax.get_title()
    ids = {t.get_text() for t in ax.texts}
    assert {"1", "2", "3", "5"} <= ids  # every robot there with its id
    assert len(by_gid(ax, "event-0")) == 2  # the kill still marked, with its label
    assert {h.get_label() for h in gf.legend_handles()} >= {"kill", "freeze", "add",
                                                              "partition", "leader"}


def test_write_gif_writes_the_frames(tmp_path):
    from conftest import ROOT
    from PIL import Image
    from ringleader.scenario import load_scenario

    scn = load_scenario(ROOT / "scenarios" / "robots" / "hexagon.toml")
    tr, events = run_with_faults()
    write_gif(tr, scn, tmp_path / "a.gif", frames=4, events=events)
    with Image.open(tmp_path / "a.gif") as im:
        assert im.format == "GIF" and im.n_frames == 4
