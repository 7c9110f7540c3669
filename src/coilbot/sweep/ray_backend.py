"""The Ray backend: the same trials through Ray Tune (``pip install coilbot[ray]``).

One Tune trial per sweep trial (a ``grid_search`` over the trial ids), each
asking for ``threads`` CPUs (``tune.with_resources``).  A Tune trial runs
one attempt (:func:`coilbot.sweep.trial.run_attempt`, the same subprocess
and run directory as locally) and raises when it fails, so Tune's
``FailureConfig(max_failures=retries)`` gives the retries (a trial the
command refused, exit status 2, returns instead: it is not retried,
as locally).  Resuming is the
sweep's own (trials whose run directory records success are not handed to
Tune at all), so a sweep can be started locally and resumed on a cluster,
or the other way round.  Tune's own experiment state goes to
``DIR/ray/tune-N/``.

On a cluster of several machines, ``DIR`` must be on storage every node
sees (NFS or similar): the trials write their run directories there, and
Ray Tune needs shared storage for its ``storage_path`` too.

Ray is imported only here, and only when ``--ray`` is given.
"""

from __future__ import annotations

from pathlib import Path

from coilbot.errors import BadInput
from coilbot.sweep.trial import Attempt, RunSettings, TrialJob, kill_unfinished, read_status, run_attempt

INSTALL_HINT = "pip install 'coilbot[ray]'"


class TrialFailed(RuntimeError):
    """A Tune trial's attempt failed; Tune retries it up to ``max_failures`` times."""


def import_ray():
    """``(ray, ray.tune)``, or BadInput saying how to install them."""
    try:
        import ray
        from ray import tune
    except ImportError:
        raise BadInput(f"--ray needs Ray Tune, which is not installed: {INSTALL_HINT}") from None
    return ray, tune


def connect(ray, address: str) -> bool:
    """Join the cluster at ``address`` (``"auto"``: the running one); True if this call connected.

    An already initialised Ray (e.g. ``ray.init(num_cpus=2)`` in a test or
    notebook) is used as it is.
    """
    if ray.is_initialized():
        return False
    try:
        ray.init(address=address, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BadInput(f"--ray {address}: cannot join a Ray cluster ({first}); start one with `ray start --head`, "
                       "or give the address of a running one") from None
    return True


def tune_trial(config: dict, jobs: dict, settings: dict) -> None:
    """The Tune trainable: one attempt of the trial ``config["trial_id"]``."""
    from ray import tune

    job = TrialJob.from_json(jobs[config["trial_id"]])
    att = run_attempt(job, RunSettings.from_json(settings))
    if att.retryable:  # raising makes Tune retry; a refused trial (exit status 2) ends here, failed
        raise TrialFailed(f"trial {job.trial.id}, attempt {att.number}: {att.reason}")
    tune.report({"attempt": att.number, "seconds": att.seconds})


def run_ray(jobs: list[TrialJob], settings: RunSettings, *, address: str, storage: Path, max_parallel, on_done) -> None:
    """Run the jobs as Ray Tune trials (see the module docstring)."""
    ray, tune = import_ray()
    if not jobs:
        return
    connected = connect(ray, address)
    try:
        trainable = tune.with_parameters(tune_trial, jobs={j.trial.id: j.to_json() for j in jobs},
                                         settings=settings.to_json())
        storage.mkdir(parents=True, exist_ok=True)
        name = f"tune-{1 + sum(1 for p in storage.iterdir() if p.name.startswith('tune-'))}"
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": settings.threads}),
            param_space={"trial_id": tune.grid_search([j.trial.id for j in jobs])},
            tune_config=tune.TuneConfig(max_concurrent_trials=max_parallel, reuse_actors=False),
            run_config=tune.RunConfig(name=name, storage_path=str(storage), verbose=0,
                                      failure_config=tune.FailureConfig(max_failures=settings.retries)),
        )
        tuner.fit()
    finally:
        if connected:
            ray.shutdown()
        for j in jobs:  # an interrupted Tune kills its actors, not the trial processes they started
            kill_unfinished(j.dir)
    for j in jobs:
        st = read_status(j.dir)
        on_done(j, Attempt(st.get("attempts", 0), st.get("status") == "ok", st.get("returncode"),
                           st.get("seconds", 0.0), st.get("reason", "not run")))
