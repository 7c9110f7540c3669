"""coilbot train-dqn / evaluate end to end on small boards."""

import json

from coilbot.cli import main
from coilbot.deep.checkpoint import resolve


def test_train_dqn_then_evaluate_json(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["train-dqn", "--env", "coilbot/Lattice-v0", "--board", "2", "--steps", "5000", "--eval-every", "1000",
               "--target-update", "250", "--variant", "nstep",
               "--out", str(out), "--no-progress", "--json", "--stop-success", "0.99"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["final_eval"]["success_rate"] >= 0.99
    rc = main(["evaluate", str(out), "--episodes", "200", "--seed", "1", "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) == {"episodes", "success_rate", "mean_steps", "mean_return"}
    assert res["episodes"] == 200 and res["success_rate"] >= 0.95
    # Resume continues the same run to a larger step budget.
    rc = main(["train-dqn", "--env", "coilbot/Lattice-v0", "--board", "2", "--steps", "5500", "--eval-every", "500",
               "--out", str(out), "--no-progress", "--json", "--resume"])
    assert rc == 0
    resumed = json.loads(capsys.readouterr().out)["steps"]
    assert summary["steps"] < resumed <= 5500


def test_lecture_variant_trains_and_evaluates(tmp_path, capsys):
    out = tmp_path / "lec"
    assert main(["train-dqn", "--env", "coilbot/Waypoint-v0", "--board", "4", "--variant", "lecture",
                 "--steps", "60000", "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(out), "--episodes", "100", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["success_rate"] >= 0.95


def test_errors_are_one_line_exit_2(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coilbot: error:") and err.count("\n") == 1
    assert main(["train-dqn", "--out", str(tmp_path / "x"), "--variant", "rainbow", "--steps", "10"]) == 2
    assert "unknown DQN variant" in capsys.readouterr().err
    assert main(["train-dqn", "--out", str(tmp_path / "y"), "--env", "coilbot/Pixels-v0", "--variant", "lecture"]) == 2


def test_config_file_reruns_a_checkpoints_recipe(tmp_path, capsys):
    """--config takes a checkpoint's config.json verbatim: same recipe, same seed, same network."""
    first = tmp_path / "a"
    assert main(["train-dqn", "--env", "coilbot/Lattice-v0", "--board", "2", "--steps", "600", "--eval-every", "300",
                 "--out", str(first), "--no-progress", "--json"]) == 0
    capsys.readouterr()
    again = tmp_path / "b"
    assert main(["train-dqn", "--config", str(first), "--out", str(again), "--no-progress", "--json"]) == 0
    capsys.readouterr()
    cfg_a = json.loads((resolve(first) / "config.json").read_text())["config"]
    cfg_b = json.loads((resolve(again) / "config.json").read_text())["config"]
    assert cfg_a == cfg_b
    assert (resolve(first) / "model.safetensors").read_bytes() == (resolve(again) / "model.safetensors").read_bytes()
    (tmp_path / "bad.json").write_text('{"config": {"total_steps": 10, "learning_rate": 1}}')
    assert main(["train-dqn", "--config", str(tmp_path / "bad.json"), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert f"--config {tmp_path / 'bad.json'}: unknown key 'learning_rate'; did you mean 'learning_starts'?" in err
    assert err.count("\n") == 1
    assert main(["train-dqn", "--config", str(tmp_path / "missing.json"), "--out", str(tmp_path / "d")]) == 2
    assert "missing.json: no such file" in capsys.readouterr().err
