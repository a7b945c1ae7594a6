"""The compose tier: `scripts/test.sh -m compose` (or `pytest -m compose`).

Why here and not in pyproject's addopts: the tier builds an image and runs the whole system in containers
(minutes, a Docker engine, root to start one), so it must never ride along in the default run. pyproject's
addopts pass `-m 'not slow'`, which would select these tests; this conftest registers the `compose` marker and
deselects its tests unless the marker expression names `compose`.
"""

from __future__ import annotations

import pytest


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "compose: builds the image and runs compose.yaml in a real Docker engine; `pytest -m compose`")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if "compose" in (config.getoption("markexpr") or ""):
        return
    keep, drop = [], []
    for item in items:
        (drop if item.get_closest_marker("compose") else keep).append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep
