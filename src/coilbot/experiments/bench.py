"""The multi-robot benchmark suite in ``coilbot reproduce``: ``results/bench.md`` and ``results/bench.json``.

Every reproduction runs the quick suite (:func:`coilbot.bench.run_suite`
with ``quick=True``: what ``make demo`` runs, about a minute); ``full``
runs the full suite (more instances, longer training: tens of minutes).  The
JSON document follows ``docs/bench_schema.json``.  The learning curve and
a fresh greedy evaluation of the shipped shared DQN (``pixels-2``) are
written too (``results/bench_dqn.md|json``, ``results/bench_dqn_curve.png``).
"""

from __future__ import annotations

from pathlib import Path

from coilbot.files import write_json, write_text


def write_bench(doc: dict, out: Path) -> list[Path]:
    """``bench.json`` (the document) and ``bench.md`` (its summary table) under ``out``."""
    from coilbot.bench.suite import markdown

    out.mkdir(parents=True, exist_ok=True)
    head = (f"# Multi-robot benchmark ({'quick' if doc['quick'] else 'full'} suite, seed {doc['seed']}, "
            f"{doc['wall_s']:.0f} s)\n\n")
    tasks = "\n".join(f"- **{t['name']}**: {t['description']} ({t['instances']} instance(s))" for t in doc["tasks"])
    return [write_json(out / "bench.json", doc), write_text(out / "bench.md", head + tasks + "\n\n" + markdown(doc) + "\n")]


def dqn_results(out: Path, *, quick: bool) -> list[Path]:
    """Greedy evaluation and learning curve of the shipped shared DQN (skipped when none is shipped or torch is missing)."""
    from coilbot.bench.suite import DQN_CHECKPOINT
    from coilbot.deep.shared_dqn import evaluate_shared_checkpoint
    from coilbot.experiments import md_table
    from coilbot.experiments.dqn import checkpoint_dir, plot_curves

    import importlib.util

    d = checkpoint_dir(DQN_CHECKPOINT)
    if not (d / "model.safetensors").is_file() or importlib.util.find_spec("torch") is None:
        return []
    ev = evaluate_shared_checkpoint(d, episodes=50 if quick else 500, seed=20_000)
    table = md_table(["checkpoint", "episodes", "joint success", "mean phases", "violations"],
                     [[DQN_CHECKPOINT, ev["episodes"], f"{ev['success_rate']:.1%}", f"{ev['mean_steps']:.2f}",
                       ev["violations"]]], align="lrrrr")
    return [write_json(out / "bench_dqn.json", ev), write_text(out / "bench_dqn.md", table + "\n"),
            plot_curves({"shared DQN, 2 robots": d}, out / "bench_dqn_curve.png")]


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """The quick (or, under ``full``, the full) benchmark suite into ``out``; the shipped shared DQN's evaluation and curve."""
    from coilbot.bench import run_suite

    out = Path(out)
    doc = run_suite(quick=not full)
    return write_bench(doc, out) + dqn_results(out, quick=quick)
