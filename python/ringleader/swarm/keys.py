"""``ringleader keys``: a certificate authority and one certificate and key per identity.

    ringleader keys DIR --robots 1-64 [--relays K] [--routers K] [--hosts 127.0.0.1,...]
                        [--days 365] [--no-orchestrator]

Writes into DIR (created 0700 if missing):

- ``ca.pem`` (the authority's certificate: every process needs it) and ``ca.key`` (its private
  key: keep it where certificates are made, never on a robot; docs/security.md);
- ``NAME.pem`` and ``NAME.key`` for each identity NAME: ``robot-K`` for each robot id K,
  ``orchestrator``, ``relay-K`` and ``router-K``; the identity is the certificate's common name
  (the Zenoh access control of ``--secure`` is derived from it: transport/security.py), with a
  subject alternative name for each host of ``--hosts`` (IP addresses or DNS names; default
  127.0.0.1), and usable as a TLS server and a TLS client (peers both listen and connect);
- ``roster.json``: the identities the authority issued (names only, nothing secret): each
  process builds its access control from it, so every machine needs the same roster.

Private keys are written 0600 (created so, never widened). Run it again on the same DIR to add
identities or re-issue certificates (rotation): the authority in DIR is kept (``ca.key`` is
read), the roster grows, and the named identities get new keys. With no ``ca.key`` in DIR a
new authority is made (its certificate must then reach every machine again).

Exit status: 0, or 2 with one line naming what was wrong.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
import sys
from pathlib import Path
from typing import Iterable, Optional, Sequence

from ..scenario.errors import OneLineParser
from ..transport.security import (CA_CERT, CA_KEY, ORCHESTRATOR, ROSTER, parse_ids, read_roster,
                                  relay_name, robot_name, router_name)

__all__ = ["add_security_flags", "ensure", "issue", "main", "security_of"]

EXIT_BAD_INPUT = 2
MAX_DAYS = 3650


def _key():
    from cryptography.hazmat.primitives.asymmetric import ec

    return ec.generate_private_key(ec.SECP256R1())  # ECDSA P-256: what rustls takes, and fast


def _write_private(path: Path, key) -> None:
    """The key in PEM (PKCS#8, unencrypted: Zenoh reads it at start), mode 0600 from creation."""
    from cryptography.hazmat.primitives import serialization

    data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.unlink()
    except FileNotFoundError:
        pass
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    os.chmod(path, 0o600)


def _write_public(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def _san(hosts: Iterable[str]):
    from cryptography import x509

    out = []
    for h in hosts:
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            out.append(x509.DNSName(h))
    return out


def _load_or_make_ca(folder: Path, days: int):
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.x509.oid import NameOID

    kp, cp = folder / CA_KEY, folder / CA_CERT
    if kp.exists():
        try:
            key = serialization.load_pem_private_key(kp.read_bytes(), password=None)
            cert = x509.load_pem_x509_certificate(cp.read_bytes())
        except (OSError, ValueError, TypeError) as e:
            raise ValueError(f"{kp}: not a readable authority key and {CA_CERT} beside it ({e})")
        return key, cert, False
    key = _key()
    now = datetime.datetime.now(datetime.timezone.utc)
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME,
                                         f"ringleader CA {os.urandom(4).hex()}")])
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=max(days, 1) * 2))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True,
                                         crl_sign=True, content_commitment=False,
                                         key_encipherment=False, data_encipherment=False,
                                         key_agreement=False, encipher_only=False,
                                         decipher_only=False), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()),
                           critical=False)
            .sign(key, hashes.SHA256()))
    _write_private(kp, key)
    _write_public(cp, cert.public_bytes(serialization.Encoding.PEM))
    return key, cert, True


def _leaf(ca_key, ca_cert, name: str, hosts: Sequence[str], days: int):
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    key = _key()
    now = datetime.datetime.now(datetime.timezone.utc)
    cert = (x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
            .issuer_name(ca_cert.subject).public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=False,
                                         crl_sign=False, content_commitment=False,
                                         key_encipherment=False, data_encipherment=False,
                                         key_agreement=False, encipher_only=False,
                                         decipher_only=False), critical=True)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                  ExtendedKeyUsageOID.CLIENT_AUTH]),
                           critical=False)
            .add_extension(x509.SubjectAlternativeName(_san(hosts)), critical=False)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()),
                           critical=False)
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(
                ca_key.public_key()), critical=False)
            .sign(ca_key, hashes.SHA256()))
    return key, cert


def issue(folder, *, robots: Iterable[int] = (), relays: int = 0, routers: int = 0,
          orchestrator: bool = True, hosts: Sequence[str] = ("127.0.0.1",),
          days: int = 365) -> list[str]:
    """Make (or reuse) the authority in ``folder`` and a certificate and key for each identity
    named; the roster updated. Returns the names issued. ValueError naming what is wrong."""
    from cryptography.hazmat.primitives import serialization

    folder = Path(folder)
    ids = sorted({int(i) for i in robots})
    if any(not 1 <= i <= 65535 for i in ids):
        raise ValueError("--robots: robot ids are 1..65535")
    if not (0 <= relays <= 1024 and 0 <= routers <= 1024):
        raise ValueError("--relays, --routers: 0..1024")
    if not 1 <= days <= MAX_DAYS:
        raise ValueError(f"--days: 1..{MAX_DAYS}")
    hosts = [h.strip() for h in hosts if h.strip()]
    if not hosts:
        raise ValueError("--hosts: at least one host name or address")
    for h in hosts:
        if not all(c.isalnum() or c in ".-:" for c in h):
            raise ValueError(f"--hosts: {h!r} is neither an IP address nor a DNS name")
    names = ([robot_name(i) for i in ids] + ([ORCHESTRATOR] if orchestrator else [])
             + [relay_name(k) for k in range(1, relays + 1)]
             + [router_name(k) for k in range(1, routers + 1)])
    if not names:
        raise ValueError("nothing to issue: give --robots, --relays, --routers or keep the "
                         "orchestrator")
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    ca_key, ca_cert, _new = _load_or_make_ca(folder, days)
    for name in names:
        key, cert = _leaf(ca_key, ca_cert, name, hosts, days)
        _write_private(folder / f"{name}.key", key)
        _write_public(folder / f"{name}.pem", cert.public_bytes(serialization.Encoding.PEM))
    roster = read_roster(folder) if (folder / ROSTER).exists() else {
        "robots": [], "relays": [], "routers": [], "orchestrator": False}
    roster["robots"] = sorted(set(roster["robots"]) | set(ids))
    roster["relays"] = sorted(set(roster["relays"]) | set(range(1, relays + 1)))
    roster["routers"] = sorted(set(roster["routers"]) | set(range(1, routers + 1)))
    roster["orchestrator"] = bool(roster["orchestrator"] or orchestrator)
    _write_public(folder / ROSTER, (json.dumps(roster, indent=1) + "\n").encode())
    return names


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = OneLineParser(prog="ringleader keys", description=__doc__.split("\n")[0])
    p.add_argument("dir", help="folder for the authority, the certificates and keys")
    p.add_argument("--robots", default="", help="robot ids, e.g. 1-64 or 1,3,5-8")
    p.add_argument("--relays", type=int, default=0, help="relay-1..relay-K")
    p.add_argument("--routers", type=int, default=0, help="router-1..router-K")
    p.add_argument("--hosts", default="127.0.0.1",
                   help="subject alternative names of every certificate: the addresses or names "
                   "the processes listen on, comma-separated (default 127.0.0.1)")
    p.add_argument("--days", type=int, default=365, help="validity of the certificates")
    p.add_argument("--no-orchestrator", action="store_true",
                   help="issue no certificate for the orchestrator")
    args = p.parse_args(argv)
    try:
        ids = parse_ids(args.robots, "--robots") if args.robots else []
        names = issue(args.dir, robots=ids, relays=args.relays, routers=args.routers,
                      orchestrator=not args.no_orchestrator, hosts=args.hosts.split(","),
                      days=args.days)
    except ValueError as e:
        print(f"ringleader keys: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:
        print(f"ringleader keys: {e.filename or args.dir}: {e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    shown = names if len(names) <= 6 else names[:3] + ["..."] + names[-2:]
    print(f"ringleader keys: {len(names)} certificates in {args.dir} ({', '.join(shown)}); "
          f"keep {Path(args.dir) / CA_KEY} off the robots", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())


# -- the flags every process of a secure swarm takes -------------------------------------------

def add_security_flags(p) -> None:
    """``--secure DIR`` and ``--zenoh-config FILE`` (agent, relay, router, swarm, demo)."""
    p.add_argument("--secure", metavar="DIR",
                   help="mutual TLS and access control from the certificates in DIR (made by "
                   "ringleader keys): every endpoint tls/...; docs/security.md")
    p.add_argument("--zenoh-config", metavar="FILE",
                   help="a Zenoh configuration file (JSON5) merged over ringleader's settings "
                   "(and --secure's): docs/security.md gives the order")


def security_of(args, identity: str):
    """The Security of ``--secure`` for ``identity`` (None without it), checked: ValueError
    naming the file that is missing or unfit; ``--zenoh-config`` read once to the same end."""
    from ..transport.security import Security
    from ..transport.zenoh_link import read_zenoh_config

    if getattr(args, "zenoh_config", None):
        read_zenoh_config(args.zenoh_config)
    folder = getattr(args, "secure", None)
    if not folder:
        return None
    return Security(str(Path(folder).resolve()), identity).check()


def ensure(folder, robots: Iterable[int]) -> bool:
    """Issue the orchestrator's and these robots' certificates in ``folder`` if it holds no
    roster yet (``ringleader demo --secure DIR``); True if it did."""
    if (Path(folder) / ROSTER).exists():
        return False
    issue(folder, robots=robots)
    return True


def check_swarm_security(args, scn):
    """``ringleader swarm --secure DIR``: the orchestrator's Security, after checking that DIR
    holds a certificate for every robot of the scenario and every relay the swarm starts, and
    that every --router is a tls/ endpoint (ValueError naming the file or flag). None without
    --secure."""
    from ..transport.security import Security, relay_name, robot_name, router_name, secure_endpoint

    sec = security_of(args, ORCHESTRATOR)
    if sec is None:
        return None
    from ..sim.runtime import mission_ids

    for rid in mission_ids(scn):
        Security(sec.folder, robot_name(rid)).check()
    relays = getattr(args, "relays", 0) or 0
    spawn = getattr(args, "routers", 0) or 0
    carried = (min(spawn, relays) if spawn else 1) if getattr(args, "router_relay", False) else 0
    for k in range(carried + 1, relays + 1):  # the relay processes the swarm starts
        Security(sec.folder, relay_name(k)).check()
    for k in range(1, spawn + 1):  # --routers K: the routers it starts
        Security(sec.folder, router_name(k)).check()
    for r in getattr(args, "router", None) or []:
        secure_endpoint(r, "--router")
    return sec
