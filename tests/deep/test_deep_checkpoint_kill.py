"""kill -9 during DQN training, again and again, then --resume: the checkpoint is always one consistent step.

A training session runs in a forked child (torch is imported once, so a session starts in
milliseconds) and is killed with SIGKILL at a random moment drawn from a seeded generator (a
fraction of an uninterrupted run's time): in the middle of an episode, of an evaluation, of a
checkpoint being written, of the pointer switch.  After every kill the run directory must hold exactly one current
checkpoint whose
files agree (weights = the train state's network, config.json, train_state.pt and both logs at
the same step, one train.csv row per episode), and the live logs must never repeat a step.  The
next session resumes from it.  After the last kill one session runs to the end.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import signal
import time

import numpy as np
import pytest
import torch

from coilbot.deep import checkpoint
from coilbot.deep.dqn import EVAL_HEADER, TRAIN_HEADER, DQNConfig, _best_score, _read_csv, train

KILLS = int(os.environ.get("COILBOT_KILL_TIMES", "20"))
CFG = DQNConfig(env_id="coilbot/Lattice-v0", env_kwargs={"n": 2}, total_steps=3_000, learning_starts=100,
                eps_steps=500, eval_every=150, eval_episodes=5, checkpoint_every=50, target_update=100,
                buffer_size=2_000, hidden=[16], stop_success=None)
#: Names a killed session may leave behind, which the next session must remove.
STALE = re.compile(r"^\.(ckpt-\d+\.tmp-[0-9a-f]{8}|.+\.[0-9a-f]{8}\..+)$")


def _session(out: str, resume: bool) -> None:
    torch.set_num_threads(1)
    train(CFG, out, resume=resume, progress=False)
    os._exit(0)


def _weights(path) -> dict:
    from safetensors.torch import load_file

    return load_file(str(path))


def check_consistent(out) -> int:
    """Assert the run directory ``out`` holds one consistent checkpoint; return its step (0 if none yet)."""
    cur = checkpoint.current(out)
    train_live = _read_csv(out / "train.csv", TRAIN_HEADER)
    eval_live = _read_csv(out / "eval.csv", EVAL_HEADER)
    for rows in (train_live, eval_live):  # the live logs never repeat (or reorder) a step
        steps = [r[0] for r in rows]
        assert steps == sorted(set(steps)), steps
    if cur is None:
        return 0
    step = int(cur.name.split("-")[1])
    assert sorted(p.name for p in cur.iterdir()) == sorted(
        ["model.safetensors", "config.json", "train_state.pt", "train.csv", "eval.csv"])
    state = torch.load(cur / "train_state.pt", weights_only=True)
    from coilbot.deep.dqn import read_config

    cfg, meta = read_config(cur / "config.json")
    assert cfg == CFG and meta["step"] == state["step"] == step
    weights = _weights(cur / "model.safetensors")
    assert weights.keys() == state["q"].keys() and all(torch.equal(weights[k], state["q"][k]) for k in weights)
    rows = _read_csv(cur / "train.csv", TRAIN_HEADER)
    assert len(rows) == state["episode"] == meta["episode"]  # one row per episode, episodes 1..E
    assert [r[1] for r in rows] == list(range(1, state["episode"] + 1))
    assert all(r[0] <= step for r in rows) and [r[0] for r in rows] == sorted({r[0] for r in rows})
    evals = [r[0] for r in _read_csv(cur / "eval.csv", EVAL_HEADER)]
    assert evals == list(range(CFG.eval_every, step + 1, CFG.eval_every))  # every evaluation up to the step, once
    assert 0.0 <= state["best_success"] <= 1.0 or (state["best_success"] == -1.0 and not evals)
    return step


def _stale(out) -> list[str]:
    return sorted(p.name for d in (out, out / "best") if d.is_dir() for p in d.iterdir() if STALE.match(p.name))


@pytest.mark.slow
def test_kill_9_at_random_moments_then_resume(tmp_path):
    torch.set_num_threads(1)
    # Warm up in this process (lazy imports, first torch calls), so each forked session starts at once, and time
    # one whole run: kill moments are drawn as fractions of it, so the kills land inside sessions on a fast
    # machine and a slow one alike (about 20 sessions' worth of moments before the run could finish).
    started = time.perf_counter()
    train(CFG, tmp_path / "warm-up", progress=False)
    whole_run = time.perf_counter() - started
    rng = np.random.default_rng(12)
    ctx = multiprocessing.get_context("fork")
    out = tmp_path / "run"
    steps_seen, killed_at, stale_seen, best_seen = [], [], 0, [-1.0]
    for _ in range(KILLS):
        resume = checkpoint.current(out) is not None if out.is_dir() else False
        child = ctx.Process(target=_session, args=(str(out), resume))
        child.start()
        delay = float(rng.uniform(0.005, 0.1)) * whole_run
        child.join(delay)
        if child.is_alive():
            os.kill(child.pid, signal.SIGKILL)
            killed_at.append(delay)
        child.join()
        step = check_consistent(out)
        assert step >= (steps_seen[-1] if steps_seen else 0)  # a resumed run never goes back
        steps_seen.append(step)
        stale_seen += len(_stale(out))
        best_seen.append(_best_score(out / "best"))
        assert best_seen[-1] >= best_seen[-2]  # best/ never holds a worse network than before
        if step == CFG.total_steps:
            break
    # The last session runs to the end; it starts by removing what the kills left.
    child = ctx.Process(target=_session, args=(str(out), checkpoint.current(out) is not None))
    child.start()
    child.join(600)
    assert child.exitcode == 0
    assert check_consistent(out) == CFG.total_steps
    assert _stale(out) == []
    best = checkpoint.current(out / "best")
    assert best is not None and sorted(p.name for p in best.iterdir()) == ["config.json", "model.safetensors"]
    print(f"\n{len(killed_at)} kills (at {', '.join(f'{t:.2f}' for t in killed_at)} s into a session); "
          f"checkpoint steps after each: {steps_seen}; stale temporaries seen after kills: {stale_seen}; "
          f"best/ success after each: {best_seen[1:]}")
    assert len(killed_at) >= min(KILLS, 10)  # the sessions were really cut off, most of them
