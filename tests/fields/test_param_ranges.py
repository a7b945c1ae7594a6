"""Every model parameter has a range from the keys that use it; out of it, a live change is refused whole, naming
the range, and a model file is refused on load."""

import dataclasses
import re

import numpy as np
import pytest
from spec_files import mutated_copy

from deixis_fields import Simulator, build
from deixis_fields.service.service import FieldsService
from deixis_fields.spec import ModelSpec
from deixis_fields.spec.keys import Range, SpecError
from deixis_fields.spec.model import COUPLINGS, INPUTS, Element
from deixis_proto import params_key
from deixis_runtime.params_service import params_request
from deixis_runtime.testing import loopback, running, wait_for

# the values an outside tester set live with `deixis params fields`, each applied before ranges existed
ABSURD = {"c_pa": (1e300, "[0, 1000]"), "tau": (1e300, "(0, 1e+15]"), "sigma_pa": (-5.0, "[0, 10000]")}


@pytest.mark.parametrize("name", sorted(ABSURD))
def test_an_absurd_value_is_refused_with_its_range_and_nothing_changes(name):
    value, shown = ABSURD[name]
    spec = ModelSpec.load("paper")
    eng = Simulator(build(spec), [0])
    before, rate = spec.params(), eng.model.rate.copy()
    with pytest.raises(SpecError, match=re.escape(f"parameter '{name}' = {value:g} is outside its range {shown}")):
        eng.set_param(name, value)
    assert spec.params() == before and np.array_equal(eng.model.rate, rate)


def test_the_message_names_the_range_and_the_keys_that_use_it():
    spec = ModelSpec.load("paper")
    for name, (value, shown) in ABSURD.items():
        with pytest.raises(SpecError) as e:
            spec.set_param(name, value)
        assert shown in str(e.value) and "it is " in str(e.value), str(e.value)
    with pytest.raises(SpecError, match=r"couplings\[\d+\]\.sigma_exc"):
        spec.set_param("sigma_pa", -5)


def test_a_parameter_s_range_is_the_intersection_over_its_keys_and_a_negated_key_flips_it():
    spec = ModelSpec.load("paper")
    tau, keys = spec.param_range("tau")
    assert tau.lo == 0 and tau.lo_open and len(keys) == 5  # a, s, r, x, g
    # the weights that read "-c_ar_gi" are signed gains: the parameter gets the same symmetric range
    gi, _ = spec.param_range("c_ar_gi")
    assert (gi.lo, gi.hi) == (-1e3, 1e3)
    assert Range(0, 10, "w", lo_open=True).negated() == Range(-10, 0, "w", hi_open=True)
    both = Range(0, 10, "a", lo_open=True).intersect(Range(-5, 5, "b"))
    assert (both.lo, both.hi, both.lo_open, str(both)) == (0, 5, True, "(0, 5]")


def test_a_value_in_range_is_applied():
    spec = ModelSpec.load("paper")
    for name, value in (("c_pa", 1e3), ("tau", 1e4), ("sigma_pa", 0.0), ("c_ar_gi", -3.0)):
        spec.set_param(name, value)
        assert spec.params()[name] == value


def test_an_expression_that_takes_a_key_out_of_range_is_refused_naming_the_parameter_and_the_key():
    spec = ModelSpec({"name": "x", "space": {"samples": 11, "min": 0, "max": 10}, "params": {"w": 1.0},
                      "elements": {"u": {"kind": "field", "tau": "10*w", "h": -5.0, "beta": 1.0}}})
    assert spec.param_range("w")[1] == []  # no key takes w as it is: the widest range, then the keys check
    with pytest.raises(SpecError, match=r"parameter 'w' = -1 refused: .*elements\.u\.tau = -10 is outside \(0, "):
        spec.set_param("w", -1.0)
    assert spec.params()["w"] == 1.0


def test_a_model_file_out_of_range_is_refused_on_load(tmp_path):
    def mutate(d):
        d["params"]["sigma_pa"] = -5.0

    with pytest.raises(SpecError, match=r"sigma_exc = -5 is outside \[0, 10000\]"):
        ModelSpec.load(mutated_copy(tmp_path, mutate))


@pytest.mark.parametrize("model, variant", [("iowa", None), ("iowa", "5"), ("iowa", "7"), ("paper", "5"),
                                            ("paper", "7"), ("paper", "10")])
def test_every_shipped_model_is_within_the_ranges(model, variant):
    ModelSpec.load(model, variant=variant)


def test_every_number_a_parameter_can_reach_has_a_range():
    """Names, flags and positions aside (a position may lie off the space), each numeric key declares a range."""
    unbounded = {"position", "min", "max", "samples"}
    for cls in (Element, *COUPLINGS.values(), *INPUTS.values()):
        for f in dataclasses.fields(cls):
            if f.metadata["read"].__name__ in ("number", "integer") and f.name not in unbounded:
                assert f.metadata.get("range") is not None, f"{cls.__name__}.{f.name}"


def test_over_the_bus_a_refused_set_changes_nothing_and_the_caller_reads_the_range():
    with loopback() as net, running(FieldsService, net.bus("fields")) as svc:
        bus = net.bus("client")
        key = params_key("fields")
        before = svc.driver.params()
        reply = wait_for(lambda: bus.query(key, params_request({"c_pa": 3.0, "sigma_pa": -5})), 5)[0]
        assert reply["changed"] == {} and "[0, 10000]" in reply["error"] and "sigma_pa" in reply["error"]
        assert svc.driver.params() == before  # c_pa, valid alone, was not applied either
