"""``ringleader relay``: forwards the robots' state messages in batches.

    ringleader relay --swarm NAME --id R [--listen EP] [--connect EP ...] [--mode peer|client]
                     [--flush 8ms] [--idle-exit 10]

A mesh of N robots moves N (N - 1) Zenoh messages per tick, and on a small machine the cost per
message (and per thread wake-up), not the bandwidth, is the limit (docs/performance.md). A relay
subscribes to every robot's state and publishes what it received as one batch on
``ringleader/NAME/batch/R`` (docs/protocol.md, "Relays"): the robots tick together, so their
states arrive as a burst once per tick, and the relay sends the burst's batch as soon as it holds
one state from every robot heard in the last second, or ``--flush`` (wall time) after the
burst's first state, whichever comes first. A relayed robot receives about one Zenoh message per
tick instead of one per peer. A relay decodes nothing: it keeps the key's
robot id beside each 112-byte message, drops messages of any other size, and every robot still
checks each record (replay, spoof, NaN) itself. It computes no control.

Run two for redundancy: a robot takes each record once from whichever relay brings it and, when
it hears no relay for two seconds, subscribes to the robots directly until a relay is back.
Exits on SIGINT/SIGTERM, or when the robots have been silent for ``--idle-exit`` seconds after
having spoken (120 s before that): no relay outlives its mission.
"""

from __future__ import annotations

import argparse
import gc
import signal
import sys
import threading
import time
from typing import Optional, Sequence

__all__ = ["main"]


def main(argv: Optional[Sequence[str]] = None) -> int:
    from .transport.codec import BATCH_MAX, STATE_SIZE, encode_batch
    from .transport.impair import parse_duration
    from .transport.zenoh_link import LinkConfig, SwarmLink, _drain, _id_from_key

    p = argparse.ArgumentParser(prog="ringleader relay", description=__doc__.split("\n")[0])
    p.add_argument("--swarm", required=True)
    p.add_argument("--id", type=int, required=True, help="relay number (its batch key)")
    p.add_argument("--listen", action="append", default=[])
    p.add_argument("--connect", action="append", default=[])
    p.add_argument("--mode", default="peer", choices=["peer", "client"])
    p.add_argument("--flush", default="8ms",
                   help="longest wait (wall time) after a burst's first state before its batch "
                   "goes out (default 8ms)")
    p.add_argument("--idle-exit", type=float, default=10.0)
    args = p.parse_args(argv)
    flush = parse_duration(args.flush)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    import zenoh

    link = SwarmLink(args.swarm, None,
                     LinkConfig(listen=args.listen if args.mode != "client" else [],
                                connect=args.connect, mode=args.mode),
                     ring=16384, orchestrator=False)
    pub = link.session.declare_publisher(f"{link.prefix}/batch/{args.id}",
                                         congestion_control=zenoh.CongestionControl.DROP)
    gc.collect()
    gc.freeze()  # the long-lived set-up out of the collector's way (as agent.py does)
    ids: dict = {}
    forwarded = dropped = batches = 0
    last_heard = time.time()
    heard = False
    known: dict = {}    # sender -> wall time of the last batch it was in (who a burst expects)
    recs: list = []     # the burst so far
    senders: set = set()
    first = 0.0         # wall time of the burst's first state
    pruned = time.time()
    try:
        while not done.is_set():
            t = time.time()
            if t - last_heard > (args.idle_exit if heard else max(120.0, args.idle_exit)):
                break
            for s in _drain(link._state_sub):
                key = str(s.key_expr)
                sid = ids.get(key, -1)
                if sid == -1:
                    sid = _id_from_key(key)
                    if len(ids) < 4096:
                        ids[key] = sid
                b = s.payload.to_bytes()
                if sid is None or len(b) != STATE_SIZE:
                    dropped += 1
                    continue
                if not recs:
                    first = t
                recs.append((sid, b))
                senders.add(sid)
            if recs:
                heard = True
                last_heard = t
                if t - pruned > 1.0:  # who is expected: the senders of the last second or so
                    known = {k: v for k, v in known.items() if t - v <= 1.0}
                    pruned = t
                # Complete: every sender of the last second is in (a sender never heard before
                # does not count until its first batch, so the first burst waits its window
                # instead of going out a record at a time).
                if (known and len(senders) >= len(known)) or t - first >= flush:
                    for sid in senders:
                        known[sid] = t
                    for k in range(0, len(recs), BATCH_MAX):
                        pub.put(encode_batch(recs[k:k + BATCH_MAX]))
                        batches += 1
                    forwarded += len(recs)
                    recs, senders = [], set()
            done.wait(0.001 if recs else 0.002)
    finally:
        try:
            pub.undeclare()
        except Exception:  # noqa: BLE001
            pass
        link.close()
    print(f"ringleader relay {args.id}: forwarded {forwarded} in {batches} batches, dropped "
          f"{dropped}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
