"""cueing.bertenthal: the model's effects set beside Bertenthal, Boyer & Harding's (2014) age x SOA pattern."""

from deixis_lab.cueing.study import BERTENTHAL_2014, CueEffect, bertenthal


def test_the_prediction_reads_a_cue_where_the_paired_effects_ci_lies_above_zero():
    effects = {"5": [CueEffect("dynamic", 100, 20, 80.0, (20.0, 140.0), 75.0),
                     CueEffect("dynamic", 500, 20, 60.0, (-10.0, 120.0), 50.0)],
               "7": [CueEffect("dynamic", 100, 20, 90.0, (30.0, 150.0), 85.0),
                     CueEffect("dynamic", 500, 20, 5.0, (-40.0, 50.0), 0.0)]}
    rows = {(r["infants_months"], r["soa"]): r for r in bertenthal(effects, kinds=("dynamic",))}
    assert set(rows) == set(BERTENTHAL_2014)
    assert [rows[k]["model_cues"] for k in (("4", 100), ("4", 500), ("6", 100), ("6", 500))] == [
        True, False, True, False]
    assert [rows[k]["agrees"] for k in (("4", 100), ("4", 500), ("6", 100), ("6", 500))] == [True, False, True, True]
    assert rows[("6", 100)]["model_months"] == "7" and rows[("4", 500)]["effect"] == 60.0
