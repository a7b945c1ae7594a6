#!/usr/bin/env bash
# Make the Dockerfile's base image available to the local engine.
#
# Why: the Dockerfile names a public base (python:3.11-slim-bookworm, by digest) so that users anywhere build the same
# image. Where Docker Hub cannot be reached (a sandbox, an offline CI runner) but a Debian mirror can, this
# builds a stand-in from Debian bookworm with debootstrap and tags it with the public name: the engine then uses
# the local image and never pulls, so there is still one Dockerfile. The stand-in has what the Dockerfile needs
# from the real image: `python3` (3.11, as bookworm ships), `python` on PATH, the venv module and CA
# certificates, and apt pointed at the same mirror.
#
#   scripts/docker-base.sh            # the image is there (local or pulled) -> nothing to do; else build it
#   DEIXIS_DEBIAN_MIRROR=URL scripts/docker-base.sh   # the mirror (default: this machine's apt source)
#   DEIXIS_BASE_IMAGE=NAME scripts/docker-base.sh     # another base name (default: the Dockerfile's)
#
# Needs root and debootstrap (installed with apt-get when missing) only when it has to build.
set -euo pipefail
cd "$(dirname "$0")/.."

base=${DEIXIS_BASE_IMAGE:-$(sed -n 's/^ARG BASE_IMAGE=//p' Dockerfile | head -1)}
[ -n "$base" ] || { echo "docker-base: no 'ARG BASE_IMAGE=' in Dockerfile" >&2; exit 1; }

if docker image inspect "$base" >/dev/null 2>&1; then
  echo "docker-base: $base is there"
  exit 0
fi
if timeout 120 docker pull -q "$base" >/dev/null 2>&1; then
  echo "docker-base: pulled $base"
  exit 0
fi
# a local image cannot carry the public digest: the stand-in takes the name alone (docker-build.sh passes it)
standin=${base%@*}
if [ "$(docker image inspect -f '{{index .Config.Labels "deixis.stand-in"}}' "$standin" 2>/dev/null)" = 1 ] \
   || { docker image inspect "$standin" >/dev/null 2>&1 && [ "$standin" != "$base" ]; }; then
  echo "docker-base: cannot pull $base; using the local $standin"
  exit 0
fi
echo "docker-base: cannot pull $base; building a stand-in from Debian bookworm as $standin"
base=$standin

mirror_from_apt() {
  # the first Debian (not security) URI of this machine's apt sources, deb822 or one-line form
  { grep -hE '^URIs:' /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '{print $2}'
    grep -hE '^deb ' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null | awk '{print $2}'
  } | grep -v -- '-security' | head -1
}
mirror=${DEIXIS_DEBIAN_MIRROR:-$(mirror_from_apt || true)}
mirror=${mirror:-http://deb.debian.org/debian}

if [ "$(id -u)" != 0 ]; then
  echo "docker-base: building the stand-in needs root (debootstrap); or pull $base on a machine that can" >&2
  exit 1
fi
if ! command -v debootstrap >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends debootstrap >/dev/null
fi

root=$(mktemp -d /tmp/deixis-base.XXXXXX)
trap 'rm -rf "$root"' EXIT
start=$(date +%s)
debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates bookworm "$root" "$mirror" \
  >"$root.log" 2>&1 || { tail -20 "$root.log" >&2; rm -f "$root.log"; exit 1; }
rm -f "$root.log"
ln -sf /usr/bin/python3 "$root/usr/local/bin/python"
# what a slim image leaves out: package caches, lists, docs, man pages, locales
rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/* "$root"/usr/share/doc/* \
       "$root"/usr/share/man/* "$root"/usr/share/info/* "$root"/var/log/*
find "$root/usr/share/locale" -mindepth 1 -maxdepth 1 ! -name 'locale.alias' -exec rm -rf {} + 2>/dev/null || true
tar -C "$root" -c . | docker import \
  -c 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
  -c 'ENV LANG=C.UTF-8' -c 'CMD ["python3"]' -c 'LABEL deixis.stand-in=1' \
  -m "deixis stand-in for $base (debootstrap bookworm)" - "$base" >/dev/null
echo "docker-base: built $base in $(( $(date +%s) - start )) s ($(docker image inspect -f '{{.Size}}' "$base" | awk '{printf "%.0f MB", $1/1e6}'))"
