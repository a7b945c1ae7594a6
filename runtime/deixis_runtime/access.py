"""The secured bus's access policy: who may publish, subscribe, query and answer what, as Zenoh's ACL.

Why at the router: a client is whoever holds a certificate our CA signed, and the router knows each link's
certificate common name, so it can refuse a message before it reaches anyone. The policy is deny by default;
each identity gets only what its service does:
- publish (put) its own topics only: only fields may publish `fields/saccade` (move the eyes), only robot_sim
  and the camera service may publish camera frames;
- declare the subscribers it needs (listed here, beside the service code: a service that reads a new topic
  needs a line in SUBSCRIBES), its own info and params queryables, and its own liveliness tokens (alive, and
  ready once it answers);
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

from collections.abc import Iterable
from typing import Any

from deixis_proto import TOPICS, alive_key, info_key, params_key, ready_key

from .certs import OPERATOR, REPLAY
from .sources import SOURCE

# Who publishes what beyond each Topic's own publisher (a service that stands in for another): the camera
# service for robot_sim's camera, `deixis replay` for the robot as a whole (what a recording feeds the stages).
EXTRA_PUBLISHES: dict[str, tuple[str, ...]] = {
    "camera": ("robot_sim/camera/left",),
    REPLAY: tuple(t.suffix for t in TOPICS.values() if t.publisher == "robot_sim"),
}

# What each service subscribes to (key suffixes under the prefix; wildcards as the service declares them).
SUBSCRIBES: dict[str, tuple[str, ...]] = {
    "robot_sim": ("fields/*", "perception/objects"),
    "perception": ("robot_sim/camera/left",),
    "features": ("robot_sim/camera/left",),
    "gesture_nets": ("features/edges", "features/flow"),
    "fields": ("perception/objects", "gesture_nets/pointing", "robot_sim/gaze"),
    "viewer": ("**",),
    "camera": (),
    REPLAY: ("fields/ack",),  # `--fast` waits for each frame's acknowledgement
    OPERATOR: ("**",),
}

# Who asks for other services' alive and ready tokens: robot_sim, whose first trial waits for its `stages`.
WATCHES_STAGES = ("robot_sim",)

EGRESS_KINDS = (
    "put", "delete", "declare_subscriber", "query", "reply", "declare_queryable", "liveliness_token",
    "declare_liveliness_subscriber", "liveliness_query",
)


def publishes(identity: str) -> tuple[str, ...]:
    """Key suffixes `identity` may put: the topics proto/ names it the publisher of, and EXTRA_PUBLISHES."""
    own = tuple(t.suffix for t in TOPICS.values() if t.publisher == identity)
    return own + EXTRA_PUBLISHES.get(identity, ())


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
        "declare_subscriber": [f"{prefix}/{s}" for s in SUBSCRIBES.get(identity, ())],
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
