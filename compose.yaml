# deixis: every service in its own container, one Zenoh router between them, the Rerun web viewer on the host.
#   docker compose up        (Compose v2)  or  docker-compose up   (v1, Debian's): the live system, robot_sim in
#                            real time looping the congruent scenario; first `scripts/docker-build.sh` where the
#                            public base image or the PyTorch index cannot be reached (`build: .` otherwise)
#   open http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy
#   docker compose --profile experiment run --rm experiment     the paper's experiment, table + summary.json in ./out
#   docker compose down      stops everything (each container within its 5 s grace period)
# Host ports and the image are variables so that a second stack (the compose test tier) can sit beside the
# first: DEIXIS_IMAGE, DEIXIS_ROUTER_PORT (7447), DEIXIS_WEB_PORT (9090), DEIXIS_GRPC_PORT (9876). Every port is
# published on 127.0.0.1 only.
# The secured profile (TLS + access control, `deixis certs`) is not wired in yet: docs/deploy.md says how.
# Kept inside the subset Debian's docker-compose 1.29 accepts (no top-level `name:`, no `depends_on.required`).

version: "3.8"

x-image: &image
  image: ${DEIXIS_IMAGE:-deixis:latest}
  init: true                      # docker-init as PID 1: SIGTERM reaches Python, which closes its Zenoh session
  stop_grace_period: 5s

x-service: &service
  <<: *image
  restart: unless-stopped         # a service that dies comes back and rejoins the router
  environment:
    DEIXIS_BUS_CONNECT: tcp/router:7447
    DEIXIS_BUS_CONNECT_TIMEOUT_S: "30"
  depends_on:
    router:
      condition: service_healthy

services:
  router:
    <<: *image
    build: .
    restart: unless-stopped
    command: ["router", "--listen", "tcp/0.0.0.0:7447"]
    ports:
      - "127.0.0.1:${DEIXIS_ROUTER_PORT:-7447}:7447"   # host tools (`deixis status`, a plain Zenoh client) join here
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 7447), 1)"]
      interval: 2s
      timeout: 2s
      retries: 15

  robot_sim:
    <<: *service
    command: ["service", "robot_sim", "--clock", "realtime", "--scenario", "congruent", "--trials", "0"]

  perception:
    <<: *service
    command: ["service", "perception"]

  features:
    <<: *service
    command: ["service", "features"]

  gesture_nets:
    <<: *service
    command: ["service", "gesture_nets"]

  fields:
    <<: *service
    command: ["service", "fields"]

  viewer:
    <<: *service
    command: ["service", "viewer", "--grpc-port", "9876", "--web-port", "9090", "--bind-ip", "0.0.0.0"]
    ports:
      - "127.0.0.1:${DEIXIS_WEB_PORT:-9090}:9090"      # the web viewer page
      - "127.0.0.1:${DEIXIS_GRPC_PORT:-9876}:9876"     # Rerun gRPC, which the page connects to

  # The paper's experiment instead of the live loop, self-contained: `deixis experiment` starts its own router
  # and services inside this one container, in lock-step (deterministic for a seed), so it needs nothing above.
  #   docker compose --profile experiment run --rm experiment                       10 trials per scenario
  #   docker compose --profile experiment run --rm experiment experiment --out /out --trials 1
  experiment:
    <<: *image
    profiles: ["experiment"]
    command: ["experiment", "--out", "/out", "--trials", "10"]
    volumes:
      - ./out:/out
