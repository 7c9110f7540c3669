"""The shipped shared-DQN checkpoint (two robots, 11x11 pixel env): files, config, and its use by the bench."""

from __future__ import annotations

import json

from coilbot.bench import run_suite
from coilbot.bench.suite import dqn_checkpoint
from coilbot.experiments.bench import dqn_results

SHIPPED = dqn_checkpoint()


def test_shipped_files_and_config():
    assert (SHIPPED / "model.safetensors").stat().st_size <= 10 * 2**20
    assert not (SHIPPED / "train_state.pt").exists()  # optimizer state is not shipped
    doc = json.loads((SHIPPED / "config.json").read_text())
    kw = doc["config"]["env_kwargs"]
    assert doc["config"]["env_id"] == "pixels" and kw["n_robots"] == 2 and kw["board"] == 11
    assert kw["goals"] == [13, 23] and kw["off_board"] == "hold"
    assert (SHIPPED / "eval.csv").read_text().splitlines()[0].startswith("step,episodes,success_rate")


def test_bench_runs_the_shipped_dqn_on_its_task():
    doc = run_suite(["pixels-2"], quick=True, controllers=["dqn"], models=["waypoint"])
    recs = doc["records"]
    assert len(recs) == 5 and all(r["controller"] == "dqn" and r["note"] == "" for r in recs)
    for r in recs:
        assert (r["makespan"] is not None) == r["success"]


def test_reproduce_writes_the_curve_and_the_evaluation(tmp_path):
    paths = dqn_results(tmp_path, full=False)
    assert sorted(p.name for p in paths) == ["bench_dqn.json", "bench_dqn.md", "bench_dqn_curve.png"]
    ev = json.loads((tmp_path / "bench_dqn.json").read_text())
    assert ev["episodes"] == 50 and 0.0 <= ev["success_rate"] <= 1.0
