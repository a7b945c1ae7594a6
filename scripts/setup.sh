#!/usr/bin/env bash
# Set up everything deixis needs on a fresh Debian 12 machine: system packages (Mesa EGL for MuJoCo's
# offscreen rendering, Chromium for the viewer's browser test, docker-compose to validate compose.yaml) and
# a virtual environment in .venv with the project installed at the versions of requirements.lock. Idempotent: a second run installs nothing.
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
command -v chromium >/dev/null 2>&1 || need+=(chromium)
command -v docker-compose >/dev/null 2>&1 || need+=(docker-compose)
[ -e /usr/lib/x86_64-linux-gnu/libEGL.so.1 ] || [ -e /usr/lib/aarch64-linux-gnu/libEGL.so.1 ] || need+=(libegl1 libgl1 libgles2)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "setup: installing Debian packages: ${need[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
  else
    echo "setup: missing Debian packages (${need[*]}); run as root or: sudo apt-get install ${need[*]}" >&2
  fi
fi

PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
# every version from requirements.lock (scripts/lock.sh refreshes it), so that each install of a commit is the same;
# the product (pyproject.toml) and its lab (lab/pyproject.toml: benches, drills, soaks), both editable
if ! .venv/bin/python -c "import deixis_runtime, deixis_lab, torch, mujoco, zenoh, rerun, cv2, ray, cma" 2>/dev/null \
   || [ pyproject.toml -nt .venv/.deixis-installed ] || [ lab/pyproject.toml -nt .venv/.deixis-installed ] \
   || [ requirements.lock -nt .venv/.deixis-installed ]; then
  .venv/bin/pip install -q --upgrade pip
  .venv/bin/pip install -q -c requirements.lock -e '.[test,lab]' -e ./lab
  touch .venv/.deixis-installed
fi
.venv/bin/rerun analytics disable >/dev/null 2>&1 || true
echo "setup: ready (.venv)"
