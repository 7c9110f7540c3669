"""``coilbot learn``: model-free tabular learning on a board, a Gymnasium env or an MDP file."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks, limits
from coilbot.cli import _options, app
from coilbot.errors import BadInput

Algo = _options.choices(
    "Algo", "The learners ``coilbot learn --algo`` offers.",
    "sarsa", "paper-sarsa", "q-learning", "expected-sarsa", "mc-es", "mc-soft", "mc-off-policy",
)
Case = _options.CASE
WindowUnit = _options.choices("WindowUnit", "What the paper-SARSA refresh window ``W`` counts.", "episodes", "steps")


#: Runs with more episodes than this (over all seeds) report progress, seed chunk by seed chunk.
PROGRESS_EPISODES = 2000


def build_problem(board, case, step_reward, env, mdp_file, actions=None, board_file=None):
    """The TabularMDP or env id to learn on, and its start state (or None)."""
    given = [x is not None for x in (board if board_file is None else board_file, env, mdp_file)]
    if sum(given) != 1:
        raise BadInput("give exactly one of --board N (or --board-file FILE), --env GYMNASIUM_ID or --mdp FILE")
    if given[0]:
        from coilbot.experiments.paper import with_actions
        if board is not None:
            limits.board_size(board)
        from coilbot.mdp.builders import paper_start, waypoint_mdp

        lat = _options.resolve_board(board, board_file).lattice
        kw = {} if step_reward is None else {"step_reward": float(step_reward)}
        if actions not in (None, 4, 5):
            raise BadInput(f"--actions must be 4 (NE, SE, SW, NW, the paper's) or 5 (with STAY), got {actions}")
        mdp = with_actions(waypoint_mdp(lat, case, **kw), actions or 5)
        return mdp, lat.waypoint_number(*paper_start(lat))
    for value, flag in ((step_reward, "--step-reward"), (actions, "--actions")):
        if value is not None:
            raise BadInput(f"{flag} applies to --board only")
    if env is not None:
        return env, None
    from coilbot.mdp.io import read_mdp

    return read_mdp(mdp_file), None


def learner_kwargs(algo: str, alpha, epsilon, max_steps, window=None, window_unit=None) -> dict:
    """Keyword arguments of the learner for the CLI's options (None = the learner's default)."""
    kw = {}
    if alpha is not None:
        _checks.probability(alpha, "--alpha")
    if epsilon is not None:
        _checks.probability(epsilon, "--epsilon")
    if max_steps is not None:
        kw["max_steps"] = max_steps
    for value, name in ((window, "window"), (window_unit, "window_unit")):
        if value is not None:
            if algo != "paper-sarsa":
                raise BadInput(f"--{name.replace('_', '-')} applies to --algo paper-sarsa only")
            kw[name] = value
    if algo.startswith("mc-"):
        if alpha is not None:
            raise BadInput(f"{algo} averages returns and takes no step size; drop --alpha")
        if algo == "mc-es":
            if epsilon is not None:
                raise BadInput("mc-es explores by its random starts and follows the greedy policy; drop --epsilon")
            return kw
    elif alpha is not None:
        kw["alpha"] = alpha
    elif algo != "paper-sarsa":
        kw["alpha"] = 0.1
    if epsilon is not None:
        kw["epsilon"] = epsilon
    return kw


def run_learner(algo: str, problem, start, *, episodes: int, seeds: list[int], kwargs: dict, progress: bool):
    """Run ``algo`` on every seed, in chunks so the progress can advance; returns the results."""
    from coilbot.progress import Task
    from coilbot.tabular import CONTROL

    fn = CONTROL[algo]
    if start is not None and algo != "mc-es":
        kwargs = dict(kwargs, start=start)
    if not progress:
        return list(fn(problem, episodes=episodes, seeds=seeds, **kwargs))
    import numba

    chunk = max(1, numba.get_num_threads())
    out = []
    with Task(f"{algo}: seeds of {episodes} episodes", len(seeds)) as task:
        for i in range(0, len(seeds), chunk):
            part = seeds[i:i + chunk]
            out.extend(fn(problem, episodes=episodes, seeds=part, **kwargs))
            task.advance(len(part))
    return out


def to_json(algo: str, episodes: int, results) -> dict:
    """The ``--json`` object: per-seed totals and returns, policy and Q of the first seed."""
    first = results[0]
    return {
        "algo": algo,
        "episodes": episodes,
        "seeds": [r.seed for r in results],
        "total_steps": [r.total_steps for r in results],
        "returns": [[float(x) for x in r.returns] for r in results],
        "policy": {str(s): a for s, a in first.policy_labels().items()},
        "Q": {str(s): {str(a): float(first.Q[i, j]) for j, a in enumerate(first.actions)}
              for i, s in enumerate(first.states)},
    }


@app.command()
def learn(
    algo: Algo = typer.Option(..., "--algo", help="Learner."),
    board: int = typer.Option(
        None, "--board", help="Board size, coils per side: learn on the paper's waypoint MDP of that board."),
    board_file: Path = _options.board_file_option(),
    case: Case = typer.Option(Case.deterministic, "--case", help="Board transitions (with --board)."),
    step_reward: float = typer.Option(None, "--step-reward", help="Reward per ordinary transition (with --board; "
                                                                  "default -5)."),
    env: str = typer.Option(None, "--env",
                            help="Gymnasium environment id with discrete spaces (e.g. CliffWalking-v1)."),
    mdp: str = typer.Option(None, "--mdp", help="MDP file (JSON or NPZ, as `coilbot solve` reads)."),
    episodes: int = typer.Option(500, "--episodes", help="Episodes per seed."),
    seeds: int = typer.Option(1, "--seeds", help="Number of seeds, run side by side: S, S+1, ..."),
    alpha: float = typer.Option(None, "--alpha", help="Constant step size (default 0.1; paper-sarsa: exp(-4e/E))."),
    epsilon: float = typer.Option(None, "--epsilon", help="Constant exploration rate (default 0.1; paper-sarsa: "
                                                          "exp(-3e/E))."),
    seed: int = typer.Option(0, "--seed", help="First seed."),
    max_steps: int = typer.Option(None, "--max-steps", help="Step cap per episode (default 10000; mc-es 1000)."),
    actions: int = typer.Option(None, "--actions", help="With --board: 5 (NE, SE, SW, NW, STAY; default) or the "
                                "paper's 4 (no STAY)."),
    window: int = typer.Option(None, "--window", help="paper-sarsa: policy-update window W (default 5)."),
    window_unit: WindowUnit = typer.Option(None, "--window-unit", help="paper-sarsa: what W counts (default "
                                           "episodes; the paper reading: steps)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object: algo, episodes, total_steps, returns, "
                                                       "policy, Q."),
) -> None:
    """Learn a policy with a tabular model-free method; board runs start at the centre of coil (N, N)."""
    limits.SEEDS.check(_checks.positive_int(seeds, "--seeds"), "--seeds")
    limits.EPISODES.check(_checks.positive_int(episodes, "--episodes"), "--episodes")
    _checks.seed(seed, "--seed")
    problem, start = build_problem(board, case.value, step_reward, env, mdp, actions, board_file)
    kwargs = learner_kwargs(algo.value, alpha, epsilon, max_steps, window,
                            None if window_unit is None else window_unit.value)
    seed_list = list(range(seed, seed + seeds))
    progress = episodes * seeds > PROGRESS_EPISODES
    results = run_learner(algo.value, problem, start, episodes=episodes, seeds=seed_list, kwargs=kwargs,
                          progress=progress)
    if as_json:
        typer.echo(json.dumps(to_json(algo.value, episodes, results), allow_nan=False))
        return
    import numpy as np
    from rich.console import Console
    from rich.table import Table

    tail = max(1, episodes // 10)
    table = Table(title=f"{algo.value}, {episodes} episodes")
    for col in ("seed", "total steps", f"mean return, last {tail}", "mean length, last {tail}".format(tail=tail)):
        table.add_column(col, justify="right")
    for r in results:
        table.add_row(str(r.seed), str(r.total_steps), f"{np.mean(r.returns[-tail:]):.4g}",
                      f"{np.mean(r.lengths[-tail:]):.4g}")
    Console().print(table)
    if start is not None:
        from coilbot.mdp.policy import greedy_path

        path, reached = greedy_path(problem, results[0].policy, problem.state_index(start))
        labels = " ".join(str(problem.states[k]) for k in path) + ("" if reached else " ...")
        typer.echo(f"greedy path of seed {results[0].seed} from state {start}: {labels}")

