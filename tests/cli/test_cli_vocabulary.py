"""One vocabulary across commands: --board is the size, --port the connection, --map the map; 0.1's spellings."""

import json

import pytest
import typer

from coilbot.cli import app, main
from coilbot.cli._options import expand_multi_values

DEPRECATION = "(the old spelling goes in the next release)"


def _commands():
    """``(path, click command)`` of every leaf command."""
    main(["--version"])  # loads every command module
    root = typer.main.get_command(app)
    out = []

    def walk(cmd, path):
        if hasattr(cmd, "commands"):
            for name, sub in cmd.commands.items():
                walk(sub, path + [name])
        else:
            out.append((" ".join(path), cmd))

    walk(root, [])
    return out


def test_every_command_has_json_and_board_means_the_size():
    commands = _commands()
    assert {p for p, _ in commands} >= {"solve", "mdp", "plan", "simulate", "learn", "train-dqn", "evaluate",
                                        "hw virtual", "hw check", "run", "reproduce"}
    for path, cmd in commands:
        opts = {o: p for p in cmd.params for o in p.opts}
        assert "--json" in opts, path
        if "--board" in opts:
            assert "coils per side" in opts["--board"].help.lower(), path
        if "--map" in opts:
            assert "board map" in opts["--map"].help.lower(), path
        # The deprecated spellings are hidden from --help.
        for old in ("--size",):
            assert old not in opts or opts[old].hidden, path


def test_help_shows_the_new_spellings(capsys):
    assert main(["run", "--help"]) == 0
    text = capsys.readouterr().out
    assert "--port" in text and "--board" in text and "--map" in text and "--size" not in text
    assert main(["hw", "virtual", "--help"]) == 0
    text = capsys.readouterr().out
    assert "--listen" in text and "socket://127.0.0.1:N" in text


def test_expand_multi_values():
    assert expand_multi_values(["plan", "--obstacle", "1", "2", "--json", "--obstacle", "3"]) == [
        "plan", "--obstacle", "1", "--obstacle", "2", "--json", "--obstacle", "3"]
    assert expand_multi_values(["simulate", "--path", "1", "2", "--", "3"]) == [
        "simulate", "--path", "1", "--path", "2", "--", "3"]


def test_obstacle_takes_several_values_like_path(capsys):
    base = ["plan", "--start", "138", "--goal", "85", "--cost", "steps", "--json"]
    assert main([*base, "--obstacle", "149", "160"]) == 0
    several = json.loads(capsys.readouterr().out)
    assert main([*base, "--obstacle", "149", "--obstacle", "160"]) == 0
    repeated = json.loads(capsys.readouterr().out)
    assert main(base) == 0
    free = json.loads(capsys.readouterr().out)
    assert several == repeated
    assert {149, 160} <= set(free["path"]) and not {149, 160} & set(several["path"])


def test_run_old_spellings_work_with_a_deprecation_line(capsys):
    new = ["run", "--port", "virtual", "--board", "8", "--start", "28", "--goal", "10", "--json"]
    assert main(new) == 0
    out_new, err_new = capsys.readouterr()
    assert err_new == ""
    old = ["run", "--board", "virtual", "--size", "8", "--start", "28", "--goal", "10", "--json"]
    assert main(old) == 0
    out_old, err_old = capsys.readouterr()
    assert json.loads(out_old) == json.loads(out_new) and json.loads(out_new)["reached"]
    assert err_old.splitlines() == [
        f"coilbot: warning: run --board PORT is deprecated, write --port PORT {DEPRECATION}",
        f"coilbot: warning: run --size N is deprecated, write --board N {DEPRECATION}",
    ]


def test_deprecated_spelling_and_bad_input_give_one_line(capsys):
    assert main(["run", "--size", "4", "--max-steps", "0"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("coilbot: error: --max-steps must be")
    assert f"(note: run --size N is deprecated, write --board N {DEPRECATION})" in err


@pytest.mark.parametrize(("argv", "words"), [
    (["run", "--board", "virtual", "--port", "virtual"], "--board is the board size (coils per side), got 'virtual'"),
    (["run", "--board", "4", "--size", "5"], "--size 5 and --board 4 disagree"),
    (["run", "--board", "0"], "--board must be a positive number of coils per side, got 0"),
])
def test_conflicting_spellings_are_refused(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err


@pytest.mark.parametrize(("argv", "words"), [
    (["mdp", "physics", "--board", "4", "--out", "OUT/p.txt"], "--out must name a .json or .npz file, got"),
    (["simulate", "--board", "4", "--path", "29", "23", "--out", "OUT/m.mp4"], "--out must name a .gif file"),
    (["reproduce", "--out", "OUT/results.json"], "names a .json file, but the command writes a directory"),
    (["run", "--board", "4", "--log", "OUT/log.csv"], "names a .csv file, but the command writes a directory"),
])
def test_an_out_suffix_the_command_cannot_write_is_refused_before_any_work(tmp_path, capsys, monkeypatch, argv,
                                                                         words):
    import coilbot.actuation.estimate as estimate
    import coilbot.physics.simulator as simulator

    def no_work(*a, **k):
        raise AssertionError("the command started work before checking --out")

    monkeypatch.setattr(estimate, "estimate_outcomes", no_work)
    monkeypatch.setattr(simulator.Simulator, "run", no_work)
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err
    assert list(tmp_path.iterdir()) == []
