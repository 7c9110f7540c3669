"""coilbot's DQN vs Stable-Baselines3's DQN: same network, hyper-parameters and env.

Both train DQN with 3-step returns (SB3's ``n_steps``; no double, no
dueling — SB3's DQN has neither — Huber loss, Adam) with the paper's network (conv 16@8×8/4, conv 32@4×4/2, FC 256,
linear head) on ``coilbot/Pixels-v0`` from 112×112×3 frames, one thread,
and are evaluated greedily with the same function and seeds
(:func:`coilbot.deep.dqn.evaluate_policy`).  Printed, for both, and the
ratios: training steps per second over one run of the same fixed length
(no early stop, evaluation time excluded; the warm-up steps before learning
starts are then the same share of both runs), and environment steps until
the greedy success rate first reaches 95 % (a second run of each, stopped
there).

Default: the 4×4 board (9×9 lattice), at most 8,000 steps each — a few minutes on
a shared 2-core CPU.  ``--long``: the 11×11 board, 300,000 steps, stop at 95 %.

Steps per second are printed per wall second (what a user waits) and per CPU
second of the process (``time.process_time``), which is less sensitive to
other jobs on a shared machine; the load average is printed beside them.
``--repeats R`` times R pairs of throughput runs in alternating order and
prints the median of each.  ``--profile`` prints where coilbot's training
time goes instead (CPU seconds by part of the loop, from ``cProfile``):
environment step and rendering, storing, replay sampling (with hindsight
re-rendering and symmetry copies), the acting forward pass, and in the
update the forward passes, backward pass, gradient clipping and optimizer,
the rest being Python overhead of the loop.  ``--threads T`` sets
``torch.set_num_threads`` for both.

    python benchmarks/dqn.py [--long] [--board N] [--steps S] [--seed S] [--speed-steps S]
                             [--speed-only] [--repeats R] [--threads T] [--profile]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import numpy as np
import torch
import torch._dynamo  # noqa: F401  (imported by the first optimizer either way; not inside a timed run)
from torch import nn


def sb3_run(cfg, eval_every: int, target: float) -> dict:
    import gymnasium as gym
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    from coilbot.deep.dqn import evaluate_policy, make_env

    class PaperFeatures(BaseFeaturesExtractor):
        """The paper's torso on SB3's (B, C, H, W) float input (SB3 scales by 1/255 itself)."""

        def __init__(self, space: gym.spaces.Box):
            super().__init__(space, features_dim=256)
            C, H, W = space.shape
            self.conv = nn.Sequential(nn.Conv2d(C, 16, 8, 4), nn.ReLU(), nn.Conv2d(16, 32, 4, 2), nn.ReLU(),
                                      nn.Flatten())
            with torch.no_grad():
                flat = self.conv(torch.zeros(1, C, H, W)).shape[1]
            self.fc = nn.Sequential(nn.Linear(flat, 256), nn.ReLU())

        def forward(self, x):
            return self.fc(self.conv(x))

    env = make_env(cfg)
    eval_env = make_env(cfg)
    model = DQN(
        "CnnPolicy", env, learning_rate=cfg.lr, buffer_size=cfg.buffer_size, learning_starts=cfg.learning_starts,
        batch_size=cfg.batch_size, tau=1.0, gamma=cfg.gamma, train_freq=cfg.train_freq,
        gradient_steps=cfg.gradient_steps, target_update_interval=cfg.target_update,
        exploration_fraction=cfg.eps_steps / cfg.total_steps, exploration_initial_eps=cfg.eps_start,
        exploration_final_eps=cfg.eps_end, max_grad_norm=cfg.max_grad_norm, seed=cfg.seed, device="cpu",
        n_steps=cfg.n_step,
        policy_kwargs={"features_extractor_class": PaperFeatures, "net_arch": [], "normalize_images": True,
                       "optimizer_kwargs": {"eps": 1.5e-4}},
    )

    class Eval(BaseCallback):
        def __init__(self):
            super().__init__()
            self.eval_s, self.first = 0.0, None

        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every:
                return True
            t = time.perf_counter()

            def act(obs):
                # predict() transposes HWC frames to SB3's CHW and scales them like training does.
                return model.predict(obs, deterministic=True)[0]

            ev = evaluate_policy(act, eval_env, cfg.eval_episodes, seed=1_000_000 + self.num_timesteps)
            self.eval_s += time.perf_counter() - t
            if self.first is None and ev["success_rate"] >= target:
                self.first = self.num_timesteps
                return False
            return True

    cb = Eval()
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=cfg.total_steps, callback=cb, progress_bar=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    steps = model.num_timesteps
    return {"steps": steps, "steps_per_s": steps / (wall - cb.eval_s), "steps_per_cpu_s": steps / cpu,
            "first_step_at_target": cb.first}


def coilbot_run(cfg, out) -> dict:
    from coilbot.deep.dqn import train

    c0 = time.process_time()
    res = train(cfg, out, progress=False)
    # includes building the learner, as SB3's includes nothing of the kind: a bias against us
    cpu = time.process_time() - c0
    return {"steps": res["steps"], "steps_per_s": res["steps_per_s"], "steps_per_cpu_s": res["steps"] / cpu,
            "first_step_at_target": res["first_step_at_target"]}


def throughput(timed, repeats: int) -> tuple[dict, dict]:
    """Median wall and CPU steps/s of ``repeats`` pairs of runs, the order alternating (ours first, then SB3 first)."""
    import tempfile

    ours, theirs = [], []
    for k in range(repeats):
        for who in (("ours", "sb3") if k % 2 == 0 else ("sb3", "ours")):
            if who == "ours":
                with tempfile.TemporaryDirectory() as tmp:
                    ours.append(coilbot_run(timed, tmp))
            else:
                theirs.append(sb3_run(timed, 10**9, 1.0))
    med = lambda runs, key: statistics.median(r[key] for r in runs)  # noqa: E731
    return ({k: med(ours, k) for k in ("steps_per_s", "steps_per_cpu_s")},
            {k: med(theirs, k) for k in ("steps_per_s", "steps_per_cpu_s")})


def profile(cfg) -> None:
    """Print where coilbot's training CPU time goes (see the module docstring).

    The functions of each part are wrapped with CPU timers for one run (a few microseconds per call);
    the update's forward passes are its time less backward, clipping and the optimizer step.
    """
    import tempfile

    import coilbot.deep.dqn as dqn
    from coilbot.envs.pixels import PixelsEnv

    spent: dict[str, float] = {}

    def timed(label, fn):
        def wrapper(*a, **kw):
            c = time.process_time()
            try:
                return fn(*a, **kw)
            finally:
                spent[label] = spent.get(label, 0.0) + time.process_time() - c
        return wrapper

    patches = [(PixelsEnv, "step", "env"), (PixelsEnv, "reset", "env"), (dqn.Replay, "store", "store"),
               (dqn.Replay, "end_episode", "store"), (dqn.Replay, "sample", "sample"), (dqn.Learner, "act", "act"),
               (dqn, "update_step", "update"), (torch.Tensor, "backward", "backward"),
               (torch.optim.Adam, "step", "optimizer"), (torch.optim.RMSprop, "step", "optimizer")]
    if hasattr(dqn, "clip_gradients"):
        patches.append((dqn, "clip_gradients", "clip"))
    patches.append((torch.nn.utils, "clip_grad_norm_", "clip"))
    saved = [(obj, name, getattr(obj, name)) for obj, name, _ in patches]
    for obj, name, label in patches:
        setattr(obj, name, timed(label, getattr(obj, name)))
    try:
        with tempfile.TemporaryDirectory() as tmp:
            c0 = time.process_time()
            res = dqn.train(cfg, tmp, progress=False)
            total = time.process_time() - c0
    finally:
        for obj, name, fn in saved:
            setattr(obj, name, fn)
    g = lambda k: spent.get(k, 0.0)  # noqa: E731
    parts = [
        ("environment step + rendering", g("env")),
        ("storing transitions (n-step returns, replay)", g("store")),
        ("replay sampling (+ hindsight frames, symmetry)", g("sample")),
        ("acting: one forward pass per greedy step", g("act")),
        ("update: forward passes, targets, loss", g("update") - g("backward") - g("clip") - g("optimizer")),
        ("update: backward pass", g("backward")),
        ("update: gradient clipping", g("clip")),
        ("update: optimizer step", g("optimizer")),
    ]
    parts.append(("the rest: loop, logging, target syncs, setup", total - sum(t for _, t in parts)))
    print(f"coilbot training, {res['steps']:,} steps in {total:.1f} CPU s ({res['steps'] / total:.0f} steps per CPU "
          f"s):")
    for label, t in parts:
        print(f"  {label:48s}{t:8.2f} s {100 * t / total:5.1f} %")


def main() -> None:
    import tempfile

    from coilbot.deep.dqn import DQNConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--long", action="store_true", help="11x11 board, 300k steps (hours on a shared CPU)")
    ap.add_argument("--board", type=int, default=None)
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--speed-steps", type=int, default=None, help="length of the throughput runs (default: half of "
                                                                  "--steps)")
    ap.add_argument("--speed-only", action="store_true", help="only the throughput runs, not the runs to 95 %%")
    ap.add_argument("--repeats", type=int, default=1, help="pairs of throughput runs (median)")
    ap.add_argument("--threads", type=int, default=1, help="torch.set_num_threads for both (default 1)")
    ap.add_argument("--profile", action="store_true", help="where coilbot's training time goes, instead of the "
                                                           "comparison")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    board = args.board or (11 if args.long else 4)
    steps = args.steps or (300_000 if args.long else 8_000)
    eval_every = 10_000 if args.long else 1_000
    cfg = DQNConfig.from_variant(
        "paper", env_id="coilbot/Pixels-v0", env_kwargs={"n": board}, total_steps=steps, seed=args.seed,
        optimizer="adam", loss="huber", lr=5e-4, n_step=3, learning_starts=1_000 if not args.long else 2_000,
        eps_steps=max(1, steps // 5) if not args.long else 20_000, target_update=500 if not args.long else 1_000,
        buffer_size=20_000 if not args.long else 30_000, train_freq=4, eval_every=eval_every,
        eval_episodes=100, stop_success=0.95, threads=args.threads,
    )
    print(f"DQN on coilbot/Pixels-v0 {board}x{board} board, paper network, {steps} steps max, {args.threads} "
          f"thread(s), "
          f"train_freq {cfg.train_freq}, batch {cfg.batch_size}, {cfg.n_step}-step returns, stop at 95% greedy success")
    # Throughput: the same number of steps for both, no evaluations, no early stop.
    # eval_episodes=1: the one greedy evaluation train() runs at its last step is not training (SB3 runs none).
    timed = dataclasses.replace(cfg, total_steps=args.speed_steps or steps // 2, stop_success=None, eval_every=10**9,
                                eval_episodes=1)
    if args.profile:
        profile(timed)
        return
    load0 = os.getloadavg()[0]
    ours_speed, theirs_speed = throughput(timed, args.repeats)
    load1 = os.getloadavg()[0]
    print(f"{'':34s}{'coilbot':>12s}{'SB3':>12s}{'ratio':>10s}")
    for key, what in (("steps_per_s", "wall"), ("steps_per_cpu_s", "CPU")):
        label = f"training steps per {what} s ({timed.total_steps:,})"
        print(f"{label:34s}{ours_speed[key]:12.1f}{theirs_speed[key]:12.1f}"
              f"{ours_speed[key] / theirs_speed[key]:10.2f}x")
    print(f"(median of {args.repeats} pair(s); load average {load0:.1f} before, {load1:.1f} after, {os.cpu_count()} "
          f"cores)")
    if not args.speed_only:
        with tempfile.TemporaryDirectory() as tmp:
            ours = coilbot_run(cfg, tmp)
        theirs = sb3_run(cfg, eval_every, 0.95)
        fmt = lambda v: "not reached" if v is None else f"{v:,}"  # noqa: E731
        a, b = ours["first_step_at_target"], theirs["first_step_at_target"]
        ratio = f"{b / a:10.2f}x" if a and b else f"{'-':>10s}"
        print(f"{'env steps to 95% success':34s}{fmt(a):>12s}{fmt(b):>12s}{ratio}")
    print("(ratio > 1: coilbot faster / needs fewer steps)")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
