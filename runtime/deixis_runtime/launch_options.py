"""What `deixis up` decides before it starts anything: the endpoint, whether it runs secured, and with which certs.

Why apart from the supervisor: these are the checks that must fail with one line and exit 2 before a single
process starts (a malformed endpoint, a port another router holds, certificates that are missing), and the
secured profile may come from a flag or from the config file's `[bus]` table, which `deixis up` reads itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .certs import CertsError, Identity, ca_key, make_certs
from .config import BusConfig, ConfigError
from .config_file import read_settings


@dataclass(frozen=True)
class LaunchOptions:
    """The endpoint services dial, and the certs folder when the profile is secured (None: plain TCP)."""

    endpoint: str
    certs_dir: str | None = None


def _bus_table(config: str | None) -> dict:
    bus = read_settings(config, None).get("bus", {}) if config else {}
    return bus if isinstance(bus, dict) else {}


def check_endpoint(endpoint: str, flag: str) -> str:
    """`endpoint` if it is `proto/host:port`; else ConfigError naming the flag and an example."""
    proto, sep, addr = endpoint.partition("/")
    host, colon, port = addr.rpartition(":")
    if not sep or proto not in ("tcp", "tls") or not colon or not host or not port.isdigit():
        raise ConfigError(f"{flag}: {endpoint!r} is not an endpoint like tcp/127.0.0.1:7447")
    return endpoint


def resolve(
    listen: str, secure_flag: bool, certs_flag: str | None, config: str | None, services: list[str],
    identities: list[str], with_router: bool = True,
) -> LaunchOptions:
    """The launch options from the flags and the config file's `[bus]` table (flags win); makes the
    certificates in the certs folder when the profile is secured and they are not there yet."""
    check_endpoint(listen, "--listen")
    bus = _bus_table(config)
    secure = secure_flag or bool(bus.get("secure", False)) or BusConfig().secure  # (DEIXIS_BUS_SECURE)
    if not secure:
        if listen.startswith("tls/"):
            raise ConfigError("--listen: a tls/ endpoint needs --secure")
        return LaunchOptions(listen)
    certs_dir = certs_flag or str(bus.get("certs_dir", BusConfig().certs_dir))
    endpoint = "tls/" + listen.split("/", 1)[1]
    needed = [*(("router",) if with_router else ()), *services]
    missing = [n for n in needed if not Identity(Path(certs_dir), n).cert.is_file()]
    if missing:
        # Make them only where this machine holds the CA's key (or there is no CA yet): a machine that joins
        # another's router must use that CA's certificates, never a CA of its own.
        if with_router and (not (Path(certs_dir) / "ca.pem").is_file() or ca_key(certs_dir).is_file()
                             or (Path(certs_dir) / "ca.key").is_file()):
            try:
                make_certs(certs_dir, identities)
            except CertsError as e:
                raise ConfigError(str(e)) from None
        else:
            raise ConfigError(f"{certs_dir}: no certificate for {', '.join(missing)} (copy them from the machine "
                              f"that ran `deixis certs`, with its ca.pem)")
    return LaunchOptions(endpoint, certs_dir)
