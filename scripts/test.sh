#!/usr/bin/env bash
# Set up, lint, type-check and run the default test tier (unit, contract, integration, the viewer in a real browser).
# Extra arguments go to pytest, e.g. `scripts/test.sh -m slow` for the long tier.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/mypy  # the packages pyproject.toml's [tool.mypy] names
# The default tier runs on two workers (pytest-xdist), one test file per worker at a time (a file's shared
# fixtures, e.g. one `deixis up` for its fault drills, stay in one process): its system tests spend much of their
# time waiting on processes and the bus, so two files at once fill the two cores. A tier named by -m (slow,
# compose) runs serially: its timing goals and its one Docker engine are not to be shared. `-n 0` runs serially.
case " $* " in
  *" -m "*|*" -m="*) exec .venv/bin/pytest "$@" ;;
  *) exec .venv/bin/pytest -n 2 --dist loadfile "$@" ;;
esac
