"""Steps per second of coilbot's SARSA and Q-learning against a plain Gymnasium loop.

Peer: a Python loop over ``gymnasium.make("CliffWalking-v1")`` calling
``env.step`` with an ε-greedy tabular update in NumPy, the way a tutorial
writes it.  coilbot: the compiled kernels on the same MDP
(``TabularMDP.from_gymnasium``), many seeds side by side on every core, and
one seed on one thread.  Same ε = 0.1, α = 0.5, γ = 1 everywhere.

Run: ``.venv/bin/python benchmarks/tabular.py [--quick]``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numba
import numpy as np

from coilbot.mdp.model import TabularMDP
from coilbot.tabular import q_learning, sarsa

ENV_ID = "CliffWalking-v1"


def gymnasium_loop(rule: str, episodes: int, seed: int = 0) -> tuple[int, float]:
    """The peer: env.step in a Python loop with an ε-greedy tabular update; (steps, seconds)."""
    env = gymnasium.make(ENV_ID)
    rng = np.random.default_rng(seed)
    nS, nA = env.observation_space.n, env.action_space.n
    Q = np.zeros((nS, nA))
    alpha, eps, gamma = 0.5, 0.1, 1.0

    def act(s):
        if rng.random() < eps:
            return int(rng.integers(nA))
        ties = np.flatnonzero(Q[s] == Q[s].max())
        return int(ties[rng.integers(len(ties))])

    steps = 0
    t0 = time.perf_counter()
    for ep in range(episodes):
        s, _ = env.reset(seed=seed if ep == 0 else None)
        a = act(s)
        done = False
        while not done:
            s2, r, terminated, truncated, _ = env.step(a)
            done = terminated or truncated
            a2 = act(s2)
            target = Q[s2, a2] if rule == "sarsa" else Q[s2].max()
            Q[s, a] += alpha * (r + (0.0 if terminated else gamma) * target - Q[s, a])
            s, a = s2, a2
            steps += 1
    return steps, time.perf_counter() - t0


def coilbot_run(fn, mdp, episodes: int, seeds) -> tuple[int, float]:
    """One call of a coilbot learner over all seeds; (steps, seconds)."""
    t0 = time.perf_counter()
    res = fn(mdp, episodes=episodes, alpha=0.5, epsilon=0.1, seeds=seeds, start=36)
    dt = time.perf_counter() - t0
    return sum(r.total_steps for r in res), dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller runs")
    args = ap.parse_args()
    peer_eps = 100 if args.quick else 300
    our_eps, n_seeds, one_eps = (2000, 8, 5000) if args.quick else (5000, 32, 40000)
    threads = numba.get_num_threads()
    t0 = time.perf_counter()
    mdp = TabularMDP.from_gymnasium(gymnasium.make(ENV_ID).unwrapped.P, gamma=1.0)
    print(f"{ENV_ID}, eps 0.1, alpha 0.5, gamma 1; numba threads: {threads}; "
          f"TabularMDP.from_gymnasium once: {1e3 * (time.perf_counter() - t0):.1f} ms")
    for name, fn in (("sarsa", sarsa), ("q-learning", q_learning)):
        coilbot_run(fn, mdp, 10, [0])  # compile / load the cached kernels outside the timing
        steps_p, dt_p = gymnasium_loop(name, peer_eps)
        peer = steps_p / dt_p
        steps_m, dt_m = coilbot_run(fn, mdp, our_eps, list(range(n_seeds)))
        many = steps_m / dt_m
        numba.set_num_threads(1)
        try:
            steps_1, dt_1 = coilbot_run(fn, mdp, one_eps, [0])
        finally:
            numba.set_num_threads(threads)
        one = steps_1 / dt_1
        print(f"{name:>10}: gymnasium loop {peer:12,.0f} steps/s ({steps_p} steps)")
        print(f"{name:>10}: coilbot, {n_seeds} seeds on {threads} threads {many:12,.0f} steps/s ({steps_m} steps)"
              f"  ratio {many / peer:8.1f}x")
        print(f"{name:>10}: coilbot, 1 seed on 1 thread {one:12,.0f} steps/s ({steps_1} steps)"
              f"  ratio {one / peer:8.1f}x")


if __name__ == "__main__":
    main()
