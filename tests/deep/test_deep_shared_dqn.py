"""The parameter-shared DQN on the multi-robot pixel env: files, determinism, and it learns a small joint task."""

from __future__ import annotations

import json

import numpy as np
import pytest

from coilbot.cli import main
from coilbot.deep import checkpoint
from coilbot.deep.dqn import DQNConfig
from coilbot.deep.shared_dqn import evaluate_shared_checkpoint, load_shared, train_shared
from coilbot.errors import BadInput

# two robots on 4x4 (separation 3), each two moves from its goal; 36-pixel grayscale frames keep it quick
TINY = dict(n_robots=2, board=4, separation=3, starts=[6, 9], goals=[15, 18], cost="sum", grayscale=True, pixels=36,
            max_steps=10)


def _cfg(**kw):
    base = dict(env_id="pixels", env_kwargs=TINY, total_steps=60, learning_starts=20, train_freq=2, eval_every=60,
                eval_episodes=2, buffer_size=500, eps_steps=40, checkpoint_every=60, target_update=20, n_step=1)
    return DQNConfig(**{**base, **kw})


def test_run_writes_a_loadable_checkpoint_and_is_deterministic(tmp_path):
    a = train_shared(_cfg(), tmp_path / "a")
    b = train_shared(_cfg(), tmp_path / "b")
    saved_a, saved_b = checkpoint.resolve(tmp_path / "a"), checkpoint.resolve(tmp_path / "b")
    for name in ("model.safetensors", "config.json", "train.csv", "eval.csv", "train_state.pt"):
        assert (saved_a / name).is_file()
    assert (saved_a / "model.safetensors").read_bytes() == (saved_b / "model.safetensors").read_bytes()
    assert a["steps"] == 60 and a["episodes"] == b["episodes"]
    cfg, q, env = load_shared(tmp_path / "a")
    assert cfg.env_id == "pixels" and env.possible_agents == ["robot_0", "robot_1"]
    ev = evaluate_shared_checkpoint(tmp_path / "a", episodes=3, seed=5)
    assert ev["episodes"] == 3 and 0.0 <= ev["success_rate"] <= 1.0
    assert json.loads((saved_a / "config.json").read_text())["config"]["env_kwargs"]["pixels"] == 36


def test_cli_evaluates_a_shared_checkpoint(tmp_path, capsys):
    train_shared(_cfg(), tmp_path / "run")
    assert main(["evaluate", str(tmp_path / "run"), "--episodes", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2


def test_single_robot_options_are_refused(tmp_path):
    with pytest.raises(BadInput, match="her or augment"):
        train_shared(_cfg(her=0.5), tmp_path)
    with pytest.raises(BadInput, match="env_id"):
        train_shared(_cfg(env_id="coilbot/Pixels-v0"), tmp_path)


@pytest.mark.slow
def test_shared_network_learns_the_tiny_joint_task(tmp_path):
    res = train_shared(_cfg(total_steps=3000, learning_starts=200, eval_every=500, eval_episodes=5, buffer_size=2000,
                            eps_steps=1000, checkpoint_every=1000, target_update=200, stop_success=1.0), tmp_path)
    assert res["first_step_at_target"] is not None
    assert res["final_eval"]["success_rate"] == 1.0 and res["final_eval"]["mean_steps"] == 2.0  # both in 2 phases
    assert np.isfinite(res["final_eval"]["mean_return"])


def test_train_dqn_config_trains_the_shared_dqn_with_a_run_record(tmp_path, capsys):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps(_cfg().to_json()))
    assert main(["train-dqn", "--config", str(cfg), "--steps", "40", "--out", str(tmp_path / "run"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 40 and set(summary["final_eval"]) >= {"success_rate", "violations"}  # the shared eval
    sessions = json.loads((tmp_path / "run" / "run.json").read_text())["sessions"]
    assert len(sessions) == 1 and sessions[0]["env_id"] == "pixels" and sessions[0]["total_steps"] == 40
    assert main(["train-dqn", "--out", str(tmp_path / "run"), "--resume"]) == 2
    assert "not supported for the shared multi-robot DQN" in capsys.readouterr().err
