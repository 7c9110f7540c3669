"""``coilbot mdp``: write a board MDP in the file format ``coilbot solve`` reads."""

from __future__ import annotations

from pathlib import Path

import typer

from coilbot import limits
from coilbot.cli import _options, app
from coilbot.errors import BadInput

Kind = _options.choices("Kind", "The MDP builders of ``coilbot mdp``.", "waypoint", "lattice", "physics")
Case = _options.CASE


def build_mdp(
    kind: str,
    board,
    *,
    case: str | None = None,
    step_reward: float | None = None,
    gamma: float = 0.9,
    rollouts: int | None = None,
    seed: int | None = None,
    obstacles: list[str] = (),
    rig_file=None,
):
    """Build the MDP that ``coilbot mdp`` writes; a TabularMDP.

    ``board`` is a :class:`~coilbot.boardfile.Board` (:func:`resolve_board`):
    the waypoint and lattice MDPs take its lattice, the physics MDP its coils,
    simulator and pattern numbers.
    ``None`` means "the builder's default" for ``case`` and ``step_reward``;
    ``rollouts``, ``seed`` and ``rig_file`` (a :class:`~coilbot.physics.rig.RigFile`)
    apply to the physics MDP only.
    """
    from coilbot.mdp import builders

    if kind not in ("waypoint", "lattice", "physics"):
        raise BadInput(f"unknown MDP kind {kind!r}; choose waypoint, lattice or physics")
    kw = {} if step_reward is None else {"step_reward": step_reward}
    if kind == "lattice":
        _refuse_rollouts(kind, rollouts, seed, rig_file)
        return builders.lattice_mdp(board.lattice, case or "deterministic", gamma=gamma, obstacles=list(obstacles),
                                    **kw)
    obs = []
    for o in obstacles:
        try:
            obs.append(int(o))
        except ValueError:
            raise BadInput(f"waypoint obstacles are paper state numbers, got {o!r}") from None
    if kind == "waypoint":
        _refuse_rollouts(kind, rollouts, seed, rig_file)
        return builders.waypoint_mdp(board.lattice, case or "deterministic", gamma=gamma, obstacles=obs, **kw)
    if case is not None:
        raise BadInput("--case does not apply to the physics MDP: its transitions are estimated from simulated "
                       "rollouts")
    from coilbot.mdp.physics import physics_mdp

    return physics_mdp(
        board.coils, rollouts=200 if rollouts is None else rollouts, seed=0 if seed is None else seed, gamma=gamma,
        obstacles=obs, sim=board.simulator() if rig_file is None else None, params=board.params(),
        rig=None if rig_file is None else rig_file.rig, prior=None if rig_file is None else rig_file.prior, **kw,
    ).mdp


def _refuse_rollouts(kind: str, rollouts, seed, rig_file=None) -> None:
    if rollouts is not None or seed is not None or rig_file is not None:
        raise BadInput(f"--rollouts, --seed and --rig apply to the physics MDP only, not to the {kind} MDP")


@app.command("mdp")
def mdp_command(
    kind: Kind = typer.Argument(..., help="waypoint (paper states 1..W + 'off'), lattice ('r,c' + 'off'), or physics."),
    board: int = typer.Option(None, "--board", help=_options.BOARD_HELP),
    board_file: Path = _options.board_file_option(),
    case: Case = typer.Option(None, "--case", help="deterministic (default) or stochastic (slip 0.8/0.1/0.05/0.05)."),
    step_reward: float = typer.Option(
        None, "--step-reward", help="Reward per ordinary move (default -5 waypoint, -0.01 lattice; paper case 2: -15)."
    ),
    gamma: float = typer.Option(0.9, "--gamma", help="Discount factor."),
    rollouts: int = typer.Option(None, "--rollouts", help="Physics MDP: simulated rollouts per (state, action) "
                                                          "(default 200)."),
    seed: int = typer.Option(None, "--seed", help="Physics MDP: random seed (default 0)."),
    obstacle: list[str] = typer.Option(
        None, "--obstacle", help="Blocked states: paper numbers (waypoint, physics) or 'r,c' (lattice): "
        "--obstacle 100 101 ..."
    ),
    rig: Path = typer.Option(None, "--rig", help="Physics MDP: a rig file (TOML, as `coilbot calibrate` "
                             "writes); its [prior] table, if any, spreads every rollout."),
    out: Path = typer.Option(..., "--out", help="Output file: .json or .npz (both keep the state labels)."),
    as_json: bool = typer.Option(False, "--json", help='Print {"out", "name", "states", "actions", "gamma"}.'),
) -> None:
    """Write a waypoint, lattice or physics-estimated MDP for ``coilbot solve``."""
    from coilbot.cli.calibrate import load_rig_file
    from coilbot.mdp.io import write_mdp

    _options.out_file(out, (".json", ".npz"))
    if board is not None:
        limits.board_size(board)
    mdp = build_mdp(
        kind.value, _options.resolve_board(board, board_file), case=None if case is None else case.value,
        step_reward=step_reward, gamma=gamma,
        rollouts=rollouts, seed=seed, obstacles=list(obstacle or []),
        rig_file=None if rig is None else load_rig_file(rig),
    )
    write_mdp(mdp, out)
    if as_json:
        import json

        typer.echo(json.dumps({"out": str(out), "name": mdp.name, "states": mdp.n_states, "actions": mdp.n_actions,
                               "gamma": mdp.gamma}))
        return
    typer.echo(f"wrote {out}: {mdp.name}, {mdp.n_states} states, {mdp.n_actions} actions, gamma {mdp.gamma:g}")
