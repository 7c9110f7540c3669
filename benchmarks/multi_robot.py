"""Several robots on one board: joint planning and the multi-magnet simulator, one script.

Planning (``coilbot.planning.mapf``):

1. CBS, 8 robots on the 11x11 board's waypoint graph: under the
   physics-derived rule (:class:`~coilbot.planning.mapf.physics.PhysicsRule`,
   the default of ``coilbot plan``; the board-edge corners, which no robot
   can be held at beside another, left out) and under fixed separations of
   6, 4 and 2 lattice units (15.12, 10.08 and 5.04 mm): planning time over
   random instances (fixed seed; starts and goals drawn so that the rule
   allows them), each with a 1 s limit; the median counts an unsolved
   instance at the limit.
2. Prioritized planning, 32 robots on the 32x32 board (6 lattice units) and
   on a plain 32x32 grid (classic vertex/swap conflicts): median time,
   instances solved, and the sum of costs over its lower bound (the sum of
   the robots' own shortest distances).
3. Plain 4-connected grid MAPF (classic rule) solved by coilbot's CBS and by
   the ``pymapf`` package's CBS (``pymapf.solve(problem, "cbs")``, the peers
   extra), same instances: both sums of costs (they must be equal, both
   being optimal) and the time ratio.

Physics (``coilbot.physics.multi``):

4. Robot-steps per second of the multi-magnet simulator: 8 robots x 128
   rollouts on the 11x11 board, 3 to 4 coils (15-20 mm) apart; four make a
   centre -> corner move and four hold their centres, their patterns
   composed into board-level currents
   (:func:`coilbot.physics.multi.board_currents`), under the nominal noise.
   One robot-step is one Heun step of one robot: two evaluations of every
   driven coil's force on it, of every other robot's force on it, and the
   hard-disc check.  The target is 1e6 robot-steps/s.  For comparison, the
   single-robot simulator (``Simulator.run``, the peer here: the same
   physics without pair forces or contacts, one 4-coil pattern per robot)
   and the multi-robot one with one robot per rollout on the same pattern.
   Each figure is the best of ``--repeat`` runs and the median (typical).

Times are wall clock (``perf_counter``) with the process's CPU time
(``process_time``) beside them, and the load average is printed: on the
shared 2-core machine the CPU time is what the code itself spent.

Run: ``.venv/bin/python benchmarks/multi_robot.py [--quick] [--repeat N]``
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
from coilbot.planning.mapf import (
    ClassicRule,
    InfeasiblePlan,
    PhysicsRule,
    SeparationRule,
    board_graph,
    cbs_plan,
    conflict_table,
    grid_graph,
    prioritized_plan,
    random_problem,
)


def lower_bound(problem) -> int:
    g = problem.graph
    return int(sum(g.distances(int(gl))[s] for s, gl in zip(problem.starts, problem.goals)))


def cbs_on_board(n_instances: int, rule, label: str, robots: int = 8, limit: float = 1.0) -> None:
    t = time.perf_counter()
    conflict_table(rule)
    built = time.perf_counter() - t
    rng = np.random.default_rng(0)
    problems = [random_problem(rule, robots, rng) for _ in range(n_instances)]
    times, cpu, solved, nodes = [], [], 0, []
    for p in problems:
        t, c = time.perf_counter(), time.process_time()
        try:
            jp = cbs_plan(p, time_limit=limit)
            solved += 1
            nodes.append(jp.stats["nodes_generated"])
        except InfeasiblePlan:
            pass
        times.append(min(time.perf_counter() - t, limit))
        cpu.append(min(time.process_time() - c, limit))
    if solved * 2 > n_instances:
        shown = f"{np.median(times) * 1e3:8.2f} ms (CPU {np.median(cpu) * 1e3:7.2f} ms)"
    else:
        shown = f"  > {limit:.0f} s (more than half unsolved)  "
    print(f"  {label:28s} median {shown}  solved within {limit:.0f} s: {solved:3d}/{n_instances}  "
          f"(median CT nodes of the solved: {np.median(nodes) if nodes else float('nan'):.0f}; "
          f"conflict table built in {built:.2f} s)")


def prioritized_32(n_instances: int) -> None:
    for name, rule in (("32x32 board, k = 6", SeparationRule(board_graph(32), 6)),
                       ("32x32 grid, classic", ClassicRule(grid_graph(32, 32)))):
        conflict_table(rule)
        rng = np.random.default_rng(0)
        problems = [random_problem(rule, 32, rng) for _ in range(n_instances)]
        prioritized_plan(problems[0])  # JIT warm-up (cached on disk)
        times, cpu, ratios, solved = [], [], [], 0
        for p in problems:
            t, c = time.perf_counter(), time.process_time()
            try:
                jp = prioritized_plan(p)
                solved += 1
                ratios.append(jp.sum_of_costs / lower_bound(p))
            except InfeasiblePlan:
                pass
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        print(f"  {name:22s} median {np.median(times) * 1e3:8.2f} ms (CPU {np.median(cpu) * 1e3:7.2f} ms)  "
              f"solved {solved}/{n_instances}  sum of costs / lower bound {np.mean(ratios):.3f}")


def grid_instances(n_instances: int, size: int, agents: int, density: float, seed: int = 1):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n_instances:
        blocked = np.flatnonzero(rng.random(size * size) < density)
        rule = ClassicRule(grid_graph(size, size, obstacles=[int(b) for b in blocked]))
        try:
            p = random_problem(rule, agents, rng)
        except InfeasiblePlan:
            continue
        out.append((blocked, p))
    return out


def against_pymapf(n_instances: int, size: int, agents: int, density: float = 0.15) -> None:
    import pymapf

    instances = grid_instances(n_instances, size, agents, density)
    cbs_plan(instances[0][1])  # JIT warm-up
    t_ours = t_peer = 0.0
    equal = both = 0
    for blocked, p in instances:
        g = p.graph
        cells = [divmod(int(g.labels[u]), size) for u in range(g.n_nodes)]
        grid = np.zeros((size, size), dtype=int)
        grid.flat[blocked] = 1
        problem = pymapf.MAPFProblem(pymapf.GridMap(grid.tolist()), [
            pymapf.Agent(f"r{i}", start=cells[s], goal=cells[gl]) for i, (s, gl) in enumerate(zip(p.starts, p.goals))
        ])
        t = time.perf_counter()
        peer = pymapf.solve(problem, "cbs", time_limit=30.0)
        t_peer += time.perf_counter() - t
        t = time.perf_counter()
        try:
            ours = cbs_plan(p, time_limit=30.0).sum_of_costs
        except InfeasiblePlan:
            ours = None
        t_ours += time.perf_counter() - t
        if peer is not None and ours is not None:
            both += 1
            equal += peer.sum_of_costs == ours
    print(f"  {n_instances} instances, {size}x{size} grid, {density:.0%} obstacles, {agents} agents: "
          f"both solved {both}, equal sums of costs {equal}/{both}")
    print(f"  pymapf CBS {t_peer:8.3f} s   coilbot CBS {t_ours:8.3f} s   ratio (pymapf / coilbot) "
          f"{t_peer / t_ours:6.1f}x")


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


def physics(repeat: int) -> None:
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer instances and repeats")
    parser.add_argument("--repeat", type=int, default=None, help="simulator runs per figure")
    args = parser.parse_args()
    n = 20 if args.quick else 100
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print("CBS, 8 robots, 11x11 board waypoint graph, sum of costs, 1 s limit each:")
    cbs_on_board(n, PhysicsRule.for_board(11, unholdable=False), "physics-derived rule")
    graph = board_graph(11)
    for k in (6, 4, 2):
        cbs_on_board(n, SeparationRule(graph, k), f"k = {k} ({k * 2.52:5.2f} mm)")
    print("Prioritized planning, 32 robots:")
    prioritized_32(5 if args.quick else 20)
    print("CBS against pymapf on plain grid MAPF (classic conflicts):")
    against_pymapf(5 if args.quick else 20, 8, 6)
    against_pymapf(5 if args.quick else 20, 16, 8)
    print("Multi-magnet simulator:")
    physics(args.repeat or (3 if args.quick else 7))


if __name__ == "__main__":
    main()
