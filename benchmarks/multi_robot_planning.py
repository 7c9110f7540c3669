"""Joint planning: CBS and prioritized planning on coil boards, and CBS against pymapf on grids.

1. CBS, 8 robots on the 11x11 board's waypoint graph under the default
   separation rule (6 lattice units = 15.12 mm): planning time over random
   instances (fixed seed; starts and goals drawn so that the rule allows
   them), each with a 1 s limit; the median counts an unsolved instance at
   the limit.  Also at smaller separations, for context.
2. Prioritized planning, 32 robots on the 32x32 board (default separation)
   and on a plain 32x32 grid (classic vertex/swap conflicts): median time,
   instances solved, and the sum of costs over its lower bound (the sum of
   the robots' own shortest distances).
3. Plain 4-connected grid MAPF (classic rule) solved by coilbot's CBS and by
   the ``pymapf`` package's CBS (``pymapf.solve(problem, "cbs")``), same
   instances: both sums of costs (they must be equal, both being optimal)
   and the time ratio.

Times are wall clock (``perf_counter``) with the process's CPU time
(``process_time``) beside them: on a shared machine the CPU time is what the
planner itself spent (the kernels are single-threaded).

Run: ``.venv/bin/python benchmarks/multi_robot_planning.py [--quick]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from coilbot.planning.mapf import (
    ClassicRule,
    InfeasiblePlan,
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


def cbs_on_board(n_instances: int, separation: float, robots: int = 8, limit: float = 1.0) -> None:
    rule = SeparationRule(board_graph(11), separation)
    conflict_table(rule)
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
    print(f"  k = {separation:3.0f} ({separation * 2.52:5.2f} mm): median {shown}  solved within {limit:.0f} s: "
          f"{solved:3d}/{n_instances}  (median CT nodes of the solved: {np.median(nodes) if nodes else float('nan'):.0f})")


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer instances")
    args = parser.parse_args()
    n = 20 if args.quick else 100
    print("CBS, 8 robots, 11x11 board waypoint graph (265 nodes), sum of costs, 1 s limit each:")
    for k in (6, 4, 2):
        cbs_on_board(n, k)
    print("Prioritized planning, 32 robots:")
    prioritized_32(5 if args.quick else 20)
    print("CBS against pymapf on plain grid MAPF (classic conflicts):")
    against_pymapf(5 if args.quick else 20, 8, 6)
    against_pymapf(5 if args.quick else 20, 16, 8)


if __name__ == "__main__":
    main()
