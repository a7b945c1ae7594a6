"""`deixis fields simulate --model retina --plot`: a 2-D model's fields as images at chosen steps, the target.

Why: the paper model's Figure 2 (space x time) has no room for a second dimension, so a 2-D model shows its
fields as azimuth x elevation images at chosen steps; the onset's image must be the state the saccade's target
was read from, so the cross drawn on it sits on that image's motor peak.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from deixis_fields.figure import parse_plot_steps, plot_retina, record_retina_trial
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_runtime.cli import main


@pytest.fixture(scope="module")
def below():
    model, protocols = ModelSpec.load("retina"), ProtocolSpec.load("retina")
    return record_retina_trial(model, protocols, "below", seed=0, trial=0, at=[150, "onset", "offset"])


def test_the_chosen_steps_are_kept_and_the_onset_is_the_state_the_target_was_read_from(below):
    assert below.onset > 150 and below.offset > below.onset
    assert below.snapshot_steps == [150, below.onset, below.offset]
    s = below.snapshots[1]["s"]
    assert s.shape == (below.ys.size, below.xs.size)
    f = 1.0 / (1.0 + np.exp(-4.0 * s))  # retina.toml: beta of s is 4
    centroid = (float((f * below.xs[None, :]).sum() / f.sum()), float((f * below.ys[:, None]).sum() / f.sum()))
    assert math.dist(centroid, below.target) < 0.2, (centroid, below.target)
    assert math.hypot(below.target[0], below.target[1] + 17.269) < 4.0  # on the ball straight below the gaze
    assert below.nodes["r"].size == below.steps.size == below.offset


def test_the_figure_is_written(tmp_path, below):
    png = plot_retina(below, tmp_path / "below.png", "below")
    assert png.stat().st_size > 20_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_plot_steps_take_numbers_and_onset_offset():
    assert parse_plot_steps(None) == [100, 300, "onset", "offset"]
    assert parse_plot_steps("onset, 50") == ["onset", 50]
    for bad in ("0", "soon"):
        with pytest.raises(ValueError, match="--plot-steps"):
            parse_plot_steps(bad)


def test_simulate_plots_a_2d_model_through_the_cli(tmp_path, capsys):
    png = tmp_path / "retina.png"
    assert main(["fields", "simulate", "--model", "retina", "--protocol", "object", "--trials", "2",
                 "--plot", str(png), "--plot-steps", "200,onset", "--no-progress"]) == 0
    assert "onset" in capsys.readouterr().out
    assert png.stat().st_size > 20_000
    assert main(["fields", "simulate", "--model", "retina", "--protocol", "object", "--trials", "1",
                 "--plot", str(png), "--plot-steps", "never", "--no-progress"]) == 2
    assert "--plot-steps" in capsys.readouterr().err
