"""Shared setup of every test, loaded before any test module is imported.

MuJoCo's GL backend (offscreen EGL unless MUJOCO_GL names another) is chosen in one place, deixis_robot_sim's
`__init__`, before mujoco is first imported. Helpers shared between test folders live in tests/support (on
pytest's pythonpath).

Tiers by kind: every test is exactly one of `unit` (no bus, no process of its own: a core on its own),
`contract` (a service or the runtime on a real loopback Zenoh router, in this process) or `system` (real
processes: `deixis up`, the CLI as a program, Chromium, network namespaces, containers), so `pytest -m unit`
runs the quick core tests alone. `slow`, `compose` and `gpu` say when a test runs at all (`-m slow`, `-m
compose`, a CUDA device). A module or test may name its kind (`pytestmark = pytest.mark.system`); otherwise it is
read from where the test lives and what its own body uses (kind_of). A unit test that opens a Zenoh session
fails and says so: its kind was misread, and it should be marked.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

import pytest

KINDS = ("unit", "contract", "system")
SYSTEM_DIRS = {"integration", "faults", "security", "bustools", "deploy"}
SYSTEM_WORDS = ("subprocess", "Popen", "cpu_hogs", "screenshot(", "ip netns", "faults.probe", "main([\"up\"")
SYSTEM_FIXTURES = {"system", "stack", "swarm", "image", "engine"}
CONTRACT_WORDS = ("loopback(", "Net(", "Bus.open", "zenoh.open", "Router(", "open_session(", "run_scenarios(")


def kind_of(item: pytest.Item) -> str:
    """The test's kind: its own marker, else its folder's, else what its body and fixtures use."""
    for kind in KINDS:
        if item.get_closest_marker(kind):
            return kind
    path = Path(str(item.fspath))
    if path.parent.name in SYSTEM_DIRS or item.get_closest_marker("browser"):
        return "system"
    if path.name.startswith("test_service"):  # a service's shell on the bus, through the module's helpers
        return "contract"
    fixtures = set(getattr(item, "fixturenames", ()))
    # the test's own body and those of the fixtures it uses (a module's fixture may run the whole pipeline)
    defs = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
    funcs = [getattr(item, "function", None), *(d.func for name in fixtures for d in defs.get(name, ()))]
    source = "".join(_source(f) for f in funcs if f is not None)
    if any(w in source for w in SYSTEM_WORDS) or fixtures & SYSTEM_FIXTURES:
        return "system"
    if any(w in source for w in CONTRACT_WORDS):
        return "contract"
    return "unit"


def _source(fn: Any) -> str:
    try:
        return inspect.getsource(fn)
    except (OSError, TypeError):
        return ""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        kind = kind_of(item)
        if not item.get_closest_marker(kind):
            item.add_marker(getattr(pytest.mark, kind))


@pytest.fixture(autouse=True)
def _unit_tests_open_no_bus(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    """A test read as `unit` that opens a Zenoh session was misread: fail with what to do."""
    if request.node.get_closest_marker("unit") is None:
        return
    import zenoh

    def refuse(*_args: object, **_kwargs: object) -> None:
        raise RuntimeError(f"{request.node.nodeid} opens a Zenoh session, so it is not a unit test: mark it "
                           f"`contract` (a loopback router in this process) or `system` (real processes)")

    monkeypatch.setattr(zenoh, "open", refuse)
