"""A DQN checkpoint in the closed loop on the virtual rig: success over random start/goal pairs, and ms per frame.

Issue 14 item 6 asks for >= 95 % of 100 random start/goal pairs reached on
the virtual rig with the simulated camera, at <= 5 ms of inference per frame
on one CPU core.  This draws ``--pairs`` distinct start/goal waypoint pairs
(seeded), runs :class:`coilbot.control.pixel_policy.CheckpointPolicy` in
:func:`coilbot.control.loop.run_loop` on a :class:`~coilbot.control.loop.VirtualRig`
for each, and prints the success rate beside value iteration's on the same
pairs (the peer: the same loop acting on the tracked state).  Inference is
timed per frame (wall and thread CPU time) with one torch thread: the warp of the camera frame to the
view (camera checkpoints) or the rendering of the tracked state (baseline),
plus the network's forward pass, i.e. everything the policy adds to a loop
step.

    python benchmarks/camera_policy.py CHECKPOINT [--pairs 100] [--seed 0] [--max-steps 60] [--no-dp]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch


def pairs(lattice, count: int, seed: int) -> list[tuple[int, int]]:
    """``count`` (start, goal) paper numbers, start != goal, drawn uniformly."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        s, g = (int(x) for x in rng.integers(1, lattice.n_waypoints + 1, size=2))
        if s != g:
            out.append((s, g))
    return out


class Timed:
    """The policy, with the wall and CPU time (this thread's) of each frame (observe + act) recorded."""

    def __init__(self, policy):
        self.policy, self.times, self._t = policy, [], (0.0, 0.0)

    def observe(self, frame, tracker):
        t = (time.perf_counter(), time.thread_time())
        self.policy.observe(frame, tracker)
        self._t = (time.perf_counter() - t[0], time.thread_time() - t[1])

    def __call__(self, state):
        t = (time.perf_counter(), time.thread_time())
        action = self.policy(state)
        self.times.append((self._t[0] + time.perf_counter() - t[0], self._t[1] + time.thread_time() - t[1]))
        return action


def main() -> None:
    from coilbot.control.loop import VirtualRig, dp_policy
    from coilbot.control.pixel_policy import CheckpointPolicy
    from coilbot.hardware.camera import SimulatedCamera
    from coilbot.layout import Lattice

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--pairs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-steps", type=int, default=60)
    ap.add_argument("--no-dp", action="store_true", help="skip the value-iteration runs")
    args = ap.parse_args()
    torch.set_num_threads(1)
    probe = CheckpointPolicy(args.checkpoint, Lattice(11), 1)
    n = probe.env.n
    lat = Lattice(n)
    camera = SimulatedCamera(lat, seed=args.seed)
    reached = {"checkpoint": 0, "dp": 0}
    times, moves = [], []
    todo = pairs(lat, args.pairs, args.seed)
    for k, (start, goal) in enumerate(todo):
        policy = Timed(CheckpointPolicy(args.checkpoint, lat, goal))
        with VirtualRig(n, start, seed=k, camera=camera) as rig:
            res = rig.run(policy, goal, max_steps=args.max_steps)
        reached["checkpoint"] += res.reached
        times += policy.times
        moves.append(res.steps)
        if not args.no_dp:
            with VirtualRig(n, start, seed=k, camera=camera) as rig:
                reached["dp"] += rig.run(dp_policy(n, goal), goal, max_steps=args.max_steps).reached
        print(f"pair {k + 1}/{len(todo)}: {start} -> {goal} {'reached' if res.reached else res.stop_reason} "
              f"in {res.steps} moves", flush=True)
    print(f"checkpoint {args.checkpoint} ({'camera image' if probe.camera else 'rendered tracked state'}), "
          f"{n}x{n} board, {len(todo)} random start/goal pairs, at most {args.max_steps} moves")
    print(f"  reached the goal: checkpoint {reached['checkpoint']}/{len(todo)} "
          f"({reached['checkpoint'] / len(todo):.0%})" + ("" if args.no_dp else
          f", value iteration {reached['dp']}/{len(todo)} ({reached['dp'] / len(todo):.0%})"))
    ms = np.array(times).reshape(-1, 2) * 1e3
    for k, what in enumerate(("wall", "CPU (this thread; less sensitive to a shared machine)")):
        print(f"  inference per frame, 1 torch thread, {what}: median {statistics.median(ms[:, k]):.2f} ms, "
              f"95th percentile {np.percentile(ms[:, k], 95):.2f} ms over {len(ms)} frames")


if __name__ == "__main__":
    main()
