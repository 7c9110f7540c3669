"""Running the benchmark suite: controllers, the two models, the records (see :mod:`coilbot.bench`)."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from coilbot.bench.tasks import BenchTask, get_tasks
from coilbot.errors import BadInput
from coilbot.physics.robot import N52_DISC
from coilbot.planning.mapf import InfeasiblePlan, Problem
from coilbot.progress import Task

#: Controllers in the order they run.
CONTROLLERS: tuple[str, ...] = ("exact", "cbs", "prioritized", "iql", "jal", "dqn")

#: Models every result is measured on.
MODELS: tuple[str, ...] = ("waypoint", "sim")

#: ``exact`` runs where the joint state space (V^R) is at most this.
EXACT_STATES = 5_000

#: ``cbs`` runs for at most this many robots.
CBS_ROBOTS = 8

#: Schema id written into every document.
SCHEMA = "coilbot.bench/1"

#: The slot of the shared-DQN checkpoint (``coilbot/data/checkpoints/<name>``; empty: none is shipped yet).
DQN_CHECKPOINT = "multi_pixels11"


def dqn_checkpoint():
    """Directory of the shipped shared-DQN checkpoint (it may be absent)."""
    from coilbot.physics.table import shipped_dir

    return shipped_dir() / "checkpoints" / DQN_CHECKPOINT


def _applicable(task: BenchTask, controller: str, problem: Problem) -> str:
    """Empty when ``controller`` runs on the task, else why not."""
    V, R = problem.graph.n_nodes, problem.n_robots
    if controller == "exact" and (R > 2 or V ** R > EXACT_STATES):
        return f"exact search only for 2 robots and at most {EXACT_STATES} joint states"
    if controller == "cbs" and R > CBS_ROBOTS:
        return f"CBS only up to {CBS_ROBOTS} robots"
    if controller == "jal" and R != 2:
        return "the joint-action learner is for 2 robots"
    if controller == "dqn" and not task.dqn:
        return "the shipped DQN was trained on pixels-2 only"
    return ""


def _plan(controller: str, problem: Problem, quick: bool) -> tuple[np.ndarray | None, float, str]:
    """Node paths (R, T + 1) of a planner, its seconds, and a note on failure."""
    from coilbot.planning.mapf import cbs_plan, exact_plan, prioritized_plan

    t0 = time.perf_counter()
    limit = 2.0 if quick else 10.0
    try:
        if controller == "exact":
            plan = exact_plan(problem, "sum")
        elif controller == "cbs":
            plan = cbs_plan(problem, "sum", time_limit=limit)
        else:
            plan = prioritized_plan(problem, "sum", time_limit=limit)
    except InfeasiblePlan as exc:
        return None, time.perf_counter() - t0, f"{exc.reason}: {exc}"
    return np.asarray(plan.paths), time.perf_counter() - t0, ""


def _learned(controller: str, task: BenchTask, problem: Problem, quick: bool, seed: int):
    """A policy ``nodes -> actions`` learned on (or shipped for) the instance, its seconds, and a note."""
    from coilbot.envs.multi_core import JointBoard
    from coilbot.tabular.multi import JointTask, independent_learning, joint_action_learning

    t0 = time.perf_counter()
    if controller == "dqn":
        return _dqn_policy(problem), time.perf_counter() - t0, ""
    world = JointTask(JointBoard(task.board, problem.rule, task.off_board), problem.goals, problem.starts[None],
                      max_steps=_max_steps(problem))
    episodes = 20_000 if quick else 100_000
    learn = independent_learning if controller == "iql" else joint_action_learning
    res = learn(world, episodes=episodes, seed=seed)
    return res.actions, time.perf_counter() - t0, ""


def _max_steps(problem: Problem) -> int:
    d = max(int(problem.graph.distances(int(g))[s]) for s, g in zip(problem.starts, problem.goals))
    return 3 * d + 10


def _dqn_policy(problem: Problem):
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        raise BadInput("the dqn controller needs torch: pip install 'coilbot[deep]'")
    from coilbot.deep import checkpoint
    from coilbot.deep.shared_dqn import greedy_actions, load_shared

    path = checkpoint.resolve(dqn_checkpoint())
    if not (path / "model.safetensors").is_file():
        raise BadInput(f"no shipped shared-DQN checkpoint at {path}")
    _, q, env = load_shared(path)

    def act(nodes):
        env.nodes, env.goals = np.asarray(nodes, dtype=np.int64), problem.goals
        obs = {f"robot_{i}": env.observe(i) for i in range(len(nodes))}
        return np.array(list(greedy_actions(q, obs).values()), dtype=np.int64)

    return act


# -- measuring a result on the two models ------------------------------------------


def _record(task, instance, controller, model, **fields) -> dict:
    rec = {"task": task.name, "instance": instance, "controller": controller, "model": model, "success": False,
           "makespan": None, "sum_of_moves": 0, "contacts": 0, "separation_violations": 0, "energy_A2s": 0.0,
           "final_error_mm": None, "time_s": 0.0, "note": ""}
    rec.update(fields)
    return rec


def plan_actions(board, paths: np.ndarray) -> np.ndarray:
    """The waypoint action of every robot in every phase of a joint plan, shape (T, R) (STAY for a hold)."""
    from coilbot.envs.multi_core import STAY

    T = paths.shape[1] - 1
    out = np.full((T, paths.shape[0]), STAY, dtype=np.int64)
    for t in range(T):
        for i, (u, v) in enumerate(zip(paths[:, t], paths[:, t + 1])):
            if u != v:
                out[t, i] = int(np.flatnonzero(board.target[u] == v)[0])
    return out


def waypoint_metrics(board, problem: Problem, paths: np.ndarray, coils) -> dict:
    """The record's metrics of a joint path (R, T + 1) on the waypoint model."""
    from coilbot.envs.multi_physics import energy, phase_currents
    from coilbot.planning.mapf.problem import robot_costs
    from coilbot.planning.mapf.rules import min_swept_distance

    graph, moves = board.graph, board.graph.moves
    P = graph.positions * graph.unit_m
    R, T1 = paths.shape
    contacts, violations, joules = 0, 0, 0.0
    D = N52_DISC.diameter  # the simulator's default robot: centres closer than this touch
    acts = plan_actions(board, paths)
    for t in range(T1 - 1):
        u, v = paths[:, t], paths[:, t + 1]
        ids = [moves.find(int(a), int(b)) for a, b in zip(u, v)]
        close = False
        for i in range(R):
            for j in range(i + 1, R):
                violations += int(board.refuses(ids[i], ids[j]))
                close |= bool(min_swept_distance(P[u[i]], P[v[i]], P[u[j]], P[v[j]]) < D)
        contacts += int(close)
        try:
            joules = None if joules is None else joules + energy(*phase_currents(coils, board.points(u), acts[t]))
        except BadInput:
            joules = None  # two patterns drive one coil differently: no single board frame exists
    at_goal = paths[:, -1] == problem.goals
    err = np.linalg.norm(P[paths[:, -1]] - P[problem.goals], axis=1).mean() * 1e3
    ok = bool(at_goal.all()) and violations == 0
    return {"success": ok, "makespan": int(robot_costs(paths, problem.goals).max()) if ok else None,
            "sum_of_moves": int(np.sum(paths[:, 1:] != paths[:, :-1])), "contacts": contacts,
            "separation_violations": violations, "energy_A2s": joules, "final_error_mm": float(err)}


def sim_metrics(task: BenchTask, problem: Problem, policy, phases: int, seed: int) -> dict:
    """The record's metrics of a policy ``(t, nodes) -> actions`` on the multi-magnet simulator."""
    from coilbot.envs.multi_physics import MultiPhysicsEnv

    labels = problem.graph.labels
    env = MultiPhysicsEnv(problem.n_robots, task.board, starts=labels[problem.starts].tolist(),
                          goals=labels[problem.goals].tolist(), rule=problem.rule, max_steps=phases,
                          off_board=task.off_board)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    t, moves, contacts, refused, joules, ok = 0, 0, 0, 0, 0.0, False
    while env.agents:
        _, _, _, _, infos = env.step(dict(zip(env.possible_agents, (int(a) for a in policy(t, env.nodes)))))
        t += 1
        first = infos[env.possible_agents[0]]
        moves += sum(int(infos[a]["moved"]) for a in infos)
        refused += sum(int(infos[a]["refused"]) for a in infos) + first["violations"]
        contacts += first["contacts"]
        joules += first["energy"]
        ok = first["is_success"]
    err = np.linalg.norm(env.xy - env.goal_xy, axis=1).mean() * 1e3
    return {"success": bool(ok), "makespan": t if ok else None, "sum_of_moves": moves, "contacts": contacts,
            "separation_violations": refused, "energy_A2s": joules, "final_error_mm": float(err),
            "time_s": time.perf_counter() - t0}


# -- the suite ---------------------------------------------------------------------------


def _run_controller(task, k, problem, controller, quick, models, seed) -> list[dict]:
    from coilbot.envs.multi_core import STAY, JointBoard
    from coilbot.layout import CoilArray
    from coilbot.tabular.multi import JointTask, rollout

    why = _applicable(task, controller, problem)
    if why:
        return []
    board = JointBoard(task.board, problem.rule, task.off_board)
    if controller in ("exact", "cbs", "prioritized"):
        paths, secs, note = _plan(controller, problem, quick)
        if paths is None:
            return [_record(task, k, controller, m, time_s=secs, note=note) for m in models]
        acts = plan_actions(board, paths)

        def policy(t, nodes):
            return acts[t] if t < len(acts) else np.full(len(nodes), STAY)

        phases = len(acts) + 3
    else:
        try:
            act, secs, note = _learned(controller, task, problem, quick, seed)
        except BadInput as exc:
            return [_record(task, k, controller, m, note=str(exc)) for m in models]
        world = JointTask(board, problem.goals, problem.starts[None], max_steps=_max_steps(problem))
        t0 = time.perf_counter()
        run = rollout(world, act, problem.starts)
        secs += time.perf_counter() - t0
        paths = run["paths"]

        def policy(t, nodes):
            return act(nodes)

        phases = world.max_steps
    out = []
    for model in models:
        if model == "waypoint":
            m = waypoint_metrics(board, problem, paths, CoilArray(task.board))
            if controller in ("iql", "jal", "dqn"):
                m["separation_violations"] += run["refused"]
            out.append(_record(task, k, controller, model, time_s=secs, **m))
        else:
            out.append(_record(task, k, controller, model, **sim_metrics(task, problem, policy, phases, seed + k)))
    return out


def run_suite(names: Sequence[str] = (), *, quick: bool = False, controllers: Sequence[str] = (),
              models: Sequence[str] = MODELS, seed: int = 0) -> dict:
    """Every applicable controller on every instance of the named tasks; the JSON document.

    Progress (one unit per task) goes through :mod:`coilbot.progress`.

    Parameters
    ----------
    names : sequence of str
        Task names (default all of :data:`~coilbot.bench.tasks.TASKS`).
    quick : bool
        The quick suite: fewer instances, shorter training and time limits.
    controllers : sequence of str
        Subset of :data:`CONTROLLERS` (default all).
    models : sequence of str
        Subset of :data:`MODELS`.
    seed : int
        Offset of the random instances' seeds and the learners' seed.

    Returns
    -------
    dict
        ``{"schema", "quick", "seed", "tasks", "records", "summary", "wall_s"}``
        (``docs/bench_schema.json``).
    """
    tasks = get_tasks(names)
    ctrls = list(controllers) or list(CONTROLLERS)
    for name, allowed, what in ((ctrls, CONTROLLERS, "controller"), (list(models), MODELS, "model")):
        bad = [c for c in name if c not in allowed]
        if bad:
            raise BadInput(f"unknown bench {what}(s) {', '.join(bad)}; choose from {', '.join(allowed)}")
    t0 = time.perf_counter()
    records, described = [], []
    with Task("bench: tasks", len(tasks)) as bar:
        for task in tasks:
            bar.update(bar.done, note=task.name)
            problems = task.problems(quick=quick, seed_offset=seed)
            described.append({"name": task.name, "description": task.description, "board": task.board,
                              "n_robots": task.n_robots, "obstacles": list(task.obstacles),
                              "instances": len(problems), "separation": task.separation})
            for k, problem in enumerate(problems):
                for c in ctrls:
                    records += _run_controller(task, k, problem, c, quick, list(models), seed)
            bar.advance()
    return {"schema": SCHEMA, "quick": bool(quick), "seed": int(seed), "tasks": described, "records": records,
            "summary": summarise(records), "wall_s": time.perf_counter() - t0}


def summarise(records: list[dict]) -> list[dict]:
    """One row per (task, controller, model): success rate and means over the instances."""
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        groups.setdefault((r["task"], r["controller"], r["model"]), []).append(r)
    rows = []
    for (task, ctrl, model), rs in groups.items():
        ok = [r for r in rs if r["success"]]

        def mean(key, among=rs):
            vals = [r[key] for r in among if r[key] is not None]
            return float(np.mean(vals)) if vals else None

        rows.append({"task": task, "controller": ctrl, "model": model, "instances": len(rs),
                     "success_rate": len(ok) / len(rs), "makespan": mean("makespan", ok),
                     "sum_of_moves": mean("sum_of_moves"), "contacts": int(sum(r["contacts"] for r in rs)),
                     "separation_violations": int(sum(r["separation_violations"] for r in rs)),
                     "energy_A2s": mean("energy_A2s"), "final_error_mm": mean("final_error_mm"),
                     "time_s": mean("time_s")})
    return rows
