#!/usr/bin/env bash
# Refresh requirements.lock: every package deixis and its test tools install, at one exact version each.
#
# Why a lock: pyproject.toml states what deixis needs (lower bounds, and exact pins where a version matters:
# numba, rocket-fft, zenoh, rerun, torch); left to resolve, the same tree installed a month apart got another
# mujoco and OpenCV major. scripts/setup.sh, the Dockerfile and CI all install with `pip install -c
# requirements.lock`, so every install of one commit has the same versions. Refresh when a dependency is added
# or on purpose to move up, and commit the new lock with the change that needs it:
#
#   scripts/lock.sh            # a fresh venv in build/lock-venv, pyproject's dependencies resolved afresh
#
# The versions are resolved for Linux x86_64, CPython 3.11 (this project's machines); torch is written as its
# release (2.13.0), which matches the CPU build's local label (2.13.0+cpu) too.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
venv=build/lock-venv
rm -rf "$venv"
"$PY" -m venv "$venv"
"$venv/bin/pip" install -q --upgrade pip
"$venv/bin/pip" install -q -e '.[test,lab]' -e ./lab  # what scripts/setup.sh installs: the lab too
{
  echo "# The exact versions every install of deixis uses: pip install -c requirements.lock ... (scripts/setup.sh,"
  echo "# the Dockerfile, CI). Written by scripts/lock.sh from pyproject.toml on $(uname -m) with Python $("$venv/bin/python" -c 'import platform; print(platform.python_version())'); refresh with it."
  "$venv/bin/pip" freeze --exclude-editable | grep -v "^deixis" | sed -e 's/^\(torch==[^+]*\)+.*/\1/' | LC_ALL=C sort -f
} >requirements.lock
rm -rf "$venv"
echo "lock: requirements.lock, $(grep -vc '^#' requirements.lock) packages"
