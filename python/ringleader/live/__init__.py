"""The live page: watch and steer a running swarm in a browser (``ringleader swarm --live``), and
replay a finished run in the same page (``ringleader view OUT_DIR``). docs/live.md.

- :mod:`.server`: the HTTP + WebSocket server (``websockets``), the page's static files;
- :mod:`.feed`: the frames, built from the orchestrator's observer only;
- :mod:`.steer`: an action from the page -> an event, checked by the scenario checker;
- :mod:`.replay`: a finished run's files -> the same frames, at any time;
- :mod:`.links`: per-link delivery measured by the robots (their reports, the observer's figures);
- :mod:`.foxglove`: the same frames to Foxglove's WebSocket protocol (``--foxglove``).
"""

from __future__ import annotations

__all__ = ["SPARE_IDS", "attach", "attach_foxglove"]

SPARE_IDS = 4  # ids reserved for robots added from the page


def _reserve_ids(orc, n: int = SPARE_IDS) -> list[int]:
    """Reserve ``n`` ids for robots the page may add: a robot subscribes to the states of its
    mission's ids only (docs/protocol.md), so the robots get a copy of the scenario
    (OUT_DIR/live-scenario.toml) that adds those ids at t = run.t_end (an add no one applies:
    the orchestrator runs its own copy's events), at the first robot's start (so that the
    plausibility box is the same). Returns the ids ([] if the file's events cannot be
    extended that way, e.g. written as an inline array: the page then adds only the ids of the
    file's own add events)."""
    from pathlib import Path

    from ..scenario import load_scenario
    from ..scenario.errors import ScenarioError

    scn = orc.scn
    if not scn.robots:
        return []
    first = max(orc.ids) + 1
    spare = [i for i in range(first, first + n) if i <= 0xFFFF]
    x, y = scn.robots[0].position
    text = Path(scn.path).read_text(encoding="utf-8")
    extra = "".join(f"\n[[events]]  # an id reserved for the live page (ringleader --live)\n"
                    f"t = {float(scn.run.t_end)!r}\naction = \"add\"\nrobot = {i}\n"
                    f"position = [{float(x)!r}, {float(y)!r}]\n" for i in spare)
    path = Path(orc.out) / "live-scenario.toml"
    path.write_text(text + "\n" + extra, encoding="utf-8")
    try:
        load_scenario(path)
    except (ScenarioError, OSError, ValueError):
        path.unlink()
        return []
    orc.agent_scenario = str(path)
    orc.ids = sorted(set(orc.ids) | set(spare))
    return spare


def attach(orc, listen: str):
    """Serve the live page of orchestrator ``orc`` on ``listen`` (``[HOST:]PORT``): its frames
    are built from what the observer keeps, the page's actions are applied by its loop. Returns
    the started :class:`~.server.LiveServer` (ValueError for a bad ``listen``, ListenError
    for a port that cannot be had, each naming the flag)."""
    from .feed import LiveFeed, scene_info
    from .server import ListenError, LiveServer, parse_listen
    from .steer import LiveChecker

    host, port = parse_listen(listen)
    _reserve_ids(orc)
    hello = scene_info(orc.scn, orc.ids, mode="live", speed=orc.speed,
                       control_period=orc.net.control_period)
    server = LiveServer(host, port, hello)
    orc.live_checker = LiveChecker(orc.scn)
    orc.live_feed = LiveFeed(orc)
    try:
        server.start()
    except OSError as e:
        raise ListenError(f"--live: cannot listen on {host}:{port}: {e.strerror or e}") \
            from None
    orc.live = server
    return server


def attach_foxglove(orc, listen: str):
    """Serve orchestrator ``orc``'s run to Foxglove on ``listen`` (``[HOST:]PORT``), beside the
    page if there is one: the same frames (live.feed), as Foxglove messages (live.foxglove).
    Returns the started :class:`~.foxglove.FoxgloveBridge` (ValueError naming --foxglove for a
    bad address or no foxglove-sdk package, ListenError for a port that cannot be had)."""
    from .feed import LiveFeed
    from .foxglove import Tee, start_foxglove

    bridge = start_foxglove(listen, orc.scn)
    if orc.live_feed is None:
        orc.live_feed = LiveFeed(orc)
    orc.live = Tee(orc.live, bridge)
    return bridge
