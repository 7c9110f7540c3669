"""What made a run: the coilbot version, the git commit of its source, the command line, seeds, mode.

Every run directory (``train-dqn --out``, ``reproduce --out``) records one
:func:`run_record` in ``run.json``, so a result can be traced to the code
and the command that produced it.
"""

from __future__ import annotations

import datetime
import platform
import subprocess
from pathlib import Path


def git_commit(path: Path | None = None) -> dict | None:
    """``{"commit", "dirty"}`` of the git checkout holding ``path`` (default: coilbot's source), or None."""
    where = Path(__file__).resolve().parent if path is None else Path(path)
    try:
        head = subprocess.run(["git", "-C", str(where), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        status = subprocess.run(["git", "-C", str(where), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None  # no git: an installed package
    return {"commit": head.stdout.strip(), "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}


def run_record(command: list[str], *, seeds: list, mode: str, **extra) -> dict:
    """The JSON-ready record of one run.

    Parameters
    ----------
    command : list of str
        The command line, ``["coilbot", ...]``.
    seeds : list
        Every seed the run used.
    mode : str
        ``"quick"`` or ``"full"`` (``reproduce``), or what else says how much the run did.
    **extra
        Further fields (``total_steps`` ...).
    """
    from coilbot import __version__

    return {
        "coilbot_version": __version__,
        "git": git_commit(),
        "command": list(command),
        "seeds": list(seeds),
        "mode": mode,
        "python": platform.python_version(),
        "started_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        **extra,
    }
