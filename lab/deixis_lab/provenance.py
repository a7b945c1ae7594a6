"""What a results file says it was measured on: the commit (and whether the tree was clean) and the machine.

Why one module: every results generator (scripts/*_results.py and the like) writes these two lines beside its
figures, because a figure from a 2-core machine under other work is a property of that commit, machine and
moment, not of the code alone; eleven generators had each written their own, in five formats.

A run that writes its results later (a long study, a copy of the tree) keeps its state in a file: the commit on
the first line, then `git status --porcelain` (`state()` writes that text; `commit(path)` reads it).
"""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def cpu() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what the platform says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def machine(load: bool = False) -> str:
    """One line: CPU, cores, memory, OS and Python; with `load`, the 1-minute load average now."""
    mem = ""
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f", {kb / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    line = (f"{cpu()}, {os.cpu_count()} cores{mem}, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}")
    if load and hasattr(os, "getloadavg"):
        line += f" (load {os.getloadavg()[0]:.1f} at writing)"
    return line


def _git(*args: str, root: Path = ROOT) -> str:
    return subprocess.run(["git", *args], capture_output=True, text=True, cwd=root).stdout.strip()


def head(short: int = 12, root: Path = ROOT) -> str:
    """The checked-out commit, abbreviated ('' outside a git tree)."""
    return _git("rev-parse", f"--short={short}", "HEAD", root=root)


def state(root: Path = ROOT) -> str:
    """The tree's state as a run keeps it: the commit, then its uncommitted files (`git status --porcelain`)."""
    return _git("rev-parse", "HEAD", root=root) + "\n" + _git("status", "--porcelain", "--untracked-files=no",
                                                             root=root) + "\n"


def commit(kept: Path | None = None, name_under: str | None = None, root: Path = ROOT) -> str:
    """'commit X, clean tree' or '..., with uncommitted changes in the tree it ran on (N files)', from a state
    file a run kept (`state()`'s text), else the tree here at writing (said so). `name_under`: name the dirty
    files under this path prefix ('' names all)."""
    if kept is None:
        text, where = state(root), " (at writing; the run's own state was not given)"
    else:
        text, where = kept.read_text(), ""
    lines = text.splitlines()
    dirty = [ln.strip().split()[-1] for ln in lines[1:] if ln.strip()]
    out = f"commit {lines[0][:12] if lines else '?'}"
    if not dirty:
        return out + ", clean tree" + where
    named = [d for d in dirty if name_under is not None and d.startswith(name_under)]
    detail = f": {', '.join(named)}" if named else ""
    return out + f", with uncommitted changes in the tree it ran on ({len(dirty)} files{detail})" + where
