"""One fidelity table: every number the paper publishes, ours beside it, and whether they match.

Each row of :data:`ROWS` quotes the paper (the exact words, so a test can
find them in the text), names the quantity, and says where our value comes
from: a constant of the code (the board, the coils, the drivers) or a key
of a results file another ``reproduce`` step wrote (``results/*.json``).
A row whose file or key is not there yet reads "not yet computed", so the
table can be written before every step exists (the paper's DQN run, the
robot separation from the pair physics).  :func:`lookup` is that small
table's mechanism: ``lookup(file, key)``, the key a dotted path through
the JSON (integers index lists).

Rules: ``"equal"`` (the same number or word), ``"spread"`` (the paper's one
run within 2 sd of our mean over seeds), ``("range", lo, hi)`` (ours in
``[lo, hi]``, for "around" and "approximately"), ``("holds", prefix)`` (a
claim: ours is a verdict sentence, a match when it starts with ``prefix``),
``"n/a"`` (nothing to compare: another machine, a figure lost in the text),
``"figure"`` (a figure another step draws: "drawn" once its file names it).

Slots other steps fill (file, key): the paper's DQN run
``dqn/dqn_paper.json`` (``episodes``, ``max_steps``,
``success_rate_last_100``, ``figure``), the robot separation
``multi_robot.json`` (``separation_mm.rest``), the physics-estimated
stochasticity ``physics_mdp.json`` (``moves.0.p_target``).

Writes ``paper_fidelity.md`` / ``.json``; it reads the other steps' files
under ``out``, so it runs last.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coilbot.experiments import md_table
from coilbot.files import write_json, write_text

#: Where the paper's text lives in this project (the test checks every quote against it when it is there).
PAPER_TEXT = Path("/work/shared/seeds/002_68fefdc2df36cca7.txt")
#: How many of our seed-to-seed sds a single published run may lie from our mean and still match.
SPREAD_SD = 2.0


#: Every verdict a row can get.
VERDICTS = ("match", "mismatch", "not comparable", "drawn", "not yet computed")


class NotComputed(Exception):
    """A value another step has not written (yet)."""


@dataclass(frozen=True)
class Row:
    """One published number (or claim) and ours.

    Attributes
    ----------
    section : str
        Where the paper gives it.
    quantity : str
        What it is.
    paper : str
        The number as printed (a substring of ``quote``).
    quote : str
        The paper's words, verbatim.
    ours : callable
        ``ours(results_dir) -> value``: a number, a string, or ``(mean, sd)``;
        raises :class:`NotComputed` when its source is missing.
    rule : str or tuple
        How to compare (see the module docstring).
    reading : str
        How we read or compute ours.
    why : str
        The reason when they differ (or why they cannot be compared).
    """

    section: str
    quantity: str
    paper: str
    quote: str
    ours: Callable[[Path], object]
    rule: object = "equal"
    reading: str = ""
    why: str = ""


def const(value_fn: Callable[[], object]) -> Callable[[Path], object]:
    """A value of the code itself (computed when the table is built; no results file)."""
    return lambda _out: value_fn()


def lookup(file: str, key: str, *, sd_key: str | None = None, scale: float = 1.0) -> Callable[[Path], object]:
    """A value from ``out / file`` at the dotted ``key`` (with ``sd_key``: a (mean, sd) pair), times ``scale``."""

    def read(out: Path):
        path = Path(out) / file
        if not path.is_file():
            raise NotComputed(f"{file} not written")
        obj = json.loads(path.read_text())
        vals = [_dig(obj, k, file) for k in (key, sd_key) if k is not None]
        vals = [v * scale if isinstance(v, (int, float)) and not isinstance(v, bool) else v for v in vals]
        return tuple(vals) if sd_key else vals[0]

    return read


def _dig(obj, key: str, file: str):
    for part in key.split("."):
        try:
            obj = obj[int(part)] if isinstance(obj, list) else obj[part]
        except (KeyError, IndexError, ValueError, TypeError):
            raise NotComputed(f"{file} has no {key}") from None
    return obj


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def verdict(row: Row, ours) -> tuple[str, str]:
    """``("match" | "mismatch" | "not comparable", reason)`` of one row given our value."""
    rule = row.rule
    if rule == "n/a":
        return "not comparable", row.why
    if rule == "figure":
        return "drawn", ""
    if rule == "spread":
        mean, sd = ours
        z = (float(row.paper) - mean) / sd if sd > 0 else np.inf
        ok = abs(z) <= SPREAD_SD
        return ("match" if ok else "mismatch"), (f"paper's run {z:+.1f} sd from our mean" + ("" if ok else f"; "
                                                                                                           f"{row.why}"))
    if isinstance(rule, tuple) and rule[0] == "range":
        ok = rule[1] <= float(ours) <= rule[2]
    elif isinstance(rule, tuple) and rule[0] == "holds":
        ok = str(ours).startswith(rule[1])
    else:
        p = _number(row.paper)
        ok = (p is not None and isinstance(ours, (int, float)) and np.isclose(float(ours), p, rtol=1e-9, atol=0)) or (
            str(ours).strip().lower() == row.paper.strip().lower())
    return ("match" if ok else "mismatch"), ("" if ok else row.why)


def _format(value) -> str:
    if isinstance(value, tuple):
        return f"{value[0]:.0f} +- {value[1]:.0f}"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def evaluate(out: Path, rows=None) -> list[dict]:
    """Every row with our value, its verdict and the reason (plain JSON types)."""
    table = []
    for row in ROWS if rows is None else rows:
        try:
            value = row.ours(Path(out))
        except NotComputed as gone:
            value, status, reason = None, "not yet computed", str(gone)
        else:
            status, reason = verdict(row, value)
        table.append({"section": row.section, "quantity": row.quantity, "paper": row.paper, "quote": row.quote,
                      "ours": None if value is None else _format(value), "reading": row.reading,
                      "verdict": status, "reason": reason})
    return table


# -- values of the code ----------------------------------------------------------------------------------


def _coils(attr: str, scale: float = 1.0):
    from coilbot.layout import CoilArray

    return const(lambda: getattr(CoilArray(11), attr) * scale)


def _units(n: int):
    from coilbot.hardware.board_map import default_board_map

    return const(lambda: len(default_board_map(n).units))


def _coils_per_unit():
    from coilbot.hardware.board_map import default_board_map

    return const(lambda: max(len(u.coils) for n in (8, 11) for u in default_board_map(n).units))


def _ratings(name: str):
    from coilbot.hardware import board_map

    return const(lambda: getattr(board_map, name))


def _magnet(attr: str, scale: float = 1.0):
    from coilbot.physics.robot import N52_DISC

    return const(lambda: getattr(N52_DISC, attr) * scale if scale != 1.0 else getattr(N52_DISC, attr))


def _hardware_period() -> float:
    from coilbot.control.loop import HARDWARE_PERIOD

    return HARDWARE_PERIOD


def _conv_torso() -> str:
    from coilbot.deep.networks import PaperCNN

    layers = [m for m in PaperCNN((112, 112, 3)).modules() if type(m).__name__ in ("Conv2d", "Linear")]
    return "; ".join(f"{m.out_channels}@{m.kernel_size[0]}x{m.kernel_size[1]}/{m.stride[0]}" if hasattr(m, "stride")
                     else f"FC {m.out_features}" for m in layers)


def _paper_schedule(which: str) -> str:
    from coilbot.tabular import paper_alpha, paper_epsilon

    return (paper_epsilon() if which == "epsilon" else paper_alpha()).describe()


def _waypoint_rewards() -> dict:
    import inspect

    from coilbot.mdp.builders import waypoint_mdp

    p = inspect.signature(waypoint_mdp).parameters
    return {k: p[k].default for k in ("edge_reward", "goal_reward", "step_reward", "gamma")}


def _paper_study(case: str, what: str = "total_steps_mean"):
    return lookup("paper_sarsa_study.json", f"cases.{case}.learners.paper-sarsa.{what}",
                  sd_key=f"cases.{case}.learners.paper-sarsa.total_steps_sd" if what == "total_steps_mean" else None)


def _paper_reading_claim(out: Path) -> str:
    table = lookup("paper_sarsa_study.json", "readings")(out)
    return next(e["claim"]["verdict"] for e in table if e["paper_reading"])


SARSA_TOTAL_WHY = ("one run of the paper against our seeds; our case runs the paper reading (4 actions, W = 5 steps) "
                   "on DESIGN.md's model; see paper_sarsa_study.md for every reading")
STOCH_WHY = ("the stochastic transition probabilities were in the paper's Figs. 12-13, lost in the text; ours are "
             "DESIGN.md's slip model (0.8 / 0.1 / 0.05 / 0.05)")

ROWS: tuple[Row, ...] = (
    # -- II. system -------------------------------------------------------------------------------------
    Row("II", "coils per side", "11", "11×11 grid of spiral coils", _coils("n")),
    Row("II", "coil size (mm)", "5.04", "Each coil measures 5.04 mm", _coils("coil_size", 1e3), reading="coil_size and "
                                                                                                        "pitch"),
    Row("II", "turns per coil", "5", "have 5 turns each", _coils("turns"), reading="concentric square turns"),
    Row("II", "trace width (mm)", "0.36", "traces of each coil winding measures 0.36 mm", _coils("trace_width", 1e3)),
    Row("II.A", "coils a centre -> corner move needs", "nine", "all nine neighboring coils of the robot are needed",
        lookup("paper_nine_coils.json", "coils_needed"), rule=("range", 9, 9),
        reading="four vs nine coils, one step and staged, noisy rollouts (paper_nine_coils.md)",
        why="in the simulator four staged coils reach the corner every time, pressed down; nine in one step lift "
        "and tip the magnet"),
    Row("II", "magnet diameter (mm)", "3.125", "3.125 mm diameter and 0.79 mm thick", _magnet("diameter", 1e3)),
    Row("II.B", "magnet thickness (mm)", "0.79", "3.125 mm diameter and 0.79 mm thick", _magnet("thickness", 1e3)),
    Row("II", "magnet thickness (mm), first description", "0.5", "3.125 mm diameter, and 0.5 mm thick N50",
        _magnet("thickness", 1e3), why="the paper contradicts itself (0.5 mm N50 in II, 0.79 mm N52 in II.B); the "
        "default is II.B's N52, the n50-thin preset is II's"),
    Row("II.B", "magnet grade", "N52", "grade N52", _magnet("grade")),
    Row("II.B", "coils per control unit", "sixteen",
        "individual control of the magnitude and direction of current through sixteen coils", _coils_per_unit(),
        rule=("range", 16, 16), reading="largest unit of the shipped board maps"),
    Row("II.B", "control units, 64-coil board", "4", "For a total of 64 coils, we use 4 controller boards", _units(8),
        reading="shipped 8x8 board map"),
    Row("II.B", "control units, 121-coil board", "8", "a total of 121 coils were controlled using 8 controller boards",
        _units(11), reading="shipped 11x11 board map"),
    Row("II.B", "current per coil (A)", "1", "provides currents up to 1 A to each coil",
        _ratings("DRIVER_RATED_CURRENT")),
    Row("II.B", "supply current (A)", "60", "supply up to 60 A", _ratings("SUPPLY_RATED_CURRENT")),
    Row("II.B", "host computer", "3.50", "i7-4771 (3.50 GHz) processor and 16 GB RAM", const(lambda: "this machine"),
        rule="n/a", why="another computer; our timings are our own"),
    Row("II.B", "robot separation for independent motion (mm)", "15", "approximately 15 mm apart",
        lookup("multi_robot.json", "separation_mm.rest"), rule=("range", 10, 20),
        reading="derived from two-robot rollouts: two robots at rest along a row (14.3 diagonally); a moving "
        "robot needs 10.7 behind it to 20.2 ahead (multi_robot.md)", why="see the multi_robot step"),
    Row("II.B", "camera rate (Hz)", "1", "at 1Hz", const(lambda: 1.0 / _hardware_period()),
        reading="coilbot run on a board: one loop step per control.loop.HARDWARE_PERIOD (simulation runs unpaced)"),
    # -- III. dynamic programming ---------------------------------------------------------------------
    Row("III.A", "waypoint states", "265", r"x \in \{1, 2, \dots, 265\}", const(lambda: _lattice().n_waypoints)),
    Row("III.A", "DP actions", "5", r"u \in \{1, 2, 3, 4, 5\}", const(lambda: len(_waypoint_actions()))),
    Row("III.A", "example start state", "138", "initial position (138) to goal location (85)",
        lookup("planning_paths.json", "rows.0.path.0")),
    Row("III.A", "example goal state", "85", "initial position (138) to goal location (85)",
        lookup("planning_paths.json", "rows.0.path.-1")),
    Row("III.A", "deviation of the robot from the planned path (mm)", "some deviation",
        "robot has some deviation from the path", lookup("physics_path.json", "max_cross_track_max_mm"),
        rule="n/a", reading="simulated 138 -> 85, largest distance from the planned polyline (physics_path.md)",
        why="the paper gives no number"),
    Row("III.B", "outcomes of one action", "s_5", "s_1, s_2, s_3, s_4 denotes the NE, SE, SW, and NW directions and "
        "s_5 denotes the current state", const(lambda: "intended, none, two neighbouring diagonals"), rule="n/a",
        why=STOCH_WHY),
    # -- IV. SARSA ----------------------------------------------------------------------------------------
    Row("IV", "RL actions", "NE,SE,SW,NW", "finite actions (NE,SE,SW,NW)",
        lookup("paper_sarsa_study.json", "cases.11-det-5.actions"), rule=("holds", "['NE', 'SE', 'SW', 'NW']"),
        reading="paper reading: STAY removed"),
    Row("IV.C", "epsilon schedule", "3", r"epsilon = 1/e^{(3*episode\#)/(max.episode\#limit)}",
        const(lambda: _paper_schedule("epsilon")), rule=("holds", "1*exp(-3 e/E)")),
    Row("IV.C", "alpha schedule", "4", r"alpha = 1/e^{((4*episode\#)/(max.episode\#limit))}",
        const(lambda: _paper_schedule("alpha")), rule=("holds", "1*exp(-4 e/E)")),
    Row("IV.D", "reward off the board", "-500", "reward at the boundaries = -500",
        const(lambda: _waypoint_rewards()["edge_reward"])),
    Row("IV.D", "reward at the goal", "500", "reward at the goal state (1,1) = 500",
        const(lambda: _waypoint_rewards()["goal_reward"])),
    Row("IV.D", "reward per transition, case 1", "-5", "reward per transition = -5",
        const(lambda: _waypoint_rewards()["step_reward"])),
    Row("IV.E", "reward per transition, case 2", "-15", "= -15$) with higher negative reward",
        const(lambda: _study_case("11-det-15").step_reward)),
    Row("IV.D", "episodes", "500", "total no. of episodes = 500", lookup("paper_sarsa_study.json", "episodes")),
    Row("IV.D", "policy update window", "5", "policy update window = 5", lookup("paper_sarsa_study.json", "window"),
        reading="counted in steps (the paper reading); paper_sarsa_study.md has the episode reading too"),
    Row("IV.D", "policy updates", "100", "no. of Policy-update limit = 100",
        lookup("paper_sarsa_study.json", "cases.11-det-5.learners.paper-sarsa.total_steps_mean", scale=1 / 5),
        reading="steps / W under the paper reading",
        why="100 x 5 = 500 fits a window counted in episodes; the published totals fit one counted in steps, which "
        "refreshes thousands of times"),
    Row("IV.D", "discount", "0.9", r"$\gamma = 0.9$", const(lambda: _waypoint_rewards()["gamma"])),
    Row("IV.D", "stochastic transitions from physics (Figs. 12-13)", "s_5",
        "s_1, s_2, s_3, s_4 denotes the NE, SE, SW, and NW directions and s_5 denotes the current state",
        lookup("physics_mdp.json", "moves.0.p_target"), rule="n/a",
        reading="p(intended corner) of an interior centre -> corner move in the physics-estimated MDP",
        why="the paper's probabilities were in its figures, lost in the text; 1.000 means the simulated physics "
        "adds no stochasticity to this move"),
    Row("IV.E", "total steps, 11x11 deterministic case 1", "28143", "takes a total of 28143 time steps",
        _paper_study("11-det-5"), rule="spread", reading="paper reading, mean +- sd over seeds", why=SARSA_TOTAL_WHY),
    Row("IV.E", "total steps, 11x11 deterministic case 2", "26875", "deterministic case 2: 26875",
        _paper_study("11-det-15"), rule="spread", reading="paper reading",
        why="-15 per step takes more steps than -5 under every reading here (zero initial Q explores longer), "
        "fewer in the paper's runs"),
    Row("IV.E", "total steps, 11x11 stochastic", "60463", "stochastic case: 60463", _paper_study("11-stoch"),
        rule="spread", reading="paper reading", why=STOCH_WHY),
    Row("IV.E", "total steps, 4x4 deterministic", "5149", "4x4 deterministic case: 5149", _paper_study("4-det"),
        rule="spread", reading="paper reading", why="the paper does not say where the 4x4 start and goal were; ours: "
        "centre of coil (4,4) to centre of coil (1,1)"),
    Row("IV.E", "total steps, 4x4 stochastic", "8544", "4x4 stochastic case: 8544", _paper_study("4-stoch"),
        rule="spread", reading="paper reading", why=STOCH_WHY),
    Row("IV.E", "time per transition on the rig (s)", "a second", "around a second for a single transition",
        lookup("physics_actuation.json", "rows.0.duration"), rule=("range", 0.5, 2.0),
        reading="simulated interior centre -> corner pattern at 1 A, drag 0.1 N s/m", why="drag is a guess"),
    Row("IV.E", "case 1 is not optimal after 500 episodes", "does not correspond",
        "but still does not correspond to the optimal one", _paper_study("11-det-5", "optimal_from_start_500"),
        rule=("range", 0.0, 0.49), reading="fraction of seeds whose greedy policy is optimal from the start"),
    Row("IV.E", "case 2 finds the optimal path (-15 vs -5)", "case 2", "case 2's solution is the exact optimal "
                                                                       "solution",
        _paper_reading_claim, rule=("holds", "holds"), reading="paper reading; every reading in paper_sarsa_study.md",
        why="under no reading does -15 make the greedy policy optimal from the start after 500 episodes"),
    Row("IV.B", "cliff walking: SARSA collects more online reward than Q-learning", "Q-learning",
        "collecting more rewards in the intermediate episodes than Q-learning",
        lookup("paper_figures.json", "cliff.curves.SARSA.online_mean_after_100"), rule=("range", -40, -15),
        reading="SARSA's mean return, episodes 101-500 (Q-learning's is about -50; paper_figures.md)"),
    # -- V. DQN -----------------------------------------------------------------------------------------------
    Row("V.C", "pixel simulator states", "23×23", "this corresponds to 23×23 states",
        const(lambda: f"{_lattice().size}×{_lattice().size}")),
    Row("V.B", "camera image states: pixel count", "300 \\times 300 \\times 3", "300 \\times 300 \\times 3",
        const(lambda: 300 * 300 * 3), rule=("range", 270000, 270000), reading="the exponent of 256^{270000}"),
    Row("V.D", "observation (pixels)", "112*112", "size 112*112", const(lambda: _observation_size()),
        rule=("holds", "112*112")),
    Row("V.D", "DQN actions", "9", "9 discrete actions", const(lambda: len(_lattice_actions()))),
    Row("V.E", "network", "16 convolution filters of 8*8 size and stride 4",
        "16 convolution filters of 8*8 size and stride 4", const(_conv_torso), rule=("holds", "16@8x8/4; 32@4x4/2; FC "
                                                                                              "256"),
        reading="coilbot.deep.networks.PaperCNN"),
    Row("V.E", "optimiser", "RMSPropOptimizer", "RMSPropOptimizer", const(lambda: _dqn_variant("paper")["optimizer"]),
        rule=("holds", "rmsprop"), reading="the 'paper' DQN variant (coilbot's default is Adam)"),
    Row("V.F", "DQN episodes as published", "3000", "simulation of 3000 episodes",
        lookup("dqn/dqn_paper.json", "episodes"), reading="the paper's DQN configuration (the DQN step)"),
    Row("V.F", "DQN success as published (Fig. 11: no visible trend)", "3000", "Total episodes = 3000",
        lookup("dqn/dqn_paper.json", "success_rate_last_100"), rule=("range", 0.0, 0.5),
        reading="greedy success of the paper's configuration after its 3000 episodes (the DQN step)"),
    Row("V.F", "Fig. 11: the paper's DQN curve (rewards and steps per episode)", "3000", "Total episodes = 3000",
        lookup("dqn/dqn_paper.json", "figure"), rule="figure", reading="the DQN step's run of the paper's "
                                                                       "configuration"),
    Row("V.F", "episode cap of the paper's DQN", "50", "Steps less than 50 represents the goal achievement",
        lookup("dqn/dqn_paper.json", "max_steps"), reading="the DQN step's paper configuration"),
    Row("V.F", "iterations for sub-optimal DQN performance", "10^7", "around 10^7 for a sub-optimal performance",
        lookup("dqn/dqn.json", "1.train_steps"), rule=("range", 1e6, 1e8),
        reading="env steps our DQN trains for 96 % greedy success on random goals",
        why="the paper quotes the Atari literature; coilbot's DQN (Double, Dueling, n-step, hindsight, symmetry) "
        "needs 2.4e5 steps on this task"),
)


def _lattice():
    from coilbot.layout import Lattice

    return Lattice(11)


def _waypoint_actions():
    from coilbot.layout import WAYPOINT_ACTIONS

    return WAYPOINT_ACTIONS


def _lattice_actions():
    from coilbot.layout import LATTICE_ACTIONS

    return LATTICE_ACTIONS


def _observation_size() -> str:
    from coilbot.envs.rendering import BoardRenderer

    h, w, _ = BoardRenderer(11).shape
    return f"{h}*{w}"


def _study_case(key: str):
    from coilbot.experiments.paper import CASES

    return next(c for c in CASES if c.key == key)


def _dqn_variant(name: str) -> dict:
    from coilbot.deep.dqn import VARIANTS

    return VARIANTS[name]


def _markdown(table: list[dict]) -> str:
    counts = {k: sum(r["verdict"] == k for r in table) for k in VERDICTS}
    lines = [
        "# Fidelity: every number the paper publishes, and ours",
        "",
        f"{len(table)} rows: " + ", ".join(f"{v} {k}" for k, v in counts.items()) + ". 'Not yet computed': the "
        "step that writes the value has not run (or does not exist yet); 'spread': the paper's single run "
        f"against our mean +- sd over seeds (match within {SPREAD_SD:g} sd).",
        "",
        md_table(["section", "quantity", "paper", "ours", "reading", "verdict", "reason"],
                 [[r["section"], r["quantity"], r["paper"], r["ours"] if r["ours"] is not None else "-", r["reading"],
                   r["verdict"], r["reason"]] for r in table]),
        "",
        "Quotes (verbatim from the paper) are in paper_fidelity.json.",
    ]
    return "\n".join(lines) + "\n"


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Write ``paper_fidelity.md`` / ``.json`` from the files already under ``out``."""
    out = Path(out)
    table = evaluate(out)
    return [write_json(out / "paper_fidelity.json", {"spread_sd": SPREAD_SD, "rows": table}),
            write_text(out / "paper_fidelity.md", _markdown(table))]
