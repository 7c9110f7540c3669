"""Sweep specs: each bad key refused (before anything runs) with its name; expansion, ids, argv."""

import math
from pathlib import Path

import numpy as np
import pytest

from coilbot.cli import main
from coilbot.cli.sweep import coilbot_group
from coilbot.errors import BadInput
from coilbot.sweep import shipped_spec
from coilbot.sweep.commands import command_argv, command_options
from coilbot.sweep.spec import load_spec, parse_spec

CLI = coilbot_group()
LEARN = 'command = "learn"\nseeds = [0, 1]\n[fixed]\nalgo = "sarsa"\nboard = 4\nepisodes = 20\n'


@pytest.mark.parametrize(('text', 'needle'), [
    ('command = "fly"\nseeds = [0]\n', "'fly'"),                                     # unknown command
    ('command = "solve"\nseeds = [0]\n', "'solve' cannot be swept"),                   # a command, not sweepable
    ('seeds = [0]\n', "no `command`"),
    (LEARN + "boards = 4\n", "boards"),                                                 # unknown option
    (LEARN.replace("board = 4", "step_reward = -5.0"), "step_reward"),
    (LEARN + "epsilon = \"0.1\"\n", "epsilon: expected a number"),                     # wrong type
    (LEARN.replace("board = 4", 'board = "4"'), "board: expected an integer"),
    (LEARN.replace("board = 4", "board = 4.0"), "board: expected an integer"),
    (LEARN + 'case = "sideways"\n', "case: expected one of 'deterministic', 'stochastic'"),
    (LEARN + "[grid]\n", "[grid] is empty"),                                            # empty grid
    (LEARN + "[grid]\nalpha = []\n", "[grid] alpha: the list of values is empty"),
    (LEARN + "[grid]\nalpha = 0.1\n", "[grid] alpha: expected a list"),
    (LEARN + "[grid]\nalpha = [0.1, 0.1]\n", "[grid] alpha: the value 0.1 is listed twice"),
    (LEARN + "board = 5\n", "duplicate key 'board'"),                                   # duplicate keys
    (LEARN + "[grid]\nboard = [4, 5]\n", "duplicate key 'board' in [fixed] and [grid/random]"),
    (LEARN + "[fixed]\n", "duplicate key 'fixed'"),
    (LEARN.replace("seeds = [0, 1]", "seeds = [0, 0]"), "seed 0 is listed twice"),     # bad seeds
    (LEARN.replace("seeds = [0, 1]", "seeds = [-1]"), "non-negative integers, got -1"),
    (LEARN.replace("seeds = [0, 1]", "seeds = [true]"), "non-negative integers, got True"),
    (LEARN.replace("seeds = [0, 1]", "seeds = []"), "seeds: expected a non-empty list"),
    (LEARN.replace("seeds = [0, 1]", "seeds = {start = 0, count = 0}"), "seeds: expected a non-empty list"),
    (LEARN.replace("seeds = [0, 1]", "seeds = {first = 0, count = 3}"), "seeds: expected {start = S, count = N}"),
    (LEARN.replace("seeds = [0, 1]\n", ""), "no `seeds`"),
    (LEARN + "seed = 3\n", "[fixed] seed: the sweep sets --seed from `seeds`"),       # owned by the sweep
    (LEARN + "json = true\n", "[fixed] json"),
    (LEARN + "seeds = 3\n", "[fixed] seeds"),
    (LEARN.replace('algo = "sarsa"\n', ""), "needs --algo"),                          # required option
    (LEARN + "[random]\nsamples = 2\n[random.space]\nalpha = {uniform = [0.1, 0.5]}\n", "[random] seed"),
    (LEARN + "[random]\nsamples = 2\nseed = 0\n[random.space]\nalpha = {uniform = [0.5, 0.1]}\n",
     "[random.space] alpha: uniform needs [lo, hi] with lo < hi"),
    (LEARN + "[random]\nsamples = 2\nseed = 0\n[random.space]\nmax-steps = {uniform = [10, 100]}\n",
     "[random.space] max-steps: uniform draws floats"),
    (LEARN + "[random]\nsamples = 2\nseed = 0\n[random.space]\nalpha = {normal = [0, 1]}\n", "[random.space] alpha"),
    (LEARN + "[random]\nsamples = 3\nseed = 0\n[random.space]\ncase = {choice = [\"deterministic\"]}\n",
     "comes out twice"),
    (LEARN + "[random]\nsamples = 2\nseed = 0\nalpha = {uniform = [0.1, 0.5]}\n", "[random] alpha"),
    (LEARN + "[grid]\nalpha = [0.1]\n[random]\nsamples = 1\nseed = 0\n", "not both"),
    (LEARN + "[[cases]]\n", "[[cases]] number 1 is empty"),
    (LEARN + "[[cases]]\nalpha = 0.1\n[[cases]]\nalpha = 0.1\n", "comes out twice"),
    (LEARN.replace("[fixed]", "retries = -1\n[fixed]"), "retries: expected an integer >= 0"),
    (LEARN.replace("[fixed]", "threads = 0\n[fixed]"), "threads: expected an integer >= 1"),
    (LEARN.replace("[fixed]", "timeout = 0\n[fixed]"), "timeout"),
    (LEARN.replace("[fixed]", "launcher = \"nice\"\n[fixed]"), "launcher"),
    (LEARN.replace("[fixed]", "seed = 1\n[fixed]"), "unknown key 'seed'"),
    ('command = "train-dqn"\nseeds = [0]\n[fixed]\nout = "x"\n', "[fixed] out: the sweep sets --out to the trial's"),
    ('command = "evaluate"\nseeds = [0]\n[fixed]\nepisodes = 5\n', "needs checkpoint"),
])
def test_bad_spec_names_the_key(text, needle):
    with pytest.raises(BadInput) as err:
        parse_spec(text, "s.toml", cli=CLI)
    msg = str(err.value)
    assert needle in msg and msg.startswith("s.toml: ")
    assert "\n" not in msg


def test_unknown_option_suggests_the_cli_spelling():
    with pytest.raises(BadInput, match=r"did you mean 'step-reward'"):
        parse_spec(LEARN + "step_reward = -5.0\n", cli=CLI)


def test_cli_refuses_before_anything_runs(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text(LEARN + "[grid]\nboard = [4, 5]\n")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "duplicate key 'board'" in err
    assert not (tmp_path / "out").exists()


def test_grid_times_seeds_in_file_order():
    spec = parse_spec(LEARN + "[grid]\ncase = [\"deterministic\", \"stochastic\"]\nalpha = [0.1, 0.5]\n", cli=CLI)
    got = [(t.params["case"], t.params["alpha"], t.seed) for t in spec.trials]
    assert got == [(c, a, s) for c in ("deterministic", "stochastic") for a in (0.1, 0.5) for s in (0, 1)]
    assert len({t.id for t in spec.trials}) == 8
    assert spec.threads == 1 and spec.retries == 2 and spec.timeout is None


def test_trial_ids_depend_on_options_and_seed_not_on_spelling_or_order():
    a = parse_spec(LEARN + "alpha = 1\n", cli=CLI)
    b = parse_spec('seeds = [0, 1]\ncommand = "learn"\n[fixed]\nalpha = 1.0\nepisodes = 20\nboard = 4\n'
                   'algo = "sarsa"\n', cli=CLI)
    assert [t.id for t in a.trials] == [t.id for t in b.trials]
    assert a.trials[0].params["alpha"] == 1.0 and isinstance(a.trials[0].params["alpha"], float)
    c = parse_spec(LEARN + "alpha = 1.5\n", cli=CLI)
    assert not {t.id for t in a.trials} & {t.id for t in c.trials}
    assert a.trials[0].id.startswith("learn-s0-") and a.trials[1].id.startswith("learn-s1-")


def test_random_search_is_seeded():
    text = LEARN + ("[random]\nsamples = 4\nseed = 7\n[random.space]\nalpha = {uniform = [0.1, 0.5]}\n"
                    "epsilon = {loguniform = [0.01, 0.3]}\nmax-steps = {randint = [10, 12]}\n"
                    "case = {choice = [\"deterministic\", \"stochastic\"]}\n")
    a, b = parse_spec(text, cli=CLI), parse_spec(text, cli=CLI)
    assert [t.params for t in a.trials] == [t.params for t in b.trials]
    assert len(a.trials) == 8  # 4 draws x 2 seeds
    # The draws in sorted key order from one Generator, as the docstring says.
    rng = np.random.default_rng(7)
    first = {"alpha": rng.uniform(0.1, 0.5)}
    first["case"] = ("deterministic", "stochastic")[int(rng.integers(2))]
    first["epsilon"] = math.exp(rng.uniform(math.log(0.01), math.log(0.3)))
    first["max-steps"] = int(rng.integers(10, 12, endpoint=True))
    assert {k: a.trials[0].params[k] for k in first} == first
    c = parse_spec(text.replace("seed = 7", "seed = 8"), cli=CLI)
    assert [t.params for t in c.trials] != [t.params for t in a.trials]
    for t in a.trials:
        assert 0.1 <= t.params["alpha"] <= 0.5 and 0.01 <= t.params["epsilon"] <= 0.3
        assert t.params["max-steps"] in (10, 11, 12)


def test_argv_flags_and_positional_arguments(tmp_path):
    opts = command_options(CLI, "train-dqn")
    assert opts["augment"].kind == "bool" and opts["progress"].off_flag == "--no-progress"
    assert opts["her"].kind == "float" and opts["out"].required
    spec = parse_spec('command = "train-dqn"\nseeds = [3]\n[fixed]\nenv = "coilbot/Lattice-v0"\nsteps = 200\n'
                      "augment = true\nher = 0\n", cli=CLI)
    t = spec.trials[0]
    argv = command_argv(spec.command, spec.options, t.params, t.seed, tmp_path)
    assert argv == ["train-dqn", "--env", "coilbot/Lattice-v0", "--steps", "200", "--augment", "--her", "0.0",
                    "--seed", "3", "--out", str(tmp_path / "run"), "--no-progress", "--json"]
    ev = parse_spec('command = "evaluate"\nseeds = [10000]\n[fixed]\ncheckpoint = "runs/a"\nepisodes = 5\n', cli=CLI)
    assert command_argv(ev.command, ev.options, ev.trials[0].params, 10000, tmp_path) == [
        "evaluate", "runs/a", "--episodes", "5", "--seed", "10000", "--json"]


def test_shipped_paper_spec_is_the_paper_study():
    from coilbot.experiments.paper import CASES, EPISODES, SEEDS

    spec = load_spec(shipped_spec("paper_sarsa_seeds"), cli=CLI)
    assert len(spec.trials) == len(CASES) * SEEDS
    settings = list(dict.fromkeys((t.params["board"], t.params["case"], t.params["step-reward"]) for t in spec.trials))
    assert settings == [(c.n, c.case, c.step_reward) for c in CASES]
    assert {t.params["episodes"] for t in spec.trials} == {EPISODES}
    assert {t.params["algo"] for t in spec.trials} == {"paper-sarsa"}
    assert sorted({t.seed for t in spec.trials}) == list(range(SEEDS))
    with pytest.raises(BadInput, match="shipped: dqn_ablation, paper_sarsa_seeds"):
        shipped_spec("nope")
    assert Path(shipped_spec("paper_sarsa_seeds.toml")) == shipped_spec("paper_sarsa_seeds")


def test_flat_metrics_keeps_numbers_only():
    from coilbot.sweep.commands import COMMANDS, flat_metrics

    doc = {"steps": 400, "final_eval": {"success_rate": 0.5, "mean_steps": 3.0}, "first_step_at_target": None,
           "total_steps": [17], "returns": [[1.0, 2.0]], "algo": "sarsa", "ok": True, "bad": float("nan")}
    assert flat_metrics(doc) == {"steps": 400, "final_eval.success_rate": 0.5, "final_eval.mean_steps": 3.0,
                                 "total_steps": 17, "ok": 1}
    ev = {"episodes": 20, "success_rate": 0.25, "mean_steps": 4.5, "mean_return": 0.1}
    assert COMMANDS["evaluate"].metrics(ev, {}) == {"success_rate": 0.25, "mean_steps": 4.5, "mean_return": 0.1}
    # learn: returns 1..20 -> mean 10.5, last tenth (19, 20) -> 19.5.
    learn = {"total_steps": [99], "returns": [[float(x) for x in range(1, 21)]], "policy": {}, "Q": {}}
    assert COMMANDS["learn"].metrics(learn, {"env": "CliffWalking-v1"}) == {
        "total_steps": 99, "return_mean": 10.5, "return_last_10pct": 19.5}
