"""Which clips and frames a dataset holds: seeded, extendable in parts, frames spread over the reach."""

import numpy as np
import pytest

from deixis_gesture_lab.dataset import DatasetConfig, kept_frames, plan_clips
from deixis_gesture_lab.randomize import sample_actor, sample_gesture


def test_a_dataset_built_in_parts_equals_one_built_at_once() -> None:
    whole = plan_clips(DatasetConfig(actors=4, gestures_per_actor=3, negatives_per_actor=2))
    part = plan_clips(DatasetConfig(actors=2, first_actor=2, gestures_per_actor=3, negatives_per_actor=2))
    assert whole[14:] == part  # 3 + 2 + 2 eye-turned clips per actor
    assert len({c.gesture for c in whole}) == len(whole)
    assert plan_clips(DatasetConfig(actors=2, seed=1)) != plan_clips(DatasetConfig(actors=2, seed=2))


def test_every_actor_gets_each_kind_of_negative() -> None:
    clips = plan_clips(DatasetConfig(actors=2, gestures_per_actor=2, negatives_per_actor=2, eye_negatives_per_actor=4))
    for actor in (0, 1):
        kinds = [c.kind for c in clips if c.actor == actor]
        assert kinds == ["point", "point", "rest", "none", "saccade", "ball", "saccade", "ball"]


def test_held_out_family_is_drawn_less_often() -> None:
    clips = plan_clips(DatasetConfig(actors=20, gestures_per_actor=20))
    share = np.mean([c.family == "noise" for c in clips])
    assert 0.05 < share < 0.16


def test_kept_frames_cover_rest_transport_and_hold() -> None:
    cfg = DatasetConfig()
    actor = sample_actor(np.random.default_rng(0), "a")
    scn = sample_gesture(np.random.default_rng(1), actor, "plain")
    frames = kept_frames(scn, cfg, np.random.default_rng(2))
    dt = 1 / cfg.fps
    t = np.array(frames) * dt
    transport = (t > scn.onset_s) & (t <= scn.onset_s + scn.transport_s)
    assert transport.sum() >= cfg.transport_frames - 1
    assert (t > scn.onset_s + scn.transport_s).sum() == cfg.hold_frames
    assert frames == sorted(set(frames)) and min(frames) >= 1  # each kept frame has a previous one to flow from


def test_bad_dataset_config_raises() -> None:
    with pytest.raises(ValueError, match="families"):
        DatasetConfig(families=("marble",))
    with pytest.raises(ValueError, match="family_weights"):
        DatasetConfig(family_weights=(0.5, 0.5, 0.5, 0.5))


def test_a_wider_spread_widens_actors_and_scenes_and_spread_one_draws_what_it_always_drew() -> None:
    plain = [sample_actor(np.random.default_rng(i), "a") for i in range(300)]
    assert plain == [sample_actor(np.random.default_rng(i), "a", 1.0) for i in range(300)]
    wide = [sample_actor(np.random.default_rng(i), "a", 1.6) for i in range(300)]
    assert [a.handedness for a in wide] == [a.handedness for a in plain]  # the same draws, wider ranges
    assert min(a.thickness for a in plain) >= 0.85 and max(a.thickness for a in plain) <= 1.15
    assert min(a.thickness for a in wide) < 0.8 and max(a.thickness for a in wide) > 1.2
    scenes = [sample_gesture(np.random.default_rng(i), plain[0], "plain", spread=1.6) for i in range(300)]
    assert min(s.hand_depth_m for s in scenes) < 0.49 and max(s.camera_noise_sigma for s in scenes) > 3.2
    assert sample_gesture(np.random.default_rng(5), plain[0], "plain") == sample_gesture(
        np.random.default_rng(5), plain[0], "plain", spread=1.0)
    with pytest.raises(ValueError):
        DatasetConfig(spread=0.5)
