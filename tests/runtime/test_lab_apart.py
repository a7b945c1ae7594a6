"""The product and its lab apart: no product module imports the lab, the image copies no lab folder, and the
lab's benches still plug into the product's `deixis bench`."""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

from deixis_runtime import registry

ROOT = Path(__file__).resolve().parents[2]
LAB_PACKAGES = ("deixis_lab", "deixis_gesture_lab")
# the folders the product's distribution finds its packages in
WHERE = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]["where"]


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def test_no_product_module_imports_the_lab():
    offenders = []
    for folder in (ROOT / w for w in WHERE):
        assert folder.is_dir(), folder
        for path in folder.rglob("*.py"):
            bad = sorted(m for m in _imports(path) if m.split(".")[0] in LAB_PACKAGES)
            if bad:
                offenders.append(f"{path.relative_to(ROOT)}: {', '.join(bad)}")
    assert offenders == []


def test_the_product_lists_no_lab_folder_and_the_image_copies_none():
    assert not any(w == "lab" or w.startswith("lab/") for w in WHERE), WHERE
    copies = [line.split()[1] for line in (ROOT / "Dockerfile").read_text().splitlines()
              if line.startswith("COPY ") and "--from" not in line]
    assert not any(c == "lab" or c.startswith("lab/") for c in copies), copies


def test_the_lab_plugs_into_the_product_commands():
    groups = tomllib.loads((ROOT / "lab" / "pyproject.toml").read_text())["project"]["entry-points"]
    assert set(groups) == {registry.BENCHES, registry.COMMANDS, registry.FIELDS_COMMANDS, registry.EXPERIMENT_TASKS}, \
        set(groups)
    for group, entries in groups.items():
        assert set(entries) <= set(registry.names(group)), "lab not installed (scripts/setup.sh installs it)"
        assert all(target.startswith(LAB_PACKAGES) for target in entries.values()), entries
