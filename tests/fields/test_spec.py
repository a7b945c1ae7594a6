"""Model and protocol files: round trips, IOWA values as published, and clear errors for bad files."""

import json

import pytest

from deixis_fields.engine import Engine
from deixis_fields.protocol import ProtocolSpec
from deixis_fields.spec import ModelSpec, SpecError, read_table


@pytest.mark.parametrize("name", ["iowa", "paper"])
@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_model_files_round_trip(tmp_path, name, suffix):
    spec = ModelSpec.load(name)
    spec.set_param("h", -4.5)
    path = tmp_path / f"m{suffix}"
    spec.save(path)
    again = ModelSpec.load(path)
    assert again.resolve() == spec.resolve()
    assert again.params()["h"] == -4.5


@pytest.mark.parametrize("age,values", [("5", (22, 20, 0.08775, 30, 0.75, 6.75, 0.9, 18, 1.1, 0.6)),
                                        ("7", (27, 24, 0.195, 40, 1.0, 7.4, 1.2, 24, 1.0, 0.55)),
                                        ("10", (27, 30, 0.195, 50, 1.25, 9.75, 1.5, 30, 0.9, 0.5))])
def test_iowa_ages_are_the_published_vectors(age, values):
    p = ModelSpec.load("iowa", variant=age).params()
    keys = ("c_aa_exc", "c_aa_inh", "c_aa_gi", "c_ss_exc", "c_ss_gi", "c_sa", "c_rs", "c_sr_gi", "q_a", "q_s")
    assert tuple(p[k] for k in keys) == values
    assert p["c_ar_gi"] == p["c_sr_gi"]


def test_iowa_compiles_to_the_published_geometry():
    eng = Engine(ModelSpec.load("iowa"), [0])
    a, s = eng.slices["a"], eng.slices["s"]
    # the a -> s projection through the foveal mask: the fovea's output drives nothing
    w, cols = next((w, cols) for src, w, cols in eng.field_w if src == a)
    a_to_s = w[:, dict((t.start, c) for t, c in cols)[s.start]]
    assert abs(a_to_s[150]).max() == 0.0 and a_to_s[160].max() > 0
    assert a_to_s[160].argmax() == 160 and a_to_s[140].argmax() == 140
    row_g = eng.node_w[eng.nodes.index("g")]
    assert row_g[a][150] == pytest.approx(-8.0) and row_g[a][0] == pytest.approx(2.0)
    assert eng.node_w[eng.nodes.index("r")][s][0] == -24.0
    assert eng.rate[0] == pytest.approx(1 / 60)


def test_protocol_conditions_of_iowa():
    p = ProtocolSpec.load("iowa")
    for cond in ("none", "tone", "valid", "invalid", "double"):
        assert cond in p.names and f"{cond}_competitive" in p.names
    double = p.condition("double")
    assert sorted(s.position for s in double.stimuli if s.width == 17) == [-110, 110]
    assert p.condition("none_competitive").stimuli[0].t_off == 2600


def bad(tmp_path, mutate):
    data = read_table(ModelSpec.load("paper").source)
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize("mutate,key", [
    (lambda d: d["elements"]["a"].update(tua=60), "tua"),
    (lambda d: d["elements"]["a"].pop("tau"), "tau"),
    (lambda d: d["couplings"][0].update(c_exd=1), "c_exd"),
    (lambda d: d["couplings"][0].update(source="nowhere"), "nowhere"),
    (lambda d: d["couplings"][0].update(c_exc="c_unknown"), "c_unknown"),
    (lambda d: d.update(spaec={}), "spaec"),
    (lambda d: d["space"].update(samples=300), "samples"),
    (lambda d: d["inputs"]["object"].update(shape="cube"), "shape"),
    (lambda d: d["params"].update(tau_p="fast"), "tau_p"),
])
def test_a_bad_model_file_is_rejected_naming_the_key(tmp_path, mutate, key):
    with pytest.raises(SpecError, match=key):
        ModelSpec.load(bad(tmp_path, mutate))


def test_a_bad_protocol_is_rejected_naming_the_key(tmp_path):
    data = read_table(ProtocolSpec.load("paper").source)
    data["protocols"]["object"]["stimuli"][0]["t_onn"] = 3
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    with pytest.raises(SpecError, match="t_onn"):
        ProtocolSpec.load(path)
    with pytest.raises(SpecError, match="unknown protocol"):
        ProtocolSpec.load("paper").condition("sideways")


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(SpecError, match="cannot read"):
        ModelSpec.load(tmp_path / "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("name = [")
    with pytest.raises(SpecError, match="not valid toml"):
        ModelSpec.load(broken)
