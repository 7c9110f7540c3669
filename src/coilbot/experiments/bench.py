"""The multi-robot benchmark suite in ``coilbot reproduce``: ``results/bench.md`` and ``results/bench.json``.

Every reproduction runs the quick suite (:func:`coilbot.bench.run_suite`
with ``quick=True``, as ``coilbot bench --quick``: what ``make demo`` runs,
about 2.5 minutes on two busy cores); ``full`` runs the full suite (more
instances, longer training: tens of minutes).  The
JSON document follows ``docs/bench_schema.json``.  When a shared-DQN
checkpoint is in its slot (:func:`coilbot.bench.suite.dqn_checkpoint`; none
is shipped yet), its learning curve and a fresh greedy evaluation
(``pixels-2``; 50 episodes, 500 under ``full``) are written too
(``results/bench_dqn.md|json``, ``results/bench_dqn_curve.png``).
"""

from __future__ import annotations

from pathlib import Path

from coilbot.experiments import md_table
from coilbot.files import write_json, write_text


def markdown(doc: dict) -> str:
    """The summary as a markdown table (for ``results/bench.md``)."""
    def f(x, fmt):
        return "–" if x is None else format(x, fmt)

    rows = [[r["task"], r["controller"], r["model"], r["instances"], f"{r['success_rate']:.0%}",
             f(r["makespan"], ".1f"), f(r["sum_of_moves"], ".1f"), r["contacts"], r["separation_violations"],
             f(r["energy_A2s"], ".1f"), f(r["final_error_mm"], ".2f"), f(r["time_s"], ".3f")]
            for r in doc["summary"]]
    head = ["task", "controller", "model", "n", "success", "makespan", "moves", "contacts", "violations",
            "energy (A²·s)", "final error (mm)", "time (s)"]
    return md_table(head, rows, align="lllrrrrrrrrr")


def write_bench(doc: dict, out: Path) -> list[Path]:
    """``bench.json`` (the document) and ``bench.md`` (its summary table) under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    head = (f"# Multi-robot benchmark ({'quick' if doc['quick'] else 'full'} suite, seed {doc['seed']}, "
            f"{doc['wall_s']:.0f} s)\n\n")
    tasks = "\n".join(f"- **{t['name']}**: {t['description']} ({t['instances']} instance(s))" for t in doc["tasks"])
    md = head + tasks + "\n\n" + markdown(doc) + "\n"
    return [write_json(out / "bench.json", doc), write_text(out / "bench.md", md)]


def dqn_results(out: Path, *, full: bool) -> list[Path]:
    """Greedy evaluation and learning curve of the shared DQN in the checkpoint slot (none without it or torch)."""
    import importlib.util

    from coilbot.bench.suite import DQN_CHECKPOINT, dqn_checkpoint
    from coilbot.deep import checkpoint
    from coilbot.experiments.dqn import plot_curves

    d = checkpoint.resolve(dqn_checkpoint())  # a run directory's current checkpoint, or a flat one
    if not (d / "model.safetensors").is_file() or importlib.util.find_spec("torch") is None:
        return []
    from coilbot.deep.shared_dqn import evaluate_shared_checkpoint

    ev = evaluate_shared_checkpoint(d, episodes=500 if full else 50, seed=20_000)
    table = md_table(["checkpoint", "episodes", "joint success", "mean phases", "violations"],
                     [[DQN_CHECKPOINT, ev["episodes"], f"{ev['success_rate']:.1%}", f"{ev['mean_steps']:.2f}",
                       ev["violations"]]], align="lrrrr")
    return [write_json(out / "bench_dqn.json", ev), write_text(out / "bench_dqn.md", table + "\n"),
            plot_curves({"shared DQN, 2 robots": d}, out / "bench_dqn_curve.png",
                        title="Parameter-shared DQN, 2 robots on the 11×11 pixel env (joint success)")]


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """The quick suite (the full one under ``full``) into ``out``; the slot's shared DQN's evaluation and curve."""
    from coilbot.bench import run_suite

    out = Path(out)
    doc = run_suite(quick=not full)
    return write_bench(doc, out) + dqn_results(out, full=full)
