"""Sweep specs: a TOML file naming a command, its options, a search over them, and seeds.

::

    command = "learn"              # a key of coilbot.sweep.commands.COMMANDS
    seeds = [0, 1, 2]              # or {start = 0, count = 20}; each trial runs one seed
    threads = 1                    # threads per trial (OMP/MKL/NUMBA/torch); default 1
    retries = 2                    # extra attempts of a failed or killed trial; default 2
    timeout = 600                  # seconds per attempt (optional)
    launcher = ["nice", "-n", "10"]  # prefix of each trial's command line (optional)

    [fixed]                        # options every trial gets
    algo = "paper-sarsa"
    board = 4

    [grid]                         # the product of these lists ...
    step-reward = [-5.0, -15.0]
    case = ["deterministic", "stochastic"]

    [random]                       # ... or a seeded random search (not both)
    samples = 8
    seed = 0
    [random.space]
    alpha = {uniform = [0.05, 0.5]}        # also loguniform (floats), randint = [lo, hi] (ints,
    epsilon = {loguniform = [0.01, 0.3]}   # inclusive) and choice = [values]

    [[cases]]                      # optional explicit settings, each combined with the search
    board = 11
    [[cases]]
    board = 4

Keys are the command's long options without dashes (``step-reward``), or
a positional argument's name (``checkpoint`` of ``evaluate``); values have
the option's type (a TOML integer for ``--board``, a string from the
choices for ``--case``, a boolean for a flag, a list for a repeatable
option).  Relative paths are resolved by the command, from the folder
``coilbot sweep`` runs in.  Everything is checked before any trial runs:
a bad spec raises :class:`~coilbot.errors.BadInput` naming the key.

Trials are the settings (cases x search, in file order) times the seeds.
A trial's id is a digest of the command, its options and its seed, so it
does not change when the spec is reordered, resumed or run elsewhere.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coilbot.errors import BadInput
from coilbot.sweep.commands import OptionInfo, SweepCommand, command_argv, command_options, sweep_command

TOP_KEYS = ("command", "description", "seeds", "threads", "retries", "timeout", "launcher", "fixed", "grid", "random",
            "cases")
DISTRIBUTIONS = {"uniform": ("float",), "loguniform": ("float",), "randint": ("int",), "choice": None}
_KIND_WORDS = {"int": "an integer", "float": "a number", "str": "a string", "path": "a path (string)",
               "bool": "true or false", "choice": "one of"}


@dataclass(frozen=True)
class Trial:
    """One run of the command: its options (spec keys -> values) and seed."""

    id: str
    command: str
    params: dict
    seed: int | None

    def to_json(self) -> dict:
        """The trial as a JSON object."""
        return {"id": self.id, "command": self.command, "params": self.params, "seed": self.seed}


@dataclass(frozen=True)
class SweepSpec:
    """A checked spec, the command's options table, and the trials it expands to, in table order."""

    command: SweepCommand
    options: dict
    trials: tuple[Trial, ...]
    threads: int = 1
    retries: int = 2
    timeout: float | None = None
    launcher: tuple[str, ...] = ()
    text: str = ""


def trial_id(command: str, params: dict, seed: int | None) -> str:
    """``<command>-s<seed>-<10 hex digits>``: a digest of the command, options and seed."""
    doc = json.dumps({"command": command, "params": params, "seed": seed}, sort_keys=True, allow_nan=False)
    digest = hashlib.sha256(doc.encode()).hexdigest()[:10]
    return f"{command}-s{seed}-{digest}" if seed is not None else f"{command}-{digest}"


def load_spec(path: str | Path, *, cli) -> SweepSpec:
    """Read and check a spec file (see the module docstring); ``cli`` as for :func:`parse_spec`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise BadInput(f"cannot read the sweep spec {path}: {exc}") from None
    return parse_spec(text, str(path), cli=cli)


def parse_spec(text: str, name: str = "spec", *, cli) -> SweepSpec:
    """Check a spec given as TOML text; ``name`` prefixes every error message.

    ``cli`` is the coilbot click group (:func:`coilbot.cli.sweep.coilbot_group`):
    the spec's options are checked against its commands' parameters.
    """
    doc = _toml(text, name)
    unknown = [k for k in doc if k not in TOP_KEYS]
    if unknown:
        raise BadInput(f"{name}: unknown key {unknown[0]!r}; a spec has {', '.join(TOP_KEYS)}")
    if "command" not in doc:
        raise BadInput(f"{name}: no `command`; add e.g. command = \"learn\" (one of the sweepable commands)")
    if not isinstance(doc["command"], str):
        raise BadInput(f"{name}: command: expected a string, got {doc['command']!r}")
    cmd = sweep_command(doc["command"], name)
    opts = command_options(cli, cmd.name)
    fixed = _section_values(name, "fixed", doc.get("fixed", {}), cmd, opts, lists=False)
    cases = _cases(name, doc.get("cases"), cmd, opts)
    if "grid" in doc and "random" in doc:
        raise BadInput(f"{name}: give [grid] or [random], not both")
    search = _grid(name, doc["grid"], cmd, opts) if "grid" in doc else (
        _random(name, doc["random"], cmd, opts) if "random" in doc else [{}])
    seeds = _seeds(name, doc.get("seeds"), cmd)
    _no_overlap(name, fixed, cases, search)
    trials = []
    for case in cases:
        for combo in search:
            params = {**fixed, **case, **combo}
            for seed in seeds:
                trials.append(Trial(trial_id(cmd.name, params, seed), cmd.name, params, seed))
    _check_trials(name, cmd, opts, trials, cli.commands[cmd.name])
    return SweepSpec(cmd, opts, tuple(trials), threads=_count(name, doc, "threads", 1, low=1),
                     retries=_count(name, doc, "retries", 2, low=0), timeout=_timeout(name, doc.get("timeout")),
                     launcher=_launcher(name, doc.get("launcher", [])), text=text)


def _toml(text: str, name: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"at line (\d+)", msg)
        if m and ("overwrite" in msg or "twice" in msg):
            line = text.splitlines()[int(m.group(1)) - 1].strip()
            key = re.match(r"""\[*\s*([^=\]]+?)\s*[=\]]""", line)
            raise BadInput(f"{name}: duplicate key {key.group(1) if key else line!r} (line {m.group(1)}): "
                           "each key may appear once per table") from None
        raise BadInput(f"{name} is not valid TOML: {msg}") from None


def _option(name: str, section: str, key: str, cmd: SweepCommand, opts: dict[str, OptionInfo]) -> OptionInfo:
    if key in cmd.owned():
        what = {cmd.seed_option: "from `seeds`", cmd.out_option: "to the trial's run directory"}.get(key, "itself")
        raise BadInput(f"{name}: [{section}] {key}: the sweep sets {opts[key].flag or key} {what}; remove it here")
    if key not in opts:
        close = difflib.get_close_matches(key.replace("_", "-"), list(opts), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise BadInput(f"{name}: [{section}] {key}: `coilbot {cmd.name}` has no option --{key}{hint}; "
                       f"its options: {', '.join(k for k in opts if k not in cmd.owned())}")
    return opts[key]


def check_value(where: str, info: OptionInfo, value):
    """``value`` (from TOML) as a value of the option ``info``, normalised (ints of float options -> float)."""
    if info.multiple:
        if not isinstance(value, list):
            raise BadInput(f"{where}: --{info.key} is repeatable: expected a list, got {value!r}")
        return [check_value(where, OptionInfo(info.key, info.flag, info.kind, info.choices), v) for v in value]
    kind = info.kind
    ok = {
        "int": isinstance(value, int) and not isinstance(value, bool),
        "float": isinstance(value, (int, float)) and not isinstance(value, bool)
        and math.isfinite(value),
        "bool": isinstance(value, bool),
        "choice": isinstance(value, str) and value in info.choices,
    }.get(kind, isinstance(value, str))
    if not ok:
        expected = _KIND_WORDS[kind] + (" " + ", ".join(map(repr, info.choices)) if kind == "choice" else "")
        raise BadInput(f"{where}: expected {expected} (the type of {info.flag or info.key}), "
                       f"got {value!r} ({type(value).__name__})")
    return float(value) if kind == "float" else value


def _section_values(name, section, table, cmd, opts, *, lists: bool) -> dict:
    if not isinstance(table, dict):
        raise BadInput(f"{name}: {section} must be a table ([{section}]), got {table!r}")
    out = {}
    for key, value in table.items():
        info = _option(name, section, key, cmd, opts)
        where = f"{name}: [{section}] {key}"
        if lists:
            if not isinstance(value, list):
                raise BadInput(f"{where}: expected a list of values to try, got {value!r}")
            if not value:
                raise BadInput(f"{where}: the list of values is empty; give at least one")
            out[key] = [check_value(where, info, v) for v in value]
        else:
            out[key] = check_value(where, info, value)
    return out


def _grid(name, table, cmd, opts) -> list[dict]:
    grid = _section_values(name, "grid", table, cmd, opts, lists=True)
    if not grid:
        raise BadInput(f"{name}: [grid] is empty; list at least one option's values, or drop the table")
    for key, values in grid.items():
        seen = [json.dumps(v) for v in values]
        dup = next((v for v, s in zip(values, seen) if seen.count(s) > 1), None)
        if dup is not None:
            raise BadInput(f"{name}: [grid] {key}: the value {dup!r} is listed twice")
    return [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]


def _random(name, table, cmd, opts) -> list[dict]:
    if not isinstance(table, dict):
        raise BadInput(f"{name}: random must be a table ([random]), got {table!r}")
    extra = [k for k in table if k not in ("samples", "seed", "space")]
    if extra:
        raise BadInput(f"{name}: [random] {extra[0]}: [random] holds samples, seed and [random.space]; "
                       f"options to draw go under [random.space]")
    for key in ("samples", "seed"):
        v = table.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < (1 if key == "samples" else 0):
            raise BadInput(f"{name}: [random] {key}: expected an integer >= {1 if key == 'samples' else 0} "
                           f"(a random search is seeded), got {v!r}")
    space = table.get("space")
    if not isinstance(space, dict) or not space:
        raise BadInput(f"{name}: [random.space] is missing or empty; give e.g. alpha = {{uniform = [0.05, 0.5]}}")
    draws = {key: _distribution(name, key, space[key], _option(name, "random.space", key, cmd, opts))
             for key in sorted(space)}
    rng = np.random.default_rng(table["seed"])
    return [{key: draw(rng) for key, draw in draws.items()} for _ in range(table["samples"])]


def _distribution(name: str, key: str, dist, info: OptionInfo):
    """A function ``rng -> value`` for one ``[random.space]`` entry."""
    where = f"{name}: [random.space] {key}"
    if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
        raise BadInput(f"{where}: expected one of {{uniform = [lo, hi]}}, {{loguniform = [lo, hi]}}, "
                       f"{{randint = [lo, hi]}} or {{choice = [values]}}, got {dist!r}")
    (kind, args), = dist.items()
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise BadInput(f"{where}: choice needs a non-empty list of values, got {args!r}")
        values = [check_value(where, info, v) for v in args]
        return lambda rng: values[int(rng.integers(len(values)))]
    if info.kind not in DISTRIBUTIONS[kind]:
        raise BadInput(f"{where}: {kind} draws {DISTRIBUTIONS[kind][0]}s but {info.flag} takes {info.kind} values")
    num = (int,) if kind == "randint" else (int, float)
    if (not isinstance(args, list) or len(args) != 2 or any(isinstance(a, bool) or not isinstance(a, num) for a in args)
            or not args[0] < args[1] or (kind == "loguniform" and args[0] <= 0)):
        raise BadInput(f"{where}: {kind} needs [lo, hi] with lo < hi{' and lo > 0' if kind == 'loguniform' else ''}"
                       f"{' (integers, both included)' if kind == 'randint' else ''}, got {args!r}")
    lo, hi = args
    if kind == "randint":
        return lambda rng: int(rng.integers(lo, hi, endpoint=True))
    if kind == "loguniform":
        return lambda rng: float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    return lambda rng: float(rng.uniform(lo, hi))


def _cases(name, raw, cmd, opts) -> list[dict]:
    if raw is None:
        return [{}]
    if not isinstance(raw, list) or not raw or not all(isinstance(c, dict) for c in raw):
        raise BadInput(f"{name}: cases must be a non-empty array of tables ([[cases]] blocks), got {raw!r}")
    out = []
    for i, case in enumerate(raw):
        if not case:
            raise BadInput(f"{name}: [[cases]] number {i + 1} is empty; give the options of that setting")
        out.append(_section_values(name, f"cases {i + 1}", case, cmd, opts, lists=False))
    return out


def _no_overlap(name: str, fixed: dict, cases: list[dict], search: list[dict]) -> None:
    sections = [("fixed", set(fixed)), ("cases", set().union(*cases)), ("grid/random", set(search[0]))]
    for (a, ka), (b, kb) in itertools.combinations(sections, 2):
        both = sorted(ka & kb)
        if both:
            raise BadInput(f"{name}: duplicate key {both[0]!r} in [{a}] and [{b}]; set each option in one place")


def _seeds(name: str, raw, cmd: SweepCommand) -> list:
    if cmd.seed_option is None:
        if raw is not None:
            raise BadInput(f"{name}: seeds: `coilbot {cmd.name}` takes no seed; remove `seeds`")
        return [None]
    if raw is None:
        raise BadInput(f"{name}: no `seeds`; add e.g. seeds = [0, 1, 2] or seeds = {{start = 0, count = 20}}")
    if isinstance(raw, dict):
        if set(raw) != {"start", "count"} or not all(isinstance(v, int) and not isinstance(v, bool)
                                                    for v in raw.values()):
            raise BadInput(f"{name}: seeds: expected {{start = S, count = N}} (integers), got {raw!r}")
        raw = list(range(raw["start"], raw["start"] + raw["count"]))
    if not isinstance(raw, list) or not raw:
        raise BadInput(f"{name}: seeds: expected a non-empty list of integers or {{start, count}}, got {raw!r}")
    for s in raw:
        if not isinstance(s, int) or isinstance(s, bool) or s < 0:
            raise BadInput(f"{name}: seeds: expected non-negative integers, got {s!r}")
    dup = next((s for s in raw if raw.count(s) > 1), None)
    if dup is not None:
        raise BadInput(f"{name}: seeds: seed {dup} is listed twice")
    return list(raw)


def _count(name: str, doc: dict, key: str, default: int, *, low: int) -> int:
    v = doc.get(key, default)
    if not isinstance(v, int) or isinstance(v, bool) or v < low:
        raise BadInput(f"{name}: {key}: expected an integer >= {low}, got {v!r}")
    return v


def _timeout(name: str, v) -> float | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
        raise BadInput(f"{name}: timeout: expected seconds per attempt (a number > 0), got {v!r}")
    return float(v)


def _launcher(name: str, v) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(x, str) and x for x in v):
        raise BadInput(f"{name}: launcher: expected a list of non-empty strings (a command prefix), got {v!r}")
    return tuple(v)


def _check_trials(name: str, cmd: SweepCommand, opts: dict[str, OptionInfo], trials: list[Trial], click_cmd) -> None:
    """Refuse repeated trials, missing required options and what the command's parser rejects."""
    import typer

    seen: dict[str, Trial] = {}
    for t in trials:
        if t.id in seen:
            raise BadInput(f"{name}: the setting {t.params} with seed {t.seed} comes out twice "
                           "(repeated [[cases]] or random draws); make the settings distinct")
        seen[t.id] = t
        missing = [k for k, info in opts.items() if info.required and k not in t.params and k not in cmd.owned()]
        if missing:
            raise BadInput(f"{name}: `coilbot {cmd.name}` needs {opts[missing[0]].flag or missing[0]} on every trial; "
                           f"add {missing[0]} = ... to [fixed] (or to every case)")
    for t in trials:
        argv = command_argv(cmd, opts, t.params, t.seed, Path("TRIAL_DIR"))
        try:
            click_cmd.make_context(cmd.name, argv[1:])
        except typer.TyperException as exc:
            raise BadInput(f"{name}: trial {t.params} is refused by `coilbot {cmd.name}`: "
                           f"{exc.format_message()}") from None
