"""``ringleader router``: a Zenoh router for robots on several machines.

    ringleader router [--listen tcp/0.0.0.0:7447] [--lease-ms 1000] [--relay R [--flush 8ms]]

Robots (``ringleader agent --connect tcp/ROUTER_HOST:7447``, or ``ringleader swarm --router ...``)
meet through it; any standard Zenoh router (zenohd) with the same endpoint works as well. Runs
until SIGINT or SIGTERM.

``--relay R``: the router is also relay R (``ringleader relay``'s batcher, in this process) for
every swarm that goes through it: each state reaches the batcher without a network hop, and the
batches leave from where the robots are connected (``ringleader swarm --router EP --relays K
--router-relay``: the router is relay 1, the swarm starts relays 2..K).
"""

from __future__ import annotations

import signal
import sys
import threading
from typing import Optional, Sequence
from ..scenario.errors import OneLineParser

__all__ = ["main"]


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = OneLineParser(prog="ringleader router",  # (the docstring's first line, without rst quotes)
                      description=__doc__.split("\n")[0].replace("``", ""))
    p.add_argument("--listen", action="append", default=[],
                   help="endpoint to listen on (repeatable); default tcp/0.0.0.0:7447")
    p.add_argument("--lease-ms", type=int, default=1000)
    p.add_argument("--relay", type=int, help="also be relay R (batches on ringleader/*/batch/R)")
    p.add_argument("--flush", default="8ms", help="with --relay: a burst's longest wait")
    args = p.parse_args(argv)
    from .relay import Batcher, check_options
    from ..transport.zenoh_link import open_router

    try:
        flush = check_options(args.flush, args.relay, "--relay")
    except ValueError as e:
        print(f"ringleader router: {e}", file=sys.stderr)
        return 2

    listen = args.listen or ["tcp/0.0.0.0:7447"]
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    session = open_router(listen, lease_ms=args.lease_ms)
    batcher = Batcher(session, args.relay, flush=flush) if args.relay is not None else None
    print(f"ringleader router: listening on {', '.join(listen)}"
          + (f"; relay {args.relay}" if batcher else ""), flush=True)
    try:
        while not done.wait(0.5):
            pass
    finally:
        if batcher is not None:
            batcher.close()
            print(f"ringleader router: relay {args.relay} forwarded {batcher.forwarded} in "
                  f"{batcher.batches} batches, dropped {batcher.dropped}, superseded "
                  f"{batcher.superseded}", flush=True)
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
