"""Robots on two "hosts" (Linux network namespaces joined to this one by veth pairs) meeting
through a Zenoh router: the multi-machine setup of docs/swarm.md, on one machine.

Needs root and `ip netns`; skipped with the reason where namespaces cannot be made. Addresses are
10.250.{1,2}.0/24, inside namespaces this test creates and deletes itself."""

import json
import os
import shutil
import subprocess
import sys
import time
import uuid

import numpy as np
import pytest

from swarm_util import scenario

TAG = uuid.uuid4().hex[:6]
NS = [f"rl{TAG}a", f"rl{TAG}b"]
VETH = [(f"rl{TAG}a0", f"rl{TAG}a1"), (f"rl{TAG}b0", f"rl{TAG}b1")]
NETS = ["10.250.1", "10.250.2"]


def _ip(*args, ns=None, check=True):
    cmd = (["ip", "netns", "exec", ns] if ns else []) + ["ip", *args]
    return subprocess.run(cmd, capture_output=True, text=True, check=check)


def _namespaces_possible() -> str:
    if os.geteuid() != 0:
        return "needs root to create network namespaces"
    if shutil.which("ip") is None:
        return "the ip command (iproute2) is not installed"
    probe = f"rl{TAG}probe"
    r = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if r.returncode != 0:
        return f"ip netns add is not allowed here: {r.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return ""


REASON = _namespaces_possible()


@pytest.fixture
def hosts():
    try:
        for ns, (a, b), net in zip(NS, VETH, NETS):
            subprocess.run(["ip", "netns", "add", ns], check=True, capture_output=True)
            _ip("link", "add", a, "type", "veth", "peer", "name", b)
            _ip("link", "set", b, "netns", ns)
            _ip("addr", "add", f"{net}.1/24", "dev", a)
            _ip("link", "set", a, "up")
            _ip("addr", "add", f"{net}.2/24", "dev", b, ns=ns)
            _ip("link", "set", b, "up", ns=ns)
            _ip("link", "set", "lo", "up", ns=ns)
        yield
    finally:
        for ns, (a, _b) in zip(NS, VETH):
            subprocess.run(["ip", "link", "del", a], capture_output=True)
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


@pytest.mark.skipif(bool(REASON), reason=REASON or "namespaces available")
def test_robots_in_two_namespaces_form_a_square_through_a_router(tmp_path, hosts):
    from ringleader.transport import codec
    from ringleader.transport.zenoh_link import LinkConfig, SwarmLink, free_port

    port = free_port()
    swarm = f"netns{TAG}"
    p = scenario(tmp_path, "netns", n=4, t_end=12.0)
    procs = []
    listen = [f"tcp/127.0.0.1:{port}"] + [f"tcp/{net}.1:{port}" for net in NETS]
    router = subprocess.Popen([sys.executable, "-m", "ringleader.cli", "router",
                               *sum((["--listen", e] for e in listen), [])],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    procs.append(router)
    obs = None
    try:
        assert "listening" in router.stdout.readline()
        obs = SwarmLink(swarm, None, LinkConfig(connect=[f"tcp/127.0.0.1:{port}"]))
        t0 = time.time() + 4.0
        for rid in (1, 2, 3, 4):
            k = 0 if rid <= 2 else 1  # robots 1, 2 on host a; 3, 4 on host b
            net = NETS[k]
            cmd = ["ip", "netns", "exec", NS[k], sys.executable, "-m", "ringleader.swarm.agent",
                   "--scenario", str(p), "--id", str(rid), "--swarm", swarm,
                   "--listen", f"tcp/{net}.2:{free_port()}", "--connect", f"tcp/{net}.1:{port}",
                   "--t0", repr(t0), "--speed", "4", "--mode", "client",
                   "--stats-out", str(tmp_path / f"r{rid}.json")]
            with open(tmp_path / f"r{rid}.log", "wb") as log:
                procs.append(subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=log))
        last: dict = {}
        deadline = t0 + 12.0 / 4 + 20.0
        while time.time() < deadline and any(pr.poll() is None for pr in procs[1:]):
            for key, payload in obs.drain_states_raw():
                st = codec.decode(payload, codec.id_from_key(key))
                if not isinstance(st, codec.Reject) and st.status != codec.STATUS_LEAVING:
                    last[st.id] = st
            time.sleep(0.02)
        assert all(pr.poll() == 0 for pr in procs[1:]), [pr.poll() for pr in procs[1:]]
    finally:
        for pr in procs:
            if pr.poll() is None:
                pr.kill()
            pr.wait()
        if router.stdout:
            router.stdout.close()
        if obs is not None:
            obs.close()
    assert sorted(last) == [1, 2, 3, 4]
    pts = np.array([[last[i].x, last[i].y] for i in (1, 2, 3, 4)])
    ang = np.argsort(np.arctan2(pts[:, 1], pts[:, 0]))
    q = pts[ang]
    sides = np.linalg.norm(q - np.roll(q, -1, axis=0), axis=1)
    assert (sides.max() - sides.min()) / sides.mean() < 0.02, sides  # a square, across hosts
    for rid in (1, 2, 3, 4):  # each robot heard the robots on the other host
        s = json.loads((tmp_path / f"r{rid}.json").read_text())
        other = (3, 4) if rid <= 2 else (1, 2)
        for o in other:
            assert s["peers"]["peers"][str(o)]["accepted"] > 100, (rid, o, s["peers"])
