"""``--secure DIR``: the Zenoh settings of mutual TLS and of the access control derived from the
certificates' names (docs/security.md).

Transport only: this module turns a folder made by ``ringleader keys`` and the identity of the
process that uses it into Zenoh configuration values (a dict of key -> JSON value that
``zenoh_link.make_config`` inserts). It opens no session and computes nothing of the control.

The identities are the certificates' common names: ``robot-K``, ``orchestrator``, ``relay-K``,
``router-K``. Every session in a secure swarm is TLS with mutual authentication against the
folder's ``ca.pem`` (no plain ``tcp/`` link is accepted), and each process filters what its
remotes may do by their name (Zenoh ``access_control``, checked on each link, on what comes in
from the remote: "ingress"):

- ``robot-K`` may put only on ``ringleader/*/state/K`` (and ``links/K``, its per-sender counts
  for the live page), declare only the liveliness token
  ``ringleader/*/alive/K``, and subscribe to what a robot needs: ``state/<id>`` for each robot
  of the roster (one key per id, not ``state/*``: robots take their mission's ids one by one,
  zenoh_link.SwarmLink(senders=...)), ``batch/*``, ``ctl/*``, and the liveliness of
  ``alive/*`` and ``orchestrator``;
- ``orchestrator`` may put only on ``ringleader/*/ctl/*`` (the only identity that may), declare
  the token ``ringleader/*/orchestrator``, subscribe to ``state/*``, ``ctl/*`` and ``links/*`` and watch
  ``alive/*``;
- ``relay-K`` may put only on ``ringleader/*/batch/K`` and subscribe to ``state/*``;
- ``router-K`` may do all of the above: a router forwards what others said, and checks each of
  them on its own links (it runs the same access control), so what reaches a robot through a
  router was checked where it entered;
- anything else (a name not in the roster, a message kind not listed: queries, queryables) is
  denied (``default_permission: deny``).

What a process sends ("egress") is allowed for every identity of the roster on
``ringleader/**``: Zenoh checks a subscription's declaration on the way out as well (a
wildcard subscriber needs an egress rule covering it, shared notes), and what we send is ours
to send. The swarm name is not part of any rule (``ringleader/*/...``): a router serves every
swarm, and the name is no secret (docs/security.md).
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Optional

__all__ = ["CA_CERT", "CA_KEY", "ORCHESTRATOR", "ROSTER", "Security", "SecurityError",
           "access_control", "parse_ids", "read_roster", "roster_names", "relay_name", "robot_name",
           "router_name", "secure_endpoint", "tls_settings"]

CA_CERT = "ca.pem"
CA_KEY = "ca.key"
ROSTER = "roster.json"
ORCHESTRATOR = "orchestrator"
PREFIX = "ringleader/*"


class SecurityError(ValueError):
    """A secure folder that cannot be used (names the file and what is wrong)."""


def robot_name(rid: int) -> str:
    return f"robot-{int(rid)}"


def relay_name(k: int) -> str:
    return f"relay-{int(k)}"


def router_name(k: int) -> str:
    return f"router-{int(k)}"


def parse_ids(text: str, flag: str) -> list[int]:
    """Robot ids from ``1-64`` or ``1,3,5-8`` (ValueError naming ``flag``)."""
    out: set = set()
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d{1,5})(?:-(\d{1,5}))?", part)
        if not m:
            raise ValueError(f"{flag}: expected ids like 1-64 or 1,3,5-8, got {part!r}")
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) else a
        if not (1 <= a <= b <= 65535):
            raise ValueError(f"{flag}: ids are 1..65535 and ranges go up, got {part!r}")
        out.update(range(a, b + 1))
    return sorted(out)


def read_roster(folder) -> dict:
    """The roster of a keys folder: {"robots": [ids], "relays": [ks], "routers": [ks],
    "orchestrator": bool}. SecurityError naming the file if it is missing or malformed."""
    path = Path(folder) / ROSTER
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError:
        raise SecurityError(f"{path}: missing (ringleader keys writes it; every machine needs "
                            "the same roster)") from None
    except (OSError, ValueError) as e:
        raise SecurityError(f"{path}: not readable JSON ({e})") from None
    if not isinstance(raw, dict):
        raise SecurityError(f"{path}: expected a JSON object")
    out: dict = {}
    for k in ("robots", "relays", "routers"):
        v = raw.get(k, [])
        if not (isinstance(v, list) and all(isinstance(i, int) and not isinstance(i, bool)
                                            and 1 <= i <= 65535 for i in v)):
            raise SecurityError(f"{path}: {k!r} must be a list of ids 1..65535")
        out[k] = sorted(set(v))
    if not isinstance(raw.get("orchestrator", False), bool):
        raise SecurityError(f"{path}: 'orchestrator' must be true or false")
    out["orchestrator"] = raw.get("orchestrator", False)
    return out


def roster_names(roster: dict) -> set:
    """Every identity of a roster (certificate common names)."""
    return ({robot_name(i) for i in roster["robots"]} | {relay_name(k) for k in roster["relays"]}
            | {router_name(k) for k in roster["routers"]}
            | ({ORCHESTRATOR} if roster["orchestrator"] else set()))


@dataclass(frozen=True)
class Security:
    """A process's part in a secure swarm: the keys folder and its own identity (a certificate
    common name: robot-K, orchestrator, relay-K, router-K)."""

    folder: str
    identity: str

    def check(self) -> "Security":
        """Self if the folder holds what this identity needs; SecurityError naming the file."""
        d = Path(self.folder)
        if not d.is_dir():
            raise SecurityError(f"--secure {self.folder}: not a folder")
        for name in (CA_CERT, f"{self.identity}.pem", f"{self.identity}.key"):
            p = d / name
            if not p.is_file():
                raise SecurityError(f"{p}: missing (ringleader keys {self.folder} ... issues it)")
            if not os.access(p, os.R_OK):
                raise SecurityError(f"{p}: not readable")
        key = d / f"{self.identity}.key"
        if os.stat(key).st_mode & 0o077:
            raise SecurityError(f"{key}: readable by others (mode "
                                f"{os.stat(key).st_mode & 0o777:o}); chmod 600 it")
        if self.identity not in roster_names(read_roster(d)):
            raise SecurityError(f"{d / ROSTER}: {self.identity} is not in the roster (the access "
                                "control would deny it everything): ringleader keys issues it")
        return self

    def settings(self) -> dict:
        """Zenoh key -> JSON value: TLS with mutual authentication and the access control."""
        out = tls_settings(self.folder, self.identity)
        out["access_control"] = access_control(read_roster(self.folder))
        return out


def tls_settings(folder, identity: str) -> dict:
    d = Path(folder).resolve()
    cert, key = str(d / f"{identity}.pem"), str(d / f"{identity}.key")
    return {
        "transport/link/protocols": ["tls"],  # a plain tcp/ link is neither made nor accepted
        "transport/link/tls/root_ca_certificate": str(d / CA_CERT),
        "transport/link/tls/listen_certificate": cert,
        "transport/link/tls/listen_private_key": key,
        "transport/link/tls/connect_certificate": cert,
        "transport/link/tls/connect_private_key": key,
        "transport/link/tls/enable_mtls": True,
        "transport/link/tls/verify_name_on_connect": True,
    }


def secure_endpoint(ep: str, flag: str) -> str:
    """``ep`` if it is a ``tls/`` endpoint; ValueError naming ``flag`` otherwise (with --secure
    every endpoint is TLS: a ``tcp/`` one would be refused by every peer)."""
    if not ep.startswith("tls/"):
        raise ValueError(f"{flag}: with --secure every endpoint is tls/HOST:PORT, got {ep!r}")
    return ep


_PUT = ["put", "delete"]
_SUB = ["declare_subscriber"]
_LIVE_SUB = ["declare_liveliness_subscriber", "liveliness_query"]
_TOKEN = ["liveliness_token"]


def _rule(rid: str, messages: list, keys: Iterable[str], flows=("ingress",)) -> dict:
    return {"id": rid, "messages": list(messages), "flows": list(flows), "permission": "allow",
            "key_exprs": list(keys)}


def access_control(roster: dict) -> dict:
    """The Zenoh ``access_control`` object for a swarm of this roster (module doc)."""
    p = PREFIX
    rules: list = []
    subjects: list = []
    policies: list = []
    everyone: list = []
    robots = roster.get("robots", [])
    robot_subs = [f"{p}/state/{i}" for i in robots] + [f"{p}/batch/*", f"{p}/ctl/*"]
    robot_live = [f"{p}/alive/*", f"{p}/orchestrator"]
    if robots:
        rules.append(_rule("robot-sub", _SUB, robot_subs))
        rules.append(_rule("robot-live", _LIVE_SUB, robot_live))
    for i in robots:
        n = robot_name(i)
        rules.append(_rule(f"{n}-own", _PUT, [f"{p}/state/{i}", f"{p}/links/{i}"]))
        rules.append(_rule(f"{n}-token", _TOKEN, [f"{p}/alive/{i}"]))
        subjects.append({"id": n, "cert_common_names": [n]})
        policies.append({"id": f"{n}-policy", "rules": ["robot-sub", "robot-live", f"{n}-own",
                                                        f"{n}-token"], "subjects": [n]})
        everyone.append(n)
    if roster.get("orchestrator"):
        n = ORCHESTRATOR
        rules.append(_rule("orchestrator-ctl", _PUT, [f"{p}/ctl/*"]))
        rules.append(_rule("orchestrator-token", _TOKEN, [f"{p}/orchestrator"]))
        rules.append(_rule("orchestrator-sub", _SUB, [f"{p}/state/*", f"{p}/ctl/*", f"{p}/links/*"]))
        rules.append(_rule("orchestrator-live", _LIVE_SUB, [f"{p}/alive/*"]))
        subjects.append({"id": n, "cert_common_names": [n]})
        policies.append({"id": "orchestrator-policy", "rules": [
            "orchestrator-ctl", "orchestrator-token", "orchestrator-sub", "orchestrator-live"],
            "subjects": [n]})
        everyone.append(n)
    relays = roster.get("relays", [])
    if relays:
        rules.append(_rule("relay-sub", _SUB, [f"{p}/state/*"]))
    for k in relays:
        n = relay_name(k)
        rules.append(_rule(f"{n}-batch", _PUT, [f"{p}/batch/{k}"]))
        subjects.append({"id": n, "cert_common_names": [n]})
        policies.append({"id": f"{n}-policy", "rules": ["relay-sub", f"{n}-batch"],
                         "subjects": [n]})
        everyone.append(n)
    routers = roster.get("routers", [])
    if routers:
        rules.append(_rule("router-all", _PUT + _SUB + _LIVE_SUB + _TOKEN, ["ringleader/**"]))
        names = [router_name(k) for k in routers]
        subjects.append({"id": "routers", "cert_common_names": names})
        policies.append({"id": "routers-policy", "rules": ["router-all"], "subjects": ["routers"]})
        everyone += names
    if everyone:
        rules.append(_rule("send", _PUT + _SUB + _LIVE_SUB + _TOKEN, ["ringleader/**"],
                           flows=("egress",)))
        subjects.append({"id": "everyone", "cert_common_names": everyone})
        policies.append({"id": "send-policy", "rules": ["send"], "subjects": ["everyone"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def identity_of(role: str, number: Optional[int] = None) -> str:
    """The identity (certificate name) of a role: ("robot", K), ("relay", K), ("router", K),
    ("orchestrator", None)."""
    if role == "robot":
        return robot_name(number)
    if role == "relay":
        return relay_name(number)
    if role == "router":
        return router_name(number or 1)
    if role == "orchestrator":
        return ORCHESTRATOR
    raise ValueError(f"unknown role {role!r}")
