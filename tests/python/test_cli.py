"""The ``ringleader`` command end to end, as a user runs it (a real subprocess)."""

import hashlib
import json
import subprocess
import sys

import pytest

from conftest import PAPER

PAPER_NAMES = ["example1", "example2", "example2_traditional", "scenario1", "scenario2",
               "scenario3"]


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ringleader.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", PAPER_NAMES)
def test_simulate_writes_trajectory_metrics_and_plot(name, tmp_path):
    out = tmp_path / "o"
    r = _run("simulate", str(PAPER / f"{name}.toml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert str(out) in r.stdout
    csv = (out / "trajectory.csv").read_text().splitlines()
    assert csv[0].startswith("t,id,x,y,vx,vy")
    m = json.loads((out / "metrics.json").read_text())
    # rows at exactly t_end, one per present body
    last_t = csv[-1].split(",")[0]
    assert float(last_t) == m["t_end"]
    n_last = sum(1 for row in csv[1:] if row.split(",")[0] == last_t)
    has_leader = name not in ("example2", "example2_traditional")
    assert n_last == len(m["final_robot_ids"]) + (1 if has_leader else 0)
    for key in ("final_sides", "final_radii", "final_side_spread", "min_pair_distance",
                "min_clearance", "time_to_formation", "leader_final_position"):
        assert key in m
    png = (out / "plot.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_simulate_is_deterministic_to_the_byte(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        r = _run("simulate", str(PAPER / "scenario2.toml"), "--out", str(d))
        assert r.returncode == 0, r.stderr
    for f in ("trajectory.csv", "metrics.json", "plot.png"):
        assert _digest(a / f) == _digest(b / f), f


def test_default_output_folder_is_out_name_in_the_current_directory(tmp_path):
    r = _run("simulate", str(PAPER / "example2.toml"), "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "example2" / "trajectory.csv").exists()


def test_t_end_and_dt_overrides(tmp_path):
    r = _run("simulate", str(PAPER / "scenario1.toml"), "--out", str(tmp_path), "--t-end", "2",
             "--dt", "0.0005", "--no-plot")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["t_end"] == 2.0 and m["dt"] == 0.0005
    assert (tmp_path / "trajectory.csv").read_text().splitlines()[-1].startswith("2,")


def test_demo_runs_six_robot_processes_and_prints_a_summary(tmp_path):
    # The README's main job, faster than its default x2 so the suite stays short.
    r = _run("demo", "--speed", "6", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "7 robot processes over Zenoh" in r.stdout and "never touched" in r.stdout
    out = tmp_path / "out" / "demo"
    for f in ("trajectory.csv", "metrics.json", "network.json", "plot.png", "swarm.gif"):
        assert (out / f).exists(), f
    m = json.loads((out / "metrics.json").read_text())
    assert m["final_robot_ids"] == [1, 2, 3, 4, 5, 7]  # lost robot 6, gained robot 7
    assert m["final_side_spread"] < 0.15  # a hexagon (sheared by the motion)
    n = json.loads((out / "network.json").read_text())
    assert 0.85 < n["delivery_ratio"] < 0.95  # 10% loss on every link
    assert n["unexpected_deaths"] == []


def test_demo_local_predicts_the_same_run_in_one_process(tmp_path):
    r = _run("demo", "--local", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "out" / "demo-local" / "metrics.json").read_text())
    assert m["final_robot_ids"] == [1, 2, 3, 4, 5, 7]
    assert m["final_side_spread"] < 0.12
    assert not m["collided"]


BAD = {
    "malformed": ("name = 'x'\n[robot\n", "", "TOML"),
    "unknown_key": ("name='x'\nbogus=1\n", "bogus", "unknown"),
    "negative_mass": (None, "robot.mass", ""),
    "nan": (None, "formation.radius", ""),
    "t_end": (None, "run.t_end", ""),
    "dup_id": (None, "robots[1].id", ""),
    "event_unknown_robot": (None, "events[0].robot", ""),
}

GOOD = """name = "x"
[robot]
mass = {mass}
damping = 1.0
kd = 9.0
[formation]
radius = {radius}
ks = 1.0
kr = 0.15
charge = 10.0
[leader]
position = [0.0, 0.0]
fixed = true
[[robots]]
position = [1.0, 1.0]
{id1}
[[robots]]
position = [2.0, 1.0]
{id2}
{events}
[run]
t_end = {t_end}
"""


def _file(case):
    kw = dict(mass="1.0", radius="3.0", t_end="1.0", id1="", id2="", events="")
    if case == "negative_mass":
        kw["mass"] = "-1.0"
    elif case == "nan":
        kw["radius"] = "nan"
    elif case == "t_end":
        kw["t_end"] = "0.0"
    elif case == "dup_id":
        kw["id1"] = kw["id2"] = "id = 3"
    elif case == "event_unknown_robot":
        kw["events"] = '[[events]]\nt = 0.5\naction = "kill"\nrobot = 9'
    return GOOD.format(**kw)


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_exits_2_with_one_line_naming_file_and_key(case, tmp_path):
    text, key, word = BAD[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(text if text is not None else _file(case))
    r = _run("simulate", str(path), "--out", str(tmp_path / "o"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(path) in lines[0] and "Traceback" not in r.stderr
    assert key in lines[0] and word in lines[0]
    assert not (tmp_path / "o").exists()  # nothing written on bad input


def test_bad_flags_and_missing_file_exit_2(tmp_path):
    r = _run("simulate", str(tmp_path / "nope.toml"))
    assert r.returncode == 2 and "nope.toml" in r.stderr and "Traceback" not in r.stderr
    r = _run("simulate", str(PAPER / "scenario1.toml"), "--t-end", "nan")
    assert r.returncode == 2 and "--t-end" in r.stderr
    r = _run("simulate", str(PAPER / "scenario1.toml"), "--t-end", "-1", "--out", str(tmp_path))
    assert r.returncode == 2 and "--t-end" in r.stderr
    r = _run("frobnicate")
    assert r.returncode == 2
