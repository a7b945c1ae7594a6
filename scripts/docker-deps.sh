#!/usr/bin/env bash
# Install a requirements file into the image's virtual environment, then drop what the services never load.
#
# Why a script: the Dockerfile's build stage runs it twice. First on build/docker-local/requirements.txt when
# scripts/docker-build.sh staged it: that layer is cached on the list's content alone, so a pyproject change
# that leaves the dependencies alone (a new entry point) keeps the long install. Then on the list read from
# pyproject.toml in the image (the only run for a plain `docker build`; after a staged run it finds everything
# installed and changes nothing). Inside the image only: it expects /opt/venv on PATH and /local/ (the staged
# wheels and CA bundle, if any).
#
#   docker-deps.sh REQUIREMENTS_FILE          (TORCH_INDEX: where torch comes from when no wheel is staged)
#
# Every version is requirements.lock's (/local/requirements.lock), as for scripts/setup.sh.
set -euo pipefail
req=$1
lock=/local/requirements.lock
if [ -f /local/ca.crt ]; then export PIP_CERT=/local/ca.crt; fi
torch=$(grep '^torch' "$req" || true)
if [ -n "$torch" ]; then
  # the CPU build: a staged wheel, else the PyTorch CPU index (PyPI's default wheel carries CUDA)
  if ls /local/torch-*.whl >/dev/null 2>&1; then
    pip install -q --find-links /local -c "$lock" "$torch"
  else
    pip install -q --index-url "${TORCH_INDEX:?}" -c "$lock" "$torch"
  fi
fi
pip install -q --find-links /local -c "$lock" -r "$req"

site=$(python3 -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
if [ -x "$site/rerun_cli/rerun" ]; then
  rerun analytics disable >/dev/null
fi
# torch's C++ headers, tests and test binaries (torch_shm_manager is loaded at import), packages' tests. Rerun's
# CLI binary stays: the viewer serves its page and data from it (`rerun --serve-web --bind`, the only server of
# Rerun 0.41 that binds one address), as `deixis view` does
rm -rf "$site"/torch/include "$site"/torch/test "$site"/torch/share/cmake "$site"/torch/lib/libtorchbind_test.so
if [ -d "$site/torch/bin" ]; then
  find "$site/torch/bin" -type f ! -name torch_shm_manager -delete
fi
find "$site" -depth -type d -name tests -path '*/site-packages/*/tests' -exec rm -rf {} +
# symbol tables of torch's and Rerun's libraries and Rerun's CLI (160 MB); not the libraries auditwheel bundled
# (numpy's OpenBLAS breaks when stripped)
for lib in "$site"/torch/lib/libtorch_cpu.so "$site"/torch/lib/libtorch_python.so "$site"/rerun_bindings/*.so \
           "$site"/rerun_cli/rerun; do
  if [ -f "$lib" ]; then strip --strip-unneeded "$lib"; fi
done
