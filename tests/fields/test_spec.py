"""Model and protocol files: round trips, IOWA values as published, and clear errors for bad files."""


import numpy as np
import pytest
from spec_files import mutated_copy

from deixis_fields import Simulator, build, kernels
from deixis_fields.spec import ModelSpec, ProtocolSpec, SpecError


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
    eng = build(ModelSpec.load("iowa"))
    a, s = eng.slices["a"], eng.slices["s"]
    a_to_s = next((k, m) for src, tgt, k, m in eng.convs if (src, tgt) == ("a", "s"))
    assert a_to_s[1][150] == 0.0 and a_to_s[0].size == 81  # foveal mask on a's output, support ±40
    a_to_a = next(k for src, tgt, k, _ in eng.convs if (src, tgt) == ("a", "a"))
    assert a_to_a.size == 161 and a_to_a.sum() == pytest.approx(27 - 24)
    row_g = eng.node_w[eng.nodes.index("g")]
    assert row_g[a][150] == pytest.approx(-8.0) and row_g[a][0] == pytest.approx(2.0)
    assert eng.node_w[eng.nodes.index("r")][s][0] == -24.0
    assert eng.sum_w[eng.fields.index("a")][a][0] == pytest.approx(-0.195)  # global inhibition in a
    assert eng.sum_w[eng.fields.index("s")][eng.slices["r"]][0] == pytest.approx(1.2)  # Σ f(s) -> r
    assert eng.rate[0] == pytest.approx(1 / 60)


def test_the_spectral_step_is_the_direct_convolution_with_zero_padding():
    """One noiseless step of the engine equals the same step with explicit convolution matrices."""
    model = ModelSpec.load("iowa")
    for name in ("q_a", "q_s", "q_r", "q_x"):
        model.set_param(name, 0.0)
    eng = Simulator(build(model), [0])
    rng = np.random.default_rng(0)
    eng.u[:] = rng.normal(-2, 3, eng.u.shape)
    u0, f = eng.u[0].copy(), eng.outputs()[0]
    m = eng.model
    want = eng.ext_fixed + f[m.node_idx] @ m.node_w
    want = want + np.array([f[eng.slices[k]].sum() for k in eng.fields]) @ m.sum_w
    for src, tgt, k, mask in m.convs:
        x = f[eng.slices[src]] * (1 if mask is None else mask)
        want[eng.slices[tgt]] += x @ kernels.conv_matrix(k, eng.n)
    eng.step(1)
    assert np.allclose(eng.u[0], u0 + m.rate * (want - u0), rtol=0, atol=1e-12)


def test_protocol_conditions_of_iowa():
    p = ProtocolSpec.load("iowa")
    for cond in ("none", "tone", "valid", "invalid", "double"):
        assert cond in p.names and f"{cond}_competitive" in p.names
    double = p.condition("double")
    assert sorted(s.position for s in double.stimuli if s.width == 17) == [-110, 110]
    assert p.condition("none_competitive").stimuli[0].t_off == 2600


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
        ModelSpec.load(mutated_copy(tmp_path, mutate))


def test_a_bad_protocol_is_rejected_naming_the_key(tmp_path):
    path = mutated_copy(tmp_path, lambda d: d["protocols"]["object"]["stimuli"][0].update(t_onn=3), ProtocolSpec)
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
