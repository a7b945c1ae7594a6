"""The secured bus's access policy: who may publish, subscribe, query and answer what, as Zenoh's ACL.

Why at the router: a client is whoever holds a certificate our CA signed, and the router knows each link's
certificate common name, so it can refuse a message before it reaches anyone. The policy is deny by default;
each identity gets only what its service does:
- publish (put) the topics its service class declares (`publishes`, dataflow.py) only: only fields may publish
  `attention/saccade` (move the eyes), only robot_sim and the camera service may publish camera frames;
- declare the subscribers its class declares (`subscribes`), its own info and params queryables, and its own
  liveliness tokens (alive, and ready once it answers);
- for one release, the same on each topic's deprecated key (proto's `Topic.alias`, the name it had while keys
  were named after their producer): a put there by the identity that may put the new key, the subscriber the
  runtime declares there beside the new one;
- hold its source token `source/<identity>/*` (who published a sample: sources.py; only X may say it is X) and
  watch every identity's source tokens (each stage follows one publisher per key);
- query nothing but its own info and liveliness tokens (its container's healthcheck, `deixis status --check`
  as itself), except that robot_sim asks every service's alive and ready tokens (its first trial waits for the
  stages that answer frames: WATCHES_STAGES). Only the operator queries the rest: `deixis status` (info,
  liveliness) and parameters. Zenoh's ACL sees a query's key, not its payload, so it cannot tell a parameter
  read from a set: queries on `*/params` (and every other query) are the operator's alone, and the operator
  publishes nothing.
Egress (what the router hands a link) is open for every known identity on the prefix: a link receives only what
it declared, and declaring is what ingress guards. Unknown common names match no subject and get nothing.
The ACL is read when the router starts.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import cache
from typing import Any

from deixis_proto import ACK, alive_key, info_key, params_key, ready_key

from .certs import OPERATOR, REPLAY
from .dataflow import Declares, alias_publishes, alias_subscribes, subscriber_suffixes
from .sources import SOURCE


@cache
def _declared(identity: str) -> Declares | None:
    """The service class registered under `identity` (its declared dataflow), or None for any other name.

    Why imported here, lazily: the declaration lives on the class, next to the code that opens the topics, so
    building a secured router's policy imports every service module once (seconds: torch, MuJoCo, Rerun)."""
    from .registry import load_service, service_names

    if identity not in service_names(include_optional=True):
        return None
    cls: Declares = load_service(identity)
    return cls


def _robot_sim_publishes() -> tuple[str, ...]:
    robot = _declared("robot_sim")
    return () if robot is None else (*(t.suffix for t in robot.publishes), *alias_publishes(robot))


# The identities that are tools, not services: `deixis replay` stands in for the robot as a whole (what a
# recording feeds the stages) and, with `--fast`, waits for each frame's acknowledgement; the operator reads all.
TOOL_PUBLISHES: dict[str, Callable[[], tuple[str, ...]]] = {REPLAY: _robot_sim_publishes}
TOOL_SUBSCRIBES: dict[str, tuple[str, ...]] = {REPLAY: (ACK.suffix, ACK.alias), OPERATOR: ("**",)}


def publishes(identity: str) -> tuple[str, ...]:
    """Key suffixes `identity` may put: the topics its service class declares (a tool's: TOOL_PUBLISHES), and
    their deprecated keys for one release."""
    if identity in TOOL_PUBLISHES:
        return TOOL_PUBLISHES[identity]()
    cls = _declared(identity)
    return () if cls is None else (*(t.suffix for t in cls.publishes), *alias_publishes(cls))


def subscribes(identity: str) -> tuple[str, ...]:
    """Key expressions (suffixes) `identity` may declare subscribers on: its class's `subscribes`, and the
    subscribers on their deprecated keys that the bus declares beside them for one release."""
    if identity in TOOL_SUBSCRIBES:
        return TOOL_SUBSCRIBES[identity]
    cls = _declared(identity)
    return () if cls is None else (*subscriber_suffixes(cls), *alias_subscribes(cls))

# Who asks for other services' alive and ready tokens: robot_sim, whose first trial waits for its `stages`.
WATCHES_STAGES = ("robot_sim",)

EGRESS_KINDS = (
    "put", "delete", "declare_subscriber", "query", "reply", "declare_queryable", "liveliness_token",
    "declare_liveliness_subscriber", "liveliness_query",
)


def _ingress(identity: str, prefix: str) -> dict[str, list[str]]:
    """Message kind -> the key expressions `identity` may send it on."""
    if identity == OPERATOR:
        return {
            "declare_subscriber": [f"{prefix}/**"],
            "query": [f"{prefix}/**"],
            "liveliness_query": [f"{prefix}/**"],
            "declare_liveliness_subscriber": [f"{prefix}/**"],
        }
    own_queryables = [info_key(identity, prefix), params_key(identity, prefix)]
    return {
        "put": [f"{prefix}/{s}" for s in publishes(identity)],
        "declare_subscriber": [f"{prefix}/{s}" for s in subscribes(identity)],
        "declare_queryable": own_queryables,
        "reply": own_queryables,
        "liveliness_token": [alive_key(identity, prefix), ready_key(identity, prefix),
                             f"{prefix}/{SOURCE}/{identity}/*"],
        "declare_liveliness_subscriber": [f"{prefix}/{SOURCE}/**"],
        # its own healthcheck (`deixis status --check NAME` as NAME): its tokens and its info, nothing else
        "query": [info_key(identity, prefix)],
        "liveliness_query": [alive_key(identity, prefix), ready_key(identity, prefix), f"{prefix}/{SOURCE}/**",
                             *((alive_key("*", prefix), ready_key("*", prefix)) if identity in WATCHES_STAGES else ())],
    }


def access_control(
    identities: Iterable[str], prefix: str = "deixis", grants: dict[str, dict[str, list[str]]] | None = None
) -> dict[str, Any]:
    """Zenoh's `access_control` block: deny by default, one subject per identity by certificate common name.

    `grants` adds ingress permissions (identity -> message kind -> key expressions), e.g. for a benchmark.
    """
    grants = grants or {}
    rules: list[dict[str, Any]] = [
        {"id": "egress", "permission": "allow", "flows": ["egress"], "messages": list(EGRESS_KINDS),
         "key_exprs": [f"{prefix}/**"]},
    ]
    subjects, policies = [], []
    names = list(dict.fromkeys([*identities, *grants, OPERATOR, REPLAY]))
    for name in names:
        subjects.append({"id": f"cn:{name}", "cert_common_names": [name]})
        ids = ["egress"]
        ingress = _ingress(name, prefix)
        for kind, keys in grants.get(name, {}).items():
            ingress[kind] = [*ingress.get(kind, []), *keys]
        for kind, keys in ingress.items():
            if keys:
                rule_id = f"{name}:{kind}"
                rules.append({"id": rule_id, "permission": "allow", "flows": ["ingress"], "messages": [kind],
                              "key_exprs": keys})
                ids.append(rule_id)
        policies.append({"id": f"policy:{name}", "rules": ids, "subjects": [f"cn:{name}"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def describe(identities: Iterable[str], prefix: str = "deixis") -> list[str]:
    """One line per identity and kind, what `deixis certs --policy` prints for a reviewer."""
    lines = []
    for name in dict.fromkeys([*identities, OPERATOR, REPLAY]):
        for kind, keys in _ingress(name, prefix).items():
            if keys:
                lines.append(f"{name:<13} {kind:<30} {', '.join(keys)}")
    return lines
