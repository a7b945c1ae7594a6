"""compose.yaml is valid for docker-compose and every container's command parses with the real CLI."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from deixis_runtime import registry
from deixis_runtime.cli import parser
from deixis_runtime.config import load_config

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "compose.yaml"


@pytest.mark.skipif(shutil.which("docker-compose") is None, reason="needs docker-compose (scripts/setup.sh)")
def test_docker_compose_accepts_the_file():
    r = subprocess.run(["docker-compose", "-f", str(COMPOSE), "config", "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def _services() -> dict:
    """The services as compose reads them with no variables set: `${NAME:-default}` becomes its default."""
    text = re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", COMPOSE.read_text())
    return yaml.safe_load(text)["services"]


def test_every_registered_service_has_a_container():
    commands = {name: spec.get("command", []) for name, spec in _services().items()}
    started = {c[1] for c in commands.values() if len(c) > 1 and c[0] == "service"}
    assert started == set(registry.service_names())
    assert commands["router"][:1] == ["router"]


@pytest.mark.parametrize("name", sorted(_services()))
def test_each_command_parses(name):
    spec = _services()[name]
    argv = spec["command"]
    if argv[0] == "service":
        cls = registry.load_service(argv[1])
        cfg = load_config(cls.config_cls, argv[2:], argv[1], env=spec.get("environment", {}))
        assert cfg.bus.connect == ("tcp/router:7447",)
    else:
        args, _rest = parser().parse_known_args(argv)
        assert args.command == argv[0]
