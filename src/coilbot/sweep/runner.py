"""Run a sweep: plan the run directories, run the trials locally or on Ray, gather the table.

Locally the trials run as subprocesses, at most ``max_parallel`` at a time
(default: the machine's cores divided by the threads per trial); a thread
per running trial only waits on its process, so this is a process pool
whose workers are the trials themselves.  With ``ray`` the same trials run
through Ray Tune (:mod:`coilbot.sweep.ray_backend`).  Both write the same
run directories, and the table is gathered from those, so it is the same
table either way.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from coilbot.errors import BadInput
from coilbot.files import write_json, write_text
from coilbot.sweep.commands import command_argv
from coilbot.sweep.results import gather, write_tables
from coilbot.sweep.spec import SweepSpec
from coilbot.sweep.trial import Attempt, ChildProcesses, RunSettings, TrialJob, is_done, run_trial, write_params

#: ``on_done(job, attempt)``: called as each trial finishes (its last attempt).
OnDone = Callable[[TrialJob, Attempt], None]


@dataclass(frozen=True)
class SweepSummary:
    """What a sweep did: counts, the table's paths, the backend and its wall time."""

    out: Path
    backend: str
    trials: int
    skipped: int
    ok: int
    failed: int
    tables: tuple[Path, ...]
    seconds: float

    def as_json(self) -> dict:
        """The summary as a JSON object (``coilbot sweep --json``)."""
        return {"out": str(self.out), "backend": self.backend, "trials": self.trials, "skipped": self.skipped,
                "ran": self.trials - self.skipped, "ok": self.ok, "failed": self.failed,
                "tables": [str(p) for p in self.tables], "seconds": self.seconds}


def plan_jobs(spec: SweepSpec, out: Path, cwd: Path | None = None) -> list[TrialJob]:
    """One job per trial, its run directory ``out/trials/<id>`` (absolute paths)."""
    out = Path(out).resolve()
    cwd = Path.cwd() if cwd is None else Path(cwd)
    jobs = []
    for t in spec.trials:
        d = out / "trials" / t.id
        jobs.append(TrialJob(t, d, tuple(command_argv(spec.command, spec.options, t.params, t.seed, d)), cwd))
    return jobs


def run_sweep(spec: SweepSpec, out: Path, *, ray: str | None = None, max_parallel: int | None = None,
              resume: bool = False, on_done: OnDone | None = None) -> SweepSummary:
    """Run every trial of ``spec`` not yet done under ``out``; write ``out/results.csv``.

    Parameters
    ----------
    spec : SweepSpec
    out : Path
        Sweep directory; must not hold a sweep already unless ``resume``.
    ray : str, optional
        ``"auto"`` or a Ray address: run through Ray Tune.  None: locally.
    max_parallel : int, optional
        Trials at a time (default: cores // threads locally; Ray's
        resources under Ray).
    resume : bool
        Skip the trials whose run directory records success.
    """
    out = Path(out)
    if max_parallel is not None and max_parallel < 1:
        raise BadInput(f"--max-parallel must be at least 1, got {max_parallel}")
    if ray is not None:
        from coilbot.sweep.ray_backend import import_ray

        import_ray()  # refuse before writing anything when Ray is not installed
    trials_dir = out / "trials"
    if not resume and trials_dir.is_dir() and any(trials_dir.iterdir()):
        raise BadInput(f"{out} already holds a sweep; add --resume to continue it, or choose a new --out")
    t0 = time.perf_counter()
    jobs = plan_jobs(spec, out)
    write_text(out / "spec.toml", spec.text)
    write_json(out / "plan.json", {"command": spec.command.name, "trials": [j.trial.to_json() for j in jobs]})
    todo = [j for j in jobs if not (resume and is_done(j.dir))]
    for j in todo:
        write_params(j)
    settings = RunSettings(spec.threads, spec.retries, spec.timeout, spec.launcher)
    done = on_done or (lambda job, att: None)
    try:
        if ray is None:
            parallel = max_parallel or max(1, (os.cpu_count() or 1) // spec.threads)
            run_local(todo, settings, parallel, done)
        else:
            from coilbot.sweep.ray_backend import run_ray

            run_ray(todo, settings, address=ray, storage=out.resolve() / "ray", max_parallel=max_parallel,
                    on_done=done)
    finally:  # an interrupted sweep still leaves the table of what finished
        rows = gather(spec.command, jobs)
        tables = write_tables(rows, out)
    ok = sum(r["status"] == "ok" for r in rows)
    return SweepSummary(out, "local" if ray is None else "ray", len(jobs), len(jobs) - len(todo), ok,
                        len(rows) - ok, tuple(tables), time.perf_counter() - t0)


def run_local(jobs: list[TrialJob], settings: RunSettings, max_parallel: int, on_done: OnDone) -> None:
    """Run the jobs as subprocesses, ``max_parallel`` at a time; Ctrl-C kills them all."""
    children = ChildProcesses()
    with ThreadPoolExecutor(max_workers=max_parallel, thread_name_prefix="trial") as pool:
        futures = {pool.submit(run_trial, j, settings, children): j for j in jobs}
        try:
            for fut in as_completed(futures):
                on_done(futures[fut], fut.result())
        except BaseException:
            for fut in futures:
                fut.cancel()
            children.stop_all()
            raise
