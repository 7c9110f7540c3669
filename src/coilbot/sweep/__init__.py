"""Sweeps over seeds and settings of a coilbot command: local by default, Ray Tune when asked.

``coilbot sweep SPEC.toml --out DIR`` runs one command (``learn``,
``train-dqn``, ``evaluate``; the registry is :data:`commands.COMMANDS`)
over a grid or seeded random search of its options times a list of seeds:

* :mod:`~coilbot.sweep.spec`: the TOML spec, checked before anything runs;
* :mod:`~coilbot.sweep.trial`: one trial = one ``python -m coilbot.cli ... --json``
  subprocess and its run directory ``DIR/trials/<trial-id>/``;
* :mod:`~coilbot.sweep.runner`: the local process pool and the sweep itself;
* :mod:`~coilbot.sweep.ray_backend`: the same trials through Ray Tune (extra ``coilbot[ray]``);
* :mod:`~coilbot.sweep.results`: ``DIR/results.csv`` (and ``.parquet``);
* :mod:`~coilbot.sweep.report`: ``coilbot sweep report DIR``.

Shipped specs live in ``coilbot/data/sweeps/`` (:func:`shipped_spec`).
"""

from __future__ import annotations

from pathlib import Path

from coilbot.errors import BadInput


def shipped_spec(name: str) -> Path:
    """Path of a spec shipped in ``coilbot/data/sweeps/`` (``name`` with or without ``.toml``)."""
    folder = Path(__file__).resolve().parent.parent / "data" / "sweeps"
    path = folder / (name if name.endswith(".toml") else f"{name}.toml")
    if not path.is_file():
        names = sorted(p.stem for p in folder.glob("*.toml"))
        raise BadInput(f"no shipped sweep spec {name!r}; shipped: {', '.join(names)}")
    return path
