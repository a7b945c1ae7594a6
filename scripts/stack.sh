#!/usr/bin/env bash
# Deploy deixis as a Docker Swarm stack, or remove it: compose.yaml's services across the swarm's nodes.
#
#   docker swarm init                                    # once, on the robot's host (the manager)
#   docker node update --label-add deixis.robot=true NODE   # the node with the robot: router and robot_sim go there
#   scripts/stack.sh deploy       # certificates (./certs), one secret per certificate and key, the stack
#   scripts/stack.sh rm           # the stack, then its secrets
#
# Settings (environment): DEIXIS_IMAGE (deixis:latest; on several nodes, an image every node can pull),
# DEIXIS_STACK (deixis), DEIXIS_ROUTER_PORT (7447, published on every node), DEIXIS_ROUTER_HOSTS (extra names or
# addresses the router's certificate must carry, comma-separated: a node's address that hosts outside the swarm
# dial), DEIXIS_CERTS (./certs). The certificates are made with the image's `deixis certs` (the CA kept if there),
# owned by whoever runs this; each becomes a content-named secret, so new certificates mean new secrets and a
# rolling update. The stack file is written by scripts/stack.py to build/stack.yaml.
set -euo pipefail
cd "$(dirname "$0")/.."
image=${DEIXIS_IMAGE:-deixis:latest}
stack=${DEIXIS_STACK:-deixis}
certs=${DEIXIS_CERTS:-$PWD/certs}
py=python3
[ -x .venv/bin/python ] && py=.venv/bin/python

deploy() {
  [ "$(docker info --format '{{.Swarm.LocalNodeState}}')" = active ] \
    || { echo "stack: this engine is not in a swarm (docker swarm init)" >&2; exit 2; }
  if ! docker node ls --filter node.label=deixis.robot=true -q | grep -q .; then
    echo "stack: no node is labelled deixis.robot=true (docker node update --label-add deixis.robot=true NODE)" >&2
    exit 2
  fi
  mkdir -p "$certs"
  docker run --rm --user "$(id -u):$(id -g)" --network none -v "$certs:/certs" "$image" \
    certs --out /certs --router-hosts "router,localhost,127.0.0.1${DEIXIS_ROUTER_HOSTS:+,$DEIXIS_ROUTER_HOSTS}" >/dev/null
  mkdir -p build
  DEIXIS_IMAGE=$image "$py" scripts/stack.py --certs "$certs" --out build/stack.yaml --stack "$stack" | while read -r name file; do
    docker secret inspect "$name" >/dev/null 2>&1 \
      || docker secret create --label "deixis.stack=$stack" "$name" "$file" >/dev/null
  done
  set +e
  DEIXIS_IMAGE=$image docker stack deploy --resolve-image never -c build/stack.yaml "$stack" 2>&1 \
    | grep -v -e 'detach' -e 'future release'
  status=${PIPESTATUS[0]}
  set -e
  [ "$status" = 0 ] || { echo "stack: docker stack deploy failed ($status)" >&2; exit "$status"; }
  echo "stack: $stack deployed ($(docker stack services -q "$stack" | wc -l) services); docker stack ps $stack"
}

remove() {
  docker stack rm "$stack" >/dev/null 2>&1 || true
  # secrets in use cannot go: wait for the stack's tasks to end first
  for _ in $(seq 120); do
    [ -z "$(docker ps -q --filter "label=com.docker.stack.namespace=$stack")" ] && break
    sleep 1
  done
  docker secret ls -q --filter "label=deixis.stack=$stack" | xargs -r docker secret rm >/dev/null || true
  echo "stack: $stack removed"
}

case "${1:-}" in
  deploy) deploy ;;
  rm) remove ;;
  *) echo "usage: scripts/stack.sh deploy|rm" >&2; exit 2 ;;
esac
