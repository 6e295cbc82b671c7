"""The live page (ringleader.live; docs/live.md): steering checked by the scenario checker, a
real swarm watched and steered from headless Chromium (the page's contract: data-robot,
data-status, data-action, #mission-time), the replay of a finished run, and their bad input.

The browser tests need Debian's `chromium` and `chromium-driver` and `selenium` from PyPI
(run.sh installs them for the tests)."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from swarm_util import agent_pid, running_swarm, scenario, wait_for
from test_mcap import check_against_trajectory, read_csv

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"


def browser():
    """Headless Chromium through its own driver (nothing downloaded: Selenium Manager is not
    asked when the driver's path is given)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    assert os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER), \
        "the browser tests need Debian's chromium and chromium-driver (run.sh installs them)"
    o = webdriver.ChromeOptions()
    o.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
              "--window-size=1280,800"):
        o.add_argument(a)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=o)


def robots_on_page(d) -> dict[int, dict]:
    """{id: {status, x, y, theta, heading}} of every robot the page draws (the contract's
    attributes; theta: data-theta, None for a point mass; heading: the triangle's path)."""
    rows = d.execute_script(
        "return [...document.querySelectorAll('#robots [data-robot]')].map(e => "
        "[e.dataset.robot, e.dataset.status, e.dataset.x, e.dataset.y, "
        "e.getAttribute('visibility'), e.dataset.theta, "
        "(e.querySelector('.heading') || {getAttribute: () => ''}).getAttribute('d')])")
    return {int(r): {"status": s, "x": float(x), "y": float(y),
                     "theta": None if th is None else float(th), "heading": hd or ""}
            for r, s, x, y, vis, th, hd in rows if vis != "hidden" and x is not None}


def mission_time(d) -> float | None:
    from selenium.webdriver.common.by import By

    text = d.find_element(By.ID, "mission-time").text
    try:
        return float(text)
    except ValueError:
        return None


def free_port() -> int:
    from ringleader.transport.zenoh_link import free_port as fp

    return fp()


# -- steering is checked as a scenario file is ---------------------------------------------------

EVENTS_KILL_THEN = """
[[events]]
t = 1.0
action = "kill"
robot = 3
[[events]]
t = 2.0
action = "{action}"
robot = 3
"""


def _steer(tmp_path, name, events=""):
    from ringleader.events import Timeline
    from ringleader.live.steer import LiveChecker, steer
    from ringleader.scenario import load_scenario

    scn = load_scenario(scenario(tmp_path, name, t_end=10.0, events=events))
    checker, timeline = LiveChecker(scn), Timeline.of(scn)

    def ask(req, t, alive=(1, 2, 3, 4, 5)):
        ev = steer(checker, timeline, req, t, alive=list(alive), ids=timeline.ids(),
                   launched=set(alive))
        while timeline.pop_due(t) is not None:  # (applied, as the orchestrator's loop does)
            pass
        return ev

    return ask


@pytest.mark.parametrize("action", ["freeze", "stop", "restart", "kill"])
def test_an_action_that_makes_no_sense_is_refused_with_the_scenario_checkers_message(tmp_path,
                                                                                   action):
    from ringleader.live.steer import Refused
    from ringleader.scenario import load_scenario
    from ringleader.scenario.errors import ScenarioError

    bad = scenario(tmp_path, "bad", events=EVENTS_KILL_THEN.format(action=action))
    with pytest.raises(ScenarioError) as file_error:
        load_scenario(bad)
    ask = _steer(tmp_path, "ok")
    ev = ask({"action": "kill", "robot": 3}, 1.0)
    assert (ev.action, ev.robot, ev.t) == ("kill", 3, 1.0)
    with pytest.raises(Refused) as live_error:
        ask({"action": action, "robot": 3}, 2.0, alive=[1, 2, 4, 5])
    assert str(live_error.value) == file_error.value.message
    assert "it was killed" in str(live_error.value)


def test_a_partition_from_the_page_is_the_selected_robots_against_the_rest(tmp_path):
    from ringleader.live.steer import Refused

    ask = _steer(tmp_path, "p")
    assert ask({"action": "partition", "robots": [4, 5]}, 3.0).groups == ((4, 5), (1, 2, 3))
    ev = ask({"action": "impair", "loss": 0.25, "latency": 0.05}, 3.0)
    assert (ev.spec.loss, ev.spec.latency) == (0.25, 0.05)
    for bad, why in (({"action": "impair", "loss": 1.5}, "loss: must be a probability"),
                     ({"action": "partition", "robots": [1, 2, 3, 4, 5]}, "at least 2 groups"),
                     ({"action": "warp", "robot": 1}, "action: must be one of"),
                     ({"action": "kill", "robot": "1; rm"}, "robot: must be a robot id"),
                     ({"action": "kill", "robot": 9}, "no such robot"),
                     ({"action": "add", "robot": 9, "position": [0, 0]},
                      "listen for the ids of the scenario's robots and add events only"),
                     ({"action": "add", "robot": 1, "position": [float("nan"), 0]},
                      "finite")):
        with pytest.raises(Refused, match=why):
            ask(bad, 3.5)


def test_an_action_that_would_make_a_scripted_event_impossible_is_refused(tmp_path):
    from ringleader.live.steer import Refused

    ask = _steer(tmp_path, "s", events="""
[[events]]
t = 5.0
action = "freeze"
robot = 2
""")
    with pytest.raises(Refused, match="would make a later event impossible: cannot freeze "
                       "robot 2 at t = 5: it was killed"):
        ask({"action": "kill", "robot": 2}, 1.0)
    assert ask({"action": "kill", "robot": 3}, 1.0).robot == 3


# -- a real swarm, watched and steered from a browser ------------------------------------------

def test_the_live_page_shows_every_robot_kills_one_and_the_run_records_it(tmp_path):
    path = scenario(tmp_path, "live", n=5, t_end=40.0)
    out = tmp_path / "out"
    swarm = f"t{os.getpid()}-live"
    port = free_port()
    d = browser()
    try:
        with running_swarm(path, out, swarm, "--live", f"127.0.0.1:{port}", speed=1.0) as orc:
            d.get(f"http://127.0.0.1:{port}/")
            wait_for(lambda: set(robots_on_page(d)) == {1, 2, 3, 4, 5}, 30, "five robots drawn")
            wait_for(lambda: all(r["status"] == "active" for r in robots_on_page(d).values()),
                     30, "five active robots")
            t0 = mission_time(d)
            wait_for(lambda: (mission_time(d) or 0) > t0 + 0.5, 10, "the mission time to run")
            pid = agent_pid(swarm, 3)
            assert pid is not None
            d.find_element("css selector", 'button[data-action="kill"][data-robot="3"]').click()
            wait_for(lambda: agent_pid(swarm, 3) is None, 20, "robot 3's process to be gone")
            wait_for(lambda: robots_on_page(d).get(3, {}).get("status") == "gone", 10,
                     "the page to show robot 3 gone")
            # an action that makes no sense now is refused with the checker's message
            d.find_element("css selector", 'button[data-action="freeze"][data-robot="3"]').click()
            msg = wait_for(lambda: d.find_element("id", "message").text.startswith("refused")
                           and d.find_element("id", "message").text, 10, "the refusal")
            assert "cannot freeze robot 3 at t = " in msg and msg.endswith("it was killed")
            assert {r: v["status"] for r, v in robots_on_page(d).items() if r != 3} == {
                1: "active", 2: "active", 4: "active", 5: "active"}
            # add a robot where the user clicks: an id reserved for the page (6: the
            # scenario has 1..5), placed at the middle of the map (about the centre)
            from selenium.webdriver.common.action_chains import ActionChains
            from selenium.webdriver.support.ui import Select

            assert d.execute_script("return [...document.querySelectorAll('#add-id option')]"
                                    ".map(o => o.value)") == ["6", "7", "8", "9"]
            Select(d.find_element("id", "add-id")).select_by_value("6")
            d.find_element("css selector", '[data-action="add"]').click()
            ActionChains(d).move_to_element(d.find_element("id", "map")).click().perform()
            wait_for(lambda: robots_on_page(d).get(6, {}).get("status") in ("joining",
                                                                            "active"), 60,
                     "robot 6 on the page")
            wait_for(lambda: agent_pid(swarm, 6) is not None, 10, "robot 6's process")
            wait_for(lambda: robots_on_page(d).get(6, {}).get("status") == "active", 30,
                     "robot 6 active (it agreed on the leader with the others)")
            shot = os.environ.get("RINGLEADER_SCREENSHOT")
            if shot:  # (the README's picture: RINGLEADER_SCREENSHOT=docs/live.png)
                time.sleep(3.0)
                d.save_screenshot(shot)
            assert orc.wait(timeout=120) == 0
    finally:
        d.quit()
    net = json.loads((out / "network.json").read_text())
    kills = [e for e in net["events"] if e["action"] == "kill"]
    assert len(kills) == 1 and kills[0]["robot"] == 3 and kills[0]["source"] == "live"
    (add,) = [e for e in net["events"] if e["action"] == "add"]
    assert add["robot"] == 6 and add["source"] == "live"
    # the others heard the robot added from the page (they listen for the reserved ids)
    r1 = json.loads((out / "agents" / "robot1-1.json").read_text())
    assert r1["peers"]["peers"]["6"]["accepted"] > 100
    assert [(r["action"], r["robot"]) for r in net["live_refused"]] == [("freeze", 3)]
    assert net["unexpected_deaths"] == []
    # robot 3 leaves the record at the kill; run.mcap agrees with trajectory.csv and has it
    rows = read_csv(out / "trajectory.csv")
    assert rows[rows[:, 1] == 3][-1, 0] < kills[0]["applied_at"] + 1.5
    msgs = check_against_trajectory(out)
    assert [m["message"] for _, m in msgs["/events"]][0] == "kill robot 3 (source live)"
    assert [m["message"] for _, m in msgs["/events"]][1].startswith("add robot 6 at (")


# -- the replay ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def demo_run(tmp_path_factory) -> Path:
    """`simulate` of the demo (unicycles: trajectory.csv has theta, v, omega), once a module."""
    out = tmp_path_factory.mktemp("live") / "demo"
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "simulate",
                        str(ROOT / "scenarios" / "demo.toml"), "--out", str(out), "--no-plot"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (out / "trajectory.csv").read_text().startswith("t,id,x,y,vx,vy,status,theta,")
    return out


def test_the_replay_moved_to_a_time_shows_the_positions_of_trajectory_csv(demo_run):
    out = demo_run
    port = free_port()
    view = subprocess.Popen([sys.executable, "-m", "ringleader.cli", "view", str(out),
                             "--listen", f"127.0.0.1:{port}"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    d = browser()
    try:
        line = view.stdout.readline()
        assert f"http://127.0.0.1:{port}/" in line, line + view.stderr.read()
        d.get(f"http://127.0.0.1:{port}/")
        wait_for(lambda: mission_time(d) == 0.0, 20, "the first frame")
        rows = read_csv(out / "trajectory.csv")
        marks = d.execute_script("return [...document.querySelectorAll('.event-mark')]"
                                 ".map(e => e.dataset.event)")
        assert marks == ["kill", "add"]
        for t in (12.34, 70.0, 90.0):
            d.execute_script("const s = document.getElementById('timeline');"
                             f"s.value = '{t}'; s.dispatchEvent(new Event('change'));")
            wait_for(lambda: mission_time(d) == pytest.approx(t, abs=0.006), 10,
                     f"the replay at {t}")
            tk = rows[rows[:, 0] <= t + 1e-9][-1, 0]
            want = {int(r[1]): (r[2], r[3]) for r in rows[rows[:, 0] == tk] if r[1] >= 1}
            got = robots_on_page(d)
            live = {i: v for i, v in got.items() if v["status"] != "gone"}
            assert set(live) == set(want)
            for i, (x, y) in want.items():
                assert (live[i]["x"], live[i]["y"]) == pytest.approx((x, y), abs=1e-6)
            # unicycles: at the axle centre (x, y above) with trajectory.csv's heading
            theta = {int(r[1]): r[7] for r in rows[rows[:, 0] == tk] if r[1] >= 1}
            for i, th in theta.items():
                assert live[i]["theta"] == pytest.approx(th, abs=1e-6)
                assert live[i]["heading"], f"robot {i} drawn without its heading"
            if t > 62.0:  # robot 6 was killed at 62: drawn gone where it was last
                assert got[6]["status"] == "gone"
        # play runs the time on
        d.find_element("css selector", '[data-action="play"]').click()
        wait_for(lambda: (mission_time(d) or 0) > 91.0, 20, "the replay to play")
    finally:
        d.quit()
        view.terminate()
        view.communicate(timeout=10)


# -- unicycles: drawn at their axle centres with their heading -----------------------------------

def _observed(tmp_path, rows: dict, *, unicycle: bool, gone=(), t=5.0):
    """An orchestrator as LiveFeed reads it, its observer (the real ObserverLog) given these
    rows {id: row} as the latest accepted message of each robot; ``gone``: killed ids."""
    from types import SimpleNamespace

    from ringleader.swarm.orchestrator import ROW_WIDTH, ROW_WIDTH_UNICYCLE, ObserverLog

    log = ObserverLog(0.02, 10.0, tmp_path, window=1.0,
                      width=ROW_WIDTH_UNICYCLE if unicycle else ROW_WIDTH)
    for rid, row in rows.items():
        assert len(row) == log.width
        log.add(rid, tuple(float(v) for v in row))
    ids = sorted(rows)
    return SimpleNamespace(
        unicycle=unicycle, log=log, ids=ids, launched={i: {i + 100} for i in ids},
        agents={i: SimpleNamespace(stopped=False) for i in ids if i not in gone},
        mission_time=lambda: t, speed=1.0, link=None, event_log=[], live_refused=[],
        net=SimpleNamespace(silent_timeout=1.0, control_period=0.02),
        model=SimpleNamespace(default=SimpleNamespace(loss=0.0, latency=0.0), overrides={}))


def _row(t, x, y, vx, vy, status, lead, inc, *tail):
    return (t, x, y, vx, vy, status, lead[0], lead[1], 0.1, 0.0, inc, 250.0, 1e9, *tail)


def test_a_unicycle_missions_frame_draws_each_robot_at_its_axle_centre_with_its_heading(
        tmp_path):
    from ringleader.live.feed import LiveFeed
    from ringleader.report.metrics import formation_shape

    rng = np.random.default_rng(7)
    la = 0.35  # the mission's lookahead
    look = {1: (2.0, 0.5), 2: (-1.0, 2.0), 3: (-1.5, -1.0), 4: (1.0, -2.0), 5: (4.0, 4.0)}
    theta = {i: float(rng.uniform(-3.1, 3.1)) for i in look}
    status = {1: 0, 2: 0, 3: 1, 4: 0, 5: 0}  # 3 frozen; 5 killed below
    rows = {i: _row(4.99, x, y, 0.3, -0.2, status[i], (0.2, 0.1), i + 100, theta[i], la)
            for i, (x, y) in look.items()}
    orc = _observed(tmp_path, rows, unicycle=True, gone={5})
    f = LiveFeed(orc).frame()
    orc.log.close()
    got = {r[0]: r for r in f["robots"]}
    assert set(got) == set(look)
    axle = {}
    for i, (xl, yl) in look.items():  # eq. U2: the axle centre behind the look-ahead point
        axle[i] = (xl - la * math.cos(theta[i]), yl - la * math.sin(theta[i]))
        rid, x, y, lx, ly, st, inc, th = got[i]
        assert (x, y) == pytest.approx(axle[i], abs=1e-12)
        assert th == pytest.approx(theta[i], abs=1e-12)
        assert (lx, ly) == (0.2, 0.1) and inc == i + 100
        assert st == {3: "frozen", 5: "gone"}.get(i, "active")
    # e(t) is the axle centres' (as metrics.json's is of trajectory.csv's), not the look-ahead
    # points'
    active = [1, 2, 3, 4]
    c = np.array([0.2, 0.1])

    def err(p):
        return float(formation_shape(np.array([0] + active), np.vstack([c, [p[i] for i in active]]),
                                     np.array([0, 0, 0, 1, 0], dtype=np.int8), True).error)

    assert f["error"] == pytest.approx(err(axle), abs=1e-12)
    assert abs(err(axle) - err(look)) > 1e-3  # (the test can tell the two apart)


def test_a_point_mass_missions_frame_is_unchanged(tmp_path):
    from ringleader.live.feed import LiveFeed

    rows = {1: _row(4.99, 2.0, 0.5, 0.3, -0.2, 0, (0.2, 0.1), 101),
            2: _row(4.99, -1.0, 2.0, 0.0, 0.4, 1, (0.3, 0.1), 102),
            3: _row(1.0, -1.5, -1.0, 0.0, 0.0, 0, (0.2, 0.0), 103)}  # silent: hung
    orc = _observed(tmp_path, rows, unicycle=False)
    f = LiveFeed(orc).frame()
    orc.log.close()
    assert f["robots"] == [[1, 2.0, 0.5, 0.2, 0.1, "active", 101],
                           [2, -1.0, 2.0, 0.3, 0.1, "frozen", 102],
                           [3, -1.5, -1.0, 0.2, 0.0, "hung", 103]]


def test_the_replay_of_a_unicycle_run_gives_trajectory_csvs_axle_centres_and_headings(
        demo_run, tmp_path):
    from ringleader.live.replay import Replay

    rows = read_csv(demo_run / "trajectory.csv")
    assert rows.shape[1] == 10
    rp = Replay(demo_run)
    for t in (0.0, 12.34, 70.0, 119.99):
        f = rp.frame_at(t)
        tk = rows[rows[:, 0] <= t + 1e-9][-1, 0]
        assert f["t"] == tk
        want = {int(r[1]): r for r in rows[rows[:, 0] == tk] if r[1] >= 1}
        got = {r[0]: r for r in f["robots"] if r[5] != "gone"}
        assert set(got) == set(want)
        for i, r in want.items():
            assert got[i][1:3] == pytest.approx([r[2], r[3]], abs=1e-12)
            assert got[i][7] == pytest.approx(r[7], abs=1e-12)
        for g in (r for r in f["robots"] if r[5] == "gone"):  # where and how it was last seen
            last = rows[(rows[:, 1] == g[0]) & (rows[:, 0] <= tk)][-1]
            assert g[1:3] == pytest.approx(last[2:4].tolist()) and g[7] == pytest.approx(last[7])
    assert any(r[5] == "gone" for r in rp.frame_at(70.0)["robots"])  # (robot 6, killed at 62)
    # the same run as a point-mass trajectory.csv (its first 7 columns): no heading
    pm = tmp_path / "pm"
    pm.mkdir()
    lines = (demo_run / "trajectory.csv").read_text().splitlines()
    (pm / "trajectory.csv").write_text(
        "\n".join(",".join(ln.split(",")[:7]) for ln in lines) + "\n")
    f = Replay(pm).frame_at(12.34)
    assert f["robots"] and all(len(r) == 7 for r in f["robots"])
    u = {r[0]: r for r in rp.frame_at(12.34)["robots"]}
    assert all(r[1:7] == u[r[0]][1:7] for r in f["robots"])


TRIANGLE = [[24.0, 22.0], [29.0, 25.0], [23.0, 27.5]]


def _triangle_and_rectangle(tmp_path) -> Path:
    """hexagon.toml with a triangle (TRIANGLE) and a rectangle for obstacles, 2 s long."""
    text = (ROOT / "scenarios" / "robots" / "hexagon.toml").read_text()
    start = text.index("[[obstacles]]")
    text = (text[:start] + f"[[obstacles]]\npolygon = {TRIANGLE}\n\n[[obstacles]]\n"
            "center = [10.0, 30.0]\nhalf_size = [1.5, 0.5]\n"
            + text[text.index("\n[[robots]]", start):]).replace("t_end = 120.0", "t_end = 2.0")
    path = tmp_path / "tri.toml"
    path.write_text(text)
    return path


def test_the_page_draws_a_polygon_and_its_turned_ellipse_live_and_in_the_replay(tmp_path):
    """A triangle and a rectangle: the live page's scene (scene_info) and the replay's (read
    back from run.mcap) give the triangle's vertices and an ellipse, turned by its angle, that
    holds every vertex; the rectangle as before (Lemma 2: semi-axes sqrt(2) half sizes)."""
    from ringleader.live.feed import scene_info
    from ringleader.live.replay import Replay
    from ringleader.scenario import load_scenario

    tri = TRIANGLE
    path = _triangle_and_rectangle(tmp_path)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "simulate", str(path), "--out",
                        str(out), "--no-plot"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    live = scene_info(load_scenario(path), [1], mode="live", speed=1.0,
                      control_period=0.02)["obstacles"]
    replay = Replay(out).hello()["obstacles"]
    for obs in (live, replay):
        assert len(obs) == 2
        t, rect = obs
        assert np.allclose(t["polygon"], tri, atol=1e-9, rtol=0)
        (cx, cy), (a, b), ang = t["ellipse_center"], t["ellipse"], t["angle"]
        c, s = math.cos(ang), math.sin(ang)
        level = [((c * (x - cx) + s * (y - cy)) / a) ** 2
                 + ((-s * (x - cx) + c * (y - cy)) / b) ** 2 for x, y in tri]
        assert max(level) == pytest.approx(1.0, abs=1e-4)  # every vertex in, some on it
        assert t["active"] == pytest.approx([a * math.sqrt(2), b * math.sqrt(2)], rel=1e-4)  # r_a 1
        assert "polygon" not in rect and rect["center"] == [10.0, 30.0]
        assert rect["ellipse"] == pytest.approx([1.5 * math.sqrt(2), 0.5 * math.sqrt(2)], rel=1e-5)
    assert replay[0]["ellipse"] == pytest.approx(live[0]["ellipse"], rel=1e-5)
    assert replay[0]["angle"] == pytest.approx(live[0]["angle"], abs=1e-5)
    assert replay[0]["ellipse_center"] == pytest.approx(live[0]["ellipse_center"], abs=1e-9)


def test_a_unicycle_swarms_live_frames_have_trajectory_csvs_axle_centres_and_headings(tmp_path):
    """A real swarm of unicycles with --live: the frames the page gets put each robot where
    trajectory.csv has it near that mission time (the axle centre: the look-ahead point it says
    is lookahead = 0.5 ahead, beyond the tolerance) with trajectory.csv's heading."""
    import asyncio

    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed

    path = scenario(tmp_path, "uni", n=3, t_end=8.0)
    path.write_text(path.read_text().replace(
        "[robot]\n", '[robot]\nmodel = "unicycle"\nlookahead = 0.5\nmax_speed = 2.0\n'
        "max_turn_rate = 4.0\n", 1))
    out = tmp_path / "out"
    port = free_port()
    frames: list = []

    async def page():
        for _ in range(100):
            try:
                ws = await connect(f"ws://127.0.0.1:{port}/ws")
                break
            except OSError:
                await asyncio.sleep(0.2)
        async for m in ws:
            f = json.loads(m)
            if f.get("type") == "frame" and f.get("t") is not None and len(f["robots"]) == 3:
                frames.append(f)

    with running_swarm(path, out, f"t{os.getpid()}-uni", "--live", f"127.0.0.1:{port}",
                       speed=1.0) as orc:
        try:
            asyncio.run(asyncio.wait_for(page(), 60))
        except (ConnectionClosed, asyncio.TimeoutError):
            pass  # the run ended (the server closes): what was received is checked below
        assert orc.wait(timeout=60) == 0
    assert len(frames) > 20
    rows = read_csv(out / "trajectory.csv")
    assert rows.shape[1] == 10  # (a unicycle run's trajectory.csv: theta, v, omega)
    # the last frame of the mission itself: at its end the robots say they are leaving, and a
    # frame sent then (a race with the end) shows that, not the mission's last sample
    during = [fr for fr in frames if all(r[5] != "leaving" for r in fr["robots"])]
    assert len(during) > 20
    f = during[-1]
    tk = rows[rows[:, 0] <= f["t"] + 1e-9][-1, 0]
    assert abs(tk - f["t"]) < 0.5
    got = {r[0]: r for r in f["robots"]}
    for r in rows[(rows[:, 0] == tk) & (rows[:, 1] >= 1)]:
        rid, x, y, _lx, _ly, status, _inc, theta = got[int(r[1])]
        assert status == "active"
        assert (x, y) == pytest.approx((r[2], r[3]), abs=0.1)
        assert math.remainder(theta - r[7], 2 * math.pi) == pytest.approx(0.0, abs=0.1)


def test_foxglove_gets_a_unicycle_at_its_axle_centre_with_its_heading_and_a_polygon_outlined(
        tmp_path):
    """The bridge (live/foxglove.py) given a unicycle mission's frame: each robot's frame in
    /tf at its axle centre (computed here from the look-ahead points), its sphere and id on
    /robots/scene locked to that frame, its pose on /robots turned to theta; /obstacles with
    the triangle's outline (not its bounding box)."""
    import foxglove

    from ringleader.live.feed import LiveFeed
    from ringleader.live.foxglove import FoxgloveBridge
    from ringleader.scenario import load_scenario

    class Channel:  # (records what is logged, as if a client subscribed)
        def __init__(self):
            self.got = []

        def has_sinks(self):
            return True

        def log(self, data, log_time):
            self.got.append(json.loads(data))

    la, theta = 0.4, {1: 2.5, 2: -0.7}
    rows = {i: _row(4.99, 3.0 * i, 1.0, 0.3, -0.2, 0, (0.2, 0.1), i + 100, theta[i], la)
            for i in theta}
    orc = _observed(tmp_path, rows, unicycle=True)
    frame = LiveFeed(orc).frame()
    orc.log.close()
    b = FoxgloveBridge(foxglove, "127.0.0.1", 0, load_scenario(_triangle_and_rectangle(tmp_path)))
    try:
        b.ch = {k: Channel() for k in b.ch}
        b.publish(frame)
    finally:
        b.stop()
    ents = {e["id"]: e for e in b.ch["/robots/scene"].got[-1]["entities"]}
    frames = {f["child_frame_id"]: f for f in b.ch["/tf"].got[-1]["transforms"]}
    poses = b.ch["/robots"].got[-1]["poses"]
    for (i, th), pose in zip(theta.items(), poses):
        axle = (3.0 * i - la * math.cos(th), 1.0 - la * math.sin(th))
        f = frames[f"robot-{i}"]
        assert f["parent_frame_id"] == "world"
        assert (f["translation"]["x"], f["translation"]["y"]) == pytest.approx(axle, abs=1e-12)
        e = ents[f"robot-{i}"]
        assert (e["frame_id"], e["frame_locked"]) == (f"robot-{i}", True)
        assert e["spheres"][0]["pose"]["position"] == {"x": 0.0, "y": 0.0, "z": 0.0}
        assert (pose["position"]["x"], pose["position"]["y"]) == pytest.approx(axle, abs=1e-12)
        q = pose["orientation"]
        assert 2 * math.atan2(q["z"], q["w"]) == pytest.approx(th, abs=1e-12)
    tri, rect = b.ch["/obstacles"].got[-1]["entities"]
    assert [[q["x"], q["y"]] for q in tri["lines"][0]["points"]] == TRIANGLE
    assert not tri["cubes"] and rect["cubes"]


def test_view_and_live_refuse_bad_input_in_one_line(tmp_path):
    cases = [
        (["view", str(tmp_path / "nothing")], "not a folder"),
        (["view", str(tmp_path)], "trajectory.csv"),
        (["swarm", str(scenario(tmp_path, "x")), "--live", "localhost:http"], "--live: not"),
        (["swarm", str(scenario(tmp_path, "y")), "--live", "70000"], "--live: port"),
        (["demo", "--local", "--live", "8000"], "--live"),
        (["swarm", str(scenario(tmp_path, "z")), "--foxglove", "localhost:ws"], "--foxglove: not"),
        (["demo", "--local", "--foxglove", "8765"], "--foxglove"),
    ]
    for argv, want in cases:
        r = subprocess.run([sys.executable, "-m", "ringleader.cli", *argv],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, (argv, r.stderr)
        assert want in r.stderr and r.stderr.count("\n") == 1, (argv, r.stderr)
        assert "Traceback" not in r.stderr


def test_a_page_port_in_use_is_one_line_naming_the_flag_and_exit_1(tmp_path):
    # The environment refused (as a Zenoh port in use: test_security), not bad input (exit 2).
    import socket

    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "simulate",
                        str(ROOT / "scenarios/paper/example1.toml"), "--out", str(out),
                        "--no-plot"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    held = socket.socket()
    held.bind(("127.0.0.1", 0))
    held.listen()
    port = held.getsockname()[1]
    try:
        cases = [(["view", str(out), "--listen", f"127.0.0.1:{port}"], "--listen"),
                 (["swarm", str(scenario(tmp_path, "x")), "--live", f"127.0.0.1:{port}"],
                  "--live"),
                 (["swarm", str(scenario(tmp_path, "y")), "--foxglove", f"127.0.0.1:{port}"],
                  "--foxglove")]
        for argv, flag in cases:
            r = subprocess.run([sys.executable, "-m", "ringleader.cli", *argv],
                               capture_output=True, text=True, timeout=60)
            assert r.returncode == 1, (argv, r.returncode, r.stderr)
            assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, (argv, r.stderr)
            assert f"{flag}: cannot listen on 127.0.0.1:{port}" in r.stderr, (argv, r.stderr)
    finally:
        held.close()


def test_what_a_page_sends_cannot_crash_the_server_and_only_its_own_files_are_served():
    import asyncio
    import urllib.error
    import urllib.request

    from websockets.asyncio.client import connect

    from ringleader.live.server import MAX_MESSAGE, LiveServer

    server = LiveServer("127.0.0.1", 0, {"type": "hello", "mode": "live"})
    url = server.start()
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            page = r.read().decode()
        assert 'id="mission-time"' in page and "app.js" in page
        for path in ("../pyproject.toml", "..%2f__init__.py", "server.py", "nothing.js"):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(url + path, timeout=10)
            e.value.close()
            assert e.value.code == 404

        async def hostile():
            async with connect(url.replace("http", "ws") + "ws") as ws:
                assert json.loads(await ws.recv()) == {"type": "hello", "mode": "live"}
                for junk in ("not json", "[1, 2]", "null", '{"type": "action"}',
                             json.dumps({"type": "action", "action": "kill", "robot": 1e309})):
                    await ws.send(junk)
                try:
                    await ws.send("x" * (MAX_MESSAGE + 1))  # too big: this connection ends
                    await asyncio.wait_for(ws.recv(), 5)
                except Exception:
                    pass
            async with connect(url.replace("http", "ws") + "ws") as ws:  # still serving
                assert json.loads(await ws.recv())["type"] == "hello"
                server.publish({"type": "frame", "t": float("nan"), "robots": []})
                frame = json.loads(await asyncio.wait_for(ws.recv(), 5))
                assert frame == {"type": "frame", "t": None, "robots": []}

        asyncio.run(hostile())
        # only the action that is JSON (without NaN or Infinity) was queued for the
        # orchestrator (which refuses it: no action named); the rest were dropped
        reqs = server.take_requests()
        assert [r for r, _answer in reqs] == [{"type": "action"}]
    finally:
        server.stop()


# -- the link matrix: per-link delivery measured by the robots ---------------------------------

def link_title(d, sender: int, receiver: int) -> str:
    """The matrix's title (tooltip) with the pointer over the cell sender -> receiver (row,
    column), as a user sees it: the pointer moved there by the browser."""
    from selenium.webdriver.common.action_chains import ActionChains

    cv = d.find_element("id", "links")
    d.execute_script("arguments[0].scrollIntoView({block: 'center'})", cv)
    ids = sorted(robots_on_page(d))
    w, cw, ch = d.execute_script("const c = document.getElementById('links');"
                                 "return [c.width, c.clientWidth, c.clientHeight]")
    pad = 16 if len(ids) <= 24 else 0
    s = (w - pad) / len(ids)
    k = w / cw
    x = (pad + (ids.index(receiver) + 0.5) * s) / k
    y = (pad + (ids.index(sender) + 0.5) * s) / k
    ActionChains(d).move_to_element_with_offset(cv, int(x - cw / 2), int(y - ch / 2)).perform()
    assert cv.get_attribute("data-from") == str(sender), \
        f"the pointer is not over that cell: {cv.get_attribute('title')!r}"
    assert cv.get_attribute("data-to") == str(receiver)
    return cv.get_attribute("title")


def link_hue(d, sender: int, receiver: int) -> str:
    """'red', 'green' or 'other': the colour the matrix draws the cell sender -> receiver in."""
    ids = sorted(robots_on_page(d))
    r, g, b = d.execute_script(
        "const [ids, a, b] = arguments; const c = document.getElementById('links');"
        "const pad = ids.length <= 24 ? 16 : 0, s = (c.width - pad) / ids.length;"
        "const x = pad + (ids.indexOf(b) + 0.5) * s, y = pad + (ids.indexOf(a) + 0.5) * s;"
        "return [...c.getContext('2d').getImageData(x, y, 1, 1).data].slice(0, 3);",
        ids, sender, receiver)
    return "red" if r > 2 * g else "green" if g > 2 * r else "other"


def measured(title: str) -> tuple[int, int]:
    """(got, said) from a cell's title: '... (measured: 51 of 102 states in the last 2.0 s)'."""
    import re

    m = re.search(r"(\d+) % delivered \(measured: (\d+) of (\d+) states in the last", title)
    assert m, title
    pct, got, said = (int(v) for v in m.groups())
    assert said > 0 and pct == round(100 * min(1, got / said)), title
    return got, said


ONEWAY = """
[[events]]
t = 2.0
action = "partition"
groups = [[1], [2, 3, 4]]
oneway = true
"""

LOSSY_LINK = """
[[network.links]]
from = [2]
to = [3]
loss = 0.5
"""


def test_the_link_matrix_shows_measured_delivery_and_a_one_way_partition_one_way(tmp_path):
    """Robot 1's messages are blocked towards 2, 3, 4 (a one-way partition), theirs still reach
    it; the link 2 -> 3 loses half its messages ([[network.links]]). The matrix shows what the
    robots measured: 1 -> 2 at 0 % (red), 2 -> 1 delivering (green), 2 -> 3 about half, and
    that figure agrees with network.json's per-link count after the run."""
    path = scenario(tmp_path, "links", n=4, t_end=16.0, events=ONEWAY, network=LOSSY_LINK)
    out = tmp_path / "out"
    swarm = f"t{os.getpid()}-links"
    port = free_port()
    d = browser()
    try:
        with running_swarm(path, out, swarm, "--live", f"127.0.0.1:{port}", speed=1.0) as orc:
            d.get(f"http://127.0.0.1:{port}/")
            wait_for(lambda: set(robots_on_page(d)) == {1, 2, 3, 4}, 30, "four robots drawn")
            # a window wholly after the partition (t = 2; the window is 2 s)
            wait_for(lambda: (mission_time(d) or 0) > 5.0, 30, "the mission past t = 5")
            for j in (2, 3, 4):
                t_blocked = wait_for(lambda j=j: (lambda t: measured(t)[0] == 0 and t)(
                    link_title(d, 1, j)), 10, f"1 -> {j} at 0 %")
                assert "0 % delivered" in t_blocked and "partitioned (one-way)" in t_blocked
                assert link_hue(d, 1, j) == "red"
                # the other way delivers (most of it: a loaded machine may drop some; what
                # the robots lose is what the figure is for)
                back = wait_for(lambda j=j: (lambda t: measured(t)[0] >= 0.6 * measured(t)[1]
                                             and t)(link_title(d, j, 1)), 10, f"{j} -> 1 up")
                assert "not partitioned" in back and link_hue(d, j, 1) != "red", back
            assert "not partitioned" in link_title(d, 3, 4)
            wait_for(lambda: (mission_time(d) or 0) > 10.0, 30, "the mission past t = 10")
            figures = []
            for _ in range(3):  # three windows, a second apart: their median
                lossy = link_title(d, 2, 3)
                assert "loss 0.5 set" in lossy, lossy
                got, said = measured(lossy)
                figures.append(got / said)
                time.sleep(1.0)
            figure = sorted(figures)[1]
            assert 0.25 <= figure <= 0.75, figures
            assert orc.wait(timeout=60) == 0
    finally:
        d.quit()
    net = json.loads((out / "network.json").read_text())
    # the page's numerator is the receiver's count of accepted states, which network.json has
    # per link for the whole run: the same figure over 2 s and over 16 s, within the noise of
    # a 2 s window of ~100 coin flips
    run = net["links"]["2->3"]["accepted"] / net["sent"]["2"]
    assert abs(figure - run) < 0.15, (figures, run)
    assert net["links"]["3->2"]["accepted"] / net["sent"]["3"] > 0.9
    # robot 1 was heard by 2 before the partition only (t < 2 of 16)
    assert net["links"]["1->2"]["accepted"] / net["sent"]["1"] < 0.2
    assert net["live_links"]["reports"] > 0 and net["live_links"]["rejected"] == {}


def test_a_link_report_is_untrusted_input():
    """What a peer says on links/<id> (docs/protocol.md "Link counts") is checked before the
    observer keeps it: its own key, a launched incarnation, mission ids, bounded counts."""
    from ringleader.live.links import decode_links, encode_links, links_max_bytes

    ids, launched = {1, 2, 3}, {1: {7}, 2: {9}}
    ok = encode_links(1, 7, 100, {2: 50, 3: 0})
    assert decode_links(1, ok, ids=ids, launched=launched) == ((1, 7, {2: 50}), "")
    bad = [
        (1, b"x" * (links_max_bytes(3) + 1), "oversize"),
        (1, b"not json", "malformed"),
        (1, b"[1, 2]", "malformed"),
        (1, json.dumps({"v": 1, "id": 1, "inc": 7, "sent": 1, "acc": [], "x": 0}).encode(),
         "malformed"),
        (1, json.dumps({"v": 2, "id": 1, "inc": 7, "sent": 1, "acc": []}).encode(), "version"),
        (2, ok, "spoofed"),
        (3, encode_links(3, 1, 1, {}), "unknown_robot"),
        (1, encode_links(1, 8, 1, {}), "unknown_incarnation"),
        (1, encode_links(1, 7, 1, {9: 1}), "sender"),
        (1, encode_links(1, 7, 1, {1: 1}), "sender"),
        (1, b'{"v":1,"id":1,"inc":7,"sent":1,"acc":[[2,1],[2,1]]}', "sender"),
        (1, b'{"v":1,"id":1,"inc":7,"sent":1,"acc":[[2,-1]]}', "count"),
        (1, b'{"v":1,"id":1,"inc":7,"sent":1,"acc":[[2,NaN]]}', "count"),
        (1, b'{"v":1,"id":1,"inc":7,"sent":1e3,"acc":[]}', "count"),
        (1, b'{"v":1,"id":1,"inc":7,"sent":1,"acc":[[2,1,3]]}', "malformed"),
        (None, ok, "spoofed"),
    ]
    for key_id, payload, why in bad:
        assert decode_links(key_id, payload, ids=ids, launched=launched) == (None, why), payload


# -- --foxglove: the live run through Foxglove's WebSocket protocol -----------------------------

def test_foxglove_clients_get_the_live_run_on_run_mcaps_topics(tmp_path):
    """A client speaking Foxglove's WebSocket protocol (subprotocol foxglove.sdk.v1: what the
    Foxglove app opens) is advertised run.mcap's topics and schemas, and gets every robot on
    /robots/scene (locked to its frame) and its frame on /tf at mission time, where
    trajectory.csv has it, and the measured links."""
    import asyncio
    import struct

    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed

    path = scenario(tmp_path, "fox", n=3, t_end=10.0)
    out = tmp_path / "out"
    swarm = f"t{os.getpid()}-fox"
    port = free_port()
    seen: dict = {"scene": [], "tf": [], "links": [], "topics": {}}

    async def client():
        for _ in range(100):
            try:
                ws = await connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"])
                break
            except OSError:
                await asyncio.sleep(0.2)
        chans = {}
        async for m in ws:
            if isinstance(m, str):
                j = json.loads(m)
                if j["op"] == "advertise":
                    for c in j["channels"]:
                        chans[c["id"]] = c["topic"]
                        seen["topics"][c["topic"]] = c["schemaName"]
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": k, "channelId": k} for k in chans]}))
                continue
            assert m[0] == 1  # message data: subscription id, log time (ns), payload
            sid, ns = struct.unpack_from("<IQ", m, 1)
            msg = json.loads(m[13:])
            if chans[sid] == "/robots/scene":
                seen["scene"].append((ns, msg))
            elif chans[sid] == "/tf":
                seen["tf"].append((ns, msg))
            elif chans[sid] == "/links" and msg["links"]:
                seen["links"].append(msg)

    with running_swarm(path, out, swarm, "--foxglove", f"127.0.0.1:{port}", speed=1.0) as orc:
        try:
            asyncio.run(asyncio.wait_for(client(), 60))
        except (ConnectionClosed, asyncio.TimeoutError):
            pass  # the run ended (the server closes): what was received is checked below
        assert orc.wait(timeout=60) == 0
    from ringleader.report.mcap import TOPICS

    assert {t: s for t, s in TOPICS.items() if t != "/network"}.items() \
        <= seen["topics"].items()
    assert len(seen["scene"]) > 50
    ns, last = seen["scene"][-1]
    ids = {e["id"]: e for e in last["entities"]}
    assert set(ids) == {"robot-1", "robot-2", "robot-3"}
    assert all(e["metadata"] == [{"key": "status", "value": "active"}] for e in ids.values())
    assert all((e["frame_id"], e["frame_locked"]) == (i, True) for i, e in ids.items())
    # the last frames' positions are trajectory.csv's near that mission time (the robots
    # stand in their formation about a fixed leader by then)
    assert len(seen["tf"]) > 50
    ns, tf = seen["tf"][-1]
    frames = {f["child_frame_id"]: f["translation"] for f in tf["transforms"]}
    assert set(frames) == {"robot-1", "robot-2", "robot-3"}
    rows = read_csv(out / "trajectory.csv")
    tk = rows[rows[:, 0] <= ns / 1e9 + 1e-9][-1, 0]
    assert abs(tk - ns / 1e9) < 0.5
    for r in rows[(rows[:, 0] == tk) & (rows[:, 1] >= 1)]:
        p = frames[f"robot-{int(r[1])}"]
        assert (p["x"], p["y"]) == pytest.approx((r[2], r[3]), abs=0.1)
    links = {(e["from"], e["to"]): e for e in seen["links"][-1]["links"]}
    assert set(links) == {(j, i) for j in (1, 2, 3) for i in (1, 2, 3) if j != i}
    assert all(e["said"] > 0 and e["delivery"] > 0.6 for e in links.values())


def test_the_observer_measures_a_link_over_its_window_and_a_flood_costs_one_decode():
    """LinkMeter (live/links.py) with reports handed to it as Zenoh would: j -> i is i's
    accepted count of j over the window against the seq j said meanwhile; a robot's restart
    starts its window again; a flood on one key is decoded once per drain."""
    from types import SimpleNamespace

    from ringleader.live.links import LINKS_WINDOW_S, LinkMeter, encode_links

    class Ring:
        def __init__(self):
            self.q = []

        def try_recv(self):
            return self.q.pop(0) if self.q else None

    class P(bytes):  # (a payload whose len() and to_bytes() Zenoh's ZBytes has)
        def to_bytes(self):
            return bytes(self)

    orc = SimpleNamespace(ids=[1, 2], launched={1: {5}, 2: {6}}, link=SimpleNamespace(
        prefix="ringleader/s"), log=SimpleNamespace(last={}))
    m = LinkMeter(orc)
    m._sub = ring = Ring()
    acc1 = acc2 = 0  # 1 accepts all of 2's states; 2 none of 1's (a one-way partition)
    t = 1000.0
    for k in range(6):  # reports every 0.5 s: 25 states said by each in between
        seq = {1: 25 * k, 2: 25 * k}
        orc.log.last = {r: (0.0,) * 10 + (inc, seq[r]) for r, inc in ((1, 5), (2, 6))}
        acc1 = 25 * k
        ring.q += [SimpleNamespace(key_expr="ringleader/s/links/1",
                                   payload=P(encode_links(1, 5, seq[1], {2: acc1}))),
                   SimpleNamespace(key_expr="ringleader/s/links/2",
                                   payload=P(encode_links(2, 6, seq[2], {1: acc2})))]
        assert m.drain(t + 0.5 * k) == 2
    cells = {(j, i): (got, said) for j, i, got, said, _ in m.cells(t + 2.5)}
    assert cells == {(2, 1): (100, 100), (1, 2): (0, 100)}  # the last 2 s: 4 periods
    assert all(span >= LINKS_WINDOW_S for *_, span in m.cells(t + 2.5))
    # a flood of 1000 reports on robot 1's key: one decode, the newest
    ring.q += [SimpleNamespace(key_expr="ringleader/s/links/1",
                               payload=P(encode_links(1, 5, 999, {2: n}))) for n in range(1000)]
    assert m.drain(t + 3.0) == 1 and m.superseded == 999
    assert m._hist[1][-1][2] == {2: 999}
    # a report of robot 1 under a new incarnation (restarted: launched) starts its window again
    orc.launched[1].add(7)
    ring.q.append(SimpleNamespace(key_expr="ringleader/s/links/1",
                                  payload=P(encode_links(1, 7, 0, {}))))
    m.drain(t + 3.5)
    assert len(m._hist[1]) == 1 and not [c for c in m.cells(t + 3.5) if c[1] == 1]
    # nothing that arrives raises or is kept: bad keys, junk
    ring.q += [SimpleNamespace(key_expr="ringleader/s/links/007", payload=P(b"{}")),
               SimpleNamespace(key_expr="ringleader/s/links/2", payload=P(b"\xff" * 50))]
    assert m.drain(t + 4.0) == 0
    assert m.rejected == {"spoofed": 1, "malformed": 1}
