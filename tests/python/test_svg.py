"""plot.svg (report/svg.py), drawn without matplotlib: the map fitted to where the robots went
and holding every final position, each event marked where and when it happened, ids at the
ends of the paths, a close-up of the final polygon, a polygon obstacle as its polygon, e(t) on
its panel; valid XML whatever the scenario is called; the same bytes for the same run. Checked
on the SVG's elements, mapped back to scenario units through each panel's limits and box."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from ringleader.report.draw import MAP_MARGIN, MAP_MARGIN_MIN, MAP_MIN_RATIO
from ringleader.report.svg import svg_text
from test_pictures import HEX, run_with_faults

NS = "{http://www.w3.org/2000/svg}"


class Panel:
    def __init__(self, g):
        self.x0, self.x1, self.y0, self.y1 = (float(g.get(f"data-{k}"))
                                              for k in ("x0", "x1", "y0", "y1"))
        self.left, self.top, self.w, self.h = map(float, g.get("data-box").split())

    def data(self, px, py):
        return (self.x0 + (px - self.left) / self.w * (self.x1 - self.x0),
                self.y1 - (py - self.top) / self.h * (self.y1 - self.y0))

    def inside(self, px, py):
        return (self.left <= px <= self.left + self.w and self.top <= py <= self.top + self.h)


def parse(text):
    root = ET.fromstring(text)
    assert root.tag == NS + "svg"
    by_id = {e.get("id"): e for e in root.iter() if e.get("id")}
    return root, by_id


def centre(el):
    """The centre of a drawn marker (circle, polygon, or a path of + or x strokes), pixels."""
    if el.tag == NS + "circle":
        return float(el.get("cx")), float(el.get("cy"))
    nums = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?",
                                         el.get("points") or el.get("d"))]
    if el.tag == NS + "path":  # "+": M x-d,y H x+d M x,y-d V y+d
        return (nums[0] + nums[2]) / 2, nums[1]
    xs, ys = nums[0::2], nums[1::2]
    return (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2


def test_the_map_is_fitted_to_the_paths_and_holds_every_final_position():
    tr, events = run_with_faults()
    root, by_id = parse(svg_text(tr, obstacles=[((25.0, 25.0), (4.0, 3.0))], ra=1.0,
                                 events=events, has_leader=True))
    mp = Panel(by_id["map"])
    lo, hi = tr.pos.min(axis=0), tr.pos.max(axis=0)
    span = hi - lo
    margin = MAP_MARGIN * span.max() + MAP_MARGIN_MIN
    for k, (a, b) in enumerate(((mp.x0, mp.x1), (mp.y0, mp.y1))):
        assert span[k] <= b - a <= max(span[k], MAP_MIN_RATIO * span.max()) + 2 * margin + 1e-9
    # equal scales on x and y (a circle is round)
    assert mp.w / (mp.x1 - mp.x0) == pytest.approx(mp.h / (mp.y1 - mp.y0), rel=1e-4)
    for rid in (1, 2, 3, 4, 5):  # every robot's id beside its last position, inside the map
        t = by_id[f"end-{rid}"]
        assert t.text == str(rid)
        px, py = float(t.get("x")), float(t.get("y"))
        assert mp.inside(px, py)
        x, y = mp.data(px, py - 3.5)  # (the text's baseline is 3.5 px below its centre)
        end = tr.path(rid)[1][-1]
        assert math.hypot(x - end[0], y - end[1]) * mp.w / (mp.x1 - mp.x0) < 13.0  # pixels
    # the obstacle as it is: its rectangle
    pts = np.array([mp.data(*map(float, p.split(",")))
                    for p in by_id["obstacle-0"].get("points").split()])
    assert pts.min(axis=0) == pytest.approx((21.0, 22.0), abs=0.05)
    assert pts.max(axis=0) == pytest.approx((29.0, 28.0), abs=0.05)


def test_each_event_has_a_marker_where_and_when_it_happened():
    tr, events = run_with_faults()
    _root, by_id = parse(svg_text(tr, events=events, has_leader=True))
    mp = Panel(by_id["map"])
    expect = {0: tr.path(4)[1][-1],  # kill: where robot 4 was last (t = 19.5)
              1: tr.path(3)[1][tr.path(3)[0] == 30.0][0],  # freeze: robot 3 at t = 30
              2: tr.path(5)[1][0],  # add: where robot 5 appeared (t = 40)
              3: tr.path(0)[1][tr.path(0)[0] == 45.0][0]}  # partition: the leader at t = 45
    px_per_unit = mp.w / (mp.x1 - mp.x0)
    for k, ev in enumerate(events):
        marker, label = list(by_id[f"event-{k}"])
        x, y = mp.data(*centre(marker))
        assert math.hypot(x - expect[k][0], y - expect[k][1]) * px_per_unit < 0.3  # pixels
        assert ev["action"] in label.text and f"t = {ev['t']:g}" in label.text
    assert f"event-{len(events)}" not in by_id
    # and a dashed line on e(t) at each event's time
    ep = Panel(by_id["error"])
    xs = sorted(float(ln.get("x1")) for ln in by_id["error"].iter(NS + "line")
                if ln.get("stroke-dasharray") == "4 2")
    assert [ep.data(x, 0)[0] for x in xs] == pytest.approx([20.0, 30.0, 40.0, 45.0], abs=0.1)


def test_a_close_up_of_the_final_polygon_holds_its_members_with_their_ids():
    tr, events = run_with_faults()
    _root, by_id = parse(svg_text(tr, events=events, has_leader=True))
    mp, cp = Panel(by_id["map"]), Panel(by_id["closeup"])
    assert cp.x1 - cp.x0 < 0.5 * (mp.x1 - mp.x0)  # a close-up indeed
    ids, pos, _v, st = tr.at(60.0)
    members = {rid: p for rid, p, s in zip(ids.tolist(), pos, st) if rid >= 1 and s == 0}
    assert sorted(members) == [1, 2, 5]
    texts = {t.text: (float(t.get("x")), float(t.get("y")))
             for t in by_id["closeup"].iter(NS + "text")}
    for rid, p in members.items():
        assert cp.x0 < p[0] < cp.x1 and cp.y0 < p[1] < cp.y1
        x, y = cp.data(texts[str(rid)][0], texts[str(rid)][1] - 3.5)
        assert math.hypot(x - p[0], y - p[1]) * cp.w / (cp.x1 - cp.x0) < 13.0
    assert "4" not in texts  # killed: not in the final polygon
    polys = [e for e in by_id["closeup"].iter(NS + "polyline")]
    assert max(len(e.get("points").split()) for e in polys) == 4  # the triangle, closed


def test_a_polygon_obstacle_is_drawn_as_its_polygon_with_its_ellipses():
    from ringleader import _core

    tr, _ = run_with_faults()
    _root, by_id = parse(svg_text(tr, obstacles=[{"polygon": HEX}], ra=1.0))
    mp = Panel(by_id["map"])
    pts = [mp.data(*map(float, p.split(","))) for p in by_id["obstacle-0"].get("points").split()]
    assert np.array(pts)[:len(HEX)] == pytest.approx(np.array(HEX), abs=0.05)
    fit = _core.polygon_ellipse([list(v) for v in HEX])
    a = 1 / math.sqrt(fit["a2"])
    rx = sorted(float(e.get("rx")) / (mp.w / (mp.x1 - mp.x0))
                for e in by_id["map"].iter(NS + "ellipse"))
    assert rx == pytest.approx([a, a * math.sqrt(2.0)], abs=0.06)  # levels 1 and 1 + ra^2


def test_any_title_gives_valid_xml_and_the_same_run_the_same_bytes():
    tr, events = run_with_faults()
    title = 'a <b> & "c" \'d\''
    text = svg_text(tr, title=title, events=events, has_leader=True)
    root, _ = parse(text)
    assert [t.text for t in root.iter(NS + "text")][0] == title
    assert svg_text(tr, title=title, events=events, has_leader=True) == text
    assert "nan" not in text and "inf" not in text


def test_drawing_the_svg_never_imports_matplotlib():
    code = ("import sys\nfrom test_pictures import run_with_faults\n"
            "from ringleader.report.svg import svg_text\n"
            "tr, ev = run_with_faults()\nsvg_text(tr, events=ev, has_leader=True)\n"
            "print('matplotlib' in sys.modules)")
    # (test_pictures imports matplotlib itself: the helper is copied instead)
    code = code.replace("from test_pictures import run_with_faults\n", "")
    code = code.replace("tr, ev = run_with_faults()", _inline_run())
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def _inline_run() -> str:
    return ("import numpy as np\nfrom ringleader.results import Trajectory\n"
            "t = np.repeat(np.arange(50) * 0.5, 2)\n"
            "ids = np.tile([0, 1], 50)\n"
            "pos = np.column_stack([t + ids, t])\n"
            "tr = Trajectory(t=t, ids=ids, pos=pos, vel=np.zeros_like(pos), "
            "status=np.zeros(100, np.int8))\n"
            "ev = [{'t': 10.0, 'action': 'kill', 'robot': 1}]")


def test_the_points_are_written_as_pythons_one_decimal_formatting():
    """_core.format_points (an SVG element's points, written in C++) gives what Python's
    '%.1f,%.1f' gives for every pair: ties of the exact binary value, negative zero, values
    far beyond a figure's pixels, nan and infinities."""
    from ringleader import _core

    rng = np.random.default_rng(11)
    xs = np.concatenate([rng.uniform(-1000, 1000, 20000), np.round(rng.uniform(-50, 50, 5000), 2),
                         [0.05, 0.15, 0.25, -0.05, -0.0, 0.0, 0.04999999999999999, 1e300,
                          -1e-300, 2.5e15, np.nan, np.inf, -np.inf]])
    ys = rng.uniform(-1, 1, xs.size)
    want = " ".join("%.1f,%.1f" % (x, y) for x, y in zip(xs.tolist(), ys.tolist()))
    assert _core.format_points(xs, ys) == want
    assert _core.format_points(np.zeros(0), np.zeros(0)) == ""
    with pytest.raises(ValueError, match="format_points"):
        _core.format_points(np.zeros(3), np.zeros(2))
