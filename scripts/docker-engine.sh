#!/usr/bin/env bash
# Have a Docker engine to talk to, and stop only the one this script started.
#
# Why: the compose test tier (and a developer on a bare Debian machine with no systemd) needs a running engine;
# where one runs already (Docker Desktop, a systemd docker.service, CI's own) it must be used and left alone.
#
#   scripts/docker-engine.sh start    # an engine answers -> exit 0; else, as root, install Debian's docker.io
#                                     # when dockerd is missing and start dockerd (pid in build/docker-engine/)
#                                     # exit 3 with the reason on stderr when no engine can run here
#   scripts/docker-engine.sh stop     # stop the dockerd that `start` started (nothing otherwise)
#   scripts/docker-engine.sh status   # 'running (started here, pid N)', 'running (not ours)' or 'not running'
set -euo pipefail
cd "$(dirname "$0")/.."

state=build/docker-engine
pidfile=$state/dockerd.pid
log=$state/dockerd.log

answers() { timeout 10 docker info >/dev/null 2>&1; }
ours() { [ -f "$pidfile" ] && kill -0 "$(cat "$pidfile")" 2>/dev/null; }

start() {
  if answers; then
    ours && echo "docker-engine: running (started here, pid $(cat "$pidfile"))" || echo "docker-engine: running"
    return 0
  fi
  if [ "$(id -u)" != 0 ]; then
    echo "docker-engine: no Docker engine answers and starting one needs root" >&2
    return 3
  fi
  if ! command -v dockerd >/dev/null 2>&1; then
    echo "docker-engine: installing Debian's docker.io"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        docker.io >/dev/null; } || { echo "docker-engine: cannot install docker.io" >&2; return 3; }
  fi
  if ! command -v docker >/dev/null 2>&1; then
    echo "docker-engine: dockerd is there but no docker CLI" >&2
    return 3
  fi
  mkdir -p "$state"
  # setsid: the daemon outlives the shell (and test process) that started it until `stop`
  setsid dockerd >"$log" 2>&1 < /dev/null &
  echo $! >"$pidfile"
  local deadline=$(( $(date +%s) + 60 ))
  until answers; do
    if ! ours; then
      echo "docker-engine: dockerd exited at start: $(tail -3 "$log" | tr '\n' ' ')" >&2
      rm -f "$pidfile"
      return 3
    fi
    if [ "$(date +%s)" -ge "$deadline" ]; then
      echo "docker-engine: dockerd did not answer within 60 s: $(tail -3 "$log" | tr '\n' ' ')" >&2
      stop
      return 3
    fi
    sleep 0.5
  done
  echo "docker-engine: started dockerd (pid $(cat "$pidfile"), log $log)"
}

stop() {
  if ! ours; then
    rm -f "$pidfile"
    return 0
  fi
  local pid deadline
  pid=$(cat "$pidfile")
  kill -TERM "$pid"
  deadline=$(( $(date +%s) + 30 ))
  while kill -0 "$pid" 2>/dev/null; do
    if [ "$(date +%s)" -ge "$deadline" ]; then
      echo "docker-engine: dockerd $pid did not stop in 30 s; killing it" >&2
      kill -KILL "$pid" 2>/dev/null || true
      break
    fi
    sleep 0.2
  done
  rm -f "$pidfile"
  echo "docker-engine: stopped dockerd (pid $pid)"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status)
    if ours; then echo "running (started here, pid $(cat "$pidfile"))"
    elif answers; then echo "running (not ours)"
    else echo "not running"; fi ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
