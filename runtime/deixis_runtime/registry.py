"""Services, benches and sub-commands plug in through entry points, one pyproject line each."""

from __future__ import annotations

import logging
from importlib.metadata import entry_points
from typing import Any

SERVICES = "deixis.services"
OPTIONAL_SERVICES = "deixis.optional_services"
BENCHES = "deixis.benches"
COMMANDS = "deixis.commands"
FIELDS_COMMANDS = "deixis.fields_commands"  # sub-commands of `deixis fields` from elsewhere: the lab's studies
EXPERIMENT_TASKS = "deixis.experiment_tasks"  # `deixis experiment --task NAME` besides paper: the lab's cueing
# what one entry of a group is called in a message (a group's name less its last letter gave "benche")
KINDS = {SERVICES: "service", OPTIONAL_SERVICES: "service", BENCHES: "bench", COMMANDS: "command",
         FIELDS_COMMANDS: "fields command", EXPERIMENT_TASKS: "experiment task"}


def names(group: str) -> list[str]:
    return sorted(ep.name for ep in entry_points(group=group))


def load(group: str, name: str) -> Any:
    """The object an entry point names; a clear error for an unknown name."""
    for ep in entry_points(group=group):
        if ep.name == name:
            return ep.load()
    raise KeyError(f"no {KINDS.get(group, group)} named {name!r}; known: {', '.join(names(group)) or '(none)'}")


def service_names(include_optional: bool = False) -> list[str]:
    found = names(SERVICES)
    return found + (names(OPTIONAL_SERVICES) if include_optional else [])


def load_service(name: str) -> Any:
    group = OPTIONAL_SERVICES if name in names(OPTIONAL_SERVICES) else SERVICES
    return load(group, name)


def register_all(group: str, subparsers: Any) -> None:
    """Every entry of a group of `register(subparsers)` functions called on `subparsers`; one that fails to load
    or register is a warning, so a broken plug-in (a lab command) does not take the whole command down."""
    for name in names(group):
        try:
            load(group, name)(subparsers)
        except Exception as e:
            logging.getLogger("deixis").warning("%s %r unavailable: %s: %s", KINDS.get(group, group), name,
                                                type(e).__name__, e)
