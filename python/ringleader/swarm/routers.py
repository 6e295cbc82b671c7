"""Routers the orchestrator starts itself (``ringleader swarm --routers K``), and the
``--router-kill T:K`` / ``--router-restart T:K`` events that take one down and bring it back
mid-mission (docs/swarm.md "Redundant routers").

Router k is ``ringleader router --id k`` on ``127.0.0.1`` (``tls/`` with ``--secure``, its
certificate ``router-k``), connected to routers 1..k-1, and carries relay k when asked
(``--router-relay``). A restarted router listens on the same port again, so the robots' retries
find it. Each is started with the kernel's parent-death signal, as every process of the swarm.
"""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

__all__ = ["RouterEvent", "RouterSet", "parse_router_events"]


@dataclass(frozen=True)
class RouterEvent:
    t: float        # mission seconds
    action: str     # "router-kill" or "router-restart"
    router: int     # 1..K


def parse_router_events(kills: Sequence[str], restarts: Sequence[str],
                        routers: int) -> list[RouterEvent]:
    """``T:K`` strings of ``--router-kill`` / ``--router-restart`` as events sorted by time;
    ValueError naming the flag."""
    out = []
    for flag, action, items in (("--router-kill", "router-kill", kills),
                                ("--router-restart", "router-restart", restarts)):
        for s in items or ():
            m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*:\s*([0-9]+)\s*", s)
            if not m:
                raise ValueError(f"{flag}: expected T:K (mission seconds : router number), "
                                 f"got {s!r}")
            t, k = float(m.group(1)), int(m.group(2))
            if not 1 <= k <= routers:
                raise ValueError(f"{flag}: router {k} is not one of the {routers} of --routers")
            out.append(RouterEvent(t, action, k))
    if out and routers < 1:
        raise ValueError("--router-kill, --router-restart: need --routers K")
    return sorted(out, key=lambda e: (e.t, e.action != "router-kill"))


class RouterSet:
    """K router processes on 127.0.0.1 (free ports chosen once)."""

    def __init__(self, count: int, folder: Path, *, scheme: str, net_flags: list[str],
                 relays: int, lease_ms: int, env: Optional[dict] = None) -> None:
        from ..transport.zenoh_link import free_port

        self.count = int(count)
        self.folder = folder
        self.net_flags = list(net_flags)
        self.relays = int(relays)  # routers 1..relays carry relay k
        # every router carries one relay and there are no others: split them (each batches its
        # own robots; the robots take every relay's batches: docs/swarm.md "Redundant routers")
        self.split = self.count if self.count > 1 and self.relays == self.count else 0
        self.lease_ms = int(lease_ms)
        self.env = env
        self.endpoints = [f"{scheme}/127.0.0.1:{free_port()}" for _ in range(self.count)]
        self.procs: dict[int, subprocess.Popen] = {}
        self.logs: dict[int, Path] = {}
        self.starts = 0

    def start(self, k: int) -> None:
        cmd = [sys.executable, "-m", "ringleader.swarm.router", "--id", str(k),
               "--listen", self.endpoints[k - 1], "--lease-ms", str(self.lease_ms),
               *self.net_flags]
        for j in range(1, k):  # to the routers before it; the later ones connect to it (and
            cmd += ["--connect", self.endpoints[j - 1]]  # again when it is restarted). With
            # every router connecting to every other, both at once, one run of 32 robots had
            # no link between the two at all (each relay heard only its own robots, each robot
            # only its own router's): a race of the two connections, likely, not proven
        if k <= self.relays:
            cmd += ["--relay", str(k)] + (["--split", str(self.split)] if self.split else [])
        self.folder.mkdir(parents=True, exist_ok=True)
        self.starts += 1
        self.logs[k] = self.folder / f"router{k}-{self.starts}.log"
        with open(self.logs[k], "wb") as fh:
            self.procs[k] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=fh,
                                             stderr=subprocess.STDOUT, env=self.env)

    def start_all(self, timeout: float = 60.0) -> None:
        """Start every router and return once each accepts connections (a robot in client
        mode that finds no router listening gives up at once: on a loaded machine a router
        takes seconds to start). RuntimeError if one died or is still not listening after
        ``timeout`` wall seconds."""
        for k in range(1, self.count + 1):
            self.start(k)
        deadline = time.monotonic() + timeout
        for k in range(1, self.count + 1):
            host, port = self.endpoints[k - 1].split("/", 1)[1].rsplit(":", 1)
            while True:
                if self.procs[k].poll() is not None:
                    raise RuntimeError(f"router {k} exited with status {self.procs[k].returncode}"
                                       f" (log: {self.logs[k]})")
                try:
                    socket.create_connection((host, int(port)), timeout=1.0).close()
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        raise RuntimeError(f"router {k} is not listening on "
                                           f"{self.endpoints[k - 1]} after {timeout:g} s") from None
                    time.sleep(0.05)

    def kill(self, k: int) -> None:
        p = self.procs.get(k)
        if p is not None and p.poll() is None:
            p.send_signal(signal.SIGKILL)
            p.wait(timeout=10)

    def apply(self, ev: RouterEvent) -> None:
        if ev.action == "router-kill":
            self.kill(ev.router)
        else:
            self.kill(ev.router)
            self.start(ev.router)

    def order_for(self, rid: int) -> list[str]:
        """The endpoints robot rid connects to, its own first (robot r: router ((r - 1) mod K)
        + 1, where its relay is), so the robots spread over the routers."""
        i = (rid - 1) % self.count
        return self.endpoints[i:] + self.endpoints[:i]

    def died(self) -> list[int]:
        return [k for k, p in self.procs.items() if p.poll() not in (None, 0)]

    def reap(self, grace: float = 3.0) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in self.procs.values():
            try:
                p.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
