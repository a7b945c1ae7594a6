#!/usr/bin/env bash
# Build the deixis image (deixis:latest) here or anywhere, and say how long it took and how big it is.
#
# Why a script and not only `docker build .`: the Dockerfile is written for a machine that reaches Docker Hub
# and the PyTorch CPU index. Where those are out of reach but PyPI is (a sandbox, an offline CI runner with a
# wheel cache), this
#   1. makes the base image available (scripts/docker-base.sh: local, pulled, or a debootstrap stand-in);
#   2. stages local inputs in build/docker-local/ (git-ignored; the Dockerfile's build stage reads it):
#      - the torch wheel the project pins, found in pip's find-links folders (pip config, $PIP_FIND_LINKS) or
#        $DEIXIS_WHEELS, so the PyTorch index is not needed;
#      - the CA bundle pip trusts on this machine ($PIP_CERT, pip config `cert`), for a TLS-inspecting proxy;
#      - the dependency list from pyproject.toml, on which alone the install layer is then cached;
#   3. builds. Nothing staged enters the final image or git.
#
#   scripts/docker-build.sh                    # deixis:latest
#   DEIXIS_IMAGE=deixis:dev scripts/docker-build.sh
#   DEIXIS_WHEELS=/path/to/wheels scripts/docker-build.sh   # stage every wheel in that folder as well
#   scripts/docker-build.sh --no-cache         # extra arguments go to docker build
set -euo pipefail
cd "$(dirname "$0")/.."

image=${DEIXIS_IMAGE:-deixis:latest}
stage=build/docker-local
scripts/docker-base.sh
base=$(sed -n 's/^ARG BASE_IMAGE=//p' Dockerfile | head -1)
base_arg=()
if ! docker image inspect "$base" >/dev/null 2>&1; then
  base_arg=(--build-arg "BASE_IMAGE=${base%@*}")  # the public digest cannot be pulled here: the local stand-in
fi

rm -rf "$stage"
mkdir -p "$stage"

pip_cfg() {  # the value of a pip setting from the environment or pip's config files, '' when none
  local env=$1 key=$2
  if [ -n "${!env:-}" ]; then echo "${!env}"; return; fi
  python3 -m pip config list 2>/dev/null | sed -n "s/^[a-z:.]*\.${key}='\(.*\)'$/\1/p" | head -1
}

torch_pin=$(sed -n 's/^ *"torch==\([^"]*\)".*/\1/p' pyproject.toml | head -1)
find_links="${DEIXIS_WHEELS:-} $(pip_cfg PIP_FIND_LINKS find-links)"
staged=0
for dir in $find_links; do
  dir=${dir#file://}
  [ -d "$dir" ] || continue
  if [ -n "${DEIXIS_WHEELS:-}" ] && [ "$dir" = "$DEIXIS_WHEELS" ]; then
    pattern='*.whl'
  else
    pattern="torch-${torch_pin}*-cp311-*linux*_$(uname -m).whl"
  fi
  for whl in "$dir"/$pattern; do
    [ -f "$whl" ] || continue
    # a hard link when on the same file system: the wheel is large and only read
    ln -f "$whl" "$stage/" 2>/dev/null || cp "$whl" "$stage/"
    echo "docker-build: local wheel $(basename "$whl")"
    staged=$((staged + 1))
  done
done
[ "$staged" -gt 0 ] || echo "docker-build: no local torch wheel; the build takes torch from the PyTorch CPU index"

# the dependency list, so that the classic builder caches the install on it alone (not on all of pyproject)
python3 -c "import tomllib; d = tomllib.load(open('pyproject.toml', 'rb')); \
print('\n'.join(d['project']['dependencies']))" >"$stage/requirements.txt" 2>/dev/null || rm -f "$stage/requirements.txt"

cert=$(pip_cfg PIP_CERT cert)
if [ -n "$cert" ] && [ -f "$cert" ]; then
  cp "$cert" "$stage/ca.crt"
  echo "docker-build: pip in the build trusts $cert"
fi

start=$(date +%s)
# the legacy builder's deprecation notice (a CLI without buildx) is noise here; the build's status is docker's
set +e
docker build -t "$image" ${base_arg[@]+"${base_arg[@]}"} "$@" . 2>&1 | grep --line-buffered -v -e '^DEPRECATED' -e 'legacy builder' \
  -e 'buildx component' -e 'Install the buildx' -e 'docs.docker.com/go/buildx'
status=${PIPESTATUS[0]}
set -e
rm -rf "$stage"
[ "$status" = 0 ] || { echo "docker-build: docker build failed ($status)" >&2; exit "$status"; }
size=$(docker image inspect -f '{{.Size}}' "$image" | awk '{printf "%.0f MB", $1/1e6}')
echo "docker-build: $image built in $(( $(date +%s) - start )) s, $size"
