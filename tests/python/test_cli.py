"""The ``ringleader`` command end to end, as a user runs it (a real subprocess)."""

import hashlib
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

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
    # plot.svg, drawn without matplotlib: an SVG with the map, e(t) and each final robot's id
    root = ET.parse(out / "plot.svg").getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    ids = {e.get("id") for e in root.iter() if e.get("id")}
    assert {"map", "error"} <= ids
    assert {f"end-{i}" for i in m["final_robot_ids"]} <= ids
    assert not (out / "plot.png").exists()  # (only with --png)
    assert "plot.svg" in r.stdout and "plot.png" not in r.stdout


def test_simulate_png_writes_plot_png_too(tmp_path):
    out = tmp_path / "o"
    r = _run("simulate", str(PAPER / "scenario1.toml"), "--out", str(out), "--png")
    assert r.returncode == 0, r.stderr
    png = (out / "plot.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert (out / "plot.svg").exists()
    assert f"wrote {out}/trajectory.csv, plot.svg, plot.png, metrics.json, run.mcap" in r.stdout


def test_simulate_is_deterministic_to_the_byte(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        r = _run("simulate", str(PAPER / "scenario2.toml"), "--out", str(d), "--png")
        assert r.returncode == 0, r.stderr
    for f in ("trajectory.csv", "metrics.json", "plot.svg", "plot.png", "run.mcap"):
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
    for f in ("trajectory.csv", "metrics.json", "network.json", "plot.svg", "swarm.gif",
              "run.mcap"):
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


# name -> (file text or None for GOOD with _file(name)'s change, the key the error names,
#          "key: reason" as the one line says it: what is wrong and what is allowed)
BAD = {
    "malformed": ("name = 'x'\n[robot\n", "invalid TOML",
        "invalid TOML: Expected ']' at the end of a table declaration (at line 2"),
    "unknown_key": ("name='x'\nbogus=1\n", "bogus",
        'bogus: unknown key (allowed: avoidance, events,'),
    "negative_mass": (None, "robot.mass",
        'robot.mass: must be > 0, got -1'),
    "nan": (None, "formation.radius",
        'formation.radius: must be finite, got nan'),
    "t_end": (None, "run.t_end",
        'run.t_end: t_end must be > 0, got 0'),
    "dup_id": (None, "robots[1].id",
        'robots[1].id: duplicate robot id 3 (also robots[0])'),
    "event_unknown_robot": (None, "events[0].robot",
        'events[0].robot: cannot kill robot 9 at t = 0.5: no such robot'),
    # values that ended in a traceback (or a MemoryError) before they were bounded
    "id_above_u16": (None, "robots[0].id",
        'robots[0].id: must be <= 65535 (robot ids are 16-bit on the wire), got 70000'),
    "add_id_above_u16": (None, "events[0].robot",
        'events[0].robot: must be <= 65535'),
    "group_id_above_u16": (None, "events[0].groups[1][0]",
        'events[0].groups[1][0]: must be <= 65535'),
    "silent_timeout_1e308": (None, "network.silent_timeout",
        'network.silent_timeout: must be at most 1e+12 in magnitude, got 1e+308'),
    "skew_1e308": (None, "network.skew.1",
        'network.skew.1: must be at most 1e+12 in magnitude'),
    "skew_id_above_u16": (None, "network.skew.70000",
        'network.skew.70000: must be <= 65535'),
    "latency_above_a_day": (None, "network.latency",
        "network.latency: must be at most one day (86400 s), got '2e5s'"),
    "t_end_1e12": (None, "run.t_end",
        'run.t_end: t_end must be at most 1e+09 (mission seconds), got 1e+12'),
    "samples_above_bound": (None, "run.sample",
        'run.sample: t_end / sample = 1e+08 samples, at most 10000000'),
    "dt_subnormal": (None, "run.dt",
        'run.dt: t_end / dt = inf integration steps, at most 1e+12'),
    "half_size_tiny": (None, "obstacles[0].half_size",
        'obstacles[0].half_size: both components must be at least 1e-12'),
    "mass_tiny": (None, "robot.mass",
        'robot.mass: must be at least 1e-12, got 1e-308'),
    "seventeen_obstacles": (None, "obstacles[16]",
        "obstacles[16]: at most 16 obstacles (the core's capacity), got 17"),
    "integer_of_5000_digits": ("name = 'x'\nn = " + "1" * 5000 + "\n", "invalid TOML",
        'invalid TOML: Exceeds the limit (4300 digits)'),
    "long_dotted_key": ("a." * 100000 + "b = 1\n", "invalid TOML",
        'invalid TOML: a dotted key of more than 64 parts (at line 1)'),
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
{obstacles}
[[robots]]
position = [1.0, 1.0]
{id1}
[[robots]]
position = [2.0, 1.0]
{id2}
{events}
[run]
t_end = {t_end}
{run}
{network}
"""

OBSTACLE = "[avoidance]\nra = 1.0\nkp = 0.0\ntau = 4.0\n" + \
    "[[obstacles]]\ncenter = [20.0, 20.0]\nhalf_size = [{half}, 1.0]\n"


def _file(case):
    kw = dict(mass="1.0", radius="3.0", t_end="1.0", id1="", id2="", events="", run="",
              network="", obstacles="")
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
    elif case == "id_above_u16":
        kw["id1"] = "id = 70000"
    elif case == "add_id_above_u16":
        kw["events"] = '[[events]]\nt = 0.5\naction = "add"\nrobot = 70000\nposition = [5.0, 5.0]'
    elif case == "group_id_above_u16":
        kw["events"] = '[[events]]\nt = 0.5\naction = "partition"\ngroups = [[1], [70000]]'
        kw["network"] = "[network]"
    elif case == "silent_timeout_1e308":
        kw["network"] = "[network]\nsilent_timeout = 1e308"
    elif case == "skew_1e308":
        kw["network"] = '[network]\nskew = { "1" = 1e308 }'
    elif case == "skew_id_above_u16":
        kw["network"] = '[network]\nskew = { "70000" = 0.1 }'
    elif case == "latency_above_a_day":
        kw["network"] = '[network]\nlatency = "2e5s"'
    elif case == "t_end_1e12":
        kw["t_end"] = "1e12"
    elif case == "samples_above_bound":
        kw["t_end"] = "1e6"
    elif case == "dt_subnormal":
        kw["run"] = "dt = 5e-324"
    elif case == "half_size_tiny":
        kw["obstacles"] = OBSTACLE.format(half="1e-308")
    elif case == "mass_tiny":
        kw["mass"] = "1e-308"
    elif case == "seventeen_obstacles":
        kw["obstacles"] = OBSTACLE.format(half="1.0") + "".join(
            f"[[obstacles]]\ncenter = [20.0, {30.0 + 5 * i}]\nhalf_size = [1.0, 1.0]\n"
            for i in range(16))
    return GOOD.format(**kw)


def _one_line_naming(r, *names):
    """Exit status 2, exactly one line on stderr, no traceback, every name in that line."""
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr[-2000:]
    for name in names:
        assert name in lines[0], (name, lines[0])
    return lines[0]


def _bad_file(tmp_path, case):
    text = BAD[case][0]
    path = tmp_path / f"{case}.toml"
    path.write_text(text if text is not None else _file(case))
    return path


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_exits_2_with_one_line_naming_file_and_key(case, tmp_path):
    path = _bad_file(tmp_path, case)
    r = _run("simulate", str(path), "--out", str(tmp_path / "o"))
    _one_line_naming(r, str(path), BAD[case][1], BAD[case][2])
    assert not (tmp_path / "o").exists()  # nothing written on bad input


def test_the_good_file_the_bad_cases_start_from_runs(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(_file("none"))
    r = _run("simulate", str(path), "--out", str(tmp_path / "o"), "--no-plot")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("case", sorted(BAD))
def test_swarm_with_a_bad_scenario_exits_2_with_one_line_and_starts_nothing(case, tmp_path):
    path = _bad_file(tmp_path, case)
    r = _run("swarm", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-gif")
    _one_line_naming(r, str(path), BAD[case][1], BAD[case][2])
    assert not (tmp_path / "o").exists()


# the flag, what is wrong and what is allowed
@pytest.mark.parametrize("flags,names", [
    (["--loss", "2"], ["--loss: invalid probability '2': must be in [0, 1]"]),
    (["--latency=-5ms"], ["--latency: a duration must be >= 0, got '-5ms'"]),
    # a bare number is not taken as seconds (docs/scenarios.md, "Durations")
    (["--latency", "50"], ["--latency: duration '50' has no unit (write \"50ms\" or \"50s\""]),
    (["--jitter", "5 parsecs"], ["--jitter: not a duration: '5 parsecs'"]),
    (["--burst", "0.5"], ["--burst: expected P_ENTER,P_EXIT[,LOSS_BAD] with P_ENTER, P_EXIT > 0"]),
    (["--speed", "0"], ["--speed: must be 0.001..1000, got 0.0"]),
    (["--speed", "nan"], ["--speed: must be 0.001..1000, got nan"]),
    (["--seed", "-1"], ["--seed: must be 0 <= seed < 2^63"]),
    (["--swarm-name", "a/b"], ["--swarm-name: letters, digits, _ and - only"]),
])
def test_swarm_bad_flags_exit_2_with_one_line_naming_the_flag(flags, names, tmp_path):
    r = _run("swarm", str(PAPER / "example1.toml"), "--out", str(tmp_path / "o"), "--quiet",
             "--no-gif", *flags)
    _one_line_naming(r, *names)
    assert not (tmp_path / "o").exists()


def _agent(scenario, *flags):
    return _run("agent", "--scenario", str(scenario), "--swarm", "cli-test-never-started",
                "--start-timeout", "1", *flags)


@pytest.mark.parametrize("case", sorted(BAD))
def test_agent_with_a_bad_scenario_exits_2_with_one_line_naming_file_and_key(case, tmp_path):
    path = _bad_file(tmp_path, case)
    r = _agent(path, "--id", "1")
    _one_line_naming(r, str(path), BAD[case][1], BAD[case][2])


@pytest.mark.parametrize("flags,names", [
    (["--id", "99"], ["--id: robot 99 is not in", "example1.toml"]),  # not in the scenario
    (["--id", "1", "--loss", "2"], ["--loss: invalid probability '2': must be in [0, 1]"]),
    (["--id", "1", "--latency", "50"], ["--latency: duration '50' has no unit"]),
    (["--id", "1", "--speed", "0"], ["--speed: must be 0.001..1000, got 0.0"]),
    (["--id", "1", "--position", "1,nan"], ["--position: not finite: '1,nan'"]),
    (["--id", "1", "--nice", "30"], ["--nice: must be 0..19"]),
])
def test_agent_bad_flags_exit_2_with_one_line_naming_the_flag(flags, names):
    _one_line_naming(_agent(PAPER / "example1.toml", *flags), *names)


def test_bad_flags_and_missing_file_exit_2(tmp_path):
    _one_line_naming(_run("simulate", str(tmp_path / "nope.toml")), str(tmp_path / "nope.toml"),
                     "cannot read file: No such file or directory")
    _one_line_naming(_run("simulate", str(PAPER / "scenario1.toml"), "--t-end", "nan"),
                     "--t-end: must be finite, got 'nan'")
    for flags, reason in ((["--t-end", "-1"], "--t-end: t_end must be > 0, got -1"),
                          (["--t-end", "1e12"], "--t-end: t_end must be at most 1e+09"),
                          (["--dt", "1e-15"], "--dt: t_end / dt = 5e+16 integration steps, at "
                           "most 1e+12 (raise dt or lower t_end)")):
        r = _run("simulate", str(PAPER / "scenario1.toml"), *flags, "--out", str(tmp_path / "o"))
        _one_line_naming(r, str(PAPER / "scenario1.toml"), reason)
    assert not (tmp_path / "o").exists()
    _one_line_naming(_run("frobnicate"), "invalid choice: 'frobnicate' (choose from 'simulate'")
    _one_line_naming(_run("demo", "--speed", "0"), "--speed: must be > 0")


def test_a_duration_without_a_unit_in_a_file_is_refused_as_in_a_flag(tmp_path):
    p = tmp_path / "bare.toml"
    p.write_text(GOOD.format(mass="1.0", radius="3.0", t_end="1.0", id1="", id2="", events="",
                             run="", network='[network]\nlatency = "50"', obstacles=""))
    _one_line_naming(_run("simulate", str(p), "--out", str(tmp_path / "o")), str(p),
                     "network.latency: duration '50' has no unit (write \"50ms\" or \"50s\"")


# ------------------------------------------------------------------ what a new user meets


def test_version_prints_the_installed_version():
    from importlib.metadata import version

    r = _run("--version")
    assert r.returncode == 0, r.stderr
    assert r.stdout == f"ringleader {version('ringleader')}\n"


def test_bare_ringleader_names_the_commands_in_one_line():
    r = _run()
    line = _one_line_naming(r, "simulate", "swarm", "demo", "ringleader -h")
    assert "required" not in line and "cmd" not in line.split()


@pytest.mark.parametrize("cmd", ["simulate", "swarm", "agent", "router", "relay", "demo", None])
def test_help_is_plain_text(cmd):
    r = _run(*([cmd] if cmd else []), "--help")
    assert r.returncode == 0, r.stderr
    assert "usage: ringleader" in r.stdout
    assert "`" not in r.stdout  # no reStructuredText quoting leaks into --help


def test_start_up_loads_no_heavy_module_before_a_command_needs_it():
    # `ringleader --version` and the parsing of every command line load neither NumPy, the
    # core, matplotlib, Zenoh nor even typing (start-up: docs/performance.md, "Start-up").
    code = ("import sys\nfrom ringleader import cli\n"
            "cli._main(['--version'])\n"
            "for argv in (['simulate', '-h'], ['demo', '-h'], ['-h']):\n"
            "    try:\n        cli._main(argv)\n    except SystemExit:\n        pass\n"
            "print(sorted(m for m in ('numpy', 'matplotlib', 'zenoh', 'ringleader._core', "
            "'ringleader.scenario', 'typing') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith("ringleader ")
    assert r.stdout.splitlines()[-1] == "[]"
    # simulate, with its plot.svg (2501 samples: paths thinned, e(t) reduced to its envelope)
    # or --no-plot, never loads matplotlib, Zenoh or numpy.ma (np.unique's import: 0.02-0.05 s)
    for extra in ([], ["--no-plot"]):
        code = ("import sys, tempfile\nfrom ringleader import cli\n"
                f"cli.main(['simulate', {str(PAPER / 'example2.toml')!r}, '--t-end', '25', "
                f"'--out', tempfile.mkdtemp()] + {extra!r})\n"
                "print(sorted(m for m in ('matplotlib', 'zenoh', 'numpy.ma') "
                "if m in sys.modules))")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip().splitlines()[-1] == "[]", extra


def test_the_cli_runs_numpy_with_one_openblas_thread_unless_told_otherwise():
    """NumPy's OpenBLAS threads spin at start-up on the core a run's second process (run.mcap's
    writer) or a swarm's other robots need: the CLI sets OPENBLAS_NUM_THREADS=1 before NumPy is
    imported, and keeps a value the user set (docs/performance.md, "End to end")."""
    code = ("import os\nfrom ringleader import cli\n"
            "print(os.environ.get('OPENBLAS_NUM_THREADS'))")
    for given, want in ((None, "1"), ("3", "3")):
        env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
        if given is not None:
            env["OPENBLAS_NUM_THREADS"] = given
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=60, env=env)
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip() == want
