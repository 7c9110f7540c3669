"""``coilbot solve FILE``: exact planning on an MDP file."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot.cli import _options, app
from coilbot.errors import BadInput

Method = _options.choices(
    "Method", "The dynamic-programming methods of ``coilbot solve``.",
    "evaluate", "policy-iteration", "value-iteration", "q-iteration", "modified-policy-iteration",
)
Sweep = _options.choices("Sweep", "Synchronous (Jacobi) or in-place (Gauss-Seidel) sweeps.", "sync", "in-place")


def solve_file(
    path: Path,
    method: str,
    *,
    sweep: str = "sync",
    tol: float = 1e-10,
    max_iter: int | None = None,
    gamma: float | None = None,
    trace: bool = False,
    epsilon: float | None = None,
) -> dict:
    """Solve an MDP file; return the JSON-ready result object of ``coilbot solve --json``."""
    from coilbot import planning
    from coilbot.mdp.io import mdp_from_json, policy_from_json, read_json_file, read_mdp
    from coilbot.mdp.model import label_text

    if path.suffix.lower() == ".npz":
        mdp, pi = read_mdp(path), None
    else:
        obj = read_json_file(path)
        mdp = mdp_from_json(obj, source=str(path))
        pi = policy_from_json(obj, mdp, source=str(path))
    if gamma is not None:
        mdp = mdp.with_gamma(gamma)
    if trace and method in ("policy-iteration", "modified-policy-iteration"):
        raise BadInput(f"--trace is available for evaluate, value-iteration and q-iteration, not {method}")
    if epsilon is not None and method in ("evaluate", "policy-iteration"):
        raise BadInput(f"--epsilon (the span stopping rule) is for value-iteration, q-iteration and "
                       f"modified-policy-iteration, not {method}; use --tol")
    if method == "evaluate":
        if pi is None:
            raise BadInput(f"{path}: --method evaluate needs a 'policy' field in the file")
        res = planning.policy_evaluation(mdp, pi, theta=tol, sweep=sweep, max_iter=max_iter, trace=trace)
    elif method == "value-iteration":
        res = planning.value_iteration(mdp, theta=tol, epsilon=epsilon, sweep=sweep, max_iter=max_iter, trace=trace)
    elif method == "q-iteration":
        res = planning.q_value_iteration(mdp, theta=tol, epsilon=epsilon, sweep=sweep, max_iter=max_iter, trace=trace)
    elif method == "policy-iteration":
        res = planning.policy_iteration(mdp, theta=tol, max_iter=max_iter)
    elif method == "modified-policy-iteration":
        res = planning.modified_policy_iteration(mdp, theta=tol, epsilon=epsilon, max_iter=max_iter)
    else:
        raise BadInput(f"unknown method {method!r}; choose one of {', '.join(m.value for m in Method)}")

    states, actions = mdp.states, mdp.actions
    out = {
        "method": method,
        "V": {label_text(s): float(v) for s, v in zip(states, res.V)},
        "Q": {label_text(s): {label_text(a): float(q) for a, q in zip(actions, row)} for s, row in zip(states, res.Q)},
        "policy": {
            label_text(s): (None if mdp.terminal[k] else actions[int(res.policy[k])]) for k, s in enumerate(states)
        },
        "iterations": int(res.iterations),
        "deltas": [float(d) for d in res.deltas],
        "converged": bool(res.converged),
    }
    if trace:
        # Q iteration traces Q tables; report V = max_a Q (0 at terminals).
        tr = res.trace if res.trace.ndim == 2 else res.trace.max(axis=2)
        out["trace"] = [{label_text(s): float(v) for s, v in zip(states, row)} for row in tr]
    return out


def _print_table(result: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    typer.echo(f"{result['method']}: {result['iterations']} iteration(s)"
               + ("" if result["converged"] else " (stopped by --max-iter)"))
    table = Table()
    table.add_column("state")
    table.add_column("V", justify="right")
    table.add_column("policy")
    for s, v in result["V"].items():
        act = result["policy"][s]
        table.add_row(s, f"{v:.6g}", "-" if act is None else str(act))
    Console().print(table)


@app.command()
def solve(
    file: Path = typer.Argument(..., help="MDP file (.json as in the README, or .npz)."),
    method: Method = typer.Option(Method.value_iteration, "--method", help="Planning algorithm."),
    sweep: Sweep = typer.Option(Sweep.sync, "--sweep", help="Synchronous or in-place (Gauss-Seidel) sweeps, for "
                                                            "evaluate, value-iteration and q-iteration."),
    tol: float = typer.Option(1e-10, "--tol", help="Stop when a sweep changes no value by this much (Δ < θ)."),
    epsilon: float = typer.Option(
        None, "--epsilon",
        help="MDPtoolbox's rule instead of --tol: stop when the span of a sweep's change is below ε(1-γ)/γ, "
             "so the greedy policy is ε-optimal (value-iteration, q-iteration, modified-policy-iteration).",
    ),
    max_iter: int = typer.Option(None, "--max-iter", help="Stop after at most this many sweeps."),
    gamma: float = typer.Option(None, "--gamma", help="Discount factor, overriding the file's."),
    trace: bool = typer.Option(False, "--trace", help="Include V after every sweep."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of a table."),
) -> None:
    """Solve an MDP file exactly: evaluate its policy, or find an optimal one."""
    result = solve_file(
        file, method.value, sweep=sweep.value, tol=tol, max_iter=max_iter, gamma=gamma, trace=trace, epsilon=epsilon
    )
    if as_json:
        typer.echo(json.dumps(result, allow_nan=False))
    else:
        _print_table(result)
        if trace:
            for k, row in enumerate(result["trace"]):
                typer.echo(f"sweep {k}: " + " ".join(f"{v:.6g}" for v in row.values()))
