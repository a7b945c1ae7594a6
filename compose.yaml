# deixis: every service in its own container, one Zenoh router between them, the Rerun web viewer on the host.
#   docker compose up        (Compose v2)  or  docker-compose up   (v1, Debian's): the live system, robot_sim in
#                            real time looping the congruent scenario; first `scripts/docker-build.sh` where the
#                            public base image or the PyTorch index cannot be reached (`build: .` otherwise)
#   open http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy
#   docker compose --profile experiment run --rm experiment     the paper's experiment, table + summary.json in ./out
#   docker compose down      stops everything (each container within its 10 s grace period)
#
# Secured by default (docs/secure-deploy.md): the one-shot `certs` container runs `deixis certs` into ./certs
# (a CA and a certificate per identity; an existing CA is kept); the router listens on TLS only, admits only
# certificates of that CA and enforces the access policy; each service container gets only the CA certificate
# and its own certificate and key. From the host, `deixis status --secure --connect tcp/127.0.0.1:7447` (as the
# operator, from ./certs) joins the bus.
#
# Host ports and the image are variables so that a second stack (the compose test tier) can sit beside the
# first: DEIXIS_IMAGE, DEIXIS_ROUTER_PORT (7447), DEIXIS_WEB_PORT (9090), DEIXIS_GRPC_PORT (9876). Every port is
# published on 127.0.0.1 only; DEIXIS_ROUTER_BIND=ADDRESS publishes the router's on another interface, for
# services on other machines (docs/deploy.md).
# Kept inside the subset Debian's docker-compose 1.29 accepts (no top-level `name:`, no `depends_on.required`).

version: "3.8"

x-image: &image
  image: ${DEIXIS_IMAGE:-deixis:latest}
  init: true                      # docker-init as PID 1: SIGTERM reaches Python, which closes its Zenoh session
  stop_grace_period: 10s          # six services closing at once on 2 shared cores take up to ~8 s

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

services:
  certs:
    <<: *image
    build: .
    restart: "no"
    command: ["certs", "--out", "/certs", "--router-hosts", "router,localhost,127.0.0.1"]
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
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 7447), 1)"]
      interval: 2s
      timeout: 2s
      retries: 15

  robot_sim:
    <<: *service
    command: ["service", "robot_sim", "--clock", "realtime", "--scenario", "congruent", "--trials", "0"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/robot_sim.pem:/certs/robot_sim.pem:ro
      - ./certs/robot_sim.key:/certs/robot_sim.key:ro

  perception:
    <<: *service
    command: ["service", "perception"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/perception.pem:/certs/perception.pem:ro
      - ./certs/perception.key:/certs/perception.key:ro

  features:
    <<: *service
    command: ["service", "features"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/features.pem:/certs/features.pem:ro
      - ./certs/features.key:/certs/features.key:ro

  gesture_nets:
    <<: *service
    command: ["service", "gesture_nets"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/gesture_nets.pem:/certs/gesture_nets.pem:ro
      - ./certs/gesture_nets.key:/certs/gesture_nets.key:ro

  fields:
    <<: *service
    command: ["service", "fields"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/fields.pem:/certs/fields.pem:ro
      - ./certs/fields.key:/certs/fields.key:ro

  viewer:
    <<: *service
    # The page's URL names the gRPC port the browser dials, so host and container ports are the same number.
    command: ["service", "viewer", "--grpc-port", "${DEIXIS_GRPC_PORT:-9876}", "--web-port", "${DEIXIS_WEB_PORT:-9090}",
              "--bind-ip", "0.0.0.0"]
    volumes:
      - ./certs/ca.pem:/certs/ca.pem:ro
      - ./certs/viewer.pem:/certs/viewer.pem:ro
      - ./certs/viewer.key:/certs/viewer.key:ro
    ports:
      - "127.0.0.1:${DEIXIS_WEB_PORT:-9090}:${DEIXIS_WEB_PORT:-9090}"      # the web viewer page
      - "127.0.0.1:${DEIXIS_GRPC_PORT:-9876}:${DEIXIS_GRPC_PORT:-9876}"    # Rerun gRPC, which the page connects to

  # The paper's experiment instead of the live loop, self-contained: `deixis experiment` starts its own router
  # and services inside this one container on its loopback, in lock-step (deterministic for a seed), so it
  # needs nothing above.
  #   docker compose --profile experiment run --rm experiment                       10 trials per scenario
  #   docker compose --profile experiment run --rm experiment experiment --out /out --trials 1
  experiment:
    <<: *image
    profiles: ["experiment"]
    command: ["experiment", "--out", "/out", "--trials", "10"]
    volumes:
      - ./out:/out
