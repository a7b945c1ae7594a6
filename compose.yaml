# deixis: every service in its own container, one Zenoh router between them, the Rerun web viewer on the host.
#   docker compose up                       live: robot_sim in real time, looping the congruent scenario
#   open http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy
# Validate without an engine: docker-compose -f compose.yaml config -q

version: "3.8"

x-service: &service
  image: deixis:latest
  init: true                      # so SIGTERM reaches Python and the session closes cleanly
  stop_grace_period: 5s
  restart: unless-stopped
  environment: &env
    DEIXIS_BUS_CONNECT: tcp/router:7447
    DEIXIS_BUS_CONNECT_TIMEOUT_S: "30"
    MUJOCO_GL: egl
  depends_on:
    router:
      condition: service_healthy

services:
  router:
    build: .
    image: deixis:latest
    init: true
    stop_grace_period: 5s
    command: ["router", "--listen", "tcp/0.0.0.0:7447"]
    ports:
      - "127.0.0.1:7447:7447"     # optional: lets host tools (`deixis status`) join the bus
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
      - "127.0.0.1:9090:9090"     # the web viewer page
      - "127.0.0.1:9876:9876"     # Rerun gRPC, which the page connects to

  # The paper's experiment instead of the live loop: docker compose --profile experiment run experiment
  experiment:
    <<: *service
    profiles: ["experiment"]
    restart: "no"
    command: ["experiment", "--out", "/out"]
    volumes:
      - ./out:/out
