"""The dataflow is declared once, on each service class (dataflow.py), and everything else agrees with it.

Checked here over every registered service: the secured router's policy is derived from the declaration; each
declared output is the service's own topic of proto (the optional camera stands in for robot_sim's camera) and
every topic of proto has a service that publishes it; each service README's in/out rows name exactly the
declared keys; compose starts exactly the services `deixis up` starts. Then a trivial service added in the
test: its declaration alone gives its policy, its README rows and its check at setup, with no other edit
(docs/CONTRIBUTING.md lists the four a new service takes).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from deixis_proto import CAMERA, OBJECTS, POINTING, SACCADE, TOPICS
from deixis_runtime import Service, access, dataflow, registry
from deixis_runtime.testing import loopback

ROOT = Path(__file__).resolve().parents[2]
ALL = registry.service_names(include_optional=True)
ROW = re.compile(r"^\| (in|out) \| `([^`]+)` \|", re.MULTILINE)


def declared_keys(cls) -> dict[str, set[str]]:
    return {"in": {t.key() for t in dataflow.inputs(cls)}, "out": {t.key() for t in dataflow.outputs(cls)}}


@pytest.mark.parametrize("name", ALL)
def test_the_policy_grants_what_the_class_declares(name):
    """What the class declares, and for one release the same on each topic's deprecated key (proto's alias)."""
    cls = registry.load_service(name)
    old_out = tuple(t.alias for t in cls.publishes if t.alias)
    assert access.publishes(name) == (*(t.suffix for t in cls.publishes), *old_out)
    assert access.subscribes(name) == (*dataflow.subscriber_suffixes(cls), *dataflow.alias_subscribes(cls))
    rules = {r["id"]: r["key_exprs"] for r in access.access_control([name])["rules"]}
    assert rules.get(f"{name}:declare_subscriber", []) == [f"deixis/{s}" for s in access.subscribes(name)]
    for entry in dataflow.alias_subscribes(cls):
        assert any(t.alias and (entry == t.alias or entry == t.alias.rsplit("/", 1)[0] + "/*")
                   for t in dataflow.inputs(cls)), entry


@pytest.mark.parametrize("name", ALL)
def test_a_service_publishes_its_own_topics_of_proto(name):
    cls = registry.load_service(name)
    stand_in = name not in registry.service_names()  # an optional service publishes in another's place
    for topic in cls.publishes:
        assert TOPICS[topic.suffix] is topic
        assert topic.publisher == name or stand_in, f"{name} declares {topic.suffix}, proto's {topic.publisher}'s"


def test_every_topic_of_proto_has_its_publisher():
    published = {t.suffix for n in registry.service_names() for t in registry.load_service(n).publishes}
    assert published == set(TOPICS), set(TOPICS) ^ published


@pytest.mark.parametrize("name", ALL)
def test_the_readme_in_out_table_is_the_declaration(name):
    text = (ROOT / "services" / name / "README.md").read_text()
    rows: dict[str, set[str]] = {"in": set(), "out": set()}
    for kind, key in ROW.findall(text):
        rows[kind].add(key)
    cls = registry.load_service(name)
    assert rows == declared_keys(cls), (
        f"services/{name}/README.md's in/out rows differ from {cls.__name__}'s declaration; its rows "
        f"(`python -m deixis_runtime.dataflow {name}`):\n" + "\n".join(dataflow.readme_rows(cls)))


def test_compose_starts_the_services_deixis_up_starts():
    compose = yaml.safe_load((ROOT / "compose.yaml").read_text())
    tools = {"certs", "router", "experiment"}
    assert sorted(set(compose["services"]) - tools) == registry.service_names()
    for name in registry.service_names():  # each as itself: its command and its own certificate
        svc = compose["services"][name]
        assert svc["command"][:2] == ["service", name]
        assert f"./certs/{name}.key:/certs/{name}.key:ro" in svc["volumes"]


class Echo(Service):
    """The trivial new service: it reads the objects and the pointing and publishes nothing."""

    name = "echo"
    subscribes = (OBJECTS, POINTING)

    def setup(self) -> None:
        self.bus.subscribe(OBJECTS, lambda _m: None)
        self.bus.subscribe(POINTING, lambda _m: None)


class Sneaky(Echo):
    """Opens a publisher its class does not declare (the eyes' command)."""

    name = "sneaky"

    def setup(self) -> None:
        super().setup()
        self.bus.publisher(SACCADE)


def test_a_new_service_gets_its_policy_and_readme_rows_from_its_declaration(monkeypatch):
    known = access._declared
    monkeypatch.setattr(access, "_declared", lambda n: Echo if n == "echo" else known(n))
    rules = {r["id"]: r["key_exprs"] for r in access.access_control(["echo"])["rules"]}
    assert rules["echo:declare_subscriber"] == ["deixis/objects", "deixis/pointing",  # and, for one release,
                                                "deixis/perception/objects", "deixis/gesture_nets/pointing"]
    assert "echo:put" not in rules  # it declares no output, so it may put nothing
    assert dataflow.readme_rows(Echo)[0].startswith("| in | `deixis/objects` | `Objects` |")


def test_ordered_inputs_are_one_subscriber_over_their_keys():
    cls = registry.load_service("robot_sim")
    assert dataflow.subscriber_suffixes(cls)[0] == "attention/*"
    assert {t.suffix for t in dataflow.inputs(cls)} == {"attention/ack", "attention/saccade", "objects"}


@pytest.mark.contract
def test_setup_opens_only_what_the_class_declares():
    with loopback() as net:
        echo = Echo(Echo.config_cls(), net.bus("echo"))
        echo.start()
        echo.stop()
        assert echo.bus.opened == [("in", OBJECTS.suffix), ("in", POINTING.suffix)]
        sneaky = Sneaky(Sneaky.config_cls(), net.bus("sneaky"))
        with pytest.raises(RuntimeError, match=r"publishes attention/saccade without declaring it.*`publishes`"):
            sneaky.start()
    assert CAMERA not in Echo.publishes


def test_proto_readme_names_each_key_s_publisher_and_subscribers():
    rows = {}
    for line in (ROOT / "proto" / "README.md").read_text().splitlines():
        m = re.match(r"^\| `deixis/([^`]+)` \| [^|]+ \| ([^|]+) \| ([^|]+) \|", line)
        if m:
            rows[m.group(1)] = (m.group(2).strip(), set(re.findall(r"[a-z_]+", m.group(3))))
    readers: dict[str, set[str]] = {suffix: set() for suffix in TOPICS}
    for name in ALL:
        for topic in dataflow.inputs(registry.load_service(name)):
            readers[topic.suffix].add(name)
    for suffix, topic in TOPICS.items():
        publisher, named = rows[suffix]
        assert publisher == topic.publisher, suffix
        assert named & set(ALL) == readers[suffix], (suffix, named & set(ALL), readers[suffix])


def test_the_frame_stages_are_those_the_declarations_make_answer_frames():
    """`deixis up` (and compose's robot_sim) waits for the stages that answer robot_sim's frames: every service
    that reads and publishes but is not the camera itself."""
    from deixis_runtime.cli import FRAME_STAGES

    derived = [n for n in registry.service_names() if (cls := registry.load_service(n)).publishes
               and cls.subscribes and CAMERA not in cls.publishes]
    assert sorted(FRAME_STAGES) == sorted(derived)
    robot = yaml.safe_load((ROOT / "compose.yaml").read_text())["services"]["robot_sim"]["command"]
    assert robot[robot.index("--stages") + 1].split(",") == list(FRAME_STAGES)


def test_the_fault_drills_fuzz_only_declared_subscribers():
    """The fault drills name the subscribers apart (it judges from outside and imports nothing of the services):
    each one it expects to count a bad payload must declare that key."""
    from deixis_lab.faults.drills import SUBSCRIBED

    for suffix, names in SUBSCRIBED.items():
        for name in names:
            assert TOPICS[suffix] in dataflow.inputs(registry.load_service(name)), (suffix, name)


def test_contributing_lists_the_four_edits_a_new_service_takes():
    """The list the trivial service above is held to: four numbered edits, and nothing else names the service."""
    text = (ROOT / "docs" / "CONTRIBUTING.md").read_text()
    after = text.split("A new service is four edits, and nothing else names it:\n", 1)[1]
    items = re.findall(r"^(\d+)\. ", after.split("\n\n", 1)[0], re.MULTILINE)
    assert items == ["1", "2", "3", "4"], items
