"""Secure swarms (issue 10): `ringleader keys`, `--secure DIR` (mutual TLS, and Zenoh access
control derived from the certificates' names), `--zenoh-config FILE`, the router's defaults.

Real TLS throughout: certificates made by `ringleader keys` (the cryptography package), Zenoh
sessions in this process for the link-level checks, and real robot processes (`ringleader swarm
--secure`) for what a user relies on: with a robot's stolen key an attacker can neither speak
for another robot nor command any, and the mission is the same as without it."""

import json
import os
import stat
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from swarm_util import (agent_stats, kill_swarm, refused_in_mission, results, run_swarm,
                        scenario)

IDS = [1, 2, 3, 4, 5]


def _cli(*args, timeout=120, cwd=None):
    return subprocess.run([sys.executable, "-m", "ringleader.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


def _one_line_naming(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.fixture(scope="module")
def keys(tmp_path_factory):
    from ringleader.swarm.keys import issue

    d = tmp_path_factory.mktemp("keys")
    issue(d, robots=range(1, 8), relays=2, routers=2)
    return d


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    """Certificates with the same names from another authority."""
    from ringleader.swarm.keys import issue

    d = tmp_path_factory.mktemp("foreign")
    issue(d, robots=range(1, 8))
    return d


# -- ringleader keys ---------------------------------------------------------------------------

def test_keys_makes_an_authority_and_a_certificate_per_identity_usable_both_ways(tmp_path):
    from cryptography import x509
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    d = tmp_path / "k"
    r = _cli("keys", str(d), "--robots", "1-3,7", "--relays", "1", "--routers", "2",
             "--hosts", "127.0.0.1,10.1.2.3,robots.example")
    assert r.returncode == 0, r.stderr
    ca = x509.load_pem_x509_certificate((d / "ca.pem").read_bytes())
    names = ["robot-1", "robot-2", "robot-3", "robot-7", "orchestrator", "relay-1", "router-1",
             "router-2"]
    for n in names:
        cert = x509.load_pem_x509_certificate((d / f"{n}.pem").read_bytes())
        assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == n
        cert.verify_directly_issued_by(ca)  # raises if the authority did not sign it
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert [str(a) for a in san.get_values_for_type(x509.IPAddress)] == ["127.0.0.1",
                                                                            "10.1.2.3"]
        assert san.get_values_for_type(x509.DNSName) == ["robots.example"]
        eku = cert.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
        assert set(eku) == {ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH}
        assert stat.S_IMODE(os.stat(d / f"{n}.key").st_mode) == 0o600
    assert stat.S_IMODE(os.stat(d / "ca.key").st_mode) == 0o600
    assert not (d / "robot-4.pem").exists()
    roster = json.loads((d / "roster.json").read_text())
    assert roster == {"robots": [1, 2, 3, 7], "relays": [1], "routers": [1, 2],
                      "orchestrator": True}
    # run again: the same authority issues robot 4 (and a fresh key for robot 1); the roster grows
    old_ca, old_key = (d / "ca.pem").read_bytes(), (d / "robot-1.key").read_bytes()
    r = _cli("keys", str(d), "--robots", "1,4", "--no-orchestrator")
    assert r.returncode == 0, r.stderr
    assert (d / "ca.pem").read_bytes() == old_ca
    assert (d / "robot-1.key").read_bytes() != old_key
    x509.load_pem_x509_certificate((d / "robot-4.pem").read_bytes()).verify_directly_issued_by(ca)
    assert json.loads((d / "roster.json").read_text())["robots"] == [1, 2, 3, 4, 7]


def test_keys_refuses_bad_input_in_one_line(tmp_path):
    _one_line_naming(_cli("keys", str(tmp_path / "a"), "--robots", "5-2"), "--robots")
    _one_line_naming(_cli("keys", str(tmp_path / "b"), "--robots", "0-3"), "--robots")
    _one_line_naming(_cli("keys", str(tmp_path / "c"), "--robots", "1", "--hosts", "a b"),
                     "--hosts")
    _one_line_naming(_cli("keys", str(tmp_path / "d"), "--robots", "1", "--days", "0"), "--days")


# -- sessions, in this process -----------------------------------------------------------------

def _raw_session(connect, settings: dict):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("connect/endpoints", json.dumps(list(connect)))
    c.insert_json5("listen/endpoints", "[]")
    for k, v in settings.items():
        c.insert_json5(k, json.dumps(v))
    return zenoh.open(c)


def _states(n=3):
    from ringleader.transport import codec

    return [codec.encode(1, 1, k, 0.02 * k, 1.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            for k in range(n)]


class _Robot1:
    """Robot 1 of swarm 's' with --secure: listens on tls/127.0.0.1:PORT and publishes."""

    def __init__(self, folder):
        from ringleader.transport.security import Security
        from ringleader.transport.zenoh_link import LinkConfig, SwarmLink, free_port

        self.ep = f"tls/127.0.0.1:{free_port()}"
        self.link = SwarmLink("s", 1, LinkConfig(listen=[self.ep],
                                                 security=Security(str(folder), "robot-1")),
                              senders=IDS)

    def publish_for(self, seconds: float) -> None:
        end = time.time() + seconds
        while time.time() < end:
            for p in _states(1):
                self.link.publish_state(p)
            time.sleep(0.02)


def test_without_a_certificate_over_plain_tcp_or_from_another_ca_a_session_hears_nothing(
        keys, foreign):
    from ringleader.transport.security import Security, tls_settings

    r1 = _Robot1(keys)
    port = r1.ep.rsplit(":", 1)[1]
    heard: dict = {}
    sessions = []
    try:
        intruders = {
            # plain TCP to the TLS port
            "plain-tcp": ([f"tcp/127.0.0.1:{port}"], {}),
            # TLS that trusts our authority but shows no certificate of its own
            "no-certificate": ([r1.ep], {
                "transport/link/protocols": ["tls"],
                "transport/link/tls/root_ca_certificate": str(keys / "ca.pem")}),
            # a certificate named robot-2, from another authority (trusting that one)
            "foreign-ca": ([r1.ep], tls_settings(foreign, "robot-2")),
            # our robot-2's certificate but another authority as its root: no trust either way
            "foreign-root": ([r1.ep], {**tls_settings(keys, "robot-2"),
                                       "transport/link/tls/root_ca_certificate":
                                       str(foreign / "ca.pem")}),
            # the positive control: the orchestrator's own certificate
            "orchestrator": ([r1.ep], Security(str(keys), "orchestrator").settings()),
        }
        for name, (connect, settings) in intruders.items():
            s = _raw_session(connect, settings)
            sessions.append(s)
            heard[name] = []
            s.declare_subscriber("ringleader/s/state/*",
                                 lambda smp, n=name: heard[n].append(str(smp.key_expr)))
        deadline = time.time() + 20.0
        while time.time() < deadline and not heard["orchestrator"]:
            r1.publish_for(0.2)
        assert heard["orchestrator"], "the orchestrator never heard robot 1 (the control)"
        r1.publish_for(1.0)  # the others had as long as it, and a second more
        for name, s in zip(intruders, sessions):
            if name == "orchestrator":
                assert list(s.info.peers_zid()), "the orchestrator is not connected"
                continue
            assert heard[name] == [], (name, heard[name][:3])
            assert list(s.info.peers_zid()) == [], f"{name} got a session with robot 1"
    finally:
        for s in sessions:
            s.close()
        r1.link.close()


def test_robot_2s_certificate_can_speak_only_for_robot_2_and_command_nobody(keys):
    """Robot 1's own access control drops robot 2's puts on robot 3's key, on robot 1's key and
    on the control keys, and its liveliness token for robot 3; robot 2's own key still passes."""
    from ringleader.transport import codec
    from ringleader.transport.security import Security

    r1 = _Robot1(keys)
    sessions = []
    try:
        rogue = _raw_session([r1.ep], Security(str(keys), "robot-2").settings())
        orc = _raw_session([r1.ep], Security(str(keys), "orchestrator").settings())
        sessions += [rogue, orc]
        tokens = [rogue.liveliness().declare_token("ringleader/s/alive/2"),
                  rogue.liveliness().declare_token("ringleader/s/alive/3")]
        st = {i: codec.encode(i, 1, 1, 0.0, 1.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0)
              for i in (1, 2, 3)}
        got = {"states": [], "control": [], "presence": []}
        deadline = time.time() + 20.0
        seen_control = False
        while time.time() < deadline and not (seen_control and got["states"]):
            rogue.put("ringleader/s/state/2", st[2])
            rogue.put("ringleader/s/state/3", st[3])
            rogue.put("ringleader/s/state/1", st[1])
            rogue.put("ringleader/s/ctl/all", codec.encode_control({"cmd": "leave"}))
            rogue.put("ringleader/s/ctl/1", codec.encode_control({"cmd": "freeze"}))
            orc.put("ringleader/s/ctl/1", codec.encode_control({"cmd": "unfreeze"}))
            time.sleep(0.05)
            got["states"] += r1.link.drain_states()
            ctl = r1.link.drain_control()
            got["control"] += ctl
            seen_control = seen_control or bool(ctl)
            got["presence"] += r1.link.drain_presence()
        for _ in range(10):  # and a little longer, for anything late
            rogue.put("ringleader/s/state/3", st[3])
            rogue.put("ringleader/s/ctl/all", codec.encode_control({"cmd": "leave"}))
            time.sleep(0.05)
        got["states"] += r1.link.drain_states()
        got["control"] += r1.link.drain_control()
        got["presence"] += r1.link.drain_presence()
        assert got["states"], "robot 2's own state never reached robot 1 (nothing was tested)"
        assert {sid for sid, _ in got["states"]} == {2}, got["states"][:5]
        cmds = {codec.decode_control(c)["cmd"] for c in got["control"]}
        assert cmds == {"unfreeze"}, cmds  # the orchestrator's only
        assert (3, True) not in got["presence"] and (2, True) in got["presence"], got["presence"]
        for t in tokens:
            t.undeclare()
    finally:
        for s in sessions:
            s.close()
        r1.link.close()


def test_a_robot_may_report_its_own_link_counts_only(keys):
    """The live page's per-sender counts (links/K, docs/live.md): the orchestrator's access
    control takes robot 2's report on links/2 and drops the one it puts on links/3."""
    import zenoh

    from ringleader.transport.security import Security
    from ringleader.transport.zenoh_link import free_port

    ep = f"tls/127.0.0.1:{free_port()}"
    c = zenoh.Config()
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("connect/endpoints", "[]")
    c.insert_json5("listen/endpoints", json.dumps([ep]))
    for k, v in Security(str(keys), "orchestrator").settings().items():
        c.insert_json5(k, json.dumps(v))
    got: list = []
    with zenoh.open(c) as orc:
        sub = orc.declare_subscriber("ringleader/s/links/*", lambda s: got.append(str(s.key_expr)))
        rogue = _raw_session([ep], Security(str(keys), "robot-2").settings())
        try:
            deadline = time.time() + 20.0
            while time.time() < deadline and "ringleader/s/links/2" not in got:
                rogue.put("ringleader/s/links/3", b"{}")
                rogue.put("ringleader/s/links/2", b"{}")
                time.sleep(0.05)
            for _ in range(10):  # and a little longer, for anything late
                rogue.put("ringleader/s/links/3", b"{}")
                time.sleep(0.05)
        finally:
            rogue.close()
            sub.undeclare()
    assert "ringleader/s/links/2" in got, "robot 2's own report never arrived (nothing tested)"
    assert set(got) == {"ringleader/s/links/2"}, sorted(set(got))


# -- --zenoh-config, --secure's checks, the router's defaults ----------------------------------

def test_a_zenoh_config_file_is_merged_over_ours_and_secure_and_a_bad_one_exits_2(tmp_path,
                                                                                 keys):
    from ringleader.transport.security import Security
    from ringleader.transport.zenoh_link import LinkConfig, make_config

    f = tmp_path / "mine.json5"
    f.write_text("// my settings\n{ transport: { link: { tx: { lease: 2345, }, }, },\n"
                 "  scouting: { gossip: { enabled: false } },\n"
                 "  access_control: { default_permission: 'allow' } }\n")
    c = json.loads(str(make_config(LinkConfig(listen=["tls/127.0.0.1:1"], user_config=str(f),
                                              security=Security(str(keys), "robot-1")))))
    assert c["transport"]["link"]["tx"]["lease"] == 2345  # ours is 1000
    assert c["scouting"]["gossip"]["enabled"] is False  # ours is on
    assert c["access_control"]["default_permission"] == "allow"  # --secure's is deny ...
    assert c["access_control"]["enabled"] is True  # ... and the rest of --secure's stays
    assert c["transport"]["link"]["tls"]["enable_mtls"] is True
    assert c["transport"]["link"]["tx"]["keep_alive"] == 4  # ours, not in the file
    bad = tmp_path / "bad.json5"
    bad.write_text("{ transport: { link: { tx: { lease: 'soon' } } } }")
    p = scenario(tmp_path, "zc", n=2, t_end=1.0)
    _one_line_naming(_cli("agent", "--scenario", str(p), "--id", "1", "--swarm", "x",
                          "--zenoh-config", str(bad), "--t0", repr(time.time())),
                     str(bad), "transport/link/tx/lease")
    (tmp_path / "broken.json5").write_text("{ transport: ")
    _one_line_naming(_cli("relay", "--swarm", "x", "--id", "1", "--zenoh-config",
                          str(tmp_path / "broken.json5")), "broken.json5", "JSON5")
    _one_line_naming(_cli("swarm", str(p), "--zenoh-config", str(tmp_path / "none.json5")),
                     "none.json5")


def test_secure_refuses_a_tcp_endpoint_a_missing_certificate_and_a_loose_key(tmp_path, keys):
    import shutil

    p = scenario(tmp_path, "sec", n=2, t_end=1.0)
    args = ["--scenario", str(p), "--swarm", "x", "--t0", repr(time.time())]
    _one_line_naming(_cli("agent", *args, "--id", "1", "--secure", str(keys), "--listen",
                          "tcp/127.0.0.1:7000"), "--listen", "tls/")
    other = tmp_path / "other"
    shutil.copytree(keys, other)
    (other / "robot-2.key").unlink()
    _one_line_naming(_cli("agent", *args, "--id", "2", "--secure", str(other)), "robot-2.key",
                     "missing")
    os.chmod(other / "robot-1.key", 0o644)
    _one_line_naming(_cli("agent", *args, "--id", "1", "--secure", str(other)), "robot-1.key",
                     "chmod 600")
    os.chmod(other / "robot-1.key", 0o600)
    # the swarm checks every robot's certificate before it starts any
    _one_line_naming(_cli("swarm", str(p), "--secure", str(other)), "robot-2.key")
    _one_line_naming(_cli("swarm", str(p), "--secure", str(keys), "--router",
                          "tcp/127.0.0.1:7447"), "--router", "tls/")
    # a robot with a certificate that the roster does not list: its access control would deny
    # it everything, so the swarm refuses to start it
    small = tmp_path / "small"
    shutil.copytree(keys, small)
    (small / "roster.json").write_text(json.dumps({"robots": [1], "relays": [], "routers": [],
                                                   "orchestrator": True}))
    _one_line_naming(_cli("swarm", str(p), "--secure", str(small)), "roster", "robot-2")


def _router(*args):
    return subprocess.Popen([sys.executable, "-m", "ringleader.cli", "router", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_the_router_warns_when_exposed_without_secure_and_not_on_loopback_or_with_secure(keys):
    from ringleader.swarm.router import default_listen
    from ringleader.transport.zenoh_link import free_port, is_loopback

    assert all(is_loopback(ep) for ep in default_listen(False) + default_listen(True))
    assert default_listen(True)[0].startswith("tls/")
    cases = [(["--listen", f"tcp/0.0.0.0:{free_port()}"], True),
             (["--listen", f"tcp/127.0.0.1:{free_port()}"], False),
             (["--listen", f"tls/0.0.0.0:{free_port()}", "--secure", str(keys)], False)]
    for args, warns in cases:
        pr = _router(*args)
        try:
            line = pr.stdout.readline()
            assert "listening on" in line, (args, line, pr.poll())
        finally:
            pr.terminate()
            _out, err = pr.communicate(timeout=30)
        assert pr.returncode == 0, (args, err)
        warned = [ln for ln in err.splitlines() if "warning" in ln]
        assert len(warned) == (1 if warns else 0), (args, err)
        if warns:
            assert "without --secure" in warned[0] and "0.0.0.0" in warned[0]


def test_a_router_relay_or_robot_the_network_refuses_says_so_in_one_line_and_exits_1(tmp_path):
    # Not bad input (exit 2): the environment refused. Before, each died with Zenoh's traceback.
    import socket

    from ringleader.transport.zenoh_link import free_port

    nobody = f"tcp/127.0.0.1:{free_port()}"  # a port no router listens on
    held = socket.socket()
    held.bind(("127.0.0.1", 0))
    held.listen()
    taken = f"tcp/127.0.0.1:{held.getsockname()[1]}"
    p = scenario(tmp_path, "refused", n=3, t_end=2.0)
    try:
        cases = [(("router", "--listen", taken), ("Address already in use", taken)),
                 (("agent", "--scenario", str(p), "--swarm", "refused", "--id", "1", "--mode",
                   "client", "--connect", nobody), ("ringleader agent 1:", "Unable to connect",
                                                    nobody, "router listening")),
                 (("relay", "--swarm", "refused", "--id", "1", "--mode", "client", "--connect",
                   nobody), ("ringleader relay:", "Unable to connect", nobody))]
        for args, words in cases:
            r = _cli(*args, timeout=60)
            lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
            assert r.returncode == 1 and len(lines) == 1 and "Traceback" not in r.stderr, \
                (args, r.returncode, r.stderr)
            for w in words:
                assert w in lines[0], (w, lines[0])
            assert ".rs:" not in lines[0] and "Single(" not in lines[0], lines[0]
        # the orchestrator's own port taken: said before any robot starts
        r = run_swarm(p, tmp_path / "o1", "--port", str(held.getsockname()[1]), timeout=120)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 1 and len(lines) == 1 and "Address already in use" in lines[0], \
            r.stderr
    finally:
        held.close()
    # A swarm whose robots find no router: the run's error says why, from the robot's own line.
    out = tmp_path / "o"
    r = run_swarm(p, out, "--router", nobody, "--agent-mode", "client", timeout=120)
    assert r.returncode == 1, r.stderr
    died = [ln for ln in r.stderr.splitlines() if "exited with status 1" in ln]
    assert died and all("before the start without being told: ringleader agent" in ln
                        and "Unable to connect" in ln for ln in died), r.stderr


# -- real robot processes ----------------------------------------------------------------------

def _forge(keys, connect: str, swarm: str, stop: threading.Event, report: dict) -> None:
    """Robot 2's stolen key, for the whole mission: robot 3's state (far away, the next sequence
    numbers of its real incarnation), leave and freeze on ctl/all, robot 3's liveliness token.
    Counts what it hears of robot 1 (allowed to robot 2): proof that it was connected."""
    from ringleader.transport import codec
    from ringleader.transport.security import Security

    s = _raw_session([connect], Security(str(keys), "robot-2").settings())
    heard = [0]
    sub = s.declare_subscriber(f"ringleader/{swarm}/state/1",
                               lambda smp: heard.__setitem__(0, heard[0] + 1))
    tok = s.liveliness().declare_token(f"ringleader/{swarm}/alive/3")
    sent = 0
    seq = 10_000_000
    t0 = time.time()
    try:
        while not stop.is_set():
            seq += 1
            t = (time.time() - t0) * 2.0
            s.put(f"ringleader/{swarm}/state/3",
                  codec.encode(3, 1, seq, t, 40.0, 40.0, 0.0, 0.0, 10.0, 0.0, 40.0, 40.0, 0.0,
                               0.0, wall=time.time()))
            s.put(f"ringleader/{swarm}/ctl/all", codec.encode_control({"cmd": "freeze"}))
            s.put(f"ringleader/{swarm}/ctl/all", codec.encode_control({"cmd": "leave"}))
            sent += 3
            time.sleep(0.01)
    finally:
        report["sent"], report["heard_robot_1"] = sent, heard[0]
        tok.undeclare()
        sub.undeclare()
        s.close()


def test_a_stolen_robot_key_forging_for_the_whole_mission_is_heard_by_no_robot(tmp_path, keys):
    from ringleader.report.output import run_metrics
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate
    from ringleader.transport.zenoh_link import free_port

    p = scenario(tmp_path, "stolen", n=5, t_end=10.0)
    out = tmp_path / "o"
    port = free_port()
    swarm = f"sec{os.getpid()}"
    stop = threading.Event()
    report: dict = {}
    th = threading.Thread(target=_forge, args=(keys, f"tls/127.0.0.1:{port}", swarm, stop,
                                               report), daemon=True)
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(p), "--out", str(out), "--speed",
           "2", "--quiet", "--no-gif", "--swarm-name", swarm, "--port", str(port), "--secure",
           str(keys)]
    # and tests/python/hostile.py holding robot 2's certificate too (--secure: the flood and
    # hostile measurements run against a secure swarm with it): robot 3's own messages echoed
    # on robot 3's key with forged sequence numbers and with a forged incarnation
    hrep = tmp_path / "hostile.json"
    hostile = [sys.executable, os.path.join(os.path.dirname(__file__), "hostile.py"), "--swarm",
               swarm, "--connect", f"tls/127.0.0.1:{port}", "--secure", str(keys), "--identity",
               "robot-2", "--victim", "3", "--mode", "forge-seq,forge-incarnation",
               "--stop-t", "9", "--report", str(hrep)]
    orc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    atk = None
    try:
        th.start()  # (its session keeps trying until the orchestrator listens)
        atk = subprocess.Popen(hostile, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True)
        _so, se = orc.communicate(timeout=240)
        _ho, he = atk.communicate(timeout=60)
    finally:
        stop.set()
        th.join(timeout=30)
        for proc in (orc, atk):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.communicate()
        kill_swarm(swarm)
    assert orc.returncode == 0, se[-3000:]
    assert report.get("sent", 0) > 1000 and report["heard_robot_1"] > 100, report
    assert atk.returncode == 0, he[-3000:]
    hr = json.loads(hrep.read_text())
    # it was connected over TLS as robot 2 (it heard robot 3, which its access control allows)
    # and it forged for most of the mission
    assert hr["identity"] == "robot-2" and hr["seen"]["3"]["messages"] > 100, hr["seen"]
    assert hr["sent"]["forge-seq"] > 100 and hr["sent"]["forge-incarnation"] > 100, hr["sent"]
    m, n = results(out)
    stats = {s["id"]: s for s in agent_stats(out)}
    assert sorted(stats) == IDS
    for rid, s in stats.items():
        assert s["ticks"] >= 0.9 * 10.0 / 0.02, (rid, s["ticks"])  # nobody left or froze
        assert s["bad_control"] == 0, (rid, s["bad_control"])
        assert refused_in_mission(s["peers"], len(IDS) - 1) == {}, (rid, s["peers"]["rejected"])
        if rid != 3:  # what robot rid took from robot 3 is what robot 3 sent, never the forgery
            p3 = s["peers"]["peers"]["3"]
            assert p3["accepted"] <= stats[3]["sent"], (rid, p3, stats[3]["sent"])
            assert p3["incarnation"] == 1 and p3["seq"] <= stats[3]["sent"], (rid, p3)
    assert n["observer_rejected"] == {}, n["observer_rejected"]
    assert m["final_robot_ids"] == IDS
    mi = run_metrics(simulate(load_scenario(p)))  # the formation without any attacker
    np.testing.assert_allclose(np.sort(m["final_sides"]), np.sort(mi["final_sides"]), rtol=0.02)


def test_a_secure_swarm_through_a_secure_router_that_is_a_relay(tmp_path, keys):
    from ringleader.transport.zenoh_link import free_port

    port = free_port()
    ep = f"tls/127.0.0.1:{port}"
    router = _router("--listen", ep, "--relay", "1", "--secure", str(keys))
    try:
        assert "listening on" in router.stdout.readline()
        p = scenario(tmp_path, "viarouter", n=5, t_end=10.0)
        out = tmp_path / "o"
        r = run_swarm(p, out, "--secure", str(keys), "--router", ep, "--agent-mode", "client",
                      "--relays", "2", "--router-relay")
    finally:
        router.terminate()
        rout, rerr = router.communicate(timeout=30)
    assert r.returncode == 0, r.stderr[-3000:]
    m, n = results(out)
    assert m["final_robot_ids"] == IDS and m["final_side_spread"] < 0.02, m["final_sides"]
    assert n["delivery_ratio"] > 0.99, n["delivery_ratio"]
    batches = sum(s["batches"] for s in agent_stats(out))
    assert batches > 1000, batches  # the robots took their states from relay batches
    import re

    fw = re.search(r"relay 1 forwarded (\d+) in (\d+) batches", rout)
    assert fw and int(fw.group(1)) > 1000, (rout, rerr)  # the router carried relay 1


def test_the_secure_demo_runs(tmp_path):
    d = tmp_path / "demo-keys"
    r = _cli("demo", "--speed", "8", "--secure", str(d), cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "made a certificate authority" in r.stdout
    assert "7 robot processes over Zenoh" in r.stdout and "never touched" in r.stdout
    m = json.loads((tmp_path / "out" / "demo" / "metrics.json").read_text())
    assert m["final_robot_ids"] == [1, 2, 3, 4, 5, 7]  # lost robot 6, gained robot 7
    assert m["final_side_spread"] < 0.15
    assert stat.S_IMODE(os.stat(d / "robot-7.key").st_mode) == 0o600


def test_two_routers_one_killed_mid_mission_the_polygon_holds_and_delivery_is_back_within_1s(
        tmp_path, keys):
    """--routers 2 --router-relay: router k is relay k of 2 split relays (it batches the robots
    whose first router it is; every robot takes both relays' batches); robots in client mode
    connect to both (their own first). Router 1 (and relay 1 in it) is SIGKILLed at t = 5 and
    started again at t = 9: its robots move to router 2, relay 2 batches them too, and no state a
    robot used was ever older than 1 s (50 control periods), at mission speed 1."""
    p = scenario(tmp_path, "failover", n=5, t_end=13.0)
    out = tmp_path / "o"
    r = run_swarm(p, out, "--secure", str(keys), "--routers", "2", "--agent-mode", "client",
                  "--relays", "2", "--router-relay", "--router-kill", "5:1",
                  "--router-restart", "9:1", speed=1.0)
    assert r.returncode == 0, r.stderr[-3000:]
    m, n = results(out)
    assert m["final_robot_ids"] == IDS and m["final_side_spread"] < 0.02, m["final_sides"]
    assert [e["action"] for e in n["events"]] == ["router-kill", "router-restart"]
    moved = set()
    for s in agent_stats(out):
        worst = max(int(k) for k in s["age_periods"])
        assert worst <= 50, (s["id"], s["age_periods"])  # delivery back within 1 s
        assert s["batches"] > 400, (s["id"], s["batches"])  # from relay batches throughout
        assert s["direct_ticks"] == 0, (s["id"], s["direct_ticks"])  # never without a relay
        # a robot that left router 1 for router 2 took its liveliness token along: the others
        # saw it go and come back
        moved |= {f["peer"] for f in s["forgotten"]
                  if f["why"] == "liveliness" and 5.0 <= f["t"] < 9.0}  # (not the end's)
    assert moved & {1, 3, 5}, "no robot had to leave router 1 (nothing was tested)"
    logs = sorted(p.name for p in (out / "agents").glob("router*.log"))
    assert len(logs) == 3, logs  # router 1, router 2, router 1 again
    # relay 2 batched router 1's robots while relay 1 was down
    import re

    taken = re.search(r"taken over from a silent one (\d+)",
                      (out / "agents" / "router2-2.log").read_text())
    assert taken and int(taken.group(1)) > 0, (out / "agents" / "router2-2.log").read_text()
