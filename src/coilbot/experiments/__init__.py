"""Experiments: each module reproduces one part of the seeds and writes ``results/``.

``coilbot reproduce`` runs the modules named in :data:`REPRODUCE_STEPS` in
order.  Each such module defines::

    def reproduce(out: pathlib.Path, *, quick: bool, full: bool) -> list[pathlib.Path]

which writes its tables (markdown + JSON) and figures under ``out`` and
returns the paths it wrote.  ``quick`` trims seeds and rollouts for a fast
look; ``full`` also retrains what is otherwise loaded from shipped files.
A module whose seeds depend on ``quick`` also defines
``run_seeds(quick) -> list[int]``, recorded in ``results/run.json`` (the
others use fixed seeds, written in their code).
Experiments are the only modules below the CLI that write files or plot.
"""

#: Module names under :mod:`coilbot.experiments`, in the order they run.
REPRODUCE_STEPS: tuple[str, ...] = (
    "lecture",
    "planning",
    "physics",
    "paper",
    "paper_figures",
    "dqn",
    "closed_loop",
    "multi_robot",
    "fidelity",
    "bench",
)


def md_table(header: list[str], rows: list[list], align: str = "") -> str:
    """A GitHub markdown table (no trailing newline).

    Parameters
    ----------
    header : list of str
    rows : list of list
        Cells, already formatted (anything else goes through ``str``).
    align : str
        One letter per column, ``"l"`` or ``"r"`` (right-aligned numbers);
        missing letters mean ``"l"``.
    """
    rule = "".join("---:|" if align[k:k + 1] == "r" else "---|" for k in range(len(header)))
    lines = ["| " + " | ".join(header) + " |", "|" + rule]
    lines += ["| " + " | ".join(str(x) for x in row) + " |" for row in rows]
    return "\n".join(lines)
