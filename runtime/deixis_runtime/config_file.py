"""Reading one service's settings out of a TOML file that may serve every service (`deixis up --config`).

Why its own rule: one deixis.toml holds a shared `[bus]` table and a table per service; a service must take
the shared tables and its own, and leave the others' alone (reading `[viewer]` as its own settings made every
other service die on "unknown key 'viewer.grpc_port'").
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """A configuration value that cannot be used; str() is the one line to show the user."""


def read_settings(path: str, section: str | None, tables: frozenset[str] = frozenset()) -> dict[str, Any]:
    """The settings of `section` in a TOML file: its top-level keys, its own table, and the tables in `tables`
    (the nested settings every service shares, e.g. `[bus]`); other services' tables are not its business."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file {path}: not found") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config file {path}: not valid TOML: {e}") from None
    if not section:
        return data
    merged = {k: v for k, v in data.items() if not isinstance(v, dict) or k in tables}
    own = data.get(section)
    if isinstance(own, dict):
        for k, v in own.items():
            if isinstance(v, dict) and isinstance(merged.get(k), dict):
                merged[k] = {**merged[k], **v}  # [robot_sim.bus] over the shared [bus]
            else:
                merged[k] = v
    return merged
