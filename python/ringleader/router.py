"""``ringleader router``: a Zenoh router for robots on several machines.

    ringleader router [--listen tcp/0.0.0.0:7447] [--lease-ms 1000]

Robots (``ringleader agent --connect tcp/ROUTER_HOST:7447``, or ``ringleader swarm --router ...``)
meet through it; any standard Zenoh router (zenohd) with the same endpoint works as well. Runs
until SIGINT or SIGTERM.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Optional, Sequence

__all__ = ["main"]


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="ringleader router", description=__doc__.split("\n")[0])
    p.add_argument("--listen", action="append", default=[],
                   help="endpoint to listen on (repeatable); default tcp/0.0.0.0:7447")
    p.add_argument("--lease-ms", type=int, default=1000)
    args = p.parse_args(argv)
    from .transport.zenoh_link import open_router

    listen = args.listen or ["tcp/0.0.0.0:7447"]
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    session = open_router(listen, lease_ms=args.lease_ms)
    print(f"ringleader router: listening on {', '.join(listen)}", flush=True)
    try:
        while not done.wait(0.5):
            pass
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
