"""Which coilbot commands a sweep can run, and what each trial's metrics are.

:data:`COMMANDS` is the registry.  An entry says how the sweep fills the
options it owns (the seed, ``--json``, a run directory) and how the
command's ``--json`` output becomes the trial's metrics.  A spec may set
any other option of the command: the options, their types and choices are
read from the typer/click command itself (:func:`command_options`, given
the CLI's click group by the caller, so this package never imports the
CLI above it), so a new option of ``learn`` is sweepable the day it is
added.

Adding a command (``bench``, the robustness study, a ``reproduce`` step
that takes parameters) is one entry::

    COMMANDS["bench"] = SweepCommand(
        "bench",                       # the CLI command, as typed after `coilbot`
        seed_option="seed",            # option the sweep sets from `seeds` (None: no seeds)
        fixed_argv=("--json",),        # appended to every trial's command line
        out_option="out",              # option given the trial's own directory (None: none)
        reserved=(),                   # further options a spec may not set
        metrics=flat_metrics,          # (json output, trial params) -> {name: number}
        timing=("wall_s",),            # metric names that measure time (the table's time.* columns)
    )

The command must print one JSON object on stdout (its last line) when
given ``fixed_argv``, and exit with status 0 on success.  Metrics default to
:func:`flat_metrics`: every number of that object, nested objects joined
with dots, one-element lists unwrapped (bools become 0/1).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from functools import partial
from pathlib import Path

from coilbot.errors import BadInput


def flat_metrics(doc: dict, params: dict | None = None, *, skip: tuple[str, ...] = ()) -> dict[str, float]:
    """The numbers of a JSON object as flat ``{dotted.name: value}`` metrics.

    Nested objects are flattened with ``.``; a list of one element counts
    as that element (``learn --seeds 1`` prints one-element lists); longer
    lists, strings and nulls are dropped; booleans become 0/1.  Keys in
    ``skip`` (top level) are dropped.
    """
    out: dict[str, float] = {}

    def walk(prefix: str, value) -> None:
        while isinstance(value, list) and len(value) == 1:
            value = value[0]
        if isinstance(value, bool):
            out[prefix] = int(value)
        elif isinstance(value, (int, float)):
            if isinstance(value, int) or math.isfinite(value):
                out[prefix] = value
        elif isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)

    walk("", {k: v for k, v in doc.items() if k not in skip})
    return out


def learn_metrics(doc: dict, params: dict) -> dict[str, float]:
    """Metrics of one ``learn --seeds 1 --json`` run.

    ``total_steps`` (time steps over all episodes), ``return_mean`` (mean
    undiscounted return per episode), ``return_last_10pct`` (over the last
    tenth of the episodes, at least one).  On ``--board`` runs also the
    quality of the learned greedy policy from the paper's start state, as
    the paper study measures it (:func:`coilbot.experiments.paper.start_quality`):
    ``optimal_from_start`` (1 if its exact value there equals V*),
    ``optimal_path``, ``reaches_goal`` (0/1) and ``value_loss_start``
    (V* - V_pi at the start).
    """
    returns = [float(x) for x in doc["returns"][0]]
    tail = returns[-max(1, len(returns) // 10):]
    out = {
        "total_steps": int(doc["total_steps"][0]),
        "return_mean": math.fsum(returns) / len(returns),
        "return_last_10pct": math.fsum(tail) / len(tail),
    }
    if params.get("board") is not None:
        out.update(_board_policy_quality(doc["policy"], params))
    return out


def _board_policy_quality(policy_labels: dict, params: dict) -> dict[str, float]:
    import numpy as np

    from coilbot.experiments.paper import start_quality, with_actions
    from coilbot.layout import Lattice
    from coilbot.mdp.builders import paper_start, waypoint_mdp
    from coilbot.mdp.policy import greedy_path
    from coilbot.planning import value_iteration

    # The MDP and start that `learn --board` builds (its defaults: deterministic, -5 per transition, 5 actions).
    n = params["board"]
    step = {} if params.get("step-reward") is None else {"step_reward": params["step-reward"]}
    mdp = with_actions(waypoint_mdp(n, params.get("case", "deterministic"), **step), params.get("actions") or 5)
    s0 = mdp.state_index(Lattice(n).waypoint_number(*paper_start(n)))
    vi = value_iteration(mdp)
    optimal, _ = greedy_path(mdp, vi.policy, s0)
    policy = np.array([mdp.action_index(policy_labels[str(s)]) for s in mdp.states], dtype=np.int64)
    q = start_quality(mdp, policy, s0, float(vi.V[s0]), len(optimal) - 1)
    return {"optimal_from_start": int(q["optimal_from_start"]), "optimal_path": int(q["optimal_path"]),
            "reaches_goal": int(q["reaches_goal"]), "value_loss_start": q["value_loss"]}


def bench_metrics(doc: dict, params: dict) -> dict[str, float]:
    """Metrics of one ``bench --json`` run: ``<task>.<controller>.<model>.<field>`` of every summary row; ``wall_s``."""
    out: dict[str, float] = {"wall_s": float(doc["wall_s"])}
    for row in doc["summary"]:
        key = f"{row['task']}.{row['controller']}.{row['model']}"
        for name in ("success_rate", "makespan", "sum_of_moves", "contacts", "separation_violations", "energy_A2s",
                     "final_error_mm", "time_s"):
            if row[name] is not None:
                out[f"{key}.{name}"] = row[name]
    return out


@dataclass(frozen=True)
class SweepCommand:
    """How a sweep runs one coilbot command (see the module docstring)."""

    name: str
    seed_option: str | None = "seed"
    fixed_argv: tuple[str, ...] = ("--json",)
    out_option: str | None = None
    reserved: tuple[str, ...] = ()
    metrics: Callable[[dict, dict], dict] = flat_metrics
    timing: tuple[str, ...] = ()

    def owned(self) -> set[str]:
        """Option keys the sweep sets itself; a spec may not."""
        return {k for k in (self.seed_option, self.out_option, "json") if k} | set(self.reserved)


#: The sweepable commands.  ``learn`` runs one seed per trial; ``train-dqn``
#: writes its checkpoint into the trial's ``run/`` folder, so an
#: ``evaluate`` sweep can point at it.
COMMANDS: dict[str, SweepCommand] = {
    "learn": SweepCommand("learn", fixed_argv=("--seeds", "1", "--json"), reserved=("seeds",), metrics=learn_metrics),
    "train-dqn": SweepCommand("train-dqn", fixed_argv=("--no-progress", "--json"), out_option="out",
                              reserved=("progress", "resume", "config"), timing=("wall_s", "steps_per_s", "eval_s")),
    "evaluate": SweepCommand("evaluate", metrics=partial(flat_metrics, skip=("episodes",))),  # echoes --episodes
    # bench: one metric per summary row and field, "<task>.<controller>.<model>.<field>"
    "bench": SweepCommand("bench", out_option="out", reserved=("list",), metrics=bench_metrics, timing=("wall_s",)),
}


@dataclass(frozen=True)
class OptionInfo:
    """One parameter of a CLI command, as a spec key.

    ``key`` is the long option without its dashes (``step-reward``) or, for
    a positional argument, its name (``checkpoint``).  ``kind`` is one of
    ``int``, ``float``, ``str``, ``path``, ``bool`` or ``choice``.
    """

    key: str
    flag: str | None  # None for a positional argument
    kind: str
    choices: tuple[str, ...] = ()
    multiple: bool = False
    required: bool = False
    off_flag: str | None = None  # e.g. --no-progress for a --progress/--no-progress switch


def _kind(annotation) -> tuple[str, tuple[str, ...], bool]:
    import typing

    if typing.get_origin(annotation) is list:
        kind, choices, _ = _kind(typing.get_args(annotation)[0])
        return kind, choices, True
    if isinstance(annotation, type) and issubclass(annotation, Enum):
        return "choice", tuple(str(e.value) for e in annotation), False
    if isinstance(annotation, type) and issubclass(annotation, Path):
        return "path", (), False
    for t, name in ((bool, "bool"), (int, "int"), (float, "float"), (str, "str")):
        if annotation is t:
            return name, (), False
    return "str", (), False


def command_options(cli, name: str) -> dict[str, OptionInfo]:
    """``{key: OptionInfo}`` of the command ``name`` of ``cli``, the coilbot click group.

    ``cli`` is ``typer.main.get_command(coilbot.cli.app)`` with every command
    loaded (:func:`coilbot.cli.sweep.coilbot_group`).
    """
    cmd = cli.commands.get(name)
    if cmd is None:
        raise BadInput(f"no coilbot command {name!r}; commands: {', '.join(sorted(cli.commands))}")
    out = {}
    for p in cmd.params:
        kind, choices, multiple = _kind(p.type_descriptor.annotation)
        if p.param_type_name == "argument":
            info = OptionInfo(p.name, None, kind, choices, multiple, p.required)
        else:
            flag = next((o for o in p.opts if o.startswith("--")), p.opts[0])
            off = p.secondary_opts[0] if p.secondary_opts else None
            info = OptionInfo(flag.lstrip("-"), flag, kind, choices, multiple, p.required, off)
        out[info.key] = info
    return out


def sweep_command(name: str, where: str = "spec") -> SweepCommand:
    """The registry entry of ``name``, or BadInput (prefixed by ``where``) naming the sweepable commands."""
    if name not in COMMANDS:
        raise BadInput(f"{where}: command = {name!r} cannot be swept; choose one of {', '.join(COMMANDS)} "
                       "(new ones are registered in coilbot.sweep.commands.COMMANDS)")
    return COMMANDS[name]


def format_value(value) -> str:
    """A parameter value as the command line spells it (floats round-trip exactly)."""
    return repr(value) if isinstance(value, float) else str(value)


def command_argv(cmd: SweepCommand, opts: dict[str, OptionInfo], params: dict, seed: int | None,
                 trial_dir: Path) -> list[str]:
    """The argument list after ``coilbot`` for one trial, positional arguments first.

    ``opts`` comes from :func:`command_options`.
    """
    positional, options = [], []
    for key, value in params.items():
        info = opts[key]
        values = value if info.multiple else [value]
        if info.flag is None:
            positional += [format_value(v) for v in values]
        elif info.kind == "bool":
            flag = info.flag if value else info.off_flag
            if flag is not None:
                options.append(flag)
        else:
            for v in values:
                options += [info.flag, format_value(v)]
    if cmd.seed_option is not None:
        options += [opts[cmd.seed_option].flag, str(seed)]
    if cmd.out_option is not None:
        options += [opts[cmd.out_option].flag, str(trial_dir / "run")]
    return [cmd.name, *positional, *options, *cmd.fixed_argv]
