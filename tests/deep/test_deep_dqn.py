"""DQN pieces: n-step returns, replay, targets, checkpoints, evaluation, and learning small boards."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from coilbot.deep.checkpoint import resolve
from coilbot.deep.dqn import (
    VARIANTS,
    DQNConfig,
    epsilon,
    evaluate_checkpoint,
    evaluate_policy,
    load_checkpoint,
    make_env,
    td_targets,
    train,
)
from coilbot.deep.networks import PaperCNN, QNetwork
from coilbot.deep.replay import NStep, ReplayBuffer
from coilbot.errors import BadInput


def test_nstep_returns_by_hand():
    ns = NStep(3, 0.5)
    assert ns.push("o0", 0, 1.0, "o1", False, False) == []
    assert ns.push("o1", 1, 2.0, "o2", False, False) == []
    # G = 1 + 0.5*2 + 0.25*4 = 3, bootstrap from o3 with 0.5**3.
    assert ns.push("o2", 2, 4.0, "o3", False, False) == [("o0", 0, 3.0, "o3", False, 0.125)]
    # Termination flushes: from o1: 2 + 0.5*4 + 0.25*8 = 6; from o2: 4 + 0.5*8 = 8; from o3: 8.
    out = ns.push("o3", 3, 8.0, "o4", True, False)
    assert out == [("o1", 1, 6.0, "o4", True, 0.125), ("o2", 2, 8.0, "o4", True, 0.25), ("o3", 3, 8.0, "o4", True, 0.5)]
    # Truncation flushes too but keeps bootstrapping (done False).
    ns.push("p0", 0, 1.0, "p1", False, False)
    assert ns.push("p1", 0, 1.0, "p2", False, True) == [("p0", 0, 1.5, "p2", False, 0.25),
                                                        ("p1", 0, 1.0, "p2", False, 0.5)]


def test_replay_ring_overwrites_oldest_and_keeps_dtype():
    buf = ReplayBuffer(3, (2, 2, 3), np.uint8)
    for k in range(5):
        buf.add(np.full((2, 2, 3), k, np.uint8), k, float(k), np.full((2, 2, 3), k + 1, np.uint8), k == 4, 0.9)
    assert len(buf) == 3 and buf.obs.dtype == np.uint8
    assert sorted(buf.action.tolist()) == [2, 3, 4]
    b = buf.sample(64, np.random.default_rng(0))
    assert set(b["action"].tolist()) == {2, 3, 4}
    assert np.all(b["next_obs"][:, 0, 0, 0] == b["obs"][:, 0, 0, 0] + 1)
    assert np.all(b["done"] == (b["action"] == 4))
    with pytest.raises(BadInput):
        ReplayBuffer(0, (1,), np.float32)


def test_td_targets_double_vs_max():
    qt = torch.tensor([[1.0, 5.0, 2.0], [0.0, 0.0, 3.0]])
    qo = torch.tensor([[9.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    r, done, disc = torch.tensor([1.0, -1.0]), torch.tensor([0.0, 1.0]), torch.tensor([0.5, 0.5])
    assert torch.allclose(td_targets(qt, qo, r, done, disc, double=False), torch.tensor([1.0 + 0.5 * 5.0, -1.0]))
    # Double: the online net picks action 0 in row 0, the target net values it at 1.
    assert torch.allclose(td_targets(qt, qo, r, done, disc, double=True), torch.tensor([1.0 + 0.5 * 1.0, -1.0]))


def test_paper_network_shapes_and_scaling():
    torso = PaperCNN((112, 112, 3))
    conv = [m for m in torso.conv if isinstance(m, torch.nn.Conv2d)]
    assert [(c.out_channels, c.kernel_size, c.stride) for c in conv] == [(16, (8, 8), (4, 4)), (32, (4, 4), (2, 2))]
    # 112 -> (112 - 8)/4 + 1 = 27 -> (27 - 4)/2 + 1 = 12: 32 * 12 * 12 = 4608 features into FC 256.
    assert torso.fc[0].in_features == 4608 and torso.fc[0].out_features == 256
    q = QNetwork("image", (112, 112, 3), 9)
    assert q(torch.zeros(2, 112, 112, 3, dtype=torch.uint8)).shape == (2, 9)
    # Scaling inside: 255 in uint8 == 1.0 in float.
    x = torch.full((1, 112, 112, 3), 255, dtype=torch.uint8)
    assert torch.allclose(q.scale(x), torch.ones(1, 3, 112, 112))
    d = QNetwork("discrete", (5,), 3, dueling=True)
    out = d(torch.tensor([0, 4]))
    assert out.shape == (2, 3)
    # Dueling: mean over actions of Q equals V.
    h = d.torso(d.scale(torch.tensor([0, 4])))
    assert torch.allclose(out.mean(dim=1), d.value(h).squeeze(1), atol=1e-6)


def test_config_variants_epsilon_and_validation():
    cfg = DQNConfig.from_variant("paper", total_steps=100)
    assert (cfg.double, cfg.dueling, cfg.n_step, cfg.optimizer, cfg.loss) == (False, False, 1, "rmsprop", "mse")
    assert DQNConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg
    assert set(VARIANTS) >= {"paper", "double", "dueling", "nstep", "coilbot"}
    c = DQNConfig(eps_start=1.0, eps_end=0.1, eps_steps=100)
    assert [epsilon(s, c) for s in (0, 50, 100, 1000)] == pytest.approx([1.0, 0.55, 0.1, 0.1])
    with pytest.raises(BadInput):
        DQNConfig(optimizer="sgd")
    with pytest.raises(BadInput):
        DQNConfig.from_variant("rainbow")
    with pytest.raises(BadInput):
        DQNConfig(batch_size=0)


def test_evaluate_policy_is_independent_of_batching():
    env = make_env(DQNConfig(env_id="coilbot/Lattice-v0", env_kwargs={"n": 3}))
    rng = np.random.default_rng(0)
    table = rng.integers(9, size=env.observation_space.n)
    act = lambda obs: table[obs]  # noqa: E731
    a = evaluate_policy(act, env, 37, seed=5, batch=1)
    b = evaluate_policy(act, env, 37, seed=5, batch=10)
    assert a == b and a["episodes"] == 37


def _small_cfg(**kw):
    base = dict(env_id="coilbot/Lattice-v0", env_kwargs={"n": 4}, total_steps=20_000, learning_starts=500,
                eps_steps=5_000, eval_every=2_000, eval_episodes=100, stop_success=0.99, buffer_size=10_000,
                target_update=500, checkpoint_every=2_000)
    base.update(kw)
    return DQNConfig(**base)


def test_dqn_learns_the_4x4_lattice_and_checkpoints_round_trip(tmp_path):
    res = train(_small_cfg(), tmp_path, progress=False)
    assert res["final_eval"]["success_rate"] >= 0.99
    cfg, q, meta = load_checkpoint(tmp_path)
    assert cfg == _small_cfg() and meta["step"] == res["steps"]
    ev = evaluate_checkpoint(tmp_path, episodes=200, seed=3)
    assert ev["success_rate"] >= 0.95
    # Optimal mean steps from random starts on the 9x9 lattice to (1,1) is the mean Chebyshev distance
    # (4.59); the learned greedy policy must not wander far from shortest paths.
    pts = [(r, c) for r in range(9) for c in range(9) if (r, c) != (1, 1)]
    cheb = np.mean([max(abs(r - 1), abs(c - 1)) for r, c in pts])
    assert cheb <= ev["mean_steps"] < 1.25 * cheb
    lines = (tmp_path / "eval.csv").read_text().splitlines()
    assert lines[0] == "step,episodes,success_rate,mean_steps,mean_return,wall_s" and len(lines) >= 2


def test_resume_continues_from_the_saved_step(tmp_path):
    cfg = _small_cfg(total_steps=1_000, stop_success=None, eval_every=500, checkpoint_every=500, learning_starts=200)
    first = train(cfg, tmp_path, progress=False)
    assert first["steps"] == 1_000
    cfg2 = _small_cfg(total_steps=1_500, stop_success=None, eval_every=500, checkpoint_every=500, learning_starts=200)
    second = train(cfg2, tmp_path, resume=True, progress=False)
    assert second["steps"] == 1_500
    rows = (tmp_path / "eval.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == [500, 1000, 1500]
    with pytest.raises(BadInput):
        train(cfg2, tmp_path / "empty", resume=True, progress=False)


def test_training_is_deterministic_under_a_seed(tmp_path):
    cfg = _small_cfg(total_steps=800, stop_success=None, eval_every=800, learning_starts=200)
    train(cfg, tmp_path / "a", progress=False)
    train(cfg, tmp_path / "b", progress=False)
    assert (tmp_path / "a" / "train.csv").read_text() == (tmp_path / "b" / "train.csv").read_text()
    assert (resolve(tmp_path / "a") / "model.safetensors").read_bytes() == \
        (resolve(tmp_path / "b") / "model.safetensors").read_bytes()


@pytest.mark.slow
def test_dqn_learns_the_4x4_pixel_board(tmp_path):
    # The paper's network from 112x112x3 frames on the 4x4 board (9x9 lattice), random starts.
    cfg = DQNConfig(env_id="coilbot/Pixels-v0", env_kwargs={"n": 4}, total_steps=30_000, learning_starts=1_000,
                    eps_steps=8_000, eval_every=2_000, eval_episodes=100, stop_success=0.99, buffer_size=20_000,
                    target_update=500)
    train(cfg, tmp_path, progress=False)
    ev = evaluate_checkpoint(tmp_path, episodes=300, seed=7)
    assert ev["success_rate"] >= 0.95


def test_hindsight_goals_come_from_later_in_the_same_episode():
    from coilbot.deep.replay import HindsightEpisodes

    h = HindsightEpisodes(capacity=100)
    h.add([10, 11, 12, 99], [0, 1, 2])  # 99 = off the board: the episode ended lost
    h.add([20, 21], [5])
    rng = np.random.default_rng(0)
    rows = h.sample(400, rng, off=99)
    assert len(rows) == 400
    # Episode 1: t=0 (10->11) takes goals 11 or 12; t=1 (11->12) goal 12; t=2 (12->off) would need goal
    # 12 (the last on-board state, replacing off) = its own start, so it is never drawn.  Episode 2: goal 21.
    allowed = {(10, 0, 11): {11, 12}, (11, 1, 12): {12}, (20, 5, 21): {21}}
    for s0, a, s1, g in rows:
        assert g in allowed[(s0, a, s1)]
    assert {r[3] for r in rows if r[0] == 10} == {11, 12}
    # Capacity drops the oldest episode.
    h.add(list(range(30, 130)), [0] * 99)
    assert len(h.episodes) == 2 and h.size == 100  # 3 + 1 + 99 > 100: the first episode goes


def test_hindsight_batch_rerenders_and_rescores_with_the_env_rule():
    from coilbot.deep.dqn import hindsight_batch
    from coilbot.deep.replay import HindsightEpisodes
    from coilbot.envs.pixels import PixelsEnv

    env = PixelsEnv(3, goal="random")
    h = HindsightEpisodes(100)
    # 7x7 lattice: (3,3)=24 -> (2,3)=17 -> (1,3)=10 -> off (49).
    h.add([24, 17, 10, 49], [0, 0, 0])
    b = hindsight_batch(env, h, 64, np.random.default_rng(1), 0.99)
    assert b["obs"].shape == (64, 112, 112, 3) and b["obs"].dtype == np.uint8
    for i in range(64):
        # Goals are 17 or 10; reaching the goal scores +1 and ends, otherwise -0.01.
        succ = (b["reward"][i] == 1.0)
        assert b["done"][i] == float(succ) and b["reward"][i] in (1.0, -0.01)
    k = int(np.argmax(b["reward"] < 0))  # a transition 24 -> 17 relabelled with goal 10
    assert np.array_equal(b["obs"][k], env.frame_of(24, 10)) and np.array_equal(b["next_obs"][k], env.frame_of(17, 10))
    assert np.all(b["discount"] == np.float32(0.99))


def test_her_and_augmentation_train_end_to_end(tmp_path):
    cfg = DQNConfig(env_id="coilbot/Pixels-v0", env_kwargs={"n": 2, "goal": "random"}, total_steps=600,
                    learning_starts=200, eps_steps=300, eval_every=600, eval_episodes=10, buffer_size=1_000,
                    target_update=100, her=0.5, augment=True)
    res = train(cfg, tmp_path, progress=False)
    assert res["steps"] == 600 and res["final_eval"]["episodes"] == 10
    with pytest.raises(BadInput):
        train(DQNConfig(env_id="coilbot/Lattice-v0", env_kwargs={"n": 2}, her=0.5, total_steps=10), tmp_path / "x",
              progress=False)


class _RecordingWriter:
    """Stands in for TensorBoard's SummaryWriter: keeps every scalar (tag, value, step)."""

    scalars: list = []

    def __init__(self, logdir):
        self.logdir = logdir

    def add_scalar(self, tag, value, step):
        _RecordingWriter.scalars.append((tag, float(value), int(step)))

    def close(self):
        pass


@pytest.fixture
def recorded_scalars(monkeypatch):
    import sys
    import types

    mod = types.ModuleType("torch.utils.tensorboard")
    mod.SummaryWriter = _RecordingWriter
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", mod)
    _RecordingWriter.scalars = []
    return _RecordingWriter.scalars


# Captured by running main at commit 4bab288 (the 211-line train loop, before it was split into Learner /
# update_step / Replay / RunLog) on this config, with the same recording writer; the split must not change
# a single update.  Losses are TensorBoard's train/loss (every 1000 steps), weights the final online network.
PRE_SPLIT_RUNS = {
    "coilbot": {"episodes": 509, "successes": 186, "returns_sum": -150.88, "abs_weight_sum": 106.00513458251953,
                "losses": [(1000, 0.15249840915203094), (2000, 0.15156005322933197)],
                "final_eval": {"episodes": 20, "success_rate": 0.55, "mean_steps": 2.0, "mean_return": 0.09}},
    "paper": {"episodes": 292, "successes": 23, "returns_sum": -259.99, "abs_weight_sum": 96.09107971191406,
              "losses": [(1000, 0.2210334837436676), (2000, 0.2394605427980423)],
              "final_eval": {"episodes": 20, "success_rate": 0.0, "mean_steps": 60.5, "mean_return": -1.001}},
}


@pytest.mark.parametrize("variant", ["coilbot", "paper"])
def test_training_reproduces_the_pre_split_loop(tmp_path, recorded_scalars, variant):
    cfg = DQNConfig.from_variant(variant, env_id="coilbot/Lattice-v0", env_kwargs={"n": 2}, total_steps=2000,
                                 learning_starts=200, eps_steps=1000, eval_every=1000, eval_episodes=20,
                                 target_update=100, buffer_size=2000, hidden=[16, 16])
    res = train(cfg, tmp_path, progress=False, tensorboard=True)  # TensorBoard is opt-in: the writer records
    want = PRE_SPLIT_RUNS[variant]
    rows = [line.split(",") for line in (tmp_path / "train.csv").read_text().splitlines()[1:]]
    assert res["episodes"] == len(rows) == want["episodes"]
    assert sum(int(r[4]) for r in rows) == want["successes"]
    assert sum(float(r[2]) for r in rows) == pytest.approx(want["returns_sum"], rel=1e-9)
    assert res["final_eval"] == pytest.approx(want["final_eval"], rel=1e-9)
    losses = [(step, v) for tag, v, step in recorded_scalars if tag == "train/loss"]
    assert [s for s, _ in losses] == [s for s, _ in want["losses"]]
    assert [v for _, v in losses] == pytest.approx([v for _, v in want["losses"]], rel=1e-5)
    _, q, _ = load_checkpoint(tmp_path)
    assert float(sum(p.detach().abs().sum() for p in q.parameters())) == pytest.approx(want["abs_weight_sum"], rel=1e-5)
    # TensorBoard gets one return and one success per episode, the loss, and every evaluation.
    tags = [t for t, _, _ in recorded_scalars]
    assert tags.count("train/return") == tags.count("train/success") == want["episodes"]
    assert tags.count("eval/success_rate") == 2


def _train_state_equal(a, b) -> bool:
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_train_state_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_train_state_equal(x, y) for x, y in zip(a, b))
    return a == b


def test_resume_restores_everything_the_checkpoint_saved(tmp_path):
    cfg = _small_cfg(total_steps=600, stop_success=None, eval_every=300, checkpoint_every=300, learning_starts=100)
    train(cfg, tmp_path, progress=False)
    ckpt = resolve(tmp_path)
    saved = {name: (ckpt / name).read_bytes() for name in ("model.safetensors", "train.csv", "eval.csv")}
    before = torch.load(ckpt / "train_state.pt", weights_only=True)
    # Nothing left to train: the resumed session only restores the state and writes it back.
    res = train(cfg, tmp_path, resume=True, progress=False)
    assert res["steps"] == 600 and res["final_eval"] is None
    assert resolve(tmp_path) == ckpt
    after = torch.load(ckpt / "train_state.pt", weights_only=True)
    assert before.keys() == after.keys()
    assert _train_state_equal({k: v for k, v in before.items() if k != "wall_s"},
                              {k: v for k, v in after.items() if k != "wall_s"})
    assert {name: (ckpt / name).read_bytes() for name in saved} == saved
    assert {name: (tmp_path / name).read_bytes() for name in ("train.csv", "eval.csv")} == \
        {name: saved[name] for name in ("train.csv", "eval.csv")}  # the live logs agree with the checkpoint


def test_resumed_run_continues_a_fresh_run_step_for_step(tmp_path):
    """Split at an episode boundary and before any update, a resumed run is the same run as an unbroken one.

    The replay buffer is not saved, so only the part of a run that does not learn can continue exactly: the
    ε-greedy actions (the restored RNG), the episode counter (reset seeds) and the logs read back and extended.
    """
    cfg = _small_cfg(total_steps=900, stop_success=None, eval_every=300, checkpoint_every=300, learning_starts=5_000)
    train(cfg, tmp_path / "whole", progress=False)
    rows = (tmp_path / "whole" / "train.csv").read_text().splitlines()
    split = int(rows[len(rows) // 2].split(",")[0])  # the step at which an episode ended mid-run
    assert 0 < split < 900
    first = dataclasses.replace(cfg, total_steps=split)
    train(first, tmp_path / "split", progress=False)
    res = train(cfg, tmp_path / "split", resume=True, progress=False)
    assert res["steps"] == 900
    assert (tmp_path / "split" / "train.csv").read_text() == (tmp_path / "whole" / "train.csv").read_text()
    st_whole = torch.load(resolve(tmp_path / "whole") / "train_state.pt", weights_only=True)
    st_split = torch.load(resolve(tmp_path / "split") / "train_state.pt", weights_only=True)
    assert st_whole["rng"] == st_split["rng"] and st_whole["episode"] == st_split["episode"]
