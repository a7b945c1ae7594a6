"""`deixis gestures make-dataset | train | evaluate` end to end on a tiny set, and clean errors."""

import json

from deixis_runtime.cli import main


def test_make_train_evaluate(tmp_path, capsys) -> None:
    data, weights = tmp_path / "d", tmp_path / "w"
    assert main(["gestures", "make-dataset", "--out", str(data), "--actors", "1", "--gestures-per-actor", "3",
                 "--negatives-per-actor", "2", "--eye-negatives-per-actor", "2", "--seed", "5", "--quiet"]) == 0
    config = json.loads(data.with_suffix(".json").read_text())
    assert config["config"]["seed"] == 5 and config["clips"] == 7
    assert main(["gestures", "train", "--data", str(data), "--out", str(weights), "--epochs", "5",
                 "--weight-decay", "1e-5", "--lr-drops", "0", "--quiet"]) == 0
    meta = json.loads((weights / "pointer.json").read_text())
    assert meta["train"]["epochs"] == 5 and meta["dataset"]["config"]["seed"] == 5
    assert (meta["train"]["weight_decay"], meta["train"]["lr_drops"]) == (1e-5, 0)
    assert {meta["nets"][k]["epochs"] for k in ("edge", "flow")} == {5}
    assert 1 <= meta["nets"]["edge"]["best_epoch"] <= 5 and meta["nets"]["flow"]["train_rows"] > 0
    capsys.readouterr()
    assert main(["gestures", "evaluate", "--data", str(data), "--weights", str(weights), "--json", "--quiet"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["all"]["edge"]["hold"]["frames"] > 0
    assert {k: v["frames"] for k, v in result["all"]["false_gesture"].items()} == {
        "nobody": 4, "rest": 4, "poised": 2, "saccade": 4, "ball": 4}
    assert main(["gestures", "evaluate", "--data", str(data), "--weights", str(weights), "--quiet"]) == 0
    assert "false gesture (said on frames where nobody points): nobody" in capsys.readouterr().out


def test_missing_dataset_is_one_clear_line(tmp_path, capsys) -> None:
    assert main(["gestures", "train", "--data", str(tmp_path / "none"), "--quiet"]) == 2
    assert "make-dataset" in capsys.readouterr().err


def test_a_bad_training_flag_is_one_clear_line(tmp_path, capsys) -> None:
    data = tmp_path / "none"
    assert main(["gestures", "train", "--data", str(data), "--weight-decay", "lots", "--quiet"]) == 2
    assert "--weight-decay: not a number: 'lots'" in capsys.readouterr().err
    assert main(["gestures", "train", "--data", str(data), "--lr-drop", "2", "--quiet"]) == 2
    assert "0 < lr_drop < 1" in capsys.readouterr().err
