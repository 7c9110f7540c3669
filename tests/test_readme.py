"""README.md's CLI tour and Python quickstart run as written, so the README cannot drift from the code.

Every ``coilbot ...`` line of the tour's code block runs in order in one
folder (later lines read what earlier ones wrote), each expected to exit 0.
Long ones run with their own documented options made smaller (fewer steps,
episodes, rollouts; :data:`SHORTER`); each such substitution must still match
its README line, and every README line must be run, so a changed command
fails here until this table follows it.  The quickstart's ``python`` block
runs as a script, as ``tests/test_walkthrough.py`` runs the longer
walkthrough (:func:`test_walkthrough.run_script`).
"""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_walkthrough import run_script

from coilbot.cli import main
from coilbot.deep.checkpoint import resolve

README = Path(__file__).resolve().parents[1] / "README.md"

#: README tour line -> [(its text, what the test runs instead)]: the command's own options, smaller.
SHORTER = {
    "coilbot mdp physics --board 11 --rollouts 200 --seed 0 --out physics.json": [
        ("--board 11", "--board 4"), ("--rollouts 200", "--rollouts 2")],
    "coilbot learn --algo paper-sarsa --board 4 --case stochastic --episodes 500 --seeds 20 --json": [
        ("--episodes 500", "--episodes 50"), ("--seeds 20", "--seeds 2")],
    "coilbot learn --algo q-learning --env CliffWalking-v1 --episodes 500": [("--episodes 500", "--episodes 50")],
    "coilbot learn --algo sarsa --env coilbot/Waypoint-v0 --episodes 500 --json": [
        ("--episodes 500", "--episodes 50")],
    "coilbot train-dqn --env coilbot/Pixels-v0 --board 11 --steps 300000 --out runs/dqn": [
        ("--steps 300000", "--steps 150")],
    "coilbot train-dqn --config src/coilbot/data/checkpoints/pixels11_random/config.json --out runs/random": [
        ("--out runs/random", "--out runs/random --steps 150")],
    "coilbot train-dqn --config runs/random --lr 3e-4 --steps 100000 --out runs/lr3e-4": [
        ("--steps 100000", "--steps 150")],
    "coilbot train-dqn --out runs/dqn --steps 400000 --resume": [("--steps 400000", "--steps 200")],
    "coilbot evaluate src/coilbot/data/checkpoints/pixels11_fixed --episodes 500 --json": [
        ("--episodes 500", "--episodes 3")],
    "coilbot evaluate src/coilbot/data/checkpoints/pixels11_fixed --episodes 20 --video eval.gif": [
        ("--episodes 20", "--episodes 1")],
    "coilbot mdp physics --board-file board.toml --rollouts 200 --out physics.json": [
        ("--rollouts 200", "--rollouts 1")],
    # the optional flags in [brackets]: the ones a quick run takes
    "coilbot sweep paper_sarsa_seeds --out runs/paper [--max-parallel 2] [--resume] [--ray auto]": [
        ("[--max-parallel 2] [--resume] [--ray auto]", "--max-parallel 2")],
    # the page serves until stopped; its --screenshot runs it on the virtual rig and exits
    "coilbot lab": [("coilbot lab", "coilbot lab --http-port 0 --screenshot lab.png")],
    "coilbot reproduce --out results [--quick] [--full] [--only lecture]": [
        ("[--quick] [--full] [--only lecture]", "--quick --only lecture")],
}

def readme_block(heading: str, language: str = "") -> str:
    """The first fenced code block (```language) after the line ``heading`` of README.md."""
    text = README.read_text(encoding="utf-8")
    after = text[text.index(heading + "\n"):]
    m = re.search(rf"^```{language}\n(.*?)^```$", after, flags=re.S | re.M)
    return m.group(1)


def tour_commands() -> list[str]:
    """The tour's ``coilbot`` lines, comments stripped."""
    out = []
    for line in readme_block("## A quick tour of the CLI").splitlines():
        if line.startswith("coilbot "):
            out.append(re.split(r"\s+#", line, maxsplit=1)[0].strip())
    return out


def shortened(cmd: str) -> str:
    for old, new in SHORTER.get(cmd, []):
        assert old in cmd, f"SHORTER[{cmd!r}] no longer matches {old!r}: update the table"
        cmd = cmd.replace(old, new)
    assert "[" not in cmd, f"optional [flags] of {cmd!r}: say in SHORTER which ones the test takes"
    return cmd


def _sweep_spec(folder: Path) -> Path:
    """The shipped paper_sarsa_seeds spec cut to its two 4x4 cases, one seed and 30 episodes each.

    ``coilbot sweep SPEC`` takes a spec file wherever it takes a shipped name;
    this one keeps every field of the shipped spec but the size.
    """
    from importlib import resources

    text = (resources.files("coilbot") / "data" / "sweeps" / "paper_sarsa_seeds.toml").read_text(encoding="utf-8")
    cases = text.split("[[cases]]")
    small = [c for c in cases[1:] if "board = 4" in c]
    assert len(small) == 2 and "count = 20" in cases[0] and "episodes = 500" in cases[0]
    head = cases[0].replace("count = 20", "count = 1").replace("episodes = 500", "episodes = 30")
    spec = folder / "paper_sarsa_small.toml"
    spec.write_text(head + "".join("[[cases]]" + c for c in small), encoding="utf-8")
    return spec


def _run_cli(cmd: str, capsys) -> str:
    """Run one tour line in this process (``> FILE`` redirects stdout); its stdout."""
    redirect = None
    if " > " in cmd:
        cmd, redirect = (s.strip() for s in cmd.split(" > "))
    argv = shlex.split(cmd)[1:]
    capsys.readouterr()
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 0, f"README line `{cmd}` exited {rc}: {err[-800:]}"
    if redirect:
        Path(redirect).write_text(out, encoding="utf-8")
    return out


def test_readme_tour_runs(tmp_path, monkeypatch, capsys):
    commands = tour_commands()
    assert len(commands) >= 25 and set(SHORTER) <= set(commands), set(SHORTER) - set(commands)
    pytest.importorskip("torch", reason="the tour trains and evaluates DQNs: the 'deep' extra")
    root = README.parent
    monkeypatch.chdir(tmp_path)
    # the paths the tour names relative to a checkout, and the MDP example of "MDP files"
    (tmp_path / "src").symlink_to(root / "src")
    (tmp_path / "mdp.json").write_text(readme_block("`coilbot solve` reads JSON:", "json"), encoding="utf-8")
    link = tmp_path / "coilbot-board"
    server = None
    try:
        for cmd in commands:
            run = shortened(cmd).replace("/tmp/coilbot-board", str(link))
            if run.startswith("coilbot sweep paper_sarsa_seeds"):
                run = run.replace("paper_sarsa_seeds", str(_sweep_spec(tmp_path)))
            if run.startswith("coilbot hw virtual"):
                # serves until stopped: in its own process, for the `hw check` line after it
                argv = [sys.executable, "-c", "import sys; from coilbot.cli import main; sys.exit(main())",
                        *shlex.split(run)[1:], "--duration", "120"]
                server = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                deadline = time.monotonic() + 60
                while not link.exists() and server.poll() is None and time.monotonic() < deadline:
                    time.sleep(0.1)
                assert link.exists(), f"`{cmd}` made no pty link: {server.stderr.read() if server.poll() else ''}"
                continue
            out = _run_cli(run, capsys)
            if cmd.startswith("coilbot run "):
                reached = json.loads(out)["reached"]  # one robot: true; several: one flag each
                assert reached is True or (isinstance(reached, list) and all(reached)), out
    finally:
        if server is not None:
            server.terminate()
            server.wait(timeout=30)
    # what the lines wrote is there: the policy `run --policy` reads, the GIF, the board file, the sweep report
    assert '"policy"' in (tmp_path / "policy.json").read_text(encoding="utf-8")
    for name in ("move.gif", "board.toml", "eval.gif", "runs/paper/report.md"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert (resolve(tmp_path / "runs" / "dqn") / "config.json").stat().st_size > 0  # the run's current checkpoint


def test_readme_tour_solve_policy_feeds_run(tmp_path, monkeypatch, capsys):
    """The tour's `solve --json > policy.json` output is a policy `run --policy` accepts as printed."""
    monkeypatch.chdir(tmp_path)
    _run_cli("coilbot mdp waypoint --board 4 --out board.json", capsys)
    _run_cli("coilbot solve board.json --json > policy.json", capsys)
    assert "null" in (tmp_path / "policy.json").read_text(encoding="utf-8")  # terminal states
    out = _run_cli("coilbot run --policy policy.json --port virtual --camera sim --board 4 --json", capsys)
    assert '"reached": true' in out


def test_readme_quickstart_runs():
    pytest.importorskip("torch", reason="the quickstart ends by evaluating the shipped DQN: the 'deep' extra")
    out = run_script(readme_block("## Python quickstart", "python"))
    # value iteration's greedy policy on the 4x4 physics MDP drives the env from the centre of coil (4, 4)
    # to coil (1, 1) the shortest way
    plan = [int(s) for s in re.search(r"plan: ([\d ,]+)", out).group(1).split(", ")]
    # (lattice (7, 7), state 36, to (1, 1), state 6: six NW moves, 36 - 31 - 26 - ... - 6 by the paper numbering)
    assert plan == [36, 31, 26, 21, 16, 11, 6]
    assert re.search(r"env: reached the goal in 6 steps", out)
    assert int(re.search(r"DQN: (\d+)% of 20 episodes", out).group(1)) >= 90
