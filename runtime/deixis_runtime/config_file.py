"""Reading one service's settings out of a TOML file that may serve every service (`deixis up --config`).

Why its own rule: one deixis.toml holds a shared `[bus]` table and a table per service; a service must take
the shared tables and its own, and leave the others' alone (reading `[viewer]` as its own settings made every
other service die on "unknown key 'viewer.grpc_port'"). Leaving the others alone must not mean ignoring a
table nobody owns: a misspelled `[robot_sm]` once ran the defaults without a word, so every top-level table
must name a known service or a shared table.
"""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """A configuration value that cannot be used; str() is the one line to show the user."""


def read_file(path: str) -> dict[str, Any]:
    """The whole TOML file, or ConfigError naming it (missing, unreadable, not TOML)."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file {path}: not found") from None
    except OSError as e:
        raise ConfigError(f"config file {path}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file {path}: not a text file") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config file {path}: not valid TOML: {e}") from None


def check_tables(path: str, data: dict[str, Any], known: Iterable[str]) -> None:
    """ConfigError naming the first top-level table of `data` that is not in `known`, and the known ones."""
    allowed = set(known)
    for name, value in data.items():
        if isinstance(value, dict) and name not in allowed:
            raise ConfigError(f"config file {path}: unknown table [{name}]{did_you_mean(name, allowed, '[{}]')} "
                              f"(known: {', '.join(f'[{k}]' for k in sorted(allowed))})")


def did_you_mean(name: str, known: Iterable[str], form: str = "{!r}") -> str:
    """'; did you mean X?' for the closest of `known` to a misspelled `name`, or '' when none is close."""
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"; did you mean {form.format(close[0])}?" if close else ""


def read_settings(
    path: str, section: str | None, tables: frozenset[str] = frozenset(), known: Iterable[str] | None = None
) -> dict[str, Any]:
    """The settings of `section` in a TOML file: its top-level keys, its own table, and the tables in `tables`
    (the nested settings every service shares, e.g. `[bus]`); other services' tables are not its business.
    With `known` (the names of every service), a table that is none of these is a ConfigError."""
    data = read_file(path)
    if known is not None:
        check_tables(path, data, {*known, *tables, *([section] if section else [])})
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
