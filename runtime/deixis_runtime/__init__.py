"""The shared runtime every deixis service uses: config, bus, service base, router, registry."""

from .bus import Bus, Counters
from .config import BusConfig, ConfigError, ServiceConfig, load_config
from .endpoints import Mailbox, Publisher
from .router import Router
from .service import Service
from .session import BusUnreachable, open_session

__all__ = [
    "Bus",
    "BusConfig",
    "BusUnreachable",
    "ConfigError",
    "Counters",
    "Mailbox",
    "Publisher",
    "Router",
    "Service",
    "ServiceConfig",
    "load_config",
    "open_session",
]
