"""The live page: watch and steer a running swarm in a browser (``ringleader swarm --live``), and
replay a finished run in the same page (``ringleader view OUT_DIR``). docs/live.md.

- :mod:`.server`: the HTTP + WebSocket server (``websockets``), the page's static files;
- :mod:`.feed`: the frames, built from the orchestrator's observer only;
- :mod:`.steer`: an action from the page -> an event, checked by the scenario checker;
- :mod:`.replay`: a finished run's files -> the same frames, at any time.
"""

from __future__ import annotations

__all__ = ["attach"]


def attach(orc, listen: str):
    """Serve the live page of orchestrator ``orc`` on ``listen`` (``[HOST:]PORT``): its frames
    are built from what the observer keeps, the page's actions are applied by its loop. Returns
    the started :class:`~.server.LiveServer` (ValueError for a bad ``listen`` or a port that
    cannot be had, naming the flag)."""
    from .feed import LiveFeed, scene_info
    from .server import LiveServer, parse_listen
    from .steer import LiveChecker

    host, port = parse_listen(listen)
    hello = scene_info(orc.scn, orc.ids, mode="live", speed=orc.speed,
                       control_period=orc.net.control_period)
    server = LiveServer(host, port, hello)
    orc.live_checker = LiveChecker(orc.scn)
    orc.live_feed = LiveFeed(orc)
    try:
        server.start()
    except OSError as e:
        raise ValueError(f"--live: cannot listen on {host}:{port}: {e.strerror or e}") from None
    orc.live = server
    return server
