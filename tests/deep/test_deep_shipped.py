"""The shipped Pixels-v0 checkpoint: size, config, greedy success, and the reproduce step."""

import json

import pytest

from coilbot.cli import main
from coilbot.experiments.dqn import checkpoint_dir, reproduce

FIXED = checkpoint_dir("pixels11_fixed")


def test_shipped_checkpoint_files_and_size():
    assert (FIXED / "model.safetensors").stat().st_size <= 10 * 2**20
    doc = json.loads((FIXED / "config.json").read_text())
    cfg = doc["config"]
    assert cfg["env_id"] == "coilbot/Pixels-v0" and cfg["env_kwargs"].get("n") == 11
    assert cfg["env_kwargs"].get("goal", (1, 1)) in ((1, 1), [1, 1])
    assert doc["meta"]["step"] <= 300_000
    assert not (FIXED / "train_state.pt").exists()  # optimizer state is not shipped
    lines = (FIXED / "eval.csv").read_text().splitlines()
    assert lines[0].startswith("step,episodes,success_rate")


def test_evaluate_cli_on_the_shipped_checkpoint(capsys):
    # 200 episodes here (500 in `coilbot reproduce` and the report); the committed run measured >= 95 %.
    assert main(["evaluate", str(FIXED), "--episodes", "200", "--seed", "10000", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["episodes"] == 200 and res["success_rate"] >= 0.95
    # Shortest paths (Chebyshev distance to (1,1)) from uniform random starts on the 23x23 lattice average
    # 13.86 steps; a greedy policy that reaches the goal cannot beat that and should stay close to it.
    assert 13.0 < res["mean_steps"] < 1.2 * 13.86


@pytest.mark.slow
def test_reproduce_quick_writes_table_and_curve(tmp_path):
    paths = reproduce(tmp_path, quick=True, full=False)
    names = {p.name for p in paths}
    assert {"dqn.json", "dqn.md", "dqn_learning_curves.png"} <= names
    rows = json.loads((tmp_path / "dqn" / "dqn.json").read_text())
    fixed = [r for r in rows if r["checkpoint"] == "pixels11_fixed"][0]
    assert fixed["success_rate"] >= 0.95 and fixed["episodes"] == 100
    # The paper's configuration, counted in episodes (quick: 100) of at most 50 steps: the fidelity table's slot.
    assert {"dqn_paper.json", "dqn_paper.png"} <= names
    paper = json.loads((tmp_path / "dqn" / "dqn_paper.json").read_text())
    assert paper["episodes"] == 100 and paper["max_steps"] == 50 and paper["steps"] <= 100 * 50
    assert 0.0 <= paper["success_rate_last_100"] <= 1.0 and paper["figure"] == "dqn_paper.png"


@pytest.mark.slow
def test_random_goal_checkpoint_meets_ninety_percent(capsys):
    # The evaluation reported for the random-goal checkpoint: 500 greedy episodes, seeds 10000..10499 -> 94.8 %
    # (seeds 20000..20499: 97.2 %), after 240,000 env steps of training (the budget is 300,000).
    d = checkpoint_dir("pixels11_random")
    doc = json.loads((d / "config.json").read_text())
    cfg = doc["config"]
    assert cfg["env_kwargs"]["goal"] == "random" and cfg["her"] > 0 and cfg["augment"]
    assert doc["meta"]["step"] <= 300_000
    assert (d / "model.safetensors").stat().st_size <= 10 * 2**20
    assert main(["evaluate", str(d), "--episodes", "500", "--seed", "10000", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["success_rate"] >= 0.90
