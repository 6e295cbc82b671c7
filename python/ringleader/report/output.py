"""Writing a run's results: trajectory.csv, metrics.json, plot.svg (and plot.png on request),
run.mcap (docs/metrics.md).

Every file is written atomically (:func:`atomic_path`: a temporary file in the same folder,
flushed to disk, then renamed over the target), so a reader, or a run killed half-way, never
sees half a file; every JSON file is strict JSON (:func:`write_json`: a value that is not finite
is written as null and counted, never as ``Infinity`` or ``NaN``). A run first removes what an
earlier run wrote into the same folder (:func:`clear_outputs`), so a folder never holds the files
of two runs. An operating-system error while writing (a full disk, a folder it may not write) is
an :class:`OutputError` naming the file: the CLI reports it as such (exit 1), never as bad input.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import struct
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from ..results import SimResult
from .files import OutputError, _writing, atomic_path, finite_json, write_json
from .metrics import compute_metrics, formation_error_series, formation_verdict

__all__ = ["CSV_HEADER", "OUTPUT_FILES", "ForkedWrite", "McapWorker", "OutputError",
           "PlotWorker", "atomic_path", "clear_outputs", "finite_json", "network_figures",
           "remove_files", "run_metrics", "verdict_line", "write_json", "write_results",
           "write_trajectory_csv"]

CSV_HEADER = "t,id,x,y,vx,vy,status"
#: unicycle runs (Trajectory.pose): x, y the axle centre, then the heading (rad), v and omega
CSV_HEADER_UNICYCLE = CSV_HEADER + ",theta,v,omega"
#: What a run writes into its folder (``ringleader swarm`` adds network.json, swarm.gif and
#: agents/); :func:`clear_outputs` removes these, and only these, before a run writes anew.
OUTPUT_FILES = ("trajectory.csv", "metrics.json", "plot.svg", "plot.png", "run.mcap")
_CSV_CHUNK = 65536  # rows formatted at once (bounded memory for a trajectory of any length)


def clear_outputs(out_dir: str | os.PathLike, names: Sequence[str] = OUTPUT_FILES,
                  folders: Sequence[str] = (), *, defer: bool = False) -> list[Path]:
    """Remove the files ``names`` (and the folders ``folders``, with what is in them) that an
    earlier run left in ``out_dir``, so that the folder never mixes the files of two runs; any
    other file in it is left alone. Creates ``out_dir`` if need be.

    ``defer``: the files are only renamed out of the way, to hidden names (``.NAME.old-PID``),
    and returned, for the caller to remove (:func:`remove_files`) once the run is written. On
    ext4 here unlinking the files of a Scenario 3 run takes 8-10 ms, renaming them 0.06 ms:
    in ``simulate`` run.mcap's child unlinks them on a thread while the run goes on (nothing
    else writes then), not the run's process before its run. What a run that died left so
    (``.NAME.old-*``) is removed now. Returns the files renamed."""
    out = Path(out_dir)
    with _writing(out):
        out.mkdir(parents=True, exist_ok=True)
    moved: list[Path] = []
    for name in names:
        path = out / name
        with _writing(path):
            with contextlib.suppress(FileNotFoundError):
                if defer:
                    trash = out / f".{name}.old-{os.getpid()}"
                    os.replace(path, trash)
                    moved.append(trash)
                else:
                    path.unlink()
    if defer:  # (a run killed before it removed them)
        with _writing(out):
            stale = [out / e.name for e in os.scandir(out)
                     if e.name.startswith(".") and ".old-" in e.name
                     and e.name[1:e.name.rindex(".old-")] in names and out / e.name not in moved]
        remove_files(stale)
    for name in folders:
        d = out / name
        if d.is_dir() and not d.is_symlink():
            with _writing(d):
                shutil.rmtree(d)
    return moved


def remove_files(paths: Sequence[str | os.PathLike]) -> None:
    """Unlink ``paths`` (those already gone are skipped); an OS error is an OutputError
    naming the file."""
    for p in paths:
        with _writing(p), contextlib.suppress(FileNotFoundError):
            os.unlink(p)


def write_trajectory_csv(res: SimResult, path: str | os.PathLike) -> None:
    """One row per present body per sample; id 0 = leader / fixed centre; status 0 active, 1 frozen.

    Times are written from the integer step count (t = k dt), so the last rows are exactly t_end.
    Numbers use 10 significant digits (``%.10g``, the bytes ``np.savetxt`` wrote before: a test
    holds them equal); the same input gives the same bytes. The text is formatted in the core
    module (``_core.format_csv``), _CSV_CHUNK rows at a time.
    """
    pose = getattr(res.traj, "pose", None)
    with atomic_path(path) as tmp, _writing(path), open(tmp, "wb") as f:
        f.write(((CSV_HEADER if pose is None else CSV_HEADER_UNICYCLE) + "\n").encode("ascii"))
        for chunk in _csv_chunks(res.traj):
            f.write(chunk)


def _csv_chunks(tr) -> Iterator[bytes]:
    """trajectory.csv's rows as bytes, _CSV_CHUNK rows at a time: t (the sample's t = k dt), id,
    x, y, vx, vy, status, and for unicycle runs theta, v, omega."""
    from .. import _core

    n = len(tr)
    pose = getattr(tr, "pose", None)  # unicycle runs: theta, v, omega after status
    times = tr.times()
    t_of_row = np.repeat(times, np.diff(tr._starts))  # the time of each row's sample
    status = (np.asarray(tr.status) != 0).astype(np.int64)
    for r0 in range(0, n, _CSV_CHUNK):
        r1 = min(n, r0 + _CSV_CHUNK)
        cols = [t_of_row[r0:r1], np.asarray(tr.ids[r0:r1], dtype=np.int64),
                tr.pos[r0:r1, 0], tr.pos[r0:r1, 1], tr.vel[r0:r1, 0], tr.vel[r0:r1, 1],
                status[r0:r1]]
        if pose is not None:
            cols += [pose[r0:r1, 0], pose[r0:r1, 1], pose[r0:r1, 2]]
        yield _core.format_csv(cols)


#: metrics.json's ``network`` (``swarm`` only): these keys of network.json
METRICS_NETWORK_KEYS = ("delivery_ratio", "state_age_s", "leader_copy_spread", "late_tick_share")


def run_metrics(res: SimResult,
                series: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, Any]:
    """metrics.json contents (docs/metrics.md), from the run's result alone, whichever runtime
    ran it. ``series``: the formation error series of ``res.traj`` if the caller has it
    (:func:`~ringleader.report.metrics.formation_error_series`). ``swarm``'s result adds
    ``network`` (:data:`METRICS_NETWORK_KEYS` of network.json) and ``kept_up``; every result
    adds its ``warnings`` and its ``verdict_extra`` clauses (:func:`verdict_line`).
    """
    scn = res.scenario
    has_leader = scn.leader is not None
    if series is None:
        series = formation_error_series(res.traj, has_leader)
    m = compute_metrics(
        res.traj,
        res.stats,
        radius_alpha=scn.formation.radius if scn.formation else None,
        obstacles=scn.obstacles,
        has_leader=has_leader,
        series=series,
    )
    last = res.events[-1]["t"] if res.events else None
    after = formation_verdict(*series, since=last) if last is not None else None
    m["formed_after_last_event"] = after.formed if after is not None else None
    m["time_to_formation_after_last_event"] = after.at if after is not None else None
    if scn.formation is None:  # nothing to form (Example 2: two robots and an obstacle)
        for k in ("formed", "time_to_formation", "steady_formation_error", "formation_band",
                  "formed_after_last_event", "time_to_formation_after_last_event"):
            m[k] = None
    m["scenario"] = scn.name
    m["dt"] = res.dt
    m["t_end"] = res.t_end
    m["interrupted"] = bool(res.interrupted)
    m["time_reached"] = res.t_end  # the mission time the run reached (t_end unless interrupted)
    m["mission_t_end"] = scn.run.t_end
    m["events"] = [{"t": e["t"], "action": e["action"], "robot": e["robot"]} for e in res.events]
    m["saturated_steps"] = int(res.stats.get("saturated_steps", 0))
    m["coincident_steps"] = int(res.stats.get("coincident_steps", 0))
    safety = getattr(scn, "safety", None)
    if safety is not None and safety.enabled:
        # robot control steps (docs/metrics.md): the centralized stepper's World.stats(), the
        # network mode's and swarm's robots' ticks (sim/runtime.py safety_totals); null only
        # from a result that did not count them
        for k in ("safety_active_steps", "safety_infeasible_steps"):
            v = res.stats.get(k)
            m[k] = None if v is None else int(v)
        m["safety_by_robot"] = _safety_by_robot(res.stats.get("safety_by_robot"))
    if res.runtime == "swarm" and res.network is not None:
        m["network"] = {k: res.network.get(k) for k in METRICS_NETWORK_KEYS}
        m["kept_up"] = res.network.get("kept_up")
    m["warnings"] = list(res.warnings)
    if scn.formation is not None and m["formed"] is False:
        m["warnings"].append("the formation never formed (docs/metrics.md, \"Did it form?\")")
    m["verdict"] = verdict_line(m, res.verdict_extra)
    return m


def _safety_by_robot(by: Any) -> dict[str, dict[str, int]] | None:
    """metrics.json's ``safety_by_robot``: {"id": {"active", "infeasible"}} in id order (JSON
    keys are strings), from a result's {id: {...}}; None without one."""
    if not isinstance(by, Mapping):
        return None
    return {str(int(rid)): {"active": int(c.get("active", 0)),
                            "infeasible": int(c.get("infeasible", 0))}
            for rid, c in sorted(by.items(), key=lambda kv: int(kv[0]))}


def network_figures(res: SimResult) -> dict[str, Any] | None:
    """The network's summary figures of a run (run.mcap's ``/network``): None for the
    centralized stepper; the network mode's offered and delivered messages (summed over every
    receive path), their ratio and the leader copies' largest spread; ``swarm``'s network.json."""
    net = res.network
    if net is None or res.runtime != "network":
        return net
    offered = delivered = 0
    for r in net.get("robots", []):
        for link in r.get("receive_path", {}).values():
            offered += int(link.get("offered", 0))
            delivered += int(link.get("delivered", 0))
    spread = [s for _, s in net.get("leader_copy_spread", [])]
    return {"offered": offered, "delivered": delivered,
            "delivery_ratio": delivered / offered if offered else None,
            "leader_copy_spread": {"max": max(spread) if spread else None}}


def _pct(x: float) -> str:
    return f"{100.0 * x:.3g} %"


def verdict_line(m: dict[str, Any], extra: Sequence[str] = ()) -> str:
    """The one-line verdict printed at the end of a run and kept as metrics.json's ``verdict``:
    interrupted or not, whether and when the formation formed (docs/metrics.md, "Did it form?"),
    whether a robot touched an obstacle; ``extra``: more clauses (``swarm``: did the machine
    keep up)."""
    parts = []
    if m.get("interrupted"):
        parts.append(f"INTERRUPTED at t = {m['time_reached']:g} of {m['mission_t_end']:g}")
    if m.get("formed") is None and m.get("formation_band") is None \
            and m.get("steady_formation_error") is None:
        parts.append("no formation to form" if m.get("radius_alpha") is None
                     else "the formation cannot be judged (no sample)")
    elif m.get("formed"):
        parts.append(f"formed at t = {m['time_to_formation']:g} (steady error "
                     f"{_pct(m['steady_formation_error'])}, within {_pct(m['formation_band'])})")
    else:
        se = m.get("steady_formation_error")
        parts.append("did NOT form " + (f"(steady error {_pct(se)}, above 20 %)" if se is not None
                                        else "(no polygon at the end: no active robot)"))
    if m.get("n_obstacles"):
        parts.append("COLLIDED with an obstacle" if m.get("collided")
                     else "never touched an obstacle")
    parts += list(extra)
    return "verdict: " + "; ".join(parts)


def write_results(res: SimResult, out_dir: str | os.PathLike, *, plot: bool = True,
                  png: bool = False, nulled: dict | None = None,
                  series: tuple[np.ndarray, np.ndarray] | None = None,
                  parallel: bool | PlotWorker = False, mcap: bool = True,
                  mcap_worker: McapWorker | None = None) -> dict[str, Any]:
    """Write trajectory.csv, plot.svg (unless ``plot`` is false: report/svg.py, no matplotlib),
    plot.png (if ``png`` and ``plot``: the same figure through matplotlib, report/plot.py),
    run.mcap (unless ``mcap`` is false: report/mcap.py, with the run's events and
    :func:`network_figures`) and then metrics.json into
    out_dir, after removing what an earlier run left there (:func:`clear_outputs`: a folder
    holds the files of one run only); return the metrics. metrics.json comes last: when it is
    there, the run's other files are complete. ``parallel``: write run.mcap in a child forked
    now (:class:`ForkedWrite`), and plot.png in another (a :class:`PlotWorker`: given one, the
    one forked before the run, which has imported matplotlib meanwhile; True: one forked now),
    while this one writes the other files: the two cores a machine has, and the same bytes;
    ``simulate`` asks for it (``swarm`` does not: a fork of a process with Zenoh's threads).
    ``nulled``: if
    given, ``nulled["metrics.json"]`` = how many non-finite values were written as null
    (compute_metrics writes null itself where a value is undefined: 0 is the rule).
    ``series``: as :func:`run_metrics`. ``mcap_worker``: the :class:`McapWorker` that was
    ``simulate``'s sink for this run; it writes run.mcap (finished here, after the other
    files), unless what it was sent is not ``res``'s trajectory (then it is ended, and run.mcap
    written as without it). Everything else comes from ``res``, whichever runtime made it.
    Raises :class:`OutputError` (naming the file) on an operating-system error."""
    out = Path(out_dir)
    worker = parallel if isinstance(parallel, PlotWorker) else None
    fork = bool(parallel) and hasattr(os, "fork")
    mcap_child: ForkedWrite | None = None
    streamed = (mcap and mcap_worker is not None and mcap_worker.rows == len(res.traj)
                and mcap_worker.path == out / "run.mcap")
    try:
        if mcap_worker is not None and not streamed:
            mcap_worker.finish(kill=True)
        clear_outputs(out)
        scn = res.scenario

        def write_run_mcap() -> None:
            from .mcap import write_mcap

            write_mcap(out / "run.mcap", res.traj, scenario_name=scn.name,
                       obstacles=scn.obstacles, ra=scn.avoidance.ra if scn.avoidance else None,
                       events=res.events, network=network_figures(res),
                       has_leader=scn.leader is not None, error_series=series)

        # run.mcap's child first (the longest to write; before any thread of ours starts): it
        # computes e(t) itself (series None) while this process does the same for the rest
        if mcap and fork and not streamed:
            mcap_child = ForkedWrite(write_run_mcap, out / "run.mcap",
                                     close=[worker._jw] if worker is not None else [])
        if series is None:
            series = formation_error_series(res.traj, scn.leader is not None)
        if streamed:  # (its child finishes run.mcap while this process writes the rest)
            mcap_worker.end(network_figures(res), series[1])
        m, n_null = finite_json(run_metrics(res, series))
        kw: dict = {}
        if plot:
            reached = f" (interrupted at {res.t_end:g})" if m["interrupted"] else ""
            kw = dict(title=f"{scn.name}: t = 0 .. {res.t_end:g}{reached}",
                      obstacles=scn.obstacles,
                      ra=scn.avoidance.ra if scn.avoidance else None,
                      events=res.events,
                      has_leader=scn.leader is not None, error_series=series,
                      band=m.get("formation_band"), formed_at=m.get("time_to_formation"))
        if mcap and not fork and not streamed:
            write_run_mcap()
        if plot and png:
            if worker is None and parallel is True and hasattr(os, "fork"):
                worker = PlotWorker()
            if worker is not None:
                worker.submit(out / "plot.png", res.traj, kw)
            else:
                _write_plot(out / "plot.png", res.traj, kw)
        write_trajectory_csv(res, out / "trajectory.csv")
        if plot:
            _write_svg(out / "plot.svg", res.traj, kw)
        if mcap_child is not None:
            mcap_child.finish()
        if streamed:
            mcap_worker.finish()
    except BaseException:  # a file failed, or a second signal came: the others stop too
        if mcap_child is not None:
            mcap_child.finish(kill=True)
        if mcap_worker is not None:
            mcap_worker.finish(kill=True)
        if worker is not None:
            worker.finish(kill=True)
        raise
    if worker is not None:
        worker.finish()  # (a plot not asked for: the worker just ends)
    write_json(out / "metrics.json", m)
    if nulled is not None:
        nulled["metrics.json"] = n_null
    return m


def _write_svg(path: Path, traj, kw: dict) -> None:
    from .svg import svg_text

    text = svg_text(traj, **kw)
    with atomic_path(path) as tmp, _writing(path), open(tmp, "w", encoding="utf-8",
                                                         newline="\n") as f:
        f.write(text)


def _write_plot(path: Path, traj, kw: dict) -> None:
    from .plot import plot_run

    with atomic_path(path) as tmp:
        plot_run(traj, tmp, **kw)


class PlotWorker:
    """plot.png drawn by a forked child, forked before the run so that it imports matplotlib
    (about 0.4 s here) while the parent simulates, then draws the plot it is sent
    (:meth:`submit`: the trajectory pickled through a pipe, written by a thread so the parent
    goes on at once) while the parent writes the other files. The child ignores SIGINT and
    SIGTERM (a Ctrl-C reaches the whole process group: the parent decides), dies with the parent
    (PR_SET_PDEATHSIG on Linux), and reports an error to the parent through a second pipe;
    :meth:`finish` waits for it (or, when the parent is leaving on an exception, kills it) and
    raises what it raised. A worker never sent a plot ends when :meth:`finish` closes its
    pipe. Also a context manager (leaving it finishes, killing the child on an exception)."""

    def __init__(self) -> None:
        def draw(jr: int) -> None:
            from . import plot as _plot  # noqa: F401 - matplotlib, while the parent runs

            job = _read_all(jr)
            if job:
                import pickle

                path, traj, kw = pickle.loads(job)
                _write_plot(path, traj, kw)

        self.pid, self._jw, self._er = _fork_writer(draw, job=True)
        self.path: Path | None = None
        self._sender = None
        self._done = False

    def submit(self, path: Path, traj, kw: dict) -> None:
        """Draw ``traj`` (plot_run's ``kw``) into ``path``: the job goes to the child from a
        thread (a pipe holds 64 KiB; the child may still be importing)."""
        import pickle
        import threading

        self.path = Path(path)
        job = pickle.dumps((self.path, traj, kw), protocol=pickle.HIGHEST_PROTOCOL)

        def send() -> None:
            try:
                with contextlib.suppress(OSError):  # (the child gone: finish reports it)
                    mv = memoryview(job)
                    while mv:
                        mv = mv[os.write(self._jw, mv):]
            finally:
                os.close(self._jw)

        self._sender = threading.Thread(target=send, name="plot-job", daemon=True)
        self._sender.start()

    def finish(self, kill: bool = False) -> None:
        if self._done:
            return
        self._done = True
        if self._sender is None:
            os.close(self._jw)  # nothing to draw: the child reads EOF and ends
        _reap(self.pid, self._er, kill, self.path if self.path is not None else "plot.png",
              "the plot's", self._sender)

    def __enter__(self) -> PlotWorker:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.finish(kill=exc_type is not None)


class McapWorker:
    """run.mcap written by a child forked before the run, while the run goes on: ``simulate``
    hands it the samples as it records them and the events as it applies them (it is
    ``simulate``'s ``sink``: :meth:`samples`, :meth:`event`), a thread of this process sends
    them through a pipe, and the child writes each part (report/mcap.py's McapStream) as soon as
    the next one comes (by then every event up to its time is known), on the core the run leaves
    idle. :meth:`finish` sends the end (the run's e(t), which run.mcap writes after the samples,
    and the network's figures) and waits for the file; it is
    what :func:`write_mcap` writes of the whole run, byte for byte (a test holds it).

    The child imports the writer while the parent builds the world, ignores SIGINT and SIGTERM
    and dies with the parent, as :class:`PlotWorker`'s does; a child that is killed, or fails,
    leaves no temporary file, and :meth:`finish` raises what it raised (an
    :class:`OutputError` naming run.mcap). ``rows`` counts the rows sent: write_results writes
    run.mcap itself when they are not the result's. ``close``: descriptors of this process the
    child must not hold (a PlotWorker's job pipe, whose reader waits for its end). ``trash``:
    an earlier run's files moved aside (``clear_outputs(..., defer=True)``), which the child
    unlinks on a thread of its own while the run goes on (unlinking is mostly waiting for the
    file system, and nothing else writes then; what it leaves, the caller removes at the end)."""

    def __init__(self, path: str | os.PathLike, scn, close: Sequence[int] = (),
                 trash: Sequence[str | os.PathLike] = ()) -> None:
        self.path = Path(path)
        self.pid, self._jw, self._er = _fork_writer(
            lambda jr: _stream_mcap(jr, self.path, scn, list(trash)), close, job=True)
        self.rows = 0
        self._queue = None
        self._sender = None
        self._ended = self._done = False

    def _send(self, kind: bytes, *pieces) -> None:
        """A frame: its kind, its length, then ``pieces`` (bytes or contiguous arrays, written
        as they are by the sender thread: no copy in this thread)."""
        if self._sender is None:  # (a thread only now: after every fork of the run's start)
            import queue
            import threading

            self._queue = queue.SimpleQueue()

            def send() -> None:
                try:
                    with contextlib.suppress(OSError):  # (the child gone: finish reports it)
                        while (frame := self._queue.get()) is not None:
                            views = [memoryview(p).cast("B") for p in frame]
                            while views:
                                done = os.writev(self._jw, views)
                                while views and done >= len(views[0]):
                                    done -= len(views[0])
                                    views.pop(0)
                                if views:
                                    views[0] = views[0][done:]
                finally:
                    os.close(self._jw)

            self._sender = threading.Thread(target=send, name="mcap-samples", daemon=True)
            self._sender.start()
        size = sum(memoryview(p).nbytes for p in pieces)
        self._queue.put((_FRAME.pack(kind, size),) + pieces)

    def samples(self, t: np.ndarray, ids: np.ndarray, data: np.ndarray) -> None:
        """Rows of the trajectory, in its order: t, id, and data's columns (x, y, vx, vy,
        status[, theta, v, omega]). The arrays are sent as they are: they must not change
        afterwards (simulate's collector keeps them as they are)."""
        n, c = data.shape
        self.rows += n
        self._send(b"S", struct.pack("<QQ", n, c), np.ascontiguousarray(t, np.float64),
                   np.ascontiguousarray(ids, np.int64), np.ascontiguousarray(data, np.float64))

    def event(self, e: dict[str, Any]) -> None:
        """An event applied (``SimResult.events``' dict)."""
        self._send(b"E", json.dumps(e).encode())

    def end(self, network: dict | None, errors: np.ndarray) -> None:
        """The run's end, sent as soon as it is known (the child writes the rest of the file
        meanwhile): ``errors``, e(t) of every sample sent (the run's series: run.mcap's
        ``/formation_error``), and ``network``, the run's network figures (its ``/network``).
        Nothing more may be sent after it; :meth:`finish` waits for the file."""
        if self._ended or self._done:
            return
        self._ended = True
        self._send(b"F", np.ascontiguousarray(errors, np.float64))
        clean, _n = finite_json(network)
        self._send(b"Z", json.dumps(clean).encode())

    def finish(self, network: dict | None = None, errors: np.ndarray | None = None,
               kill: bool = False) -> None:
        """The end (as :meth:`end`, unless it was sent), then wait for the child and raise what
        it raised; ``kill``: end it now (a run that failed, or is leaving on a second signal),
        leaving no file."""
        if self._done:
            return
        if not kill and not self._ended:
            if errors is None:
                raise ValueError("McapWorker.finish: the run's e(t) is needed (errors)")
            self.end(network, errors)
        self._done = True
        if self._sender is None:
            os.close(self._jw)
        else:
            self._queue.put(None)
        _reap(self.pid, self._er, kill, self.path, "run.mcap's", self._sender)


_FRAME = struct.Struct("<cQ")  # kind, payload length


def _keep_freed_memory() -> None:
    """glibc's malloc told to keep what is freed for the next allocation (large blocks from its
    heap, not mapped and unmapped each time; the heap not trimmed): run.mcap's child allocates
    and frees megabytes a part (texts, records, chunks), and each new mapping is page faults.
    Measured in the child of a Scenario 3 run: 10,000 minor faults -> 5,200, 15-30 ms less
    system time. Elsewhere (not glibc) nothing is done."""
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        libc.mallopt(-3, 256 << 20)  # M_MMAP_THRESHOLD: blocks below 256 MiB from the heap
        libc.mallopt(-1, 1 << 30)  # M_TRIM_THRESHOLD: keep up to 1 GiB free at the top
    except (OSError, AttributeError):
        pass


def _stream_mcap(fd: int, path: Path, scn, trash: Sequence = ()) -> None:
    """The body of a :class:`McapWorker`'s child: run.mcap from the frames read on ``fd``
    (S: samples, E: an event, F: the run's e(t), Z: the end; the samples read straight into
    their arrays). Whatever has come in when it looks is taken at once: the events added, and
    the samples of every S frame but the last written as one part (the last waits for the next
    frame: until then an event at its last sample's time may still come). A child that falls
    behind so writes fewer, larger parts (about 1 ms of set-up each)."""
    from .mcap import McapStream

    _keep_freed_memory()
    remover = None
    if trash:  # (an error here is left to the parent, which removes what is left)
        import threading

        def remove() -> None:
            with contextlib.suppress(OSError):
                remove_files(trash)

        remover = threading.Thread(target=remove, name="remove-old-outputs", daemon=True)
        remover.start()
    with atomic_path(path) as tmp, _writing(path), open(tmp, "wb") as out:
        s = McapStream(out, scenario_name=scn.name, obstacles=scn.obstacles,
                       ra=scn.avoidance.ra if scn.avoidance else None)
        waiting: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # samples not yet written
        errors = None
        try:
            while True:
                frames = [_read_frame(fd)]  # (waits for one)
                while frames[-1][0] != b"Z" and _readable(fd):  # and those come in meanwhile
                    frames.append(_read_frame(fd))
                ended, network = False, None
                for kind, payload in frames:
                    if kind == b"S":
                        waiting.append(payload)
                    elif kind == b"E":
                        s.add_events([json.loads(payload)])
                    elif kind == b"F":
                        errors = np.frombuffer(bytes(payload), np.float64)
                    elif kind == b"Z":
                        ended, network = True, json.loads(payload)
                    else:
                        raise RuntimeError(f"run.mcap's child: a frame of unknown kind {kind!r}")
                if ended:
                    if waiting:
                        s.add(_part(waiting))
                    if errors is None:
                        raise RuntimeError("run.mcap's child: the run ended without its e(t)")
                    s.finish(errors, network)
                    if remover is not None:
                        remover.join()
                    return
                if len(waiting) > 1:
                    s.add(_part(waiting[:-1]))
                    del waiting[:-1]
        finally:
            os.close(fd)


def _read_into(fd: int, buffers: Sequence) -> None:
    """Fill ``buffers`` (bytearrays, arrays) from ``fd``, in order, waiting as need be."""
    views = [v for v in (memoryview(b).cast("B") for b in buffers) if v.nbytes]
    while views:
        got = os.readv(fd, views)
        if got == 0:
            raise RuntimeError("the run's samples ended before the run did (its process is "
                               "gone)")
        while views and got >= len(views[0]):
            got -= len(views[0])
            views.pop(0)
        if views:
            views[0] = views[0][got:]


def _read_frame(fd: int):
    """The next frame on ``fd``: (kind, payload), an S frame's payload its (t, ids, data)
    arrays, read into them (no copy of the samples in this process)."""
    head = bytearray(_FRAME.size)
    _read_into(fd, [head])
    kind, size = _FRAME.unpack(head)
    if kind != b"S":
        payload = bytearray(size)
        _read_into(fd, [payload])
        return kind, payload
    nc = bytearray(16)
    _read_into(fd, [nc])
    n, c = struct.unpack("<QQ", nc)
    if 16 + 8 * n * (2 + c) != size:
        raise RuntimeError(f"run.mcap's child: a samples frame of {size} bytes for {n} rows of "
                           f"{c} columns")
    t, ids, d = np.empty(n), np.empty(n, np.int64), np.empty((n, c))
    _read_into(fd, [t, ids, d])
    return kind, (t, ids, d)


def _readable(fd: int) -> bool:
    """Bytes are waiting on ``fd`` (a frame under way)."""
    import select

    return bool(select.select([fd], [], [], 0)[0])


def _part(pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray]]):
    """Consecutive S frames' rows (t, id, data) as one trajectory."""
    from ..results import Trajectory

    if len(pieces) == 1:
        t, ids, d = pieces[0]
    else:
        t = np.concatenate([p[0] for p in pieces])
        ids = np.concatenate([p[1] for p in pieces])
        d = np.concatenate([p[2] for p in pieces])
    return Trajectory(t=t, ids=ids, pos=d[:, 0:2], vel=d[:, 2:4], status=d[:, 4].astype(np.int8),
                      pose=d[:, 5:8] if d.shape[1] == 8 else None)


def _read_all(fd: int) -> bytes:
    parts = []
    while chunk := os.read(fd, 1 << 20):
        parts.append(chunk)
    return b"".join(parts)


def _fork_writer(work, close: Sequence[int] = (), job: bool = False) -> tuple[int, int, int]:
    """Fork a writer child that runs ``work(jr)`` (:func:`_child`: its error reported through a
    pipe, signals left to the parent, dead with the parent) and never returns; ``job``: with a
    pipe from this process to it (``jr`` its read end, -1 without); ``close``: descriptors of
    this process the child must not hold. Returns (pid, the job pipe's write end or -1, the
    error pipe's read end)."""
    parent = os.getpid()
    jr, jw = os.pipe() if job else (-1, -1)  # the job: parent -> child
    er, ew = os.pipe()  # an error: child -> parent
    pid = os.fork()
    if pid == 0:  # the child: never returns
        if job:
            os.close(jw)
        for fd in close:
            with contextlib.suppress(OSError):
                os.close(fd)
        _child(parent, er, ew, lambda: work(jr))
    if job:
        os.close(jr)
    os.close(ew)
    return pid, jw, er


def _child(parent: int, er: int, ew: int, work) -> None:
    """The body of a forked writer: ``work()``, its error (if any) sent to the parent through
    ``ew``; never returns. SIGINT and SIGTERM are ignored (a Ctrl-C, or a SIGTERM to the
    process group, reaches the whole group: the parent decides, and writes what was recorded),
    and it dies with the parent."""
    import signal

    code = 0
    try:
        os.close(er)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        _die_with(parent)
        work()
    except BaseException as e:  # noqa: BLE001 - everything goes to the parent
        code = 1
        err = {"errno": getattr(e, "errno", None),
               "strerror": getattr(e, "reason", None) or getattr(e, "strerror", None),
               "text": f"{type(e).__name__}: {e}"}
        with contextlib.suppress(Exception):
            os.write(ew, json.dumps(err).encode())
    finally:
        os._exit(code)


def _reap(pid: int, er: int, kill: bool, where, what: str, sender=None) -> None:
    """Wait for a forked writer (SIGKILL it first if ``kill``) and raise what it raised: an
    :class:`OutputError` naming ``where`` for an operating-system error, else RuntimeError. A
    writer killed (asked, or because an exception such as a second Ctrl-C came while waiting)
    is reaped, and the temporary file it may have left (atomic_path's ``.NAME.*``) removed."""
    msg, status = b"", 0
    try:
        if kill:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, 9)
        try:
            _, status = os.waitpid(pid, 0)
        except BaseException:  # (interrupted while waiting: the child goes too)
            kill = True
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, 9)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
            raise
        if sender is not None:
            sender.join()
        msg = _read_all(er)
    finally:
        os.close(er)
        if (kill or status != 0) and isinstance(where, Path):
            for left in where.parent.glob(f".{where.name}.*"):
                with contextlib.suppress(OSError):
                    left.unlink()
    if kill or status == 0:
        return
    err = json.loads(msg) if msg else {"text": f"{what} process ended with {status}"}
    if err.get("strerror"):
        raise OutputError(where, OSError(err.get("errno") or 0, err["strerror"]))
    raise RuntimeError(f"{where}: {err['text']}")


class ForkedWrite:
    """``work()`` (a file's writer) run in a child forked now, which has this process's data as
    it is (nothing is sent), while this process writes the other files: the two cores a machine
    has. :meth:`finish` waits for it and raises what it raised (an :class:`OutputError` naming
    ``path``), or kills it (the parent leaving on an exception). The child ignores SIGINT and
    SIGTERM and dies with the parent, as :class:`PlotWorker`'s does; ``close``: descriptors of this process
    the child must not hold (a PlotWorker's job pipe, whose reader waits for its end)."""

    def __init__(self, work, path, close: Sequence[int] = ()) -> None:
        self.pid, _jw, self._er = _fork_writer(lambda _jr: work(), close)
        self.path = Path(path)
        self._done = False

    def finish(self, kill: bool = False) -> None:
        if self._done:
            return
        self._done = True
        _reap(self.pid, self._er, kill, self.path, f"{self.path.name}'s")


def _die_with(parent: int) -> None:
    """In a forked child: SIGKILL when the parent dies (Linux), or now if it already has."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, 9, 0, 0, 0)  # PR_SET_PDEATHSIG, SIGKILL
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:
        os._exit(1)
