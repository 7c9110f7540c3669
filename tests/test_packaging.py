"""Packaging: a planning-only install runs the planning commands without torch, OpenCV or pyserial.

A fresh venv with ``pip install .`` per test would take minutes, so the
tests run the commands in a subprocess whose ``sitecustomize`` makes the
optional modules uninstallable: a meta-path finder that logs every attempt
to import them and raises ModuleNotFoundError, as a missing package would.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import coilbot
from coilbot.cli import EXTRAS

ROOT = Path(__file__).resolve().parents[1]
SRC = Path(coilbot.__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"

#: Distribution that installs each optional module (pyproject names distributions).
DISTRIBUTION_OF = {"torch": "torch", "safetensors": "safetensors", "cv2": "opencv-python-headless",
                   "serial": "pyserial", "fastapi": "fastapi", "uvicorn": "uvicorn", "websockets": "websockets"}

BLOCKER = '''
import os, sys

class _Missing:
    """Pretend the optional packages are not installed, and log who asked."""

    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {blocked!r}:
            with open(os.environ["COILBOT_TEST_IMPORT_LOG"], "a") as log:
                log.write(name + "\\n")
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None

sys.meta_path.insert(0, _Missing())
'''

# One process runs every command through the console-script entry point and
# prints each exit status, so the test pays the start-up once.
RUNNER = '''
import json, sys
from coilbot.cli import main
print(json.dumps([main(argv) for argv in json.loads(sys.argv[1])]))
'''


def _run_without_extras(tmp_path: Path, commands: list[list[str]]) -> tuple[list[int], list[str], str, str]:
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(BLOCKER.format(blocked=set(EXTRAS)), encoding="utf-8")
    log = tmp_path / "imports.log"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(site), str(SRC)]),
        "COILBOT_TEST_IMPORT_LOG": str(log),
        "COILBOT_CACHE": str(tmp_path / "cache"),
    }
    proc = subprocess.run(
        [sys.executable, "-c", RUNNER, json.dumps(commands)],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    codes = json.loads(proc.stdout.strip().splitlines()[-1])
    attempts = log.read_text(encoding="utf-8").split() if log.exists() else []
    return codes, attempts, proc.stdout, proc.stderr


def test_the_blocker_really_blocks(tmp_path):
    # The check below is only worth something if the hook makes the import fail.
    codes, attempts, _, stderr = _run_without_extras(
        tmp_path, [["evaluate", str(SRC / "coilbot/data/checkpoints/pixels11_fixed"), "--episodes", "1"]]
    )
    assert codes == [2] and "torch" in attempts
    assert stderr.strip().splitlines() == [
        "coilbot: error: this command needs PyTorch, which is not installed: pip install 'coilbot[deep]'"
    ]


def test_planning_commands_run_without_torch_opencv_or_pyserial(tmp_path):
    commands = [
        ["solve", str(DATA / "puterman_two_state.json"), "--json"],
        ["solve", str(DATA / "sutton_barto_4_1.json"), "--method", "policy-iteration"],
        ["plan", "--board", "11", "--start", "138", "--goal", "85", "--cost", "steps", "--json"],
        ["mdp", "waypoint", "--board", "4", "--case", "stochastic", "--out", str(tmp_path / "board.json")],
        ["mdp", "physics", "--board", "2", "--rollouts", "3", "--seed", "0", "--out", str(tmp_path / "physics.json")],
        ["solve", str(tmp_path / "board.json"), "--json"],
        ["learn", "--algo", "sarsa", "--board", "4", "--episodes", "20", "--seeds", "2", "--json"],
        ["learn", "--algo", "q-learning", "--env", "CliffWalking-v1", "--episodes", "5", "--json"],
    ]
    codes, attempts, stdout, stderr = _run_without_extras(tmp_path, commands)
    assert codes == [0] * len(commands), stderr
    assert attempts == []
    # the plan is the paper's 14 moves, so the commands really ran
    plan = next(json.loads(line) for line in stdout.splitlines() if line.startswith('{"path"'))
    assert plan["path"][0] == 138 and plan["path"][-1] == 85 and plan["moves"] == 14
    assert json.loads((tmp_path / "physics.json").read_text())["name"].startswith("waypoint-2x2")


def test_commands_that_need_an_extra_name_it(tmp_path):
    codes, attempts, _, stderr = _run_without_extras(tmp_path, [
        ["train-dqn", "--env", "coilbot/Lattice-v0", "--board", "2", "--steps", "100", "--out", str(tmp_path / "d")],
        ["hw", "check", "--port", str(tmp_path / "no-such-port")],
    ])
    assert codes == [2, 2]
    assert stderr.strip().splitlines() == [
        "coilbot: error: this command needs PyTorch, which is not installed: pip install 'coilbot[deep]'",
        "coilbot: error: this command needs pyserial, which is not installed: pip install 'coilbot[hardware]'",
    ]
    assert {a.partition(".")[0] for a in attempts} == {"torch", "serial"}


def _requirement_names(reqs: list[str]) -> set[str]:
    return {re.split(r"[\s<>=!~;\[]", r, maxsplit=1)[0].lower() for r in reqs}


def test_extras_table_matches_pyproject():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    project = meta["project"]
    extras = project["optional-dependencies"]
    core = _requirement_names(project["dependencies"])
    for module, (_, extra) in EXTRAS.items():
        dist = DISTRIBUTION_OF[module]
        assert dist in _requirement_names(extras[extra]), (module, extra)
        assert dist not in core, f"{dist} must be optional"
    assert set(extras["all"]) == {"coilbot[deep,hardware,lab]"}
    # a range in pyproject, the exact pin in the Makefile, installed with `all` in one pip command
    torch_req = next(r for r in extras["deep"] if r.startswith("torch"))
    assert "==" not in torch_req and "<3" in torch_req
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r'pip install --quiet "torch==2\.13\.0" -e "\.\[all,docs,[^"]*\]"', makefile)
    # PEP 639: a license expression and its file, and a setuptools that reads them (>= 77)
    assert project["license"] == "MIT" and (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert meta["build-system"]["requires"] == ["setuptools>=77"]


def test_loading_the_cli_imports_nothing_heavy():
    # Every command module is imported to build the CLI; none of them may import
    # a heavy library at module level, or every command (and --help) pays for it.
    # (NumPy is allowed: the shared input checks need it, and so does every command but --help.)
    heavy = ["scipy", "numba", "torch", "magpylib", "matplotlib", "cv2", "serial", "gymnasium", "rich", "pydantic"]
    code = (
        "import sys; from coilbot import cli; cli._load_commands(); "
        f"print([m for m in {heavy!r} if m in sys.modules])"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(SRC)}, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"

