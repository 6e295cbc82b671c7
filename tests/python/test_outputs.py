"""What a run leaves behind: files written whole, the same bytes as before, a folder of one run,
OS errors as such, what a signal leaves; and the one answer to "did it form?" (docs/metrics.md).
Real ``ringleader`` subprocesses where a user would see the behaviour."""

from __future__ import annotations

import io
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import PAPER

PAPER_NAMES = ["example1", "example2", "example2_traditional", "scenario1", "scenario2",
               "scenario3"]


def _cli(*args):
    return [sys.executable, "-m", "ringleader.cli", *args]


def _run(*args, cwd=None, file_size_limit=None):
    cmd = _cli(*args)
    if file_size_limit is not None:  # (set by the child itself: no preexec_fn in a process
        # with threads, as pytest-xdist's workers are; swarm/lifeline.py says why)
        cmd = [sys.executable, "-c", (
            "import os, resource, signal, sys\n"
            "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() then fails with EFBIG\n"
            f"resource.setrlimit(resource.RLIMIT_FSIZE, ({file_size_limit}, {file_size_limit}))\n"
            "os.execv(sys.executable, [sys.executable] + sys.argv[1:])"), *cmd[1:]]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=300)


def _wait_for(cond, deadline_s, what):
    """Poll ``cond`` until it is true; fail naming ``what`` after ``deadline_s`` (a deadline on a
    condition, not a timing assertion)."""
    end = time.monotonic() + deadline_s
    while not cond():
        if time.monotonic() > end:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def _one_line(r, status, *names):
    assert r.returncode == status, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr[-2000:]
    for name in names:
        assert name in lines[0], (name, lines[0])
    return lines[0]


# ------------------------------------------------------------------ trajectory.csv: same bytes


def _savetxt_bytes(tr) -> str:
    """trajectory.csv as the writer before this one wrote it (np.savetxt, %.10g)."""
    cols = np.column_stack([tr.t, tr.ids, tr.pos, tr.vel, tr.status])
    f = io.StringIO()
    f.write("t,id,x,y,vx,vy,status\n")
    np.savetxt(f, cols, fmt=["%.10g", "%d", "%.10g", "%.10g", "%.10g", "%.10g", "%d"],
               delimiter=",")
    return f.getvalue()


@pytest.mark.parametrize("name", ["scenario2", "example2"])
def test_the_csv_writer_writes_the_bytes_np_savetxt_wrote(name, paper_runs, tmp_path):
    from ringleader.report.output import write_trajectory_csv

    res = paper_runs(name)
    write_trajectory_csv(res, tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text() == _savetxt_bytes(res.traj)


def test_the_csv_writer_formats_awkward_values_as_np_savetxt(tmp_path, monkeypatch):
    from ringleader.report import output
    from ringleader.results import SimResult, Trajectory

    rng = np.random.default_rng(5)
    n = 3000
    special = np.array([0.0, -0.0, 1e-5, 1e-4, 9.9999999995e-5, 1e10, 9999999999.5, 1e16,
                        -1e-300, 5e-324, 1.7976931348623157e308, 0.5, 1.25, 123456789012.0,
                        2.0 / 3.0, -7.0])
    vals = np.concatenate([special, rng.standard_normal(n) * 10.0 ** rng.integers(-12, 12, n)])
    rows = vals.size
    k = rows // 4
    t = np.repeat(np.arange(rows // k + 1) * 0.1, k)[:rows]
    ids = np.tile(np.arange(1, k + 1), rows // k + 1)[:rows]
    tr = Trajectory(t=t, ids=ids, pos=np.column_stack([vals, vals[::-1]]),
                    vel=np.column_stack([-vals, vals * 0.5]),
                    status=(ids % 2).astype(np.int8))
    monkeypatch.setattr(output, "_CSV_CHUNK", 777)  # several chunks, one cut mid-sample
    res = SimResult(scenario=None, traj=tr, stats={}, dt=0.1, t_end=float(t[-1]))
    output.write_trajectory_csv(res, tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text() == _savetxt_bytes(tr)


# ------------------------------------------------------------------ formation error in arrays


def _reference_series(traj, has_leader):
    from ringleader.report.metrics import formation_shape

    return np.array([formation_shape(ids, pos, st, has_leader).error
                     for _t, ids, pos, _v, st in traj.samples()])


@pytest.mark.parametrize("name", ["scenario2", "example2", "scenario3"])
def test_the_error_series_in_arrays_is_formation_shape_sample_by_sample(name, paper_runs):
    from ringleader.report.metrics import formation_error_series

    res = paper_runs(name)
    has_leader = res.scenario.leader is not None
    for hl in (has_leader, None):
        times, e = formation_error_series(res.traj, hl)
        np.testing.assert_array_equal(times, res.traj.times())
        np.testing.assert_array_equal(e, _reference_series(res.traj, hl))


def test_the_error_series_follows_bodies_coming_going_and_freezing():
    from ringleader.report.metrics import formation_error_series
    from ringleader.results import Trajectory

    rng = np.random.default_rng(11)
    t, ids, st = [], [], []
    plan = [[0, 1, 2, 3, 4]] * 5 + [[0, 1, 2, 3]] * 4 + [[1, 2, 3, 5]] * 3 + [[0, 2]] * 2 \
        + [[0]] * 2 + [[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]] * 3 + [[3]] * 2
    for k, bodies in enumerate(plan):
        for b in bodies:
            t.append(0.5 * k)
            ids.append(b)
            st.append(1 if (b == 3 and 6 <= k < 12) else 0)
    n = len(t)
    pos = rng.standard_normal((n, 2)) * 3.0
    pos[5] = pos[6]  # two robots at the same angle about the leader: the tie broken by id
    tr = Trajectory(t=np.array(t), ids=np.array(ids), pos=pos, vel=np.zeros((n, 2)),
                    status=np.array(st, np.int8))
    for hl in (True, False, None):
        _times, e = formation_error_series(tr, hl)
        np.testing.assert_array_equal(e, _reference_series(tr, hl))


# ------------------------------------------------------------------ did it form?


def test_a_moving_formation_forms_relative_to_its_own_steady_shape(paper_runs):
    # Scenario 1's moving square is sheared by ~8.6 % for good (docs/reproduction.md): a fixed
    # 2 % threshold said "not reached"; against its own steady level it formed, early.
    from ringleader.report.output import run_metrics

    m = run_metrics(paper_runs("scenario1"))
    assert m["formed"] is True
    assert 0.07 < m["steady_formation_error"] < 0.10
    assert m["formation_band"] == pytest.approx(1.25 * m["steady_formation_error"])
    assert 0.0 < m["time_to_formation"] < 15.0
    assert m["verdict"].startswith("verdict: formed at t = ")
    assert m["warnings"] == []


def test_a_formation_at_rest_is_held_to_two_percent(paper_runs):
    # Example 1 (fixed centre) settles to ~1e-4: its band is the 2 % floor, the rule of before.
    from ringleader.report.metrics import formation_error_series, time_to_formation
    from ringleader.report.output import run_metrics

    res = paper_runs("example1")
    m = run_metrics(res)
    assert m["formed"] is True and m["formation_band"] == 0.02
    assert m["time_to_formation"] == time_to_formation(res.traj, tol=0.02, has_leader=True)
    t, e = formation_error_series(res.traj, True)
    assert np.all(e[t >= m["time_to_formation"]] <= 0.02)
    assert e[t < m["time_to_formation"]][-1] > 0.02


def test_a_run_cut_before_its_formation_settles_did_not_form(tmp_path):
    # Example 1 to t = 20 is still converging (error ~28-48 %): not formed, said in the
    # verdict, in metrics.json and as a warning.
    out = tmp_path / "o"
    r = _run("simulate", str(PAPER / "example1.toml"), "--t-end", "20", "--out", str(out),
             "--no-plot")
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["formed"] is False and m["time_to_formation"] is None
    assert m["steady_formation_error"] > 0.2
    assert any("never formed" in w for w in m["warnings"])
    last = r.stdout.strip().splitlines()[-1]
    assert last == m["verdict"] and last.startswith("verdict: did NOT form")


def test_a_scenario_without_a_formation_has_nothing_to_form(paper_runs):
    from ringleader.report.output import run_metrics

    m = run_metrics(paper_runs("example2"))
    assert m["formed"] is None and m["time_to_formation"] is None
    assert "no formation to form" in m["verdict"] and "never touched an obstacle" in m["verdict"]


def test_a_fault_is_judged_by_the_same_rule_from_the_event_to_the_next(paper_runs):
    # Scenario 2: robot 4 freezes at t = 10; the triangle's own steady level is its band.
    from ringleader.report.metrics import formation_error_series, formation_verdict
    from ringleader.report.output import run_metrics

    res = paper_runs("scenario2")
    m = run_metrics(res)
    t, e = formation_error_series(res.traj, True)
    v = formation_verdict(t, e, since=10.0)
    assert v.formed and m["formed_after_last_event"] is True
    assert m["time_to_formation_after_last_event"] == v.at == m["time_to_formation"]
    assert 10.0 < v.at < 40.0
    before = formation_verdict(t, e, until=10.0)  # the square before the fault
    assert before.formed and before.at < 10.0 and before.steady_error < v.steady_error


def test_the_verdict_is_the_last_line_of_every_simulate(tmp_path):
    for name in ("scenario3", "example2"):
        out = tmp_path / name
        r = _run("simulate", str(PAPER / f"{name}.toml"), "--out", str(out))
        assert r.returncode == 0, r.stderr
        m = json.loads((out / "metrics.json").read_text())
        assert r.stdout.strip().splitlines()[-1] == m["verdict"]
        assert f"wrote {out}/trajectory.csv, plot.svg, metrics.json" in r.stdout


def test_no_plot_does_not_say_it_wrote_a_plot(tmp_path):
    r = _run("simulate", str(PAPER / "example2.toml"), "--out", str(tmp_path / "o"), "--no-plot")
    assert r.returncode == 0, r.stderr
    assert "plot.svg" not in r.stdout and "plot.png" not in r.stdout
    assert not (tmp_path / "o" / "plot.svg").exists()
    assert not (tmp_path / "o" / "plot.png").exists()


# ------------------------------------------------------------------ one run per folder


def test_a_reused_folder_holds_the_files_of_the_last_run_only(tmp_path):
    out = tmp_path / "o"
    r = _run("simulate", str(PAPER / "example2.toml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    (out / "notes.txt").write_text("mine\n")
    # a run killed after it moved the last run's files aside left one (clear_outputs(defer=True))
    (out / ".trajectory.csv.old-999999").write_text("stale\n")
    (out / ".notes.txt.old-1").write_text("mine too\n")  # not one of ours
    r = _run("simulate", str(PAPER / "scenario1.toml"), "--out", str(out), "--no-plot",
             "--t-end", "1")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == [".notes.txt.old-1", "metrics.json",
                                                      "notes.txt", "run.mcap", "trajectory.csv"]
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "scenario1"
    assert (out / "notes.txt").read_text() == "mine\n"  # not ours: left alone


# ------------------------------------------------------------------ OS errors are not bad input


def test_a_full_disk_is_an_os_error_naming_the_file_and_leaves_no_half_file(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "metrics.json").write_text('{"scenario": "an earlier run"}\n')
    r = _run("simulate", str(PAPER / "scenario3.toml"), "--out", str(out), "--no-plot",
             file_size_limit=200_000)  # trajectory.csv is ~4 MB
    line = _one_line(r, 1, str(out / "trajectory.csv"), "File too large")
    assert "bad input" not in line
    assert [p.name for p in out.iterdir()] == []  # no half file, no stale metrics.json


def test_an_output_folder_that_cannot_be_made_is_an_os_error(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    r = _run("simulate", str(PAPER / "example2.toml"), "--out", str(blocker / "o"))
    _one_line(r, 1, str(blocker / "o"), "Not a directory")


# ------------------------------------------------------------------ signals


def _long_scenario(tmp_path, n=120, t_end=2000.0):
    """Many robots for a long time (a run of minutes), sampled seldom (a small trajectory)."""
    robots = "".join(f"[[robots]]\nposition = [{3 * math.cos(k):.6f}, {3 * math.sin(k):.6f}]\n"
                     for k in range(n))
    text = f"""name = "long"
[robot]
mass = 1.0
damping = 1.0
kd = 9.0
[formation]
radius = 3.0
ks = 1.0
kr = 0.15
charge = 10.0
[leader]
position = [0.0, 0.0]
fixed = true
{robots}
[run]
t_end = {t_end}
dt = 0.001
sample = 1.0
"""
    p = tmp_path / "long.toml"
    p.write_text(text)
    return p


def _signal_a_simulate(tmp_path, sig, *args, group=False):
    """``simulate`` of a long mission with ``args``, into a folder holding an earlier run's
    plot.png, sent ``sig`` once it steps (to its whole process group with ``group``): (its
    folder, the process, stdout, stderr)."""
    scn = _long_scenario(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    (out / "plot.png").write_bytes(b"an earlier run's plot")
    proc = subprocess.Popen(_cli("simulate", str(scn), "--out", str(out), *args),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=group)
    try:
        # The earlier run's files go just before the stepping starts (the handler is set).
        _wait_for(lambda: not (out / "plot.png").exists(), 60, "simulate to start stepping")
        if group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    return out, proc, stdout, stderr


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_simulate_writes_what_was_recorded(sig, status, tmp_path):
    out, proc, stdout, stderr = _signal_a_simulate(tmp_path, sig, "--no-plot")
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True and m["mission_t_end"] == 2000.0
    assert 0.0 <= m["time_reached"] < 2000.0 and m["t_end"] == m["time_reached"]
    assert m["verdict"].startswith("verdict: INTERRUPTED at t = ")
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == m["time_reached"]
    assert stdout.strip().splitlines()[-1] == m["verdict"]
    assert not (out / "plot.png").exists()
    # run.mcap (written while the run went on) holds the samples recorded, as the CSV does
    import mcap.reader as mcap_reader

    with open(out / "run.mcap", "rb") as f:
        reader = mcap_reader.make_reader(f)
        topics = {c.id: c.topic for c in reader.get_summary().channels.values()}
        n = {topics[c]: k for c, k in
             reader.get_summary().statistics.channel_message_counts.items()}
    assert n["/formation_error"] == len({r.split(",")[0] for r in rows[1:]})
    assert not list(out.glob(".*"))


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_to_the_whole_process_group_writes_every_file_with_png(sig, status, tmp_path):
    # A Ctrl-C in a terminal, or a SIGTERM to the process group (a CI job's timeout), reaches
    # simulate's children too: plot.png's (forked before the run) ignores it, as run.mcap's
    # does, and the parent writes every file of what was recorded; no traceback, no half file.
    out, proc, stdout, stderr = _signal_a_simulate(tmp_path, sig, "--png", group=True)
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.json", "plot.png", "plot.svg", "run.mcap", "trajectory.csv"]
    assert (out / "plot.png").read_bytes()[:4] == b"\x89PNG"
    assert stdout.strip().splitlines()[-1] == m["verdict"]


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_simulates_network_mode_writes_what_was_recorded(sig, status, tmp_path):
    """The demo's [network] (six robot nodes, loss, latency) run to t = 3000: a signal half-way
    ends it at the next control tick with what it recorded, as in the centralized mode."""
    out = tmp_path / "o"
    out.mkdir()
    (out / "plot.png").write_bytes(b"an earlier run's plot")
    demo = PAPER.parent / "demo.toml"
    proc = subprocess.Popen(_cli("simulate", str(demo), "--out", str(out), "--no-plot",
                                 "--t-end", "3000"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: not (out / "plot.png").exists(), 60, "simulate to start ticking")
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    assert "interrupted at t = " in stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True and m["mission_t_end"] == 3000.0
    assert 0.0 <= m["time_reached"] < 3000.0 and m["t_end"] == m["time_reached"]
    assert m["verdict"].startswith("verdict: INTERRUPTED at t = ")
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == m["time_reached"]
    assert {r.split(",")[1] for r in rows[1:]} >= {"0", "1", "2", "3", "4", "5", "6"}
    assert (out / "run.mcap").stat().st_size > 0
    assert stdout.strip().splitlines()[-1] == m["verdict"]
    assert not (out / "plot.png").exists()


def test_the_network_mode_stopped_keeps_the_numbers_of_the_full_run_up_to_then():
    """Asking ``stop`` between ticks changes nothing: the run stopped at t = 6 holds the rows of
    the uninterrupted run's first 6 s, to the bit."""
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    scn = load_scenario(PAPER.parent / "demo.toml").with_run(t_end=10.0)
    full = simulate(scn)
    ticks = iter(range(10**9))
    period = scn.network.control_period
    cut = simulate(scn, stop=lambda: next(ticks) * period >= 6.0)
    assert cut.interrupted and not full.interrupted
    assert 5.0 < cut.time_reached <= 6.0 and full.time_reached == 10.0
    k = full.traj.t <= cut.time_reached + 1e-9
    assert np.array_equal(full.traj.t[k], cut.traj.t)
    assert np.array_equal(full.traj.ids[k], cut.traj.ids)
    assert np.array_equal(full.traj.pos[k], cut.traj.pos)
    assert np.array_equal(full.traj.vel[k], cut.traj.vel)


def test_sigint_during_swarm_writes_what_was_heard_and_leaves_no_process(tmp_path):
    from swarm_util import agent_pids, scenario

    scn = scenario(tmp_path, "sigint", n=3, t_end=60.0)
    out = tmp_path / "o"
    name = f"outputs-sigint-{os.getpid()}"
    proc = subprocess.Popen(_cli("swarm", str(scn), "--out", str(out), "--no-gif",
                                 "--speed", "2", "--swarm-name", name),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: list = []
    try:
        def reached():  # a progress line past mission time 4
            line = proc.stdout.readline()
            lines.append(line)
            parts = line.split()
            return (len(parts) > 3 and parts[0] == "[swarm]" and parts[1] == "t"
                    and float(parts[3]) > 4.0) or proc.poll() is not None
        _wait_for(reached, 120, "the swarm's mission to pass t = 4")
        assert proc.poll() is None, "".join(lines) + proc.stderr.read()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True and 4.0 < m["time_reached"] < 60.0
    assert m["verdict"].startswith("verdict: INTERRUPTED")
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert 4.0 < float(rows[-1].split(",")[0]) <= m["time_reached"]
    assert (out / "network.json").exists() and (out / "plot.svg").exists()
    _wait_for(lambda: not agent_pids(name), 10, "every robot process of the swarm to be gone")


def test_the_machine_not_keeping_up_is_a_warning_and_in_the_verdict(tmp_path):
    from ringleader.swarm.orchestrator import LATE_TICKS_MAX, keep_up_verdict, network_report
    from swarm_util import scenario

    from ringleader.scenario import load_scenario
    from ringleader.swarm.orchestrator import Orchestrator

    scn = load_scenario(scenario(tmp_path, "late", n=2, t_end=10.0))
    orc = Orchestrator(scn, out=tmp_path / "o", speed=20.0, cli_spec={}, seed=None, flags=[],
                       swarm_name="late")
    agents = tmp_path / "o" / "agents"
    agents.mkdir(parents=True)
    from ringleader.report.trajectory import trajectory_from_messages

    traj, spread = trajectory_from_messages({}, [], sample=0.1, t_end=1.0, silent_timeout=1.0,
                                            has_leader=True)
    for late in (0, 40):
        for rid in (1, 2):
            (agents / f"robot{rid}-1.json").write_text(json.dumps(
                {"id": rid, "incarnation": 1, "ticks": 1000, "late_ticks": late}))
        net = network_report(orc, traj, spread)
        assert net["ticks"] == 2000 and net["late_ticks"] == 2 * late
        assert net["kept_up"] is (2 * late <= LATE_TICKS_MAX * 2000)
        warnings, clauses = keep_up_verdict(net, orc.speed)
        if late:
            assert clauses == ["the machine could NOT keep up"]
            assert "4 %" in warnings[0] and "--speed 20" in warnings[0]
        else:
            assert warnings == [] and clauses == ["the machine kept up"]
    orc.log.close()


def test_every_file_is_written_through_a_temporary_name(tmp_path, monkeypatch, paper_runs):
    # A run that dies half-way leaves each file whole or absent: every output goes through
    # atomic_path (a temporary name, fsync, rename), which a failing write leaves untouched.
    from ringleader.report import output

    res = paper_runs("example2")
    seen = []
    real = output.atomic_path

    def spy(path):
        seen.append(os.path.basename(path))
        return real(path)

    from ringleader.report import files, mcap

    for module in (output, files, mcap):  # each writer's own name for it
        monkeypatch.setattr(module, "atomic_path", spy)
    output.write_results(res, tmp_path, plot=True, png=True)
    assert sorted(seen) == ["metrics.json", "plot.png", "plot.svg", "run.mcap", "trajectory.csv"]
    (tmp_path / "metrics.json").write_text("old\n")

    def boom(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(output.os, "fsync", boom)
    with pytest.raises(output.OutputError) as ei:
        output.write_json(tmp_path / "metrics.json", {"a": 1})
    assert str(ei.value) == f"cannot write {tmp_path / 'metrics.json'}: No space left on device"
    assert (tmp_path / "metrics.json").read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_swarm_reports_an_output_folder_it_cannot_make_as_an_os_error(tmp_path):
    from swarm_util import scenario

    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    scn = scenario(tmp_path, "oserr", n=2, t_end=5.0)
    r = _run("swarm", str(scn), "--out", str(blocker / "o"), "--quiet", "--no-gif")
    _one_line(r, 1, str(blocker / "o"), "Not a directory")


def test_the_plot_drawn_in_a_child_is_the_same_and_its_errors_reach_the_parent(
        tmp_path, paper_runs, monkeypatch):
    from ringleader.report import output

    res = paper_runs("scenario2")
    output.write_results(res, tmp_path / "seq", png=True)
    output.write_results(res, tmp_path / "par", png=True, parallel=True)
    for f in ("plot.png", "plot.svg", "trajectory.csv", "metrics.json", "run.mcap"):
        assert (tmp_path / "seq" / f).read_bytes() == (tmp_path / "par" / f).read_bytes(), f
    # a failure in the child (here: plot_run meets a full disk) is the parent's error
    import ringleader.report.plot as plot

    def fail(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(plot, "plot_run", fail)
    with pytest.raises(output.OutputError) as ei:
        output.write_results(res, tmp_path / "fail", png=True, parallel=True)
    assert str(ei.value) == f"cannot write {tmp_path / 'fail' / 'plot.png'}: No space left on device"
    assert not (tmp_path / "fail" / "metrics.json").exists()  # metrics.json only when all is whole


def test_run_mcap_written_by_a_child_reports_its_errors_and_leaves_no_half_file(
        tmp_path, paper_runs, monkeypatch):
    # write_results(parallel=True), what simulate runs: run.mcap in a child forked after the run
    # while this process writes the other files. Its failure is the parent's error, naming the
    # file; killed half-way (the parent failed), it leaves no temporary file behind.
    from ringleader.report import files, mcap, output

    res = paper_runs("scenario2")

    def fail(*_a, **_k):
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as m:
        m.setattr(mcap, "write_mcap", fail)
        with pytest.raises(output.OutputError) as ei:
            output.write_results(res, tmp_path / "fail", parallel=True)
    assert str(ei.value) == f"cannot write {tmp_path / 'fail' / 'run.mcap'}: No space left on device"
    assert not (tmp_path / "fail" / "metrics.json").exists()
    # the parent fails while the child writes: the child is killed, its temporary file removed
    real = mcap.write_mcap

    def slow(path, *a, **k):
        with files.atomic_path(path) as tmp:
            tmp.write_bytes(b"half")
            import time
            time.sleep(60)  # (killed before)
        return real(path, *a, **k)

    def csv_fails(*_a, **_k):  # once the child is half-way through run.mcap
        _wait_for(lambda: list((tmp_path / "slow").glob(".run.mcap.*")), 30,
                  "the child to start writing run.mcap")
        raise OutputError(tmp_path / "slow" / "trajectory.csv", OSError(28, "No space"))

    from ringleader.report.files import OutputError

    monkeypatch.setattr(mcap, "write_mcap", slow)
    monkeypatch.setattr(output, "write_trajectory_csv", csv_fails)
    with pytest.raises(OutputError, match="trajectory.csv"):
        output.write_results(res, tmp_path / "slow", parallel=True)
    assert sorted(p.name for p in (tmp_path / "slow").iterdir()) == []


@pytest.mark.parametrize("path", ["demo.toml", "paper/scenario2.toml"])
def test_run_mcap_written_while_the_run_goes_on_is_the_whole_runs_file(path, tmp_path):
    """simulate's run.mcap child (McapWorker: forked before the run, fed the samples and events
    as they come) writes what write_mcap writes of the finished run, byte for byte: unicycles,
    a robot killed and one added (the demo, centralized), a robot frozen (Scenario 2); and it
    leaves no process."""
    import dataclasses

    from conftest import ROOT
    from ringleader.report import mcap, output
    from ringleader.report.metrics import formation_error_series
    from ringleader.scenario import load_scenario
    from ringleader.sim.central import simulate

    scn = dataclasses.replace(load_scenario(ROOT / "scenarios" / path), network=None)
    if path == "demo.toml":
        scn = scn.with_run(t_end=85.0)
    out = tmp_path / "o"
    out.mkdir()
    worker = output.McapWorker(out / "run.mcap", scn)
    res = simulate(scn, sink=worker)
    assert worker.rows == len(res.traj) and len(res.events) == (2 if path == "demo.toml" else 1)
    output.write_results(res, out, parallel=True, mcap_worker=worker)
    mcap.write_mcap(tmp_path / "whole.mcap", res.traj, scenario_name=scn.name,
                    obstacles=scn.obstacles, ra=scn.avoidance.ra if scn.avoidance else None,
                    events=res.events, network=None, has_leader=scn.leader is not None)
    assert (out / "run.mcap").read_bytes() == (tmp_path / "whole.mcap").read_bytes()
    with pytest.raises(ChildProcessError):
        os.waitpid(worker.pid, os.WNOHANG)  # reaped
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "plot.svg", "run.mcap",
                                                     "trajectory.csv"]
    # a child far behind (every frame there at once: it writes them as one part) writes the
    # same file
    late = output.McapWorker(tmp_path / "late.mcap", scn)
    frames: list = []

    class _Held:
        def samples(self, *a):
            frames.append(("samples", a))

        def event(self, e):
            frames.append(("event", (e,)))

    again = simulate(scn, sink=_Held())
    for name, a in frames:
        getattr(late, name)(*a)
    late.finish(None, formation_error_series(again.traj, scn.leader is not None)[1])
    assert len(again.traj) == len(res.traj) and len(frames) > 5
    assert (tmp_path / "late.mcap").read_bytes() == (tmp_path / "whole.mcap").read_bytes()
    if path != "demo.toml":  # and so does `ringleader simulate`, which runs it this way
        r = _run("simulate", str(ROOT / "scenarios" / path), "--out", str(tmp_path / "cli"))
        assert r.returncode == 0, r.stderr
        for f in ("run.mcap", "trajectory.csv", "metrics.json"):
            assert (tmp_path / "cli" / f).read_bytes() == (out / f).read_bytes(), f


def test_run_mcaps_child_reports_its_errors_and_is_not_trusted_with_another_run(
        tmp_path, paper_runs, monkeypatch):
    """McapWorker: an OS error in its child is the parent's error naming run.mcap (no
    metrics.json); a parent that fails half-way kills it and no temporary file is left; a
    worker fed other samples than the result's is ended and run.mcap written without it."""
    from ringleader.report import mcap, output
    from ringleader.sim.central import simulate

    res = paper_runs("scenario2")
    scn = res.scenario

    def full(*_a, **_k):
        raise OSError(28, "No space left on device")

    out = tmp_path / "full"
    out.mkdir()
    with monkeypatch.context() as m:
        m.setattr(mcap.McapStream, "add", full)
        worker = output.McapWorker(out / "run.mcap", scn)  # (forked with add failing)
    fed = simulate(scn.with_run(t_end=5.0), sink=worker)
    with pytest.raises(output.OutputError) as ei:
        output.write_results(fed, out, parallel=True, mcap_worker=worker)
    assert str(ei.value) == f"cannot write {out / 'run.mcap'}: No space left on device"
    assert not (out / "metrics.json").exists() and not list(out.glob(".run.mcap.*"))
    # the parent fails while the child writes: the child is killed, its temporary file removed
    out = tmp_path / "half"
    out.mkdir()
    worker = output.McapWorker(out / "run.mcap", scn)
    short = simulate(scn.with_run(t_end=5.0), sink=worker)
    _wait_for(lambda: list(out.glob(".run.mcap.*")), 30, "the child to start writing run.mcap")

    def csv_fails(*_a, **_k):
        raise output.OutputError(out / "trajectory.csv", OSError(28, "No space"))

    with monkeypatch.context() as m:
        m.setattr(output, "write_trajectory_csv", csv_fails)
        with pytest.raises(output.OutputError, match="trajectory.csv"):
            output.write_results(short, out, parallel=True, mcap_worker=worker)
    assert sorted(p.name for p in out.iterdir()) == []
    with pytest.raises(ChildProcessError):
        os.waitpid(worker.pid, os.WNOHANG)
    # fed a shorter run than the one written: not used (ended), run.mcap is the result's
    out = tmp_path / "other"
    out.mkdir()
    worker = output.McapWorker(out / "run.mcap", scn)
    simulate(scn.with_run(t_end=2.0), sink=worker)
    output.write_results(res, out, parallel=True, mcap_worker=worker)
    output.write_results(res, tmp_path / "seq")
    assert (out / "run.mcap").read_bytes() == (tmp_path / "seq" / "run.mcap").read_bytes()
    with pytest.raises(ChildProcessError):
        os.waitpid(worker.pid, os.WNOHANG)


def test_a_plot_worker_forked_before_the_run_draws_the_same_plot_and_leaves_no_child(
        tmp_path, paper_runs):
    from ringleader.report import output

    res = paper_runs("scenario2")
    output.write_results(res, tmp_path / "seq", png=True)
    worker = output.PlotWorker()  # as `simulate --png` does: forked before the run
    output.write_results(res, tmp_path / "early", png=True, parallel=worker)
    for f in ("plot.png", "plot.svg", "trajectory.csv", "metrics.json", "run.mcap"):
        assert (tmp_path / "seq" / f).read_bytes() == (tmp_path / "early" / f).read_bytes(), f
    with pytest.raises(ChildProcessError):
        os.waitpid(worker.pid, os.WNOHANG)  # reaped
    # a worker that is never sent a plot (--no-plot, or the run failed) ends when finished
    idle = output.PlotWorker()
    output.write_results(res, tmp_path / "noplot", plot=False, png=True, parallel=idle)
    assert not (tmp_path / "noplot" / "plot.png").exists()
    assert not (tmp_path / "noplot" / "plot.svg").exists()
    assert (tmp_path / "noplot" / "metrics.json").exists()
    with pytest.raises(ChildProcessError):
        os.waitpid(idle.pid, os.WNOHANG)
    with output.PlotWorker() as left:
        pass
    with pytest.raises(ChildProcessError):
        os.waitpid(left.pid, os.WNOHANG)


@pytest.mark.parametrize("name", ["scenario2", "scenario3"])
def test_stepping_in_chunks_changes_no_number(name, monkeypatch):
    # simulate asks `stop` between chunks of the core's stepping; the chunks must not change a
    # bit of the run (the core samples by its absolute step count).
    import ringleader.sim.central as central
    from ringleader.scenario import load_scenario

    scn = load_scenario(PAPER / f"{name}.toml")
    monkeypatch.setattr(central, "CHUNK_PAIR_STEPS", 10 ** 15)  # one call per event interval
    whole = central.simulate(scn)
    monkeypatch.setattr(central, "CHUNK_PAIR_STEPS", 16 * 37)  # chunks of 37 steps
    asked = []
    chunked = central.simulate(scn, stop=lambda: asked.append(1) and False)
    assert len(asked) > 1000 and not chunked.interrupted
    for k in ("t", "ids", "pos", "vel", "status"):
        np.testing.assert_array_equal(getattr(whole.traj, k), getattr(chunked.traj, k))
    assert whole.stats == chunked.stats and whole.t_end == chunked.t_end


# ------------------------------------------------------------------ one result for every runtime


def test_every_runtime_returns_one_result_that_the_writer_takes_alone(paper_runs, tmp_path):
    """The centralized stepper and the network mode return the same SimResult (swarm's is made
    and written by test_sigint_during_swarm... and test_the_machine_not_keeping_up...); the
    files come from it alone: run.mcap's /network from the network mode's per-robot figures."""
    import mcap.reader as mcap_reader

    from ringleader.report.output import write_results
    from ringleader.results import SimResult
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    central = paper_runs("scenario1")
    assert type(central) is SimResult and central.runtime == "central"
    assert central.network is None and central.time_reached == central.mission_t_end
    net = simulate(load_scenario(PAPER.parent / "demo.toml"), t_end=10.0)
    assert type(net) is SimResult and net.runtime == "network" and not net.interrupted
    assert net.time_reached == 10.0 and net.mission_t_end == 10.0
    links = [v for r in net.network["robots"] for v in r["receive_path"].values()]
    offered = sum(v["offered"] for v in links)
    delivered = sum(v["delivered"] for v in links)
    assert 0 < delivered < offered  # the demo's [network] loses some
    m = write_results(net, tmp_path, plot=False)
    assert "network" not in m and "kept_up" not in m  # (swarm's keys)
    with open(tmp_path / "run.mcap", "rb") as f:
        got = [json.loads(msg.data) for _s, ch, msg in
               mcap_reader.make_reader(f).iter_messages() if ch.topic == "/network"]
    assert got and got[0]["offered"] == offered and got[0]["delivered"] == delivered
    assert got[0]["delivery_ratio"] == pytest.approx(delivered / offered)
    with pytest.raises(ValueError, match="runtime"):
        SimResult(scenario=None, traj=central.traj, stats={}, dt=0.1, t_end=1.0, runtime="x")


def _safety_keys(m):
    return sorted(k for k in m if k.startswith("safety_"))


SAFETY_KEYS = ["safety_active_steps", "safety_by_robot", "safety_infeasible_steps"]


def _check_safety_counts(m, ids, steps):
    """metrics.json's safety keys (docs/metrics.md): robot control steps, so each robot's
    count is at most its steps and the totals are the per-robot counts summed."""
    by = m["safety_by_robot"]
    assert sorted(by, key=int) == [str(i) for i in ids], by
    for rid, c in by.items():
        assert sorted(c) == ["active", "infeasible"], (rid, c)
        assert 0 <= c["active"] <= steps and 0 <= c["infeasible"] <= steps, (rid, c)
    assert m["safety_active_steps"] == sum(c["active"] for c in by.values())
    assert m["safety_infeasible_steps"] == sum(c["infeasible"] for c in by.values())
    assert 0 < m["safety_active_steps"] <= len(ids) * steps


def test_the_safety_filters_counters_are_in_metrics_json_when_it_is_on(tmp_path):
    """[safety]: metrics.json says at how many robot control steps the filter changed a command
    and found none admissible, in total and per robot, from the centralized stepper and from
    the network mode alike (docs/metrics.md); without [safety], the keys are in neither."""
    robots = PAPER.parent / "robots"
    src = (robots / "scenario3_safety.toml").read_text()
    r = _run("simulate", str(robots / "scenario3_safety.toml"), "--t-end", "40", "--no-plot",
             "--out", str(tmp_path / "on"))
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "on" / "metrics.json").read_text())
    assert _safety_keys(m) == SAFETY_KEYS
    steps = round(40 / m["dt"])
    # Scenario 3's square squeezes past the obstacle by t = 40: the filter binds, for more than
    # one robot (a pair's barrier binds on both sides), and holds every pair 0.5 apart
    _check_safety_counts(m, [1, 2, 3, 4], steps)
    assert sum(c["active"] > 0 for c in m["safety_by_robot"].values()) >= 2
    assert m["min_pair_distance"] >= 0.5 - 1e-6
    # the network mode (control period 0.02: a count of robot control ticks)
    net = tmp_path / "net.toml"
    net.write_text(src + "\n[network]\ncontrol_period = 0.02\n")
    r = _run("simulate", str(net), "--t-end", "40", "--no-plot", "--out", str(tmp_path / "n"))
    assert r.returncode == 0, r.stderr
    mn = json.loads((tmp_path / "n" / "metrics.json").read_text())
    assert _safety_keys(mn) == SAFETY_KEYS
    _check_safety_counts(mn, [1, 2, 3, 4], round(40 / 0.02))
    # without [safety]: not there, centralized nor network mode
    r = _run("simulate", str(PAPER / "scenario3.toml"), "--t-end", "40", "--no-plot",
             "--out", str(tmp_path / "off"))
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "off" / "metrics.json").read_text())
    assert _safety_keys(m) == []
    off = tmp_path / "off.toml"
    off.write_text((PAPER / "scenario3.toml").read_text() + "\n[network]\ncontrol_period = 0.02\n")
    r = _run("simulate", str(off), "--t-end", "10", "--no-plot", "--out", str(tmp_path / "noff"))
    assert r.returncode == 0, r.stderr
    assert _safety_keys(json.loads((tmp_path / "noff" / "metrics.json").read_text())) == []


def test_metrics_json_has_the_safety_keys_only_with_safety_whatever_the_runtime():
    """run_metrics writes the safety keys from a result's statistics for [safety] scenarios
    only, for a swarm result as for the others; a result that counted nothing says null."""
    import dataclasses

    from ringleader.report.output import run_metrics
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    on = load_scenario(PAPER.parent / "robots" / "scenario3_safety.toml")
    on = dataclasses.replace(on, run=dataclasses.replace(on.run, t_end=0.5))
    res = simulate(on)
    counts = {"safety_active_steps": 7, "safety_infeasible_steps": 1,
              "safety_by_robot": {3: {"active": 5, "infeasible": 1}, 1: {"active": 2,
                                                                          "infeasible": 0}}}
    swarm = dataclasses.replace(res, runtime="swarm", stats={**res.stats, **counts})
    m = run_metrics(swarm)
    assert (m["safety_active_steps"], m["safety_infeasible_steps"]) == (7, 1)
    assert m["safety_by_robot"] == {"1": {"active": 2, "infeasible": 0},
                                    "3": {"active": 5, "infeasible": 1}}
    assert list(m["safety_by_robot"]) == ["1", "3"]  # in id order
    bare = {k: v for k, v in res.stats.items() if not k.startswith("safety_")}
    m = run_metrics(dataclasses.replace(res, runtime="swarm", stats=bare))
    assert [m[k] for k in SAFETY_KEYS] == [None, None, None]
    off = dataclasses.replace(on, safety=type(on.safety)())  # the default: off
    assert not off.safety.enabled
    for rt in ("central", "network", "swarm"):
        m = run_metrics(dataclasses.replace(swarm, scenario=off, runtime=rt))
        assert _safety_keys(m) == [], rt


def test_a_forked_writer_interrupted_while_waited_for_is_killed_and_leaves_no_file(
        tmp_path, monkeypatch):
    # A second Ctrl-C while write_results waits for run.mcap's child: the child is killed and
    # reaped (no process left to finish on its own) and its temporary file removed.
    import time

    from ringleader.report import files, output

    target = tmp_path / "x.bin"

    def work():
        with files.atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            time.sleep(60)

    child = output.ForkedWrite(work, target)
    _wait_for(lambda: list(tmp_path.glob(".x.bin.*")), 30, "the child's temporary file")
    real, calls = os.waitpid, []

    def interrupted(pid, flags):
        if not calls:
            calls.append(pid)
            raise KeyboardInterrupt
        return real(pid, flags)

    monkeypatch.setattr(os, "waitpid", interrupted)
    with pytest.raises(KeyboardInterrupt):
        child.finish()
    monkeypatch.undo()
    assert calls == [child.pid]
    with pytest.raises(ChildProcessError):
        os.waitpid(child.pid, os.WNOHANG)  # reaped
    assert list(tmp_path.iterdir()) == []
    child.finish(kill=True)  # (done: nothing more to do)
