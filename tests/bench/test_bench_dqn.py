"""The bench's ``dqn`` controller and reproduce's DQN step: the checkpoint slot, empty or holding a shared DQN.

No shared-DQN checkpoint is shipped yet (``data/checkpoints/multi_pixels11``
is empty); these tests point the slot at an empty folder and at a tiny
checkpoint trained here on the pixels-2 env (11x11, 46-pixel frames).
"""

from __future__ import annotations

import json

import pytest

import coilbot.bench.suite as suite
from coilbot.bench import TASKS, run_suite
from coilbot.experiments.bench import dqn_results

pytest.importorskip("torch", reason="the shared DQN needs torch: the 'deep' extra")


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    from coilbot.deep.dqn import DQNConfig
    from coilbot.deep.shared_dqn import train_shared

    task = TASKS["pixels-2"]
    kw = dict(n_robots=2, board=task.board, goals=list(task.goals), cost="sum", off_board=task.off_board,
              grayscale=True, pixels=46, max_steps=8)
    out = tmp_path_factory.mktemp("multi_pixels11")
    train_shared(DQNConfig(env_id="pixels", env_kwargs=kw, total_steps=40, learning_starts=20, train_freq=4,
                           eval_every=40, eval_episodes=2, buffer_size=200, eps_steps=20, checkpoint_every=40,
                           target_update=20, n_step=1), out)
    return out


def test_without_a_checkpoint_the_dqn_records_say_so_and_reproduce_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(suite, "dqn_checkpoint", lambda: tmp_path / "none")
    doc = run_suite(["pixels-2"], quick=True, controllers=["dqn", "cbs"], models=["waypoint"])
    dqn = [r for r in doc["records"] if r["controller"] == "dqn"]
    assert len(dqn) == TASKS["pixels-2"].quick_instances
    assert all(not r["success"] and "no shipped shared-DQN checkpoint" in r["note"] for r in dqn)
    assert all(r["success"] for r in doc["records"] if r["controller"] == "cbs")  # the other controllers still run
    assert dqn_results(tmp_path / "out", full=False) == []


def test_bench_and_reproduce_run_a_checkpoint_in_the_slot(tiny_checkpoint, tmp_path, monkeypatch):
    monkeypatch.setattr(suite, "dqn_checkpoint", lambda: tiny_checkpoint)
    doc = run_suite(["pixels-2"], quick=True, controllers=["dqn"], models=["waypoint"])
    recs = doc["records"]
    assert len(recs) == TASKS["pixels-2"].quick_instances and all(r["note"] == "" for r in recs)
    for r in recs:
        assert (r["makespan"] is not None) == r["success"]
    paths = dqn_results(tmp_path, full=False)
    assert sorted(p.name for p in paths) == ["bench_dqn.json", "bench_dqn.md", "bench_dqn_curve.png"]
    ev = json.loads((tmp_path / "bench_dqn.json").read_text())
    assert ev["episodes"] == 50 and 0.0 <= ev["success_rate"] <= 1.0 and ev["mean_steps"] <= 8
