"""``ringleader router``: a Zenoh router for robots on several machines.

    ringleader router [--listen tcp/127.0.0.1:7447] [--connect EP ...] [--lease-ms 1000]
                      [--relay R [--flush 8ms] [--split K]] [--secure DIR [--id K]]
                      [--zenoh-config FILE]

Robots (``ringleader agent --connect tcp/ROUTER_HOST:7447``, or ``ringleader swarm --router ...``)
meet through it; any standard Zenoh router (zenohd) with the same endpoint works as well. Runs
until SIGINT or SIGTERM.

``--relay R``: the router is also relay R (``ringleader relay``'s batcher, in this process) for
every swarm that goes through it: each state reaches the batcher without a network hop, and the
batches leave from where the robots are connected (``ringleader swarm --router EP --relays K
--router-relay``: the router is relay 1, the swarm starts relays 2..K). ``--split K``: relay R
is one of K routers' relays and batches only its own robots (docs/swarm.md "Redundant routers").

It listens on 127.0.0.1 unless told otherwise, and warns (one line on stderr) when told to
listen on an address other machines can reach without ``--secure``: then anyone who reaches the
port can publish as any robot and command them all (docs/security.md). ``--secure DIR``: mutual
TLS and access control with the certificate ``DIR/router-K.pem`` (``--id K``, default 1); the
default endpoint is then ``tls/127.0.0.1:7447``. ``--connect``: other routers (redundant routers
meet each other; robots connect to all of them).
"""

from __future__ import annotations

import signal
import sys
import time
from typing import Optional, Sequence
from ..scenario.errors import OneLineParser

__all__ = ["default_listen", "main"]


def default_listen(secure: bool) -> list[str]:
    """Where a router listens unless told: loopback only (docs/security.md)."""
    return [f"{'tls' if secure else 'tcp'}/127.0.0.1:7447"]


def main(argv: Optional[Sequence[str]] = None) -> int:
    from .lifeline import hold_on

    hold_on()  # (started by an orchestrator: die with it)
    p = OneLineParser(prog="ringleader router",  # (the docstring's first line, without rst quotes)
                      description=__doc__.split("\n")[0].replace("``", ""))
    p.add_argument("--listen", action="append", default=[],
                   help="endpoint to listen on (repeatable); default tcp/127.0.0.1:7447 "
                   "(tls/127.0.0.1:7447 with --secure)")
    p.add_argument("--connect", action="append", default=[],
                   help="another router to connect to (repeatable)")
    p.add_argument("--id", type=int, default=1,
                   help="with --secure: this router's number (its certificate router-K.pem)")
    p.add_argument("--lease-ms", type=int, default=1000)
    p.add_argument("--relay", type=int, help="also be relay R (batches on ringleader/*/batch/R)")
    p.add_argument("--flush", default="8ms", help="with --relay: a burst's longest wait")
    p.add_argument("--split", type=int, default=0, metavar="K",
                   help="with --relay R: R is one of K relays carried by K routers; batch only "
                   "the robots r with ((r - 1) mod K) + 1 == R (this router's own) and those of "
                   "a relay silent for 0.5 s; the robots take every relay's batches "
                   "(ringleader swarm --routers K --relays K --router-relay)")
    from .keys import add_security_flags, security_of

    add_security_flags(p)
    args = p.parse_args(argv)
    from .relay import Batcher, check_options
    from ..transport.security import router_name
    from ..transport.zenoh_link import SessionError, is_loopback, open_router

    try:
        flush = check_options(args.flush, args.relay, "--relay")
        if not 1 <= args.id <= 65535:
            raise ValueError("--id: must be 1..65535")
        if args.split and not (args.relay is not None and 2 <= args.split <= 65535
                               and args.relay <= args.split):
            raise ValueError("--split: needs --relay R and K >= 2 relays with R <= K")
        security = security_of(args, router_name(args.id))
    except ValueError as e:
        print(f"ringleader router: {e}", file=sys.stderr)
        return 2

    listen = args.listen or default_listen(security is not None)
    exposed = [ep for ep in listen if not is_loopback(ep)]
    if exposed and security is None:
        print(f"ringleader router: warning: listening on {', '.join(exposed)} without --secure: "
              "anyone who reaches it can publish as any robot (docs/security.md)",
              file=sys.stderr, flush=True)
    # A signal only sets a flag, which the loop below polls: a handler that called Event.set()
    # could deadlock, since it runs in the main thread, which may hold that Event's lock inside
    # Event.wait() when the signal arrives (seen here: a router that SIGTERM never stopped).
    stop: list = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    try:
        session = open_router(listen, lease_ms=args.lease_ms, connect=args.connect,
                              security=security, user_config=args.zenoh_config)
    except ValueError as e:
        print(f"ringleader router: {e}", file=sys.stderr)
        return 2
    except SessionError as e:  # a port in use, an address not of this host
        print(f"ringleader router: {e}", file=sys.stderr)
        return 1
    batcher = (Batcher(session, args.relay, flush=flush, split=args.split)
               if args.relay is not None else None)
    print(f"ringleader router: listening on {', '.join(listen)}"
          + (f"; relay {args.relay}" if batcher else ""), flush=True)
    try:
        while not stop:
            time.sleep(0.1)
    finally:
        if batcher is not None:
            batcher.close()
            print(f"ringleader router: relay {args.relay} {batcher.summary()}", flush=True)
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
