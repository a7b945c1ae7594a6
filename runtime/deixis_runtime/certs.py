"""`deixis certs`: a private CA and one certificate per identity, for the secured bus (TLS, mutual auth).

Why our own CA: the router admits only clients whose certificate this CA signed (mutual TLS), and its access
control tells services apart by the certificate's common name, so each identity (the router, every service,
the operator) gets its own key pair with CN = the identity. The router's certificate also carries the names
and addresses clients dial (subjectAltName), since a client checks the router's name on connect. Made with
the `openssl` command line, which every Debian machine and the image have; nothing here is ever committed
(the default folder `certs/` is in .gitignore).

Layout: `ca.pem` and each identity's `NAME.pem` (readable by all: certificates are public) and `NAME.key` (mode
0600, owned by whoever runs that identity: `--owner`, `--operator-owner`) in the folder; the CA's key apart in
`ca-private/ca.key` (0700 folder), so that what is mounted or copied for a service never carries it.
"""

from __future__ import annotations

import ipaddress
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger("deixis.certs")

CA_NAME = "ca"
ROUTER = "router"
OPERATOR = "operator"
# `deixis replay` on a secured bus: it stands in for the robot (publishes what robot_sim does), nothing more
REPLAY = "replay"
CA_KEY_DIR = "ca-private"  # the CA's key, apart from everything a service or the operator reads
DEFAULT_DIR = "certs"
DEFAULT_ROUTER_HOSTS = ("localhost", "127.0.0.1")
VALID_DAYS = 825


class CertsError(RuntimeError):
    """Certificates could not be made or are missing; str() is the one line to show."""


@dataclass(frozen=True)
class Identity:
    """Where one identity's certificate and key lie in a certs folder."""

    folder: Path
    name: str

    @property
    def cert(self) -> Path:
        return self.folder / f"{self.name}.pem"

    @property
    def key(self) -> Path:
        return self.folder / f"{self.name}.key"

    @property
    def ca(self) -> Path:
        return self.folder / f"{CA_NAME}.pem"

    def check(self) -> Identity:
        """This identity, or CertsError naming what is missing and how to make it."""
        missing = [p for p in (self.ca, self.cert, self.key) if not p.is_file()]
        if missing:
            raise CertsError(
                f"no certificate for identity {self.name!r}: {', '.join(map(str, missing))} missing "
                f"(make them with `deixis certs --out {self.folder}`)"
            )
        return self


def _openssl(*args: str) -> None:
    exe = shutil.which("openssl")
    if exe is None:
        raise CertsError("the `openssl` command is not installed (apt-get install openssl)")
    r = subprocess.run([exe, *args], capture_output=True, text=True)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise CertsError(f"openssl {args[0]} failed: {last}")


def _san(hosts: Iterable[str]) -> str:
    parts = []
    for h in hosts:
        try:
            ipaddress.ip_address(h)
            parts.append(f"IP:{h}")
        except ValueError:
            parts.append(f"DNS:{h}")
    return ",".join(parts)


def ca_key(folder: Path | str) -> Path:
    """Where the CA's private key lies (ca-private/ca.key; an older folder's ca.key beside the leaves is moved)."""
    folder = Path(folder)
    return folder / CA_KEY_DIR / f"{CA_NAME}.key"


def _keep_ca_key_apart(folder: Path) -> None:
    old, new = folder / f"{CA_NAME}.key", ca_key(folder)
    new.parent.mkdir(mode=0o700, exist_ok=True)
    new.parent.chmod(0o700)
    if old.is_file() and not new.is_file():
        old.replace(new)
        log.info("moved the CA's key to %s (apart from the leaf keys)", new)


def router_names(cert: Path) -> set[str] | None:
    """The names and addresses a router certificate carries (subjectAltName), None if it cannot be read."""
    exe = shutil.which("openssl")
    if exe is None or not cert.is_file():
        return None
    r = subprocess.run([exe, "x509", "-in", str(cert), "-noout", "-ext", "subjectAltName"], capture_output=True,
                       text=True)
    if r.returncode != 0:
        return None
    names = set()
    for part in r.stdout.replace("\n", ",").split(","):
        kind, _, value = part.strip().partition(":")
        if kind in ("DNS", "IP Address") and value:
            names.add(str(ipaddress.ip_address(value)) if kind == "IP Address" else value)
    return names


def _normal(hosts: Iterable[str]) -> set[str]:
    out = set()
    for h in hosts:
        try:
            out.add(str(ipaddress.ip_address(h)))
        except ValueError:
            out.add(h)
    return out


def _make_ca(folder: Path) -> None:
    _openssl(
        "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
        "-keyout", str(ca_key(folder)), "-out", str(folder / f"{CA_NAME}.pem"),
        "-days", str(VALID_DAYS), "-subj", "/CN=deixis-ca",
        "-addext", "basicConstraints=critical,CA:TRUE", "-addext", "keyUsage=critical,keyCertSign,cRLSign",
    )


def _make_leaf(folder: Path, name: str, hosts: Iterable[str]) -> None:
    ident = Identity(folder, name)
    with tempfile.TemporaryDirectory() as tmp:
        csr, ext = Path(tmp) / "req.csr", Path(tmp) / "ext.cnf"
        _openssl(
            "req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
            "-keyout", str(ident.key), "-out", str(csr), "-subj", f"/CN={name}",
        )
        ext.write_text(
            "basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature\n"
            "extendedKeyUsage=serverAuth,clientAuth\n"
            f"subjectAltName={_san(hosts) or 'DNS:' + name}\n"
        )
        _openssl(
            "x509", "-req", "-in", str(csr), "-CA", str(ident.ca), "-CAkey", str(ca_key(folder)),
            "-CAserial", str(ca_key(folder).with_suffix(".srl")), "-CAcreateserial", "-out", str(ident.cert),
            "-days", str(VALID_DAYS), "-extfile", str(ext),
        )
    ident.key.chmod(0o600)


def tls_problem(host: str, port: int, ident: Identity, timeout_s: float = 3.0) -> str | None:
    """Why a TLS client with `ident` cannot join the router at host:port, when the reason is its certificate.

    Why: Zenoh reports a failed TLS handshake only as an unreachable router; the usual cause after a move to
    another host is a router certificate that does not name the address dialled. This makes the handshake with
    Python's ssl module, which says what failed. None when the handshake succeeds or nothing answers at all.
    """
    import socket
    import ssl

    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    try:
        ctx.load_verify_locations(str(ident.ca))
        ctx.load_cert_chain(str(ident.cert), str(ident.key))
    except (OSError, ssl.SSLError) as e:
        return f"cannot load {ident.name}'s certificate or the CA from {ident.folder}: {e}"
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as raw:
            with ctx.wrap_socket(raw, server_hostname=host):
                return None
    except ssl.SSLCertVerificationError as e:
        reason = e.verify_message or str(e)
        if "mismatch" in reason.lower() or "not valid for" in reason.lower():
            return (f"the router's certificate does not name {host!r} ({reason}); remake it with "
                    f"`deixis certs --out {ident.folder} --router-hosts {host},...` on the router's machine and "
                    f"restart the router")
        return f"the router's certificate is not one this CA ({ident.ca}) signed: {reason}"
    except (OSError, ssl.SSLError):
        return None


def _owner(spec: str | None) -> tuple[int, int] | None:
    """'UID:GID' (numbers) as a pair; None for no change."""
    if not spec:
        return None
    uid, _, gid = spec.partition(":")
    try:
        return int(uid), int(gid or uid)
    except ValueError:
        raise CertsError(f"owner {spec!r} is not UID:GID (numbers)") from None


def make_certs(
    out: Path | str, identities: Iterable[str], router_hosts: Iterable[str] | None = None,
    force: bool = False, owner: str | None = None, operator_owner: str | None = None,
) -> list[Path]:
    """A CA (kept if already there) and a certificate per identity plus the router, the operator and replay.

    `router_hosts` are the names and IP addresses clients dial to reach the router (its subjectAltName): a
    router certificate that does not carry exactly these is made anew (a second host's address added to an
    existing folder, say), since a client refuses a router whose certificate does not name what it dialled.
    None keeps the router's certificate as it is (DEFAULT_ROUTER_HOSTS for a new one).
    Other leaves are kept unless `force`. `owner` ('UID:GID') gets every identity's key but the operator's, which
    `operator_owner` gets (the containers' user and the host's operator, for compose); returns the certificates
    written.
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    folder.chmod(0o755)  # certificates are public; every key is 0600 and the CA's key sits in a 0700 folder
    _keep_ca_key_apart(folder)
    if force or not (folder / f"{CA_NAME}.pem").is_file() or not ca_key(folder).is_file():
        _make_ca(folder)
        force = True  # a new CA invalidates every leaf
    written = []
    names = dict.fromkeys([ROUTER, OPERATOR, REPLAY, *identities])
    hosts = tuple(router_hosts) if router_hosts is not None else None
    owners = {None: _owner(owner), OPERATOR: _owner(operator_owner) or _owner(owner)}
    for name in names:
        if not name or "/" in name or name in (CA_NAME, CA_KEY_DIR):
            raise CertsError(f"bad identity name {name!r}")
        ident = Identity(folder, name)
        renew = force or not ident.cert.is_file() or not ident.key.is_file()
        if not renew and name == ROUTER and hosts is not None:
            have = router_names(ident.cert)
            if have != _normal(hosts):
                log.warning("router certificate names %s, not %s: making it anew",
                            ", ".join(sorted(have or ())) or "(unreadable)", ", ".join(sorted(_normal(hosts))))
                renew = True
        if renew:
            _make_leaf(folder, name, (hosts or DEFAULT_ROUTER_HOSTS) if name == ROUTER else (name,))
            written.append(ident.cert)
        ident.cert.chmod(0o644)
        ident.key.chmod(0o600)
        who = owners.get(name, owners[None])
        if who is not None:
            os.chown(ident.key, *who)
    (folder / f"{CA_NAME}.pem").chmod(0o644)
    ca_key(folder).chmod(0o600)
    log.info("certificates in %s: %s", folder, ", ".join(names))
    return written
