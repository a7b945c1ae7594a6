"""The typed model: keys declared once (model.py), misspellings named with the nearest key, defaults filled in."""

from dataclasses import FrozenInstanceError, fields

import pytest
from spec_files import mutated_copy

from deixis_fields.spec import ModelSpec, ProtocolSpec, SpecError
from deixis_fields.spec import model as m
from deixis_fields.spec.keys import describe, table_keys


@pytest.mark.parametrize("mutate,where,near", [
    (lambda d: d["elements"]["a"].update(noise_sigmaa=2.0), "elements.a", "noise_sigma"),
    (lambda d: d["couplings"][0].update(sigma_exe=1), r"couplings\[0\]", "sigma_exc"),
    (lambda d: d["inputs"]["object"].update(amplitde=1), "inputs.object", "amplitude"),
    (lambda d: d["space"].update(sample=3), "space", "samples"),
    (lambda d: d["variants"]["7"].update(c_aa_exd=1), "variants.7", "c_aa_exc"),
])
def test_a_misspelled_key_names_the_file_the_key_and_the_nearest_one(tmp_path, mutate, where, near):
    path = mutated_copy(tmp_path, mutate)
    with pytest.raises(SpecError, match=rf"bad.json: {where}: unknown key .*did you mean '{near}'\?"):
        ModelSpec.load(path)


def test_a_misspelled_protocol_key_and_parameter_name_the_nearest_one(tmp_path):
    def typo(d):
        d["protocols"]["object"]["stimuli"][0]["t_onn"] = 3

    with pytest.raises(SpecError, match=r"stimuli\[0\]: unknown key 't_onn' \(did you mean 't_on'\?"):
        ProtocolSpec.load(mutated_copy(tmp_path, typo, ProtocolSpec))
    with pytest.raises(SpecError, match=r"unknown parameter 'c_aa_exd' \(did you mean 'c_aa_exc'\?\)"):
        ModelSpec.load(mutated_copy(tmp_path, lambda d: d["couplings"][4].update(c_exc="c_aa_exd")))


def test_the_allowed_keys_are_the_declared_fields():
    assert table_keys(m.KernelCoupling) == (
        {"source", "target", "c_exc", "sigma_exc", "c_inh", "sigma_inh", "c_glob", "mask_sigma", "support"},
        {"source", "target"})
    assert table_keys(m.Element)[1] == {"kind", "tau", "h", "beta"}
    assert table_keys(m.LevelInput)[0] == {"target", "suppress_in_saccade", "doc"}
    assert set(m.COUPLINGS) == {"kernel", "sum", "pattern", "scalar", "preshape", "foveal"}
    assert set(m.INPUTS) == {"box", "gauss", "level", "ray"}
    for cls in (m.Space, m.Element, *m.COUPLINGS.values(), *m.INPUTS.values()):
        assert all(f.metadata["help"] for f in fields(cls)), cls  # every key says what it means
        assert set(describe(cls)) == table_keys(cls)[0]


def test_the_model_is_frozen_typed_objects_with_the_defaults():
    model = ModelSpec.load("paper").model()
    assert model.space.samples == 301 and model.elements["r"].noise_sigma == 0.0
    p_to_a = next(c for c in model.couplings if (c.source, c.target) == ("p", "a"))
    assert isinstance(p_to_a, m.KernelCoupling) and p_to_a.c_inh == 0.0 and p_to_a.support is None
    assert isinstance(model.inputs["gaze_drive"], m.LevelInput) and not model.inputs["gaze_drive"].suppress_in_saccade
    with pytest.raises(FrozenInstanceError):
        model.space.samples = 3  # type: ignore[misc]


def test_a_live_override_reaches_the_typed_model():
    spec = ModelSpec.load("iowa")
    spec.set_param("c_aa_exc", 30.0)
    a_to_a = next(c for c in spec.model().couplings if (c.source, c.target) == ("a", "a"))
    assert a_to_a.c_exc == 30.0 and spec.resolve()["couplings"][0]["c_exc"] == 30.0


def test_a_flag_must_be_a_flag(tmp_path):
    with pytest.raises(SpecError, match=r"inputs\.object\.suppress_in_saccade: expected true or false"):
        ModelSpec.load(mutated_copy(tmp_path, lambda d: d["inputs"]["object"].update(suppress_in_saccade="yes")))
