"""``ringleader simulate`` shows a progress bar on a terminal, and nothing when its stderr is not
one (a log file, a pipe); the runtimes call the progress callback about every 1 % of the mission,
never per step, and at the end."""

from __future__ import annotations

import math
import os
import pty
import re
import select
import subprocess
import sys
import time

import pytest

from conftest import PAPER

def _ring(tmp_path, n=40, t_end=60.0):
    """n robots about a fixed centre for t_end s (dt 0.001): about 1e8 robot-pair steps, long
    enough (a second or so) for the bar to be redrawn every 1 %."""
    robots = "".join(f"[[robots]]\nposition = [{3 * math.cos(k):.6f}, {3 * math.sin(k):.6f}]\n"
                     for k in range(n))
    p = tmp_path / "ring.toml"
    p.write_text(f"""name = "ring"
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
sample = 0.1
""")
    return p


BAR = re.compile(r"\r\[([#-]{30})\] +(\d+) %  t = ([0-9.]+) / ([0-9.]+) s")


def _cli(*args):
    return [sys.executable, "-m", "ringleader.cli", *args]


def _run_on_a_pty(args, deadline_s=300.0):
    """Run the command with stderr on a pseudo-terminal (stdout a pipe); returns (status, what
    the terminal showed, stdout)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=slave, close_fds=True)
    os.close(slave)
    shown = b""
    end = time.monotonic() + deadline_s
    try:
        while True:
            if time.monotonic() > end:
                pytest.fail("the command did not end in time")
            r, _, _ = select.select([master], [], [], 0.5)
            if not r:
                if proc.poll() is not None:
                    break
                continue
            try:
                chunk = os.read(master, 65536)
            except OSError:  # EIO: every writer of the terminal has closed it
                break
            if not chunk:
                break
            shown += chunk
        stdout = proc.stdout.read()
        proc.wait(timeout=60)
    finally:
        proc.kill()
        proc.stdout.close()
        os.close(master)
    return proc.returncode, shown.decode(), stdout.decode()


@pytest.mark.parametrize("mode", ["centralized", "network-mode"])
def test_a_terminal_shows_a_bar_that_ends_at_100_percent(mode, tmp_path):
    scenario = _ring(tmp_path) if mode == "centralized" else PAPER.parent / "demo.toml"
    t_end = "60" if mode == "centralized" else "20"
    status, shown, stdout = _run_on_a_pty(_cli("simulate", str(scenario), "--out",
                                               str(tmp_path), "--no-plot", "--t-end", t_end))
    assert status == 0, shown
    bars = BAR.findall(shown)
    assert len(bars) >= 20, shown[:2000]  # (about one per percent; a few at least)
    pcts = [int(p) for _, p, _, _ in bars]
    assert pcts == sorted(pcts) and len(set(pcts)) == len(pcts)  # redrawn when it moves only
    hashes, pct, t, end = bars[-1]
    assert pct == "100" and hashes == "#" * 30 and float(t) == float(end) == float(t_end)
    # the bar's line is ended before anything else is said; the summary goes to stdout
    assert shown.rstrip("\r\n").endswith(f"t = {float(t_end):.1f} / {t_end} s")
    assert "verdict: " in stdout


def test_no_terminal_no_bar(tmp_path):
    r = subprocess.run(_cli("simulate", str(PAPER / "scenario3.toml"), "--out", str(tmp_path),
                            "--no-plot"), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "\r" not in r.stderr and "#" not in r.stderr and " %  t = " not in r.stderr
    assert "\r" not in r.stdout and " %  t = " not in r.stdout


@pytest.mark.parametrize("name", ["scenario3", "example1"])
def test_progress_is_called_every_percent_and_at_the_end_and_changes_no_number(name,
                                                                              monkeypatch):
    import numpy as np

    from ringleader.scenario import load_scenario
    from ringleader.sim import central, simulate

    monkeypatch.setattr(central, "PROGRESS_PAIR_STEPS", 1)  # every 1 %, however short the run
    scn = load_scenario(PAPER / f"{name}.toml")
    calls = []
    with_bar = simulate(scn, progress=lambda t, end: calls.append((t, end)))
    plain = simulate(scn)
    assert 90 <= len(calls) <= 102, len(calls)  # about 1 % apart, never once per step
    ts = [t for t, _ in calls]
    assert ts == sorted(ts) and calls[-1] == (scn.run.t_end, scn.run.t_end)
    assert max(np.diff(ts)) <= 0.011 * scn.run.t_end + scn.run.sample
    assert np.array_equal(with_bar.traj.pos, plain.traj.pos)
    assert np.array_equal(with_bar.traj.t, plain.traj.t)
    assert with_bar.stats == plain.stats


def test_a_short_run_is_not_split_for_its_bar(tmp_path):
    """Scenario 3 (1.9e6 robot-pair steps, about 25 ms of compute) is stepped in at most a few
    pieces with a bar (PROGRESS_PAIR_STEPS), a long run every 1 %."""
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    calls = []
    scn = load_scenario(PAPER / "scenario3.toml")
    simulate(scn, progress=lambda t, end: calls.append(t))
    assert 1 <= len(calls) <= 5 and calls[-1] == scn.run.t_end
    calls.clear()
    simulate(load_scenario(_ring(tmp_path, n=40, t_end=60.0)),
             progress=lambda t, end: calls.append(t))
    assert 99 <= len(calls) <= 101


def test_the_network_mode_calls_progress_every_percent_of_its_ticks():
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    scn = load_scenario(PAPER.parent / "demo.toml").with_run(t_end=10.0)
    calls = []
    simulate(scn, progress=lambda t, end: calls.append((t, end)))
    assert 99 <= len(calls) <= 101, len(calls)
    assert calls[-1] == (10.0, 10.0) and [t for t, _ in calls] == sorted(t for t, _ in calls)
