"""`deixis fields simulate` and `deixis bench fields` through the real CLI entry point."""

import json

import pytest

from deixis_lab.fields.bench import bench
from deixis_runtime.cli import main


def test_simulate_iowa_none_json(capsys):
    assert main(["fields", "simulate", "--model", "iowa", "--age", "7", "--protocol", "none", "--trials", "12",
                 "--seed", "3", "--json", "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("onset_median", "onset_mean", "rt_mean", "accuracy", "trials"):
        assert key in out
    assert out["trials"] == 12 and out["accuracy"] == 1.0
    assert 100 <= out["rt_mean"] <= 600  # offset − 600 + 75: the target saccade of a 7-month-old


def test_simulate_text_and_plot(tmp_path, capsys):
    png = tmp_path / "fig2.png"
    assert main(["fields", "simulate", "--model", "paper", "--protocol", "incongruent", "--trials", "6",
                 "--plot", str(png), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "onset" in text and "won by the target" in text
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("command", [
    ["simulate", "--protocol", "congruent", "--trials", "4"],
    ["sweep", "--objects=-2*pi/3", "--pointing=none", "--trials", "2"],
])
def test_a_plot_that_cannot_be_written_is_one_line_after_the_statistics(tmp_path, capsys, command):
    """The run's figures are printed first; the failed write is one line naming --plot, exit 1, no traceback."""
    target = tmp_path / "f.png"
    target.mkdir()  # a folder where the file should go: no file can be written there, even by root
    assert main(["fields", *command, "--plot", str(target), "--no-progress"]) == 1
    out, err = capsys.readouterr()
    assert "onset" in out
    assert err.splitlines() == [f"deixis fields {command[0]}: --plot {target}: cannot write the figure: "
                                f"Is a directory (the figures above stand)"]


@pytest.mark.parametrize("argv,msg", [
    (["--model", "iowa", "--protocol", "sideways"], "unknown protocol"),
    (["--model", "iowa"], "--protocol is required"),
    (["--model", "nosuchmodel", "--protocol", "none"], "cannot read"),
    (["--model", "iowa", "--protocol", "none", "--set", "c_xyz=1"], "c_xyz"),
    (["--model", "iowa", "--protocol", "none", "--age", "12"], "unknown variant"),
])
def test_simulate_rejects_bad_arguments_clearly(capsys, argv, msg):
    assert main(["fields", "simulate", *argv, "--trials", "2", "--no-progress"]) == 2
    assert msg in capsys.readouterr().err


@pytest.mark.slow  # the whole bench (~10 s: every figure's warm-up); its parts run in the default tier
def test_bench_reports_its_figures():  # (test_bench_paired.py, test_bench_device.py)
    out = bench(["--steps", "20", "--batch", "8", "--batch-steps", "16", "--repeats", "1"])
    assert out["float64"]["single_steps_per_s"] > 0 and out["float32"]["batch_trial_steps_per_s"] > 0
    assert out["bounds"]["rng_bound_trial_steps_per_s"] > 0 and out["state_size_D"] == 1207


def test_simulate_replays_recorded_inputs(tmp_path, capsys):
    import math

    from deixis_fields.service.record import InputRecord
    from deixis_fields.spec import ModelSpec, ProtocolSpec
    from deixis_fields.trial import LiveTrial, TrialSetup

    live = LiveTrial(TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), 9), trial=2)
    rec = InputRecord("paper", 9, 2)
    onset = None
    for frame in range(40):
        start = live.step
        events = live.advance(round((frame + 1) / 30 * 1000) - start) if frame else []
        rec.add(start, live.step, live.inputs() if frame else {})
        onset = onset or next((e.onset for e in events), None)
        live.set_object(-2 * math.pi / 3)
        live.set_pointing(-2 * math.pi / 3 if frame >= 3 else None, -2 * math.pi / 3 if 3 <= frame < 15 else None)
    path = tmp_path / "rec.json"
    rec.write(path)
    assert main(["fields", "simulate", "--model", "paper", "--inputs", str(path), "--seed", "9", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert onset is not None and out["onset_step"] == onset and out["trial"] == 2
    assert main(["fields", "simulate", "--model", "paper", "--inputs", str(path), "--seed", "10", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["onset_step"] != onset  # another seed, another trial


def test_results_name_their_noise_method(monkeypatch, capsys):
    """The same seed gives other trials under another noise method, so every report says which one ran."""
    argv = ["fields", "simulate", "--model", "iowa", "--protocol", "none", "--trials", "2", "--json", "--no-progress"]
    monkeypatch.delenv("DEIXIS_FIELDS_NOISE", raising=False)
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["noise_method"] == "convolved"
    monkeypatch.setenv("DEIXIS_FIELDS_NOISE", "spectral")
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["noise_method"] == "spectral"
    assert main([a for a in argv if a != "--json"]) == 0  # the text report too
    assert "(spectral noise)" in capsys.readouterr().out


def test_a_replay_under_another_noise_method_is_refused(tmp_path, monkeypatch, capsys):
    from deixis_fields.service.record import InputRecord

    path = tmp_path / "rec.json"
    InputRecord("paper", 9, 2, noise_method="convolved").write(path)
    monkeypatch.setenv("DEIXIS_FIELDS_NOISE", "spectral")
    assert main(["fields", "simulate", "--model", "paper", "--inputs", str(path)]) == 2
    err = capsys.readouterr().err
    assert "recorded with noise method 'convolved'" in err and "DEIXIS_FIELDS_NOISE=convolved" in err


def test_simulate_text_says_its_units_and_how_rt_is_computed(capsys):
    """`[95% CI -2--2]` and `rt = onset - 0 + 0` once read as riddles: the interval is [lo, hi], every figure has
    its unit, and RT is said in words with the protocol's numbers."""
    assert main(["fields", "simulate", "--model", "paper", "--protocol", "congruent", "--trials", "6",
                 "--no-progress"]) == 0
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines() if line.strip()}
    assert " steps  95% CI [" in rows["onset"] and "(rt = the saccade's onset step; " in rows["rt"]
    lo, hi = rows["landing"].split("95% CI [")[1].split("]")[0].split(", ")
    assert float(lo) <= float(hi) < 0  # paper: landing in rad, ]-pi, 0[
    assert rows["onset,"] == "onset, offset and rt in model steps (1 step = 1 ms); landing in rad"
    assert main(["fields", "simulate", "--model", "iowa", "--protocol", "valid", "--trials", "4",
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert ("rt = the saccade's offset step - 600 (the protocol's origin step) + 75 (latency steps)" in text
            and "landing in 0.1 deg" in text)
