"""The compose tier: build the image, `docker compose up` the whole system, judge it from the host.

Why: compose.yaml is the first way a user runs deixis, and only running it shows that the image builds, that
every service starts in its own container and finds the router, and that the restart policy and the stop grace
period do what the file says. The judge is a plain Zenoh client on the host (bus_probe.py: zenoh + msgpack,
nothing of the project), the way a user's own tool would see the system.

Run: `scripts/test.sh -m compose` (deselected otherwise, see conftest.py). It starts a Docker engine when none
answers and it may (root; scripts/docker-engine.sh, which installs Debian's docker.io if needed), builds with
scripts/docker-build.sh (the build cache is kept between runs), runs the stack under its own project name and
host ports beside anything else, and removes its containers, network and image tag, then stops the engine it
started. Where no engine can run, every test skips and says why.

Settings: DEIXIS_COMPOSE=v1|v2 picks `docker-compose` or `docker compose` (default: v2 when present);
DEIXIS_COMPOSE_TRIALS (default 1) trials per scenario in the experiment profile's run; figures of each run
are written to build/compose-tier/timings.json.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.compose

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "compose.yaml"
PROBE = Path(__file__).with_name("bus_probe.py")
IMAGE = "deixis:compose-test"
LIVE = {"router", "robot_sim", "perception", "features", "gesture_nets", "fields", "viewer"}
TIMINGS = ROOT / "build" / "compose-tier" / "timings.json"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _grace_s() -> float:
    spec = yaml.safe_load(COMPOSE.read_text())["services"]["fields"]
    m = re.fullmatch(r"(\d+(?:\.\d+)?)s", str(spec["stop_grace_period"]))
    assert m, spec["stop_grace_period"]
    return float(m.group(1))


def _run(cmd: list[str], timeout: float, env: dict | None = None, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
    if check and r.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} -> {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r


def _record(**figures: float) -> None:
    TIMINGS.parent.mkdir(parents=True, exist_ok=True)
    old = json.loads(TIMINGS.read_text()) if TIMINGS.exists() else {}
    old.update({k: round(v, 1) if isinstance(v, float) else v for k, v in figures.items()})
    TIMINGS.write_text(json.dumps(old, indent=2) + "\n")


def _compose_cli() -> list[str] | None:
    choice = os.environ.get("DEIXIS_COMPOSE", "")
    candidates = {"v2": [["docker", "compose"]], "v1": [["docker-compose"]]}.get(
        choice, [["docker", "compose"], ["docker-compose"]])
    for cli in candidates:
        try:
            if subprocess.run([*cli, "version"], capture_output=True, timeout=30).returncode == 0:
                return cli
        except (OSError, subprocess.TimeoutExpired):
            continue
    return None


def _probe(stack: Stack, timeout_s: float, want: str = "frames,pointing,saccades", min_saccades: int = 1,
           plain: bool = False, min_s: float = 0.0) -> dict:
    """The plain client's verdict; as the operator over mTLS, or (`plain`) over TCP with no certificate."""
    how = ["--connect", stack.endpoint.replace("tls/", "tcp/")] if plain else stack.probe_args
    r = subprocess.run([sys.executable, str(PROBE), *how, "--timeout-s", str(timeout_s),
                        "--want", want, "--min-saccades", str(min_saccades), "--min-s", str(min_s)],
                       capture_output=True, text=True, timeout=timeout_s + 30)
    return json.loads(r.stdout.strip().splitlines()[-1])


def _containers(project: str, all_: bool = False) -> list[dict]:
    ids = _run(["docker", "ps", "-q", *(["-a"] if all_ else []), "--filter",
                f"label=com.docker.compose.project={project}"], 30).stdout.split()
    if not ids:
        return []
    return json.loads(_run(["docker", "inspect", *ids], 30).stdout)


class Stack:
    """One compose project: its CLI, name, directory (./out lands there), host ports and environment."""

    def __init__(self, cli: list[str], directory: Path) -> None:
        self.cli, self.dir = cli, directory
        self.project = f"deixis-test-{os.getpid()}"
        self.router_port, self.web_port, self.grpc_port = free_port(), free_port(), free_port()
        self.env = dict(os.environ, DEIXIS_IMAGE=IMAGE, DEIXIS_ROUTER_PORT=str(self.router_port),
                        DEIXIS_WEB_PORT=str(self.web_port), DEIXIS_GRPC_PORT=str(self.grpc_port))
        # secured (compose.yaml's default): TLS, and a certificate of the stack's CA, as the operator
        self.endpoint = f"tls/127.0.0.1:{self.router_port}"
        self.probe_args = ["--connect", self.endpoint, "--certs", str(directory / "certs"), "--identity", "operator"]
        self.up_probe: dict = {}
        self.up_t = 0.0

    def compose(self, *args: str, timeout: float = 300, check: bool = True) -> subprocess.CompletedProcess:
        cmd = [*self.cli, "-f", str(COMPOSE), "--project-directory", str(self.dir), "-p", self.project, *args]
        return _run(cmd, timeout, env=self.env, check=check)


@pytest.fixture(scope="module")
def engine():
    before = _run([str(ROOT / "scripts/docker-engine.sh"), "status"], 30, check=False).stdout.strip()
    r = _run([str(ROOT / "scripts/docker-engine.sh"), "start"], 300, check=False)
    if r.returncode != 0:
        pytest.skip(f"no Docker engine can run here: {r.stderr.strip() or r.stdout.strip()}")
    yield
    if before != "running (not ours)":
        _run([str(ROOT / "scripts/docker-engine.sh"), "stop"], 60, check=False)


@pytest.fixture(scope="module")
def image(engine):
    t0 = time.monotonic()
    r = _run([str(ROOT / "scripts/docker-build.sh")], 1800, env=dict(os.environ, DEIXIS_IMAGE=IMAGE), check=False)
    if r.returncode != 0:
        pytest.fail(f"scripts/docker-build.sh -> {r.returncode}\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}")
    size = int(_run(["docker", "image", "inspect", "-f", "{{.Size}}", IMAGE], 30).stdout)
    _record(build_s=time.monotonic() - t0, image_mb=size / 1e6)
    yield IMAGE
    # the tag only: its layers stay as the build cache of the next run (scripts/docker-build.sh reuses them)
    _run(["docker", "rmi", "--no-prune", IMAGE], 60, check=False)


@pytest.fixture(scope="module")
def stack(image, tmp_path_factory):
    cli = _compose_cli()
    if cli is None:
        pytest.skip("neither `docker compose` (v2) nor `docker-compose` (v1) runs here")
    s = Stack(cli, tmp_path_factory.mktemp("compose"))
    try:
        probe = subprocess.Popen([sys.executable, str(PROBE), *s.probe_args, "--timeout-s", "300"],
                                 stdout=subprocess.PIPE, text=True)
        t0 = time.time()
        s.compose("up", "-d", timeout=300)
        s.up_t = time.time() - t0
        out, _ = probe.communicate(timeout=330)
        s.up_probe = json.loads(out.strip().splitlines()[-1])
        if s.up_probe["saccades"]:
            _record(compose_cli=" ".join(cli), up_s=s.up_t,
                    up_to_first_frame_s=s.up_probe["streams"]["frames"]["first_t"] - t0,
                    up_to_first_saccade_s=s.up_probe["saccades"][0]["t"] - t0)
        yield s
    finally:
        s.compose("--profile", "experiment", "down", "-v", "--remove-orphans", "-t", "10", timeout=120, check=False)


def test_every_service_runs_in_its_own_container(stack):
    running = [c for c in _containers(stack.project) if c["State"]["Running"]]
    services = sorted(c["Config"]["Labels"]["com.docker.compose.service"] for c in running)
    assert sorted(LIVE) == services, services
    assert all(c["Config"]["Image"] == IMAGE for c in running)


def _wait_healthy(ids: list[str], timeout_s: float) -> dict[str, str]:
    """Each container's health status once all are healthy, or as they stand at the deadline."""
    deadline = time.monotonic() + timeout_s
    while True:
        states = {c["Name"]: (c["State"].get("Health") or {}).get("Status", "none")
                  for c in json.loads(_run(["docker", "inspect", *ids], 30).stdout)}
        if all(v == "healthy" for v in states.values()) or time.monotonic() > deadline:
            return states
        time.sleep(2)


def test_every_container_is_hardened_and_healthy(stack):
    """Non-root, no capabilities, no new privileges, a read-only root, rotated logs, a healthcheck that passes
    (each service's token and info, asked as itself), and robot_sim weighted above the rest."""
    running = {c["Config"]["Labels"]["com.docker.compose.service"]: c for c in _containers(stack.project)}
    for name, c in running.items():
        host = c["HostConfig"]
        assert c["Config"]["User"] == "10001:10001", (name, c["Config"]["User"])
        assert host["ReadonlyRootfs"] and host["CapDrop"] == ["ALL"], name
        assert "no-new-privileges:true" in host["SecurityOpt"], name
        assert host["LogConfig"]["Type"] == "json-file" and host["LogConfig"]["Config"]["max-size"] == "10m", name
        assert c["Config"].get("Healthcheck", {}).get("Test"), name
    assert running["robot_sim"]["HostConfig"]["CpuShares"] == 2048
    states = _wait_healthy([c["Id"] for c in running.values()], 400)
    assert set(states.values()) == {"healthy"}, states


def test_frames_pointing_and_saccades_reach_a_plain_client(stack):
    p = stack.up_probe
    assert p["imported_project"] == [], "the probe must judge from the wire alone"
    assert p["bad"] == []
    assert p["complete"], json.dumps(p, indent=1)[:3000]
    assert p["streams"]["frames"]["count"] > 0 and p["gestures"]["count"] > 0 and p["saccades"]


def test_robot_sim_loops_in_real_time(stack):
    """Frames flow, never faster than the camera's 30 fps, and saccades of more than one trial: the scenario
    loops. How near real time the camera stays is a figure, not asserted here (`deixis bench live`): under CPU
    contention from outside the containers (a loaded CI host) robot_sim's real-time loop sheds frames (7 fps at a
    load of 26 on 2 cores), which the fields' per-frame steps absorb."""
    p = _probe(stack, 120, want="frames,saccades", min_saccades=3, min_s=5)
    assert p["complete"], json.dumps(p, indent=1)[:3000]
    frames = p["streams"]["frames"]
    span = frames["last_t"] - frames["first_t"]
    assert span > 4.0
    assert 2 <= (frames["count"] - 1) / span <= 40
    assert len({s["trial"] for s in p["saccades"]}) >= 2, p["saccades"]


def test_a_client_without_a_certificate_gets_nothing(stack):
    """Secured by default: plain TCP with no certificate is refused by the TLS-only router."""
    p = _probe(stack, 8, want="frames", plain=True)
    assert not p["complete"] and p["streams"]["frames"]["count"] == 0, p


def test_viewer_page_is_served_on_localhost(stack):
    deadline = time.monotonic() + 60
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{stack.web_port}/", timeout=5) as r:
                body = r.read(200_000).decode(errors="replace")
                assert r.status == 200
                break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(1)
    assert "<html" in body.lower() or "<!doctype" in body.lower()


def test_a_killed_service_comes_back(stack):
    """The fields container's process killed (a crash, not `docker stop`): the restart policy brings it back,
    and saccades flow again (it rejoined the router and got frames)."""
    fields = next(c for c in _containers(stack.project) if c["Config"]["Labels"]["com.docker.compose.service"]
                  == "fields")
    restarts = fields["RestartCount"]
    os.kill(fields["State"]["Pid"], signal.SIGKILL)
    t0 = time.time()
    deadline = time.monotonic() + 60
    while True:
        now = json.loads(_run(["docker", "inspect", fields["Id"]], 30).stdout)[0]
        if now["RestartCount"] > restarts and now["State"]["Running"]:
            break
        assert time.monotonic() < deadline, f"fields not restarted within 60 s: {now['State']}"
        time.sleep(0.5)
    p = _probe(stack, 120, want="saccades")
    assert p["complete"], json.dumps(p, indent=1)[:3000]
    _record(restart_to_saccade_s=p["saccades"][0]["t"] - t0)


def test_down_stops_everything_within_the_grace_period(stack):
    grace = _grace_s()
    events = subprocess.Popen(["docker", "events", "--filter", f"label=com.docker.compose.project={stack.project}",
                               "--filter", "event=die", "--format", "{{json .}}"],
                              stdout=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        stack.compose("down", "-v", "--remove-orphans", timeout=120)
        took = time.monotonic() - t0
    finally:
        time.sleep(0.5)  # let the last die event reach the stream before it is closed
        events.send_signal(signal.SIGINT)
        out, _ = events.communicate(timeout=30)
    _record(down_s=took)
    died = [json.loads(line) for line in out.splitlines() if line.strip()]
    codes = {e["Actor"]["Attributes"]["name"]: e["Actor"]["Attributes"].get("exitCode") for e in died}
    assert len(codes) == len(LIVE), codes
    # 137: SIGKILLed when the grace period ran out; 0 or 143 mean the service stopped on SIGTERM
    assert all(c in ("0", "143") for c in codes.values()), codes
    assert _containers(stack.project, all_=True) == []
    assert took < grace + 10, f"down took {took:.1f} s (grace {grace} s)"


def test_experiment_profile_writes_the_table_and_summary(stack):
    trials = os.environ.get("DEIXIS_COMPOSE_TRIALS", "1")
    t0 = time.monotonic()
    r = stack.compose("--profile", "experiment", "run", "--rm", "-T", "experiment",
                      "experiment", "--out", "/out", "--trials", trials, timeout=900)
    _record(experiment_s=time.monotonic() - t0, experiment_trials=int(trials))
    assert "order congruent < object < incongruent: True" in r.stdout, r.stdout[-3000:]
    summary = json.loads((stack.dir / "out" / "summary.json").read_text())
    assert summary["order_congruent_object_incongruent"] is True
    assert [s["scenario"] for s in summary["scenarios"]] == ["object", "congruent", "incongruent"]
    assert summary["noise_method"] == "convolved"  # from the fields container's info


# ---------------------------------------------------------------- the same system as a Docker Swarm stack

@pytest.fixture(scope="module")
def swarm(image, tmp_path_factory):
    """scripts/stack.sh deploy on a single-node swarm (initialised here when the engine is in none, and left
    after), the node labelled as the robot's; removed with its secrets afterwards."""
    state = _run(["docker", "info", "--format", "{{.Swarm.LocalNodeState}}"], 30).stdout.strip()
    made = state != "active"
    if made:
        r = _run(["docker", "swarm", "init", "--advertise-addr", "127.0.0.1"], 120, check=False)
        if r.returncode != 0:
            pytest.skip(f"no swarm can be initialised here: {r.stderr.strip()}")
    node = _run(["docker", "info", "--format", "{{.Swarm.NodeID}}"], 30).stdout.strip()
    _run(["docker", "node", "update", "--label-add", "deixis.robot=true", node], 60)
    folder = tmp_path_factory.mktemp("stack")
    port = free_port()
    env = dict(os.environ, DEIXIS_IMAGE=image, DEIXIS_STACK=f"deixis-stack-{os.getpid()}",  # not compose's name
               DEIXIS_ROUTER_PORT=str(port), DEIXIS_CERTS=str(folder / "certs"))
    try:
        t0 = time.monotonic()
        _run([str(ROOT / "scripts/stack.sh"), "deploy"], 600, env=env)
        yield {"env": env, "endpoint": f"tls/127.0.0.1:{port}", "certs": folder / "certs", "t0": t0}
    finally:
        _run([str(ROOT / "scripts/stack.sh"), "rm"], 300, env=env, check=False)
        _run(["docker", "node", "update", "--label-rm", "deixis.robot", node], 60, check=False)
        if made:
            _run(["docker", "swarm", "leave", "--force"], 120, check=False)


def test_the_swarm_stack_runs_the_pipeline(swarm):
    args = ["--connect", swarm["endpoint"], "--certs", str(swarm["certs"]), "--identity", "operator"]
    r = subprocess.run([sys.executable, str(PROBE), *args, "--timeout-s", "400", "--want",
                        "frames,pointing,saccades"], capture_output=True, text=True, timeout=430)
    p = json.loads(r.stdout.strip().splitlines()[-1])
    assert p["complete"] and p["imported_project"] == [], json.dumps(p, indent=1)[:3000]
    _record(stack_deploy_to_first_saccade_s=time.monotonic() - swarm["t0"])


def test_the_stack_s_services_use_secrets_placement_and_the_hardening(swarm):
    stack = swarm["env"]["DEIXIS_STACK"]
    ids = _run(["docker", "stack", "services", "-q", stack], 30).stdout.split()
    specs = {s["Spec"]["Name"].removeprefix(f"{stack}_"): s["Spec"]
             for s in json.loads(_run(["docker", "service", "inspect", *ids], 30).stdout)}
    assert set(specs) == LIVE - {"viewer"}, sorted(specs)
    for name, spec in specs.items():
        c = spec["TaskTemplate"]["ContainerSpec"]
        assert c["ReadOnly"] and c["CapabilityDrop"] == ["ALL"], name
        assert {s["File"]["Name"] for s in c["Secrets"]} == {"ca.pem", f"{name}.pem", f"{name}.key"}, name
        assert c["Healthcheck"]["Test"], name
        placed = spec["TaskTemplate"].get("Placement", {}).get("Constraints", [])
        assert placed == (["node.labels.deixis.robot == true"] if name in ("router", "robot_sim") else []), name
    assert specs["robot_sim"]["TaskTemplate"]["Resources"]["Reservations"]["NanoCPUs"] == 10**9
    tasks = _run(["docker", "ps", "-q", "--filter", f"label=com.docker.stack.namespace={stack}"], 30).stdout.split()
    users = {c["Name"]: c["Config"]["User"] for c in json.loads(_run(["docker", "inspect", *tasks], 30).stdout)}
    assert set(users.values()) == {"10001:10001"}, users  # the image's user: the stack sets none of its own
    states = _wait_healthy(tasks, 400)
    assert set(states.values()) == {"healthy"}, states
