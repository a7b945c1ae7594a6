"""The dataflow, declared once: each service class names the topics it publishes and the topics it reads.

A `Service` subclass says `publishes = (SACCADE, ...)` and `subscribes = (OBJECTS, ...)`; an entry of
`subscribes` that is a tuple of topics is one subscriber over all of them, in arrival order
(`Bus.subscribe_ordered`: robot_sim reads the saccade and the ack that way, under `attention/*`). Everything else
reads that declaration rather than restating it: the secured router's access policy (access.py), the check that
`setup()` opens what the class declares and nothing more (service.py), the in/out tables of the service READMEs
and compose's service list (tests/runtime/test_dataflow.py), and the contract test's check of what each service
really published and subscribed to (tests/integration/test_service_contract.py).

Why on the class, not in a table beside the router: a service that reads a new topic is one edit, in the code that
reads it, and nothing can be granted that no service declares. `python -m deixis_runtime.dataflow [NAME]` prints
each service's in/out rows for its README.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any, Protocol, TypeAlias

from deixis_proto import Topic

# One entry of `subscribes`: a topic, or several read through one ordered subscriber.
Input: TypeAlias = Topic[Any] | tuple[Topic[Any], ...]


class Declares(Protocol):
    """What a service class declares (the class attributes of `Service`)."""

    @property
    def publishes(self) -> tuple[Topic[Any], ...]: ...

    @property
    def subscribes(self) -> tuple[Input, ...]: ...


def covering_expr(keys: Sequence[str]) -> str:
    """The narrowest key expression over these keys: their common leading chunks, then `*` when every key has
    one chunk more, else `**` (a single key is itself)."""
    parts = [k.split("/") for k in keys]
    if len(set(keys)) == 1:
        return keys[0]
    common: list[str] = []
    for chunks in zip(*parts, strict=False):
        if len(set(chunks)) != 1:
            break
        common.append(chunks[0])
    rest = {len(p) - len(common) for p in parts}
    return "/".join([*common, "*" if rest == {1} else "**"])


def inputs(cls: Declares) -> tuple[Topic[Any], ...]:
    """Every topic the service reads, each once, in declaration order."""
    flat: list[Topic[Any]] = []
    for entry in cls.subscribes:
        for topic in entry if isinstance(entry, tuple) else (entry,):
            if topic not in flat:
                flat.append(topic)
    return tuple(flat)


def outputs(cls: Declares) -> tuple[Topic[Any], ...]:
    return tuple(cls.publishes)


def subscriber_suffixes(cls: Declares) -> tuple[str, ...]:
    """The key expressions (under the prefix) the service declares its subscribers on: what the router grants."""
    return tuple(
        covering_expr([t.suffix for t in entry]) if isinstance(entry, tuple) else entry.suffix
        for entry in cls.subscribes
    )


def alias_publishes(cls: Declares) -> tuple[str, ...]:
    """The deprecated keys (proto's `Topic.alias`) of the service's outputs: the router admits a put there for
    one release (a user's own build of the service may still publish them); the service itself does not."""
    return tuple(t.alias for t in cls.publishes if t.alias)


def alias_subscribes(cls: Declares) -> tuple[str, ...]:
    """The key expressions of the subscribers `Bus` declares on the deprecated keys of the service's inputs."""
    return tuple(
        covering_expr([t.alias for t in entry if t.alias]) if isinstance(entry, tuple) else entry.alias
        for entry in cls.subscribes
        if any(t.alias for t in (entry if isinstance(entry, tuple) else (entry,)))
    )


def readme_rows(cls: Declares, prefix: str = "deixis") -> list[str]:
    """The README's in/out rows, `| in | `key` | `Type` | ...` (the last column is the README's to write)."""
    rows = [f"| in | `{t.key(prefix)}` | `{t.type.__name__}` | {t.doc} |" for t in inputs(cls)]
    rows += [f"| out | `{t.key(prefix)}` | `{t.type.__name__}` | {t.doc} |" for t in outputs(cls)]
    return rows


def main(argv: list[str] | None = None) -> int:
    from .registry import load_service, service_names

    names = (argv if argv is not None else sys.argv[1:]) or service_names(include_optional=True)
    for name in names:
        sys.stdout.write(f"{name}\n| | key | message | what |\n|---|---|---|---|\n")
        sys.stdout.write("\n".join(readme_rows(load_service(name))) + "\n\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
