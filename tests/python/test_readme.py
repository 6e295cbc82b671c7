"""Every code block of README.md runs, as written.

The shell blocks run with bash in a fresh folder laid out as the clone's root is for a user (its
``scenarios/`` and a ``.venv`` that is the environment running these tests), so what they write
(``out/``, ``results/``) lands there and not in the clone. The Python block runs in a folder
that is not the clone. Two blocks are not run from here, each for a reason this file checks:

- the ``./run.sh demo`` / ``./run.sh test`` block: ``./run.sh test`` is the command that runs this
  file (running it from here would run the suite inside itself); ``./run.sh demo`` is its set-up
  followed by ``ringleader demo``, which ``test_cli.py`` runs. Here: run.sh takes exactly those
  two commands.
- the C++ block: ctest ``readme_snippet`` extracts the README's first ``cpp`` block, compiles it
  with warnings as errors and checks its output (cpp/tests/CMakeLists.txt). Here: it is the only
  ``cpp`` block, so none escapes that test.

The "Watch it live" block starts servers (``demo --live``, ``view``), which a user stops with
Ctrl-C: test_the_live_block_runs_as_written runs each of its lines as written, fetches the page
each prints the address of, and stops ``view`` with SIGINT as a user would.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

README = ROOT / "README.md"
_BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def blocks() -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2)) for m in _BLOCK.finditer(README.read_text())]


def _name(block: tuple[str, str]) -> str:
    lang, text = block
    first = text.strip().splitlines()[0] if text.strip() else ""
    return f"{lang}:{re.sub(r'[^A-Za-z0-9]+', '-', first)[:48]}"


SHELL = [b for b in blocks() if b[0] == "sh" and "./run.sh" not in b[1]
         and "--live" not in b[1]]
#: the "Watch it live" block: servers, run line by line by test_the_live_block_runs_as_written
LIVE = [b for b in blocks() if b[0] == "sh" and "--live" in b[1]]


def test_every_block_is_run_here_or_by_a_named_test():
    langs = [lang for lang, _ in blocks()]
    assert set(langs) <= {"sh", "python", "cpp"}, langs  # a new kind of block needs a runner
    assert langs.count("cpp") == 1  # ctest readme_snippet runs the first one only
    run_sh = [b for b in blocks() if b[0] == "sh" and "./run.sh" in b[1]]
    assert len(run_sh) == 1 and len(LIVE) == 1
    assert len(SHELL) + len(run_sh) + len(LIVE) == langs.count("sh")
    cmake = (ROOT / "cpp" / "tests" / "CMakeLists.txt").read_text()
    assert "README.md" in cmake and "add_test(NAME readme_snippet" in cmake


def test_the_run_sh_block_names_the_two_commands_run_sh_has():
    (_, text), = [b for b in blocks() if b[0] == "sh" and "./run.sh" in b[1]]
    commands = re.findall(r"^\./run\.sh (\w+)", text, re.M)
    assert commands == ["demo", "test"]
    script = (ROOT / "run.sh").read_text()
    for c in commands:
        assert re.search(rf"^\s*{c}\)", script, re.M), c  # a case of run.sh's dispatch
    assert subprocess.run(["bash", "-n", str(ROOT / "run.sh")]).returncode == 0


@pytest.fixture
def user_root(tmp_path):
    """A folder laid out as the clone's root: scenarios/ and .venv (this test's environment)."""
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    (tmp_path / ".venv").symlink_to(Path(sys.prefix))
    assert (tmp_path / ".venv" / "bin" / "ringleader").exists(), "the package is not installed"
    return tmp_path


@pytest.mark.parametrize("block", SHELL, ids=_name)
def test_shell_block_runs_as_written(block, user_root):
    _, text = block
    r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", text], cwd=user_root,
                       capture_output=True, text=True, timeout=900,
                       env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert r.returncode == 0, f"{text}\nstdout:\n{r.stdout[-3000:]}\nstderr:\n{r.stderr[-3000:]}"
    runs = len(re.findall(r"ringleader (?:simulate|swarm) ", text))
    verdicts = [line for line in r.stdout.splitlines() if line.startswith("verdict: ")]
    assert len(verdicts) == runs, r.stdout[-3000:]  # each run ends with its verdict
    for v in verdicts:
        assert "INTERRUPTED" not in v, v
        # Formed, unless the swarm says the machine could not keep up (64 robot processes on a
        # machine busy with other work): then the run was not the mission, and it says so.
        assert "did NOT form" not in v or "could NOT keep up" in v, v
    for out in re.findall(r"# -> (\S+)/", text):  # the folders the comments promise
        assert (user_root / out / "metrics.json").exists(), out
    if "--out results/" in text:
        assert (user_root / "results" / "metrics.json").exists()


def test_python_block_runs_as_written_outside_the_clone(tmp_path):
    (_, text), = [b for b in blocks() if b[0] == "python"]
    r = subprocess.run([sys.executable, "-c", text], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("[0 1 2 3 4]")  # the centre and the four robots at the end


def test_the_scenarios_table_of_the_docs_says_how_long_each_paper_case_runs():
    # docs/scenarios.md once said Example 1 runs to 30 while its file runs to 150.
    from ringleader.scenario import load_scenario

    text = (ROOT / "docs" / "scenarios.md").read_text()
    said = dict(re.findall(r"^\| `(\w+)\.toml` \|.*?t_end (\d+(?:\.\d+)?)", text, re.M))
    assert len(said) >= 4, said  # example1, example2, scenario1 and scenario3 name theirs
    for name, t_end in said.items():
        assert load_scenario(ROOT / "scenarios" / "paper" / f"{name}.toml").run.t_end == \
            float(t_end), name


def _wait_for_url(proc, pattern: str, timeout: float) -> str:
    """The first http URL on a line of ``proc``'s stdout that matches ``pattern``."""
    import selectors
    import time

    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline and proc.poll() is None:
        if sel.select(timeout=0.5):
            line = proc.stdout.readline()
            seen.append(line)
            m = re.search(r"(http://[0-9.]+:[0-9]+/?)", line)
            if m and re.search(pattern, line):
                return m.group(1)
    raise AssertionError(f"no {pattern!r} URL within {timeout} s; stdout: {''.join(seen)[-2000:]}")


def _fetch(url: str) -> str:
    import urllib.request

    with urllib.request.urlopen(url, timeout=10) as r:
        assert r.status == 200
        return r.read().decode("utf-8", "replace")


def test_the_live_block_runs_as_written(user_root):
    import signal

    (_, text), = LIVE
    lines = [ln.split("#")[0].strip() for ln in text.strip().splitlines()]
    demo, view = lines
    assert " demo --live " in demo and " view " in view
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen(["bash", "-c", "exec " + demo], cwd=user_root, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env)
    try:
        url = _wait_for_url(p, "live page", 120)
        assert "<html" in _fetch(url).lower()  # the page, while the demo runs
        out, err = p.communicate(timeout=900)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 0, err[-3000:]
    assert any(ln.startswith("verdict: ") for ln in out.splitlines()), out[-3000:]
    v = subprocess.Popen(["bash", "-c", "exec " + view], cwd=user_root, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env)
    try:
        url = _wait_for_url(v, "ringleader view", 60)
        assert "<html" in _fetch(url).lower()  # the replay of what the demo wrote
        v.send_signal(signal.SIGINT)  # Ctrl-C, as the README's user stops it
        _, err = v.communicate(timeout=30)
    finally:
        if v.poll() is None:
            v.kill()
            v.communicate()
    assert v.returncode == 0, err[-3000:]
