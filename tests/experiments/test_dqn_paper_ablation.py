"""The paper's DQN configuration (issue 14 item 2), its episode-counted run, and the ablation table."""

import csv
import json

import pytest

from coilbot.cli import main
from coilbot.deep import checkpoint
from coilbot.deep.dqn import DQNConfig, build_network, make_env, train
from coilbot.deep.networks import PaperCNN
from coilbot.errors import BadInput
from coilbot.experiments import dqn as exp
from coilbot.sweep import shipped_spec


def test_paper_config_is_the_published_one():
    cfg = exp.paper_config(3000)
    # Section V.E: RMSProp on the squared error, a plain (not double, not dueling) one-step DQN.
    assert (cfg.optimizer, cfg.loss, cfg.double, cfg.dueling, cfg.n_step) == ("rmsprop", "mse", False, False, 1)
    # Section V.F: 3000 episodes of at most 50 steps (Fig. 11), so at most 150,000 steps.
    assert cfg.total_episodes == 3000 and cfg.total_steps == 3000 * 50
    env = make_env(cfg)
    assert env.max_steps == 50 and env.action_space.n == 9  # 9 discrete actions, section V.D
    assert env.observation_space.shape == (112, 112, 3)  # "size 112*112"
    assert env.rewards == (0.0, 1.0, -1.0)  # terminal rewards only
    assert isinstance(build_network(cfg, env).torso, PaperCNN)


def test_a_run_counted_in_episodes_stops_after_exactly_that_many(tmp_path):
    cfg = DQNConfig(env_id="coilbot/Pixels-v0", env_kwargs={"n": 2, "goal": "random", "max_steps": 6},
                    total_steps=10_000, total_episodes=7, learning_starts=10, eps_steps=50, eval_every=10_000,
                    eval_episodes=5, buffer_size=500, target_update=20)
    res = train(cfg, tmp_path, progress=False)
    rows = (tmp_path / "train.csv").read_text().splitlines()[1:]
    assert res["episodes"] == 7 and len(rows) == 7
    lengths = [int(r.split(",")[3]) for r in rows]
    assert res["steps"] == sum(lengths) <= 7 * 6  # stopped at the 7th episode's end, not at total_steps
    assert res["final_eval"]["episodes"] == 5  # the last greedy evaluation ran at the stop
    with pytest.raises(BadInput, match="total_episodes must be a positive integer, got 0"):
        DQNConfig(total_episodes=0)


def _ablation_cases():
    import tomllib

    doc = tomllib.loads(shipped_spec("dqn_ablation").read_text(encoding="utf-8"))
    return [{k: str(v) for k, v in case.items()} for case in doc["cases"]]


def test_every_case_of_the_shipped_ablation_removes_one_ingredient():
    labels = [exp.ablation_label(case) for case in _ablation_cases()]
    assert labels[0] == "shipped recipe (all of them)"
    assert sorted(labels[1:]) == sorted(label for _, label in exp.ABLATED.values())  # each once, nothing twice


def test_the_shipped_ablation_spec_loads_as_train_dqn_trials():
    from coilbot.cli.sweep import coilbot_group
    from coilbot.sweep.spec import load_spec

    spec = load_spec(shipped_spec("dqn_ablation"), cli=coilbot_group())
    assert spec.command.name == "train-dqn" and len(spec.trials) == 7 * 3  # 7 settings, 3 seeds each
    assert {t.params["steps"] for t in spec.trials} == {300_000}
    assert {t.params["goal"] for t in spec.trials} == {"random"}


def test_ablation_table_from_a_sweep_results_table(tmp_path):
    # Two settings, two seeds each: success 0.9 and 1.0 (mean 0.95), and 0.5 and 0.7 (mean 0.6).
    cols = ["trial_id", "seed", "status", "attempts", "param.augment", "param.her", "param.double",
            "metric.final_eval.success_rate", "metric.steps"]
    rows = [["a0", 0, "ok", 1, "true", "0.5", "", 0.9, 300000], ["a1", 1, "ok", 1, "true", "0.5", "", 1.0, 240000],
            ["b0", 0, "ok", 1, "true", "0.5", "false", 0.5, 300000],
            ["b1", 1, "ok", 1, "true", "0.5", "false", 0.7, 300000],
            ["b2", 2, "failed", 1, "true", "0.5", "false", "", ""]]
    with open(tmp_path / "results.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        w.writerows(rows)
    text, table = exp.ablation_table(tmp_path)
    assert [r["setting"] for r in table] == ["shipped recipe (all of them)", "no Double DQN"]
    assert table[0]["success"][0] == pytest.approx(0.95) and table[1]["success"][0] == pytest.approx(0.6)
    # 95 % t-interval, 1 degree of freedom: 12.706 * sd / sqrt(2) = 12.706 * 0.1414 / 1.414 = 1.27 (0.5 and 0.7)
    assert table[1]["success"][1] == pytest.approx(12.706 * 0.1414214 / 2 ** 0.5, rel=1e-3)
    assert (table[1]["seeds_ok"], table[1]["seeds_failed"]) == (2, 1)
    assert "| no Double DQN | 2 | 60 ± 127 | 300,000 |" in text


def test_train_dqn_ablation_flags_reach_the_config(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train-dqn", "--env", "coilbot/Lattice-v0", "--board", "2", "--steps", "200", "--eval-every", "200",
            "--eval-episodes", "3", "--no-double", "--no-dueling", "--n-step", "2", "--optimizer", "rmsprop",
            "--eps-steps", "150", "--out", str(out), "--json", "--no-progress"]
    assert main(argv) == 0
    cfg = json.loads((checkpoint.resolve(out) / "config.json").read_text())["config"]  # the current checkpoint
    assert (cfg["double"], cfg["dueling"], cfg["n_step"], cfg["optimizer"], cfg["eps_steps"], cfg["eval_episodes"]) == \
        (False, False, 2, "rmsprop", 150, 3)
    assert json.loads(capsys.readouterr().out)["final_eval"]["episodes"] == 3
