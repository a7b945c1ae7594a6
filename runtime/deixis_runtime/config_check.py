"""`deixis up --config FILE`, checked before anything starts: every service's table against its config class.

Why: each service reads the shared file itself, after `deixis up` has started the router and the others, so a
misspelled key used to stop one service while the rest ran on, its one line lost in the start-up log. Here the
file is read the way every service to be started will read it (same argv, same environment), and the first
problem is the one line `deixis up` prints before it exits 2.

Why in a process of its own: knowing a service's settings means importing its module (torch for gesture_nets,
MuJoCo, Rerun), a few hundred MB that the supervisor, which lives as long as the run, must not keep.
"""

from __future__ import annotations

import argparse
import logging
import subprocess
import sys

from . import registry
from .config import ConfigError, load_config
from .config_file import check_tables, read_file

log = logging.getLogger("deixis.up")


def check(config: str, services: list[str], argv: list[str]) -> None:
    """ConfigError (one line) for the first problem of `config` for any of `services`, or of a service whose
    table the file has though it is not started now (its table is checked all the same: a typo waits there)."""
    data = read_file(config)
    known = registry.service_names(include_optional=True)
    check_tables(config, data, [*known, "bus"])
    tabled = [name for name in known if isinstance(data.get(name), dict)]
    for name in [*services, *(n for n in tabled if n not in services)]:
        try:
            cls = registry.load_service(name)
        except Exception as e:  # cannot import: the service itself will say so when it starts
            log.warning("cannot check %s's settings: %s: %s", name, type(e).__name__, e)
            continue
        load_config(cls.config_cls, [*argv, "--config", config], name)


def check_in_child(config: str, services: list[str], argv: list[str]) -> str | None:
    """`check` run in a child process: None if the file fits every service, else the one line to show."""
    cmd = [sys.executable, "-m", "deixis_runtime.config_check", config, ",".join(services), *argv]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode == 0:
        return None
    lines = [ln for ln in done.stderr.splitlines() if ln.strip()]
    if done.returncode == 2 and lines:
        return lines[-1]
    return f"config file {config}: the check of its settings failed (exit {done.returncode}): " + (
        lines[-1] if lines else "no message")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m deixis_runtime.config_check", description=__doc__)
    p.add_argument("config", help="the TOML file of `deixis up --config`")
    p.add_argument("services", help="comma-separated services to be started")
    p.add_argument("argv", nargs=argparse.REMAINDER, help="settings every service gets from `deixis up`")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    try:
        check(args.config, [s for s in args.services.split(",") if s], args.argv)
    except ConfigError as e:
        sys.stderr.write(f"{e}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
