"""Robot-steps per second of the multi-magnet simulator: 8 robots x 128 rollouts, pair forces included.

The scenario is one joint phase of the issue's target: 8 robots on the
11x11 board, 3 to 4 coils (15-20 mm) apart; four make a centre -> corner
move and four hold their centres, their patterns composed into board-level
currents (:func:`coilbot.physics.multi.board_currents`), under the nominal
noise.  One robot-step is one Heun step of one robot: two evaluations of
every driven coil's force on it, of every other robot's force on it, and
the hard-disc check.  The target is 1e6 robot-steps/s.

For comparison, the single-robot simulator (``Simulator.run``, the peer
here: the same physics without pair forces or contacts, one 4-coil pattern
per robot) and the multi-robot one with one robot per rollout on the same
pattern.  Each figure is the best of ``--repeat`` runs and the median
(typical); the machine's load average is printed with them, because the
2-core machine is shared.

Run: ``.venv/bin/python benchmarks/multi_robot_physics.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from coilbot.actuation import pattern_for_move
from coilbot.layout import CoilArray
from coilbot.physics.multi import board_currents, run_robots
from coilbot.physics.simulator import NOMINAL_NOISE, Simulator

#: Robots' start waypoints (coil centres, lattice (r, c)) and moves: 3-4 coils apart.
ROBOTS = [((3, 3), "NE"), ((3, 11), "STAY"), ((3, 19), "NE"), ((11, 3), "STAY"),
          ((11, 11), "SE"), ((11, 19), "STAY"), ((19, 7), "NW"), ((19, 15), "STAY")]


def _times(fn, repeat: int) -> np.ndarray:
    """Wall and process CPU seconds of each of ``repeat`` calls, shape (repeat, 2)."""
    out = []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        out.append((time.perf_counter() - t, time.process_time() - c))
    return np.array(out)


def _report(label: str, work: int, times: np.ndarray) -> float:
    # per CPU-second: what the kernel costs, whatever else shares the cores
    best, typical = work / times[:, 0].min(), work / np.median(times[:, 0])
    per_cpu = work / np.median(times[:, 1])
    print(f"  {label:60s} best {best:9.4g} /s  typical {typical:9.4g} /s  per CPU-second {per_cpu:9.4g}")
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--repeat", type=int, default=None)
    args = ap.parse_args()
    repeat = args.repeat or (3 if args.quick else 7)

    board = CoilArray(11)
    sim = Simulator(board)
    pats = [pattern_for_move(board, p, a) for p, a in ROBOTS]
    cur, dur = board_currents(board.n_coils, [[board.coil_index(*c) for c in p.coils] for p in pats],
                              [p.currents for p in pats], [p.durations for p in pats])
    starts = np.array([board.lattice.position(*p) for p, _ in ROBOTS])
    N, K = 128, len(ROBOTS)
    steps = int(sum(round(d / sim.dt) for d in dur))
    run_robots(sim, starts, cur, 0.01 * dur, rollouts=N, noise=NOMINAL_NOISE, seed=0)  # compile / load

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; numba threads {numba.get_num_threads()}")
    print(f"8 robots x {N} rollouts on 11x11: {np.count_nonzero(np.any(cur != 0, axis=0))} coils driven, "
          f"{len(dur)} phases, {steps} steps ({steps * sim.dt:.2f} s)")
    last = None

    def multi():
        nonlocal last
        last = run_robots(sim, starts, cur, dur, rollouts=N, noise=NOMINAL_NOISE, seed=1)

    rate = _report("multi-robot simulator, pair forces and contacts", N * K * steps, _times(multi, repeat))
    print(f"    closest approach {last.closest.min() * 1e3:.2f} mm, contacts {int(last.contacts.sum())}")

    pat = pats[0]
    one_cur, one_dur = board_currents(board.n_coils, [[board.coil_index(*c) for c in pat.coils]], [pat.currents],
                                      [pat.durations])
    R = N * K
    one_steps = int(sum(round(d / sim.dt) for d in pat.durations))
    x0 = board.lattice.position(*ROBOTS[0][0])
    sim.run(x0, pat.coil_xy(board), pat.currents, 0.01 * pat.durations, rollouts=R, noise=NOMINAL_NOISE, seed=0)
    t_single = _times(lambda: sim.run(x0, pat.coil_xy(board), pat.currents, pat.durations, rollouts=R,
                                      noise=NOMINAL_NOISE, seed=1), repeat)
    single = _report(f"single-robot Simulator.run, {R} rollouts, 4-coil pattern", R * one_steps, t_single)
    t_one = _times(lambda: run_robots(sim, x0[None], one_cur, one_dur, rollouts=R, noise=NOMINAL_NOISE, seed=1),
                   repeat)
    _report(f"multi-robot simulator, 1 robot x {R} rollouts, same pattern", R * one_steps, t_one)
    print(f"  ratio 8-robot multi / single-robot simulator: {rate / single:.3g}x   "
          f"target 1e6 robot-steps/s: {'met' if rate >= 1e6 else 'NOT met'} (best)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
