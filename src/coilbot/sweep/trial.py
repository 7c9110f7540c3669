"""One trial: a ``python -m coilbot.cli ... --json`` subprocess and its run directory.

Each trial runs in its own process, so a crash, a kill or a leak in one
trial never takes the sweep down, and a timeout or Ctrl-C can stop it by
killing its process group.  The price is the interpreter start and the
imports, about 0.9 s per trial on the 2-core development machine
(``python -m coilbot.cli learn ... --json`` of a 4x4 board, 50 episodes:
0.88 s in a fresh process, 0.008 s repeated in a warm one; a bare
``python -m coilbot.cli --version`` takes 0.08 s, the rest is numba, scipy
and gymnasium loading) -- small next to the minutes of a real trial.

The run directory ``DIR/trials/<trial-id>/`` holds::

    params.json      the trial: id, command, options, seed, command line
    attempt-N.json   one per attempt: start, return code, seconds, why it failed
    stdout.log       the last attempt's stdout;  stdout.json  its JSON result (on success)
    stderr.log       every attempt's stderr, each after a "== attempt N" line
    status.json      {"status": "ok" | "failed", "attempts", "returncode", "seconds", "reason"}

A failed or killed attempt is retried; one the command refused (exit
status 2, bad input) is not, since a rerun would repeat it.  A trial
counts as done when ``status.json`` says ``ok`` and ``stdout.json``
exists; ``--resume`` skips exactly those.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from coilbot.files import write_json, write_text
from coilbot.sweep.spec import Trial

#: Thread-count variables set in every trial's environment (BLAS, OpenMP, numba; torch follows OMP/MKL).
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS",
               "VECLIB_MAXIMUM_THREADS", "NUMBA_NUM_THREADS")


#: Exit status of a coilbot command that refused its input (CoilbotError): not worth a retry.
REFUSED = 2


@dataclass(frozen=True)
class RunSettings:
    """How every trial runs: threads, extra attempts, a per-attempt timeout, a command prefix."""

    threads: int = 1
    retries: int = 2
    timeout: float | None = None
    launcher: tuple[str, ...] = ()

    def to_json(self) -> dict:
        """These settings as a JSON object."""
        return {"threads": self.threads, "retries": self.retries, "timeout": self.timeout,
                "launcher": list(self.launcher)}

    @classmethod
    def from_json(cls, doc: dict) -> RunSettings:
        """Settings from :meth:`to_json`'s object."""
        return cls(doc["threads"], doc["retries"], doc["timeout"], tuple(doc["launcher"]))


@dataclass(frozen=True)
class TrialJob:
    """A trial and where it runs: its run directory, its arguments after ``coilbot``, its working folder."""

    trial: Trial
    dir: Path
    argv: tuple[str, ...]
    cwd: Path

    def to_json(self) -> dict:
        """The job as a JSON object (what a Ray worker receives)."""
        return {"trial": self.trial.to_json(), "dir": str(self.dir), "argv": list(self.argv), "cwd": str(self.cwd)}

    @classmethod
    def from_json(cls, doc: dict) -> TrialJob:
        """A job from :meth:`to_json`'s object."""
        t = doc["trial"]
        return cls(Trial(t["id"], t["command"], t["params"], t["seed"]), Path(doc["dir"]), tuple(doc["argv"]),
                   Path(doc["cwd"]))


@dataclass(frozen=True)
class Attempt:
    """The outcome of one attempt."""

    number: int
    ok: bool
    returncode: int | None
    seconds: float
    reason: str = ""

    @property
    def retryable(self) -> bool:
        """False for exit status 2: the command refused its input (a CoilbotError), which a rerun repeats."""
        return not self.ok and self.returncode != REFUSED


class ChildProcesses:
    """The trial processes running now, so an interrupt can kill them all."""

    def __init__(self):
        self._procs: set[subprocess.Popen] = set()
        self._lock = threading.Lock()
        self.stopping = threading.Event()

    def add(self, proc: subprocess.Popen) -> None:
        """Track ``proc``; kill it at once if the sweep is stopping (it started after :meth:`stop_all`)."""
        with self._lock:
            self._procs.add(proc)
            if self.stopping.is_set():
                kill_group(proc)

    def discard(self, proc: subprocess.Popen) -> None:
        """Forget a finished process."""
        with self._lock:
            self._procs.discard(proc)

    def stop_all(self) -> None:
        """No new attempts; kill every running trial's process group."""
        with self._lock:
            self.stopping.set()
            procs = list(self._procs)
        for p in procs:
            kill_group(p)


def kill_group(proc: subprocess.Popen) -> None:
    """SIGKILL the process group of ``proc`` (the trial and anything it started)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def write_params(job: TrialJob) -> None:
    """Create the run directory and its ``params.json``."""
    write_json(job.dir / "params.json", {**job.trial.to_json(), "argv": ["coilbot", *job.argv]})


def read_status(trial_dir: Path) -> dict:
    """The trial's ``status.json`` (``{}`` when it has not run)."""
    try:
        return json.loads((trial_dir / "status.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def is_done(trial_dir: Path) -> bool:
    """Whether the run directory records a successful trial."""
    return read_status(trial_dir).get("status") == "ok" and (trial_dir / "stdout.json").is_file()


def kill_unfinished(trial_dir: Path) -> bool:
    """Kill the process group of the trial's last attempt if it started on this host and never finished.

    For a backend whose workers can die without their trials (a Ray actor
    killed when a sweep is interrupted): the trial runs in its own process
    group, which outlives the worker.  True if a group was signalled.
    """
    attempts = sorted(trial_dir.glob("attempt-*.json"), key=lambda p: int(p.stem.split("-")[1]))
    if not attempts:
        return False
    try:
        rec = json.loads(attempts[-1].read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if "ok" in rec or rec.get("host") != socket.gethostname() or not rec.get("pgid"):
        return False
    try:
        os.killpg(int(rec["pgid"]), signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def child_env(threads: int, trial_id: str, attempt: int) -> dict[str, str]:
    """The trial's environment: ours, with thread counts pinned and the trial named."""
    env = dict(os.environ)
    env.update({k: str(threads) for k in THREAD_VARS})
    env.update({"COILBOT_SWEEP_TRIAL": trial_id, "COILBOT_SWEEP_ATTEMPT": str(attempt)})
    return env


def run_attempt(job: TrialJob, settings: RunSettings, children: ChildProcesses | None = None) -> Attempt:
    """Run the trial once, record the attempt and the status in its run directory."""
    d = job.dir
    n = 1 + len(list(d.glob("attempt-*.json")))
    started = time.time()
    cmd = [*settings.launcher, sys.executable, "-m", "coilbot.cli", *job.argv]
    t0 = time.perf_counter()
    timed_out = False
    with open(d / "stdout.log", "wb") as out, open(d / "stderr.log", "ab") as err:
        err.write(f"== attempt {n}: {shlex.join(cmd)}\n".encode())
        err.flush()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, stdin=subprocess.DEVNULL, cwd=job.cwd,
                                env=child_env(settings.threads, job.trial.id, n), start_new_session=True)
        if children is not None:
            children.add(proc)
        # Written before the wait: a sweep whose worker died can find and kill what it left running.
        write_json(d / f"attempt-{n}.json", {"attempt": n, "started": started, "host": socket.gethostname(),
                                             "pgid": proc.pid})
        try:
            rc = proc.wait(timeout=settings.timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            kill_group(proc)
            rc = proc.wait()
        finally:
            if proc.poll() is None:  # interrupted while waiting: never leave the trial running
                kill_group(proc)
                proc.wait()
            if children is not None:
                children.discard(proc)
    seconds = time.perf_counter() - t0
    result, reason = _outcome(d, rc, timed_out, settings.timeout,
                              interrupted=children is not None and children.stopping.is_set())
    if result is not None:
        write_text(d / "stdout.json", result + "\n")
    att = Attempt(n, result is not None, rc, seconds, reason)
    write_json(d / f"attempt-{n}.json", {"attempt": n, "started": started, "ok": att.ok, "returncode": rc,
                                         "seconds": seconds, "reason": reason})
    write_json(d / "status.json", {"id": job.trial.id, "status": "ok" if att.ok else "failed", "attempts": n,
                                   "returncode": rc, "seconds": seconds, "reason": reason})
    return att


def _outcome(d: Path, rc: int, timed_out: bool, timeout, *, interrupted: bool) -> tuple[str | None, str]:
    """(the JSON line of stdout, or None; why the attempt failed, or "")."""
    if timed_out:
        return None, f"timed out after {timeout:g} s"
    if rc < 0:
        name = signal.Signals(-rc).name if -rc in signal.valid_signals() else str(-rc)
        return None, "interrupted" if interrupted else f"killed by {name}"
    if rc != 0:
        tail = [ln for ln in (d / "stderr.log").read_text(encoding="utf-8", errors="replace").splitlines() if ln]
        return None, f"exit status {rc}: {tail[-1] if tail else ''}".rstrip(": ")
    lines = [ln for ln in (d / "stdout.log").read_text(encoding="utf-8", errors="replace").splitlines() if ln.strip()]
    try:
        if lines and isinstance(json.loads(lines[-1]), dict):
            return lines[-1], ""
    except ValueError:
        pass
    return None, "exit status 0 but the last line of stdout is not a JSON object"


def run_trial(job: TrialJob, settings: RunSettings, children: ChildProcesses | None = None) -> Attempt:
    """Run the trial until it succeeds or is refused, at most ``1 + settings.retries`` times (local backend)."""
    att = None
    for _ in range(1 + settings.retries):
        if children is not None and children.stopping.is_set():
            break
        att = run_attempt(job, settings, children)
        if not att.retryable:
            break
    return att if att is not None else Attempt(0, False, None, 0.0, "interrupted")
