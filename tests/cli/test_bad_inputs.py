"""Every bad input is one line on stderr and exit status 2, leaves nothing behind and changes nothing.

The cases are the rows of :data:`bad_input_cases.TABLE` (several hundred, across every command
and through the JSON, NPZ, checkpoint, run-directory, board-map, sweep-spec and sweep-report loaders).  Each runs
in-process
through ``coilbot.cli.main(argv)`` in a fresh working directory holding the scratch targets of
:data:`bad_input_cases.SCRATCH` (a FIFO, symlinks, a directory, regular files), and asserts:

* exit status 2;
* exactly one line on stderr (file descriptor 2, so C-level and warning output count too), the
  ``coilbot: error:`` line, matching the case's pattern, and no traceback;
* no hang: a timer interrupts a case after :data:`TIMEOUT_S` seconds;
* nothing left behind and nothing changed: the working directory and the fixture directory are
  the same before and after (names, file types, inodes, sizes, modification times; the content
  of every scratch file), so no temporary or partial file appeared and no pre-existing target
  (FIFO, symlink, directory, regular file) was replaced or written through.

A few cases also run as a separate process (``python -m coilbot.cli``), the way a user runs them.
``pytest tests/cli -rA`` or the terminal summary (conftest) prints the count per command.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import signal
import stat
import subprocess
import sys
from pathlib import Path

import bad_input_cases
import bad_input_fixtures
import pytest

from coilbot.cli import main

#: Seconds a case may take before it counts as a hang.
TIMEOUT_S = 60
CASES = bad_input_cases.cases()


class CaseTimedOut(BaseException):
    """Raised by the timer inside a case that ran too long (a BaseException: nothing catches it)."""


@pytest.fixture(scope="session")
def fixture_dir(tmp_path_factory) -> Path:
    return bad_input_fixtures.build(tmp_path_factory.mktemp("bad-input-fixtures"))


def _make_scratch(work: Path) -> None:
    for name, kind in bad_input_cases.SCRATCH.items():
        p = work / name
        if kind == "file":
            p.write_text(f"pre-existing {name}\n")
        elif kind == "fifo":
            os.mkfifo(p)
        elif kind == "dir":
            p.mkdir()
    for name, kind in bad_input_cases.SCRATCH.items():
        if kind.startswith("->"):
            os.symlink(kind[2:], work / name)


def snapshot(root: Path, *, content: bool) -> dict:
    """Every entry under ``root``: type, inode, size, mtime (and a content hash of regular files).

    A directory's size and mtime are left out: checking that a directory accepts new files
    (:func:`coilbot.files.check_writable`) creates and removes a file in it, which changes them.
    """
    out = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = os.lstat(p)
            if stat.S_ISDIR(st.st_mode):
                out[str(p.relative_to(root))] = (stat.S_IFDIR, st.st_ino)
                continue
            entry = (stat.S_IFMT(st.st_mode), st.st_ino, st.st_size, st.st_mtime_ns)
            if content and stat.S_ISREG(st.st_mode):
                entry += (hashlib.sha256(p.read_bytes()).hexdigest(),)
            out[str(p.relative_to(root))] = entry
    return out


def _argv(case_argv: str, fixtures: Path, work: Path) -> list[str]:
    argv = []
    for token in shlex.split(case_argv.replace("{F}", str(fixtures))):
        if token.startswith("COPY:"):  # a scratch copy of a fixture run directory, itself a pre-existing target
            shutil.copytree(fixtures / token[5:], work / "run", symlinks=True, copy_function=_copy_entry)
            token = "run"
        argv.append(token)
    return argv


def _copy_entry(src: str, dst: str) -> None:
    if stat.S_ISFIFO(os.lstat(src).st_mode):
        os.mkfifo(dst)
    else:
        shutil.copy2(src, dst)


def _on_alarm(signum, frame):
    raise CaseTimedOut


def run_in_process(argv: list[str], capfd) -> tuple[object, str]:
    """``main(argv)`` under a timer; return (exit status or the exception that escaped, stderr)."""
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, TIMEOUT_S)
    try:
        rc = main(argv)
    except CaseTimedOut:
        rc = f"hang: still running after {TIMEOUT_S} s"
    except BaseException as exc:  # noqa: BLE001 - anything escaping main() is what this test exists to catch
        rc = f"{type(exc).__name__} escaped main(): {exc}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return rc, capfd.readouterr().err


def _ids() -> list[str]:
    return [f"{g.split(':')[0].replace(' ', '-')}-{k:03d}" for k, (g, _, _, _) in enumerate(CASES)]


@pytest.mark.parametrize(("group", "case_argv", "pattern", "env"), CASES, ids=_ids())
def test_bad_input(group, case_argv, pattern, env, fixture_dir, tmp_path, monkeypatch, capfd):
    work = tmp_path / "work"
    work.mkdir()
    _make_scratch(work)
    monkeypatch.chdir(work)
    for var, value in env.items():
        monkeypatch.setenv(var, value)
    argv = _argv(case_argv, fixture_dir, work)
    before_work, before_fixtures = snapshot(work, content=True), snapshot(fixture_dir, content=False)
    capfd.readouterr()
    rc, err = run_in_process(argv, capfd)
    assert rc == 2, f"exit status {rc!r}, stderr {err!r}"
    assert err.count("\n") == 1 and err.endswith("\n"), f"not one line on stderr: {err!r}"
    assert err.startswith("coilbot: error: ") and "Traceback" not in err, err
    assert __import__("re").search(pattern, err), f"{pattern!r} not in {err!r}"
    assert snapshot(work, content=True) == before_work, "the working directory changed"
    assert snapshot(fixture_dir, content=False) == before_fixtures, "a fixture changed"


#: Cases run once more as a separate process, the way a user runs them (indices into CASES).
SUBPROCESS = [k for k, (g, a, _, _) in enumerate(CASES)
              if a.split()[:2] in (["solve", "{F}/fifo.json"], ["solve", "{F}/cycle.json"]) and len(a.split()) == 2
              or a.startswith("hw virtual --link link.json") or a.startswith("mdp waypoint --board 2 --out fifo.json")]


@pytest.mark.parametrize("k", SUBPROCESS, ids=[_ids()[k] for k in SUBPROCESS])
def test_bad_input_in_a_separate_process(k, fixture_dir, tmp_path):
    group, case_argv, pattern, env = CASES[k]
    work = tmp_path / "work"
    work.mkdir()
    _make_scratch(work)
    argv = _argv(case_argv, fixture_dir, work)
    before = snapshot(work, content=True)
    src = Path(bad_input_fixtures.__file__).resolve().parents[2] / "src"
    proc = subprocess.run([sys.executable, "-m", "coilbot.cli", *argv], cwd=work, capture_output=True, text=True,
                          timeout=TIMEOUT_S * 3,
                          env={**os.environ, **env,
                               "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")])})
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert __import__("re").search(pattern, proc.stderr) and "Traceback" not in proc.stderr
    assert snapshot(work, content=True) == before


def test_the_table_covers_every_command_and_loader():
    groups = [g for g, _, _, _ in CASES]
    commands = {g.split(":")[0] for g in groups}
    loaders = {g.split(":")[1] for g in groups if ":" in g}
    assert len(CASES) >= 300
    assert {"solve", "mdp", "plan", "learn", "simulate", "train-dqn", "evaluate", "run", "hw check", "hw virtual",
            "reproduce", "sweep", "cli"} <= commands
    import typer.main

    from coilbot.cli import _load_commands, app

    _load_commands()
    group = typer.main.get_command(app)
    names = {f"hw {n}" if n in group.commands["hw"].commands else n
             for n in [*group.commands, *group.commands["hw"].commands] if n != "hw"}
    assert names <= commands, f"commands without a bad-input case: {sorted(names - commands)}"
    assert {"json", "npz", "ckpt", "run", "map", "spec", "report"} <= loaders
    assert len({(a, tuple(sorted(e.items()))) for _, a, _, e in CASES}) == len(CASES), "a case is listed twice"
