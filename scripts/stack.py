"""compose.yaml as a Docker Swarm stack file: the same services, images, commands, hardening and healthchecks.

Why generated, not a second file: `docker stack deploy` (Docker 20.10) refuses what compose needs (`profiles`,
`cpu_shares`, one-shot `depends_on` conditions) and ignores others (`restart`, `security_opt`, short `tmpfs`),
while Swarm wants what compose lacks: certificates as secrets, placement, a restart policy. Writing the stack
from compose.yaml keeps one description of the system. What changes:

- the one-shot `certs` container and the `experiment` profile are left out (scripts/stack.sh makes the
  certificates before deploying; the experiment is self-contained and runs anywhere);
- the viewer is left out: its page and Rerun's data port serve the bus without authentication, and a Swarm
  port is published on every interface of a node; watch from your own machine instead, a viewer joining the
  router over TLS as the `viewer` identity (docs/deploy.md);
- each identity's certificate and key are Swarm secrets (mode 0400, owned by the image's user), mounted in
  /run/secrets; the router and robot_sim are placed on the node labelled `deixis.robot=true` (the robot's
  host), every other service anywhere;
- `restart: unless-stopped` becomes a restart policy; /tmp a tmpfs mount; the router's port is published on
  the robot's node (host mode) and the router found by DNS (dnsrr), not through the routing mesh.

    python scripts/stack.py --certs certs --out build/stack.yaml    # prints "SECRET_NAME FILE" per secret
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
LEFT_OUT = ("certs", "experiment", "viewer")
ON_ROBOT = ("router", "robot_sim")  # the camera's real-time loop and the port other hosts dial
DROPPED_KEYS = ("build", "depends_on", "restart", "cpu_shares", "security_opt", "profiles", "network_mode", "tmpfs",
                "container_name")
SECRETS_DIR = "/run/secrets"
TMP_BYTES = 512 * 2**20


def expand(text: str, env: dict[str, str]) -> str:
    """compose's `${NAME:-default}` and `${NAME}` with this environment."""
    return re.sub(r"\$\{([A-Z_][A-Z0-9_]*)(?::-([^}]*))?\}", lambda m: env.get(m[1]) or (m[2] or ""), text)


def _secret(kind: str, identity: str, folder: Path, stack: str) -> tuple[str, str, Path]:
    """(the stack's key for it, the swarm's name: content-addressed, since a secret cannot change, its file)."""
    path = folder / f"{identity}.{kind}"
    if not path.is_file():
        raise SystemExit(f"stack: {path} missing (make the certificates first: scripts/stack.sh does)")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    return f"{identity}_{kind}", f"{stack}_{identity}_{kind}_{digest}", path


def stack_file(compose: dict, certs: Path, stack: str, router_port: int) -> tuple[dict, list[tuple[str, Path]]]:
    services, secrets, files = {}, {}, {}
    for name, svc in compose["services"].items():
        if name in LEFT_OUT:
            continue
        svc = {k: v for k, v in svc.items() if k not in DROPPED_KEYS}
        identity = name
        mounts = []
        for kind, target, mode in (("pem", "ca.pem", 0o444), ("pem", f"{identity}.pem", 0o444),
                                   ("key", f"{identity}.key", 0o400)):
            who = "ca" if target == "ca.pem" else identity
            key, swarm_name, path = _secret(kind, who, certs, stack)
            secrets[key] = {"external": True, "name": swarm_name}
            files[swarm_name] = path
            mounts.append({"source": key, "target": target, "uid": "10001", "gid": "10001", "mode": mode})
        svc["secrets"] = mounts
        volumes = [v for v in svc.get("volumes", []) if not (isinstance(v, str) and "/certs" in v)]
        svc["volumes"] = [*volumes, {"type": "tmpfs", "target": "/tmp", "tmpfs": {"size": TMP_BYTES}}]
        svc["command"] = [SECRETS_DIR if a == "/certs" else a for a in svc["command"]]
        if "healthcheck" in svc:
            test = svc["healthcheck"]["test"]
            svc["healthcheck"] = {**svc["healthcheck"], "test": [SECRETS_DIR if a == "/certs" else a for a in test]}
        if "environment" in svc:
            svc["environment"] = {**svc["environment"], "DEIXIS_BUS_CERTS_DIR": SECRETS_DIR}
        deploy = dict(svc.get("deploy", {}))
        deploy["restart_policy"] = {"condition": "any", "delay": "2s"}
        if name in ON_ROBOT:
            deploy["placement"] = {"constraints": ["node.labels.deixis.robot == true"]}
        svc["deploy"] = deploy
        if name == "router":
            # on the robot's node itself (host mode), found by name through DNS (dnsrr): neither needs the
            # routing mesh's virtual IPs, which need the kernel's IPVS (absent on some hosts, this sandbox's too)
            svc["ports"] = [{"target": 7447, "published": router_port, "protocol": "tcp", "mode": "host"}]
            deploy["endpoint_mode"] = "dnsrr"
        services[name] = svc
    used = {v.split(":", 1)[0] for s in services.values() for v in s["volumes"] if isinstance(v, str)}
    doc = {"version": compose["version"], "services": services, "secrets": secrets,
           "volumes": {k: v for k, v in compose.get("volumes", {}).items() if k in used}}
    return doc, sorted(files.items())


class _NoAliases(yaml.SafeDumper):
    """Each service written out in full (compose's anchors are shared objects once loaded)."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--certs", default="certs", help="folder of `deixis certs` (ca.pem, NAME.pem, NAME.key)")
    ap.add_argument("--out", default="build/stack.yaml", help="stack file to write")
    ap.add_argument("--stack", default=os.environ.get("DEIXIS_STACK", "deixis"), help="stack name")
    ap.add_argument("--router-port", type=int, default=int(os.environ.get("DEIXIS_ROUTER_PORT", "7447")),
                    help="the router's port, published on every node of the swarm")
    args = ap.parse_args(argv)
    compose = yaml.safe_load(expand((ROOT / "compose.yaml").read_text(), dict(os.environ)))
    doc, files = stack_file(compose, Path(args.certs), args.stack, args.router_port)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("# Written by scripts/stack.py from compose.yaml; deploy with scripts/stack.sh.\n"
                   + yaml.dump(doc, Dumper=_NoAliases, sort_keys=False))
    sys.stdout.write("".join(f"{name} {path}\n" for name, path in files))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
