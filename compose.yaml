# deixis: every service in its own container, one Zenoh router between them, the Rerun web viewer on the host.
#   docker compose up        (Compose v2)  or  docker-compose up   (v1, Debian's): the live system, robot_sim in
#                            real time looping the congruent scenario; first `scripts/docker-build.sh` where the
#                            public base image or the PyTorch index cannot be reached (`build: .` otherwise)
#   open http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy
#   docker compose --profile experiment run --rm experiment     the paper's experiment, table + summary.json in ./out
#   docker compose down      stops everything (each container within its 10 s grace period)
#
# Secured by default (docs/secure-deploy.md): the one-shot `certs` container runs `deixis certs` into ./certs
# (a CA and a certificate per identity; an existing CA is kept, its key in ./certs/ca-private); the router
# listens on TLS only, admits only certificates of that CA and enforces the access policy; each service
# container gets only the CA certificate and its own certificate and key. From the host, `deixis status --secure
# --connect tcp/127.0.0.1:7447` (as the operator, from ./certs) joins the bus: the operator's key belongs to
# DEIXIS_HOST_UID:DEIXIS_HOST_GID (put `DEIXIS_HOST_UID=$(id -u)` and `DEIXIS_HOST_GID=$(id -g)` in .env; root
# when unset), so no sudo is needed.
#
# Hardened: every long-running container runs as the image's user deixis (uid 10001) with every capability
# dropped, no-new-privileges, a read-only root file system (a tmpfs at /tmp; fields' numba cache on a volume of
# its own), rotated logs (3 x 10 MB), and a healthcheck from its own liveliness and info (`deixis status
# --check NAME` as NAME; `docker ps` shows a hung service unhealthy). robot_sim, the real-time loop, weighs
# twice the others under CPU contention (cpu_shares) and reserves one CPU where a scheduler places it (Swarm).
# The same file deploys as a Docker Swarm stack: stack.yaml and docs/deploy.md.
#
# Host ports and the image are variables so that a second stack (the compose test tier) can sit beside the
# first: DEIXIS_IMAGE, DEIXIS_ROUTER_PORT (7447), DEIXIS_WEB_PORT (9090), DEIXIS_GRPC_PORT (9876). Every port is
# published on 127.0.0.1 only; DEIXIS_ROUTER_BIND=ADDRESS publishes the router's on another interface, for
# services on other machines (docs/deploy.md).
# Kept inside the subset Debian's docker-compose 1.29 accepts (no top-level `name:`, no `depends_on.required`).

version: "3.8"

x-logging: &logging
  driver: json-file
  options: {max-size: "10m", max-file: "3"}

x-image: &image
  image: ${DEIXIS_IMAGE:-deixis:latest}
  init: true                      # docker-init as PID 1: SIGTERM reaches Python, which closes its Zenoh session
  stop_grace_period: 10s          # six services closing at once on 2 shared cores take up to ~8 s
  logging: *logging
  cap_drop: [ALL]
  security_opt: ["no-new-privileges:true"]
  read_only: true
  tmpfs: ["/tmp:size=512m,mode=1777"]

x-service: &service
  <<: *image
  restart: unless-stopped         # a service that dies comes back and rejoins the router
  environment:
    DEIXIS_BUS_CONNECT: tcp/router:7447     # tls/router:7447 when secure
    DEIXIS_BUS_CONNECT_TIMEOUT_S: "30"
    DEIXIS_BUS_SECURE: "true"
    DEIXIS_BUS_CERTS_DIR: /certs
  depends_on:
    router:
      condition: service_healthy

# Each service's healthcheck: its token and its info answer, asked as itself (NAME replaced per service); slow
# and generous, so that a loaded machine's slow answer is not a failure (a check costs a Python start and a TLS
# session: ~1 s of CPU).
x-health: &health
  interval: 30s
  timeout: 45s
  retries: 3
  start_period: 180s

services:
  certs:
    <<: *image
    build: .
    restart: "no"
    user: "0:0"                   # gives each key its owner: the services' user, the host's operator
    cap_add: [CHOWN, DAC_OVERRIDE, FOWNER]
    network_mode: none
    command: ["certs", "--out", "/certs", "--router-hosts", "router,localhost,127.0.0.1", "--owner", "10001:10001",
              "--operator-owner", "${DEIXIS_HOST_UID:-0}:${DEIXIS_HOST_GID:-0}"]
    volumes:
      - ./certs:/certs

  router:
    <<: *image
    restart: unless-stopped
    command: ["router", "--secure", "--certs", "/certs", "--listen", "tcp/0.0.0.0:7447"]
    depends_on:
      certs:
        condition: service_completed_successfully
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/router.pem:/certs/router.pem:ro
      - ./certs/router.key:/certs/router.key:ro
    ports:
      - "${DEIXIS_ROUTER_BIND:-127.0.0.1}:${DEIXIS_ROUTER_PORT:-7447}:7447"   # host tools; other machines (docs/deploy.md)
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 7447), 10)"]
      interval: 3s
      timeout: 15s
      retries: 40
      start_period: 60s

  robot_sim:
    <<: *service
    # the first trial waits for the stages that answer frames (their liveliness), as under `deixis up`
    command: ["service", "robot_sim", "--clock", "realtime", "--scenario", "congruent", "--trials", "0",
              "--stages", "perception,features,gesture_nets,fields"]
    cpu_shares: 2048              # twice any other container's weight when the CPUs are contended
    deploy:
      resources:
        reservations: {cpus: "1.0"}
    healthcheck:
      <<: *health
      test: ["CMD", "deixis", "status", "--check", "robot_sim", "--identity", "robot_sim", "--connect",
             "tcp/router:7447", "--secure", "--certs", "/certs", "--timeout-s", "20"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/robot_sim.pem:/certs/robot_sim.pem:ro
      - ./certs/robot_sim.key:/certs/robot_sim.key:ro

  perception:
    <<: *service
    command: ["service", "perception"]
    healthcheck:
      <<: *health
      test: ["CMD", "deixis", "status", "--check", "perception", "--identity", "perception", "--connect",
             "tcp/router:7447", "--secure", "--certs", "/certs", "--timeout-s", "20"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/perception.pem:/certs/perception.pem:ro
      - ./certs/perception.key:/certs/perception.key:ro

  features:
    <<: *service
    command: ["service", "features"]
    healthcheck:
      <<: *health
      test: ["CMD", "deixis", "status", "--check", "features", "--identity", "features", "--connect",
             "tcp/router:7447", "--secure", "--certs", "/certs", "--timeout-s", "20"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/features.pem:/certs/features.pem:ro
      - ./certs/features.key:/certs/features.key:ro

  gesture_nets:
    <<: *service
    command: ["service", "gesture_nets"]
    healthcheck:
      <<: *health
      test: ["CMD", "deixis", "status", "--check", "gesture_nets", "--identity", "gesture_nets", "--connect",
             "tcp/router:7447", "--secure", "--certs", "/certs", "--timeout-s", "20"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/gesture_nets.pem:/certs/gesture_nets.pem:ro
      - ./certs/gesture_nets.key:/certs/gesture_nets.key:ro

  fields:
    <<: *service
    command: ["service", "fields"]
    healthcheck:
      <<: *health
      test: ["CMD", "deixis", "status", "--check", "fields", "--identity", "fields", "--connect",
             "tcp/router:7447", "--secure", "--certs", "/certs", "--timeout-s", "20"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/fields.pem:/certs/fields.pem:ro
      - ./certs/fields.key:/certs/fields.key:ro
      - numba-cache:/var/cache/deixis/numba   # numba loads its compiled step only from a writable cache

  viewer:
    <<: *service
    # The page's URL names the gRPC port the browser dials, so host and container ports are the same number.
    command: ["service", "viewer", "--grpc-port", "${DEIXIS_GRPC_PORT:-9876}", "--web-port", "${DEIXIS_WEB_PORT:-9090}",
              "--bind-ip", "0.0.0.0"]
    healthcheck:
      <<: *health
      test: ["CMD", "deixis", "status", "--check", "viewer", "--identity", "viewer", "--connect",
             "tcp/router:7447", "--secure", "--certs", "/certs", "--timeout-s", "20"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/viewer.pem:/certs/viewer.pem:ro
      - ./certs/viewer.key:/certs/viewer.key:ro
    ports:
      - "127.0.0.1:${DEIXIS_WEB_PORT:-9090}:${DEIXIS_WEB_PORT:-9090}"      # the web viewer page
      - "127.0.0.1:${DEIXIS_GRPC_PORT:-9876}:${DEIXIS_GRPC_PORT:-9876}"    # Rerun gRPC, which the page connects to

  # The paper's experiment instead of the live loop, self-contained: `deixis experiment` starts its own router
  # and services inside this one container on its loopback, in lock-step (deterministic for a seed), so it
  # needs nothing above. It runs as DEIXIS_HOST_UID:DEIXIS_HOST_GID, so ./out is yours; unset, as root with no
  # capabilities (Docker makes a missing ./out as root, which the image's user could not write).
  #   docker compose --profile experiment run --rm experiment                       10 trials per scenario
  #   docker compose --profile experiment run --rm experiment experiment --out /out --trials 1
  experiment:
    <<: *image
    profiles: ["experiment"]
    user: "${DEIXIS_HOST_UID:-0}:${DEIXIS_HOST_GID:-0}"
    command: ["experiment", "--out", "/out", "--trials", "10"]
    volumes:
      - ./out:/out

volumes:
  numba-cache: {}
