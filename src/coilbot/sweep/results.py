"""The results table of a sweep: one row per trial, gathered from the run directories.

Columns, in this order:

* ``trial_id``, ``seed``, ``status`` (``ok``, ``failed``, ``not run``, or
  ``bad output`` when the command's JSON lacks what its metrics need),
  ``attempts``;
* ``param.<key>``: every option the spec sets, in spec order (a list
  option as JSON);
* ``metric.<name>``: the command's metrics (``coilbot.sweep.commands``;
  for ``learn`` see :func:`~coilbot.sweep.commands.learn_metrics`), sorted
  by name, empty where a trial has none;
* ``time.seconds`` (the last attempt's wall time) and ``time.<name>`` for
  the metrics a command marks as timing (``train-dqn``'s ``wall_s``,
  ``steps_per_s``, ``eval_s``).

Rows are in the spec's trial order (settings in file order, then seeds).
Everything but the ``time.*`` columns depends only on the trials' outputs,
so a sweep gives the same table locally and under Ray.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from coilbot.files import atomic_path, read_text, write_text
from coilbot.sweep.commands import SweepCommand
from coilbot.sweep.trial import TrialJob, read_status

BASE_COLUMNS = ("trial_id", "seed", "status", "attempts")


def trial_row(cmd: SweepCommand, job: TrialJob) -> dict:
    """The table row of one trial, read from its run directory."""
    st = read_status(job.dir)
    t = job.trial
    row = {"trial_id": t.id, "seed": t.seed, "status": st.get("status", "not run"), "attempts": st.get("attempts", 0)}
    row.update({f"param.{k}": v for k, v in t.params.items()})
    row["time.seconds"] = st.get("seconds")
    if row["status"] != "ok":
        return row
    try:
        doc = json.loads((job.dir / "stdout.json").read_text(encoding="utf-8"))
        metrics = cmd.metrics(doc, t.params)
    except (OSError, ValueError, KeyError, IndexError, TypeError):
        row["status"] = "bad output"
        return row
    for name, value in metrics.items():
        row[f"time.{name}" if name in cmd.timing else f"metric.{name}"] = value
    return row


def gather(cmd: SweepCommand, jobs: list[TrialJob]) -> list[dict]:
    """Rows of every trial, in trial order."""
    return [trial_row(cmd, j) for j in jobs]


def table_columns(rows: list[dict]) -> list[str]:
    """The column order (see the module docstring)."""
    params, metrics, times = [], set(), set()
    for row in rows:
        for k in row:
            if k.startswith("param.") and k not in params:
                params.append(k)
            elif k.startswith("metric."):
                metrics.add(k)
            elif k.startswith("time.") and k != "time.seconds":
                times.add(k)
    return [*BASE_COLUMNS, *params, *sorted(metrics), "time.seconds", *sorted(times)]


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return json.dumps(value)
    return str(value)


def csv_text(rows: list[dict]) -> str:
    """The table as CSV text."""
    cols = table_columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in rows:
        w.writerow([_cell(row.get(c)) for c in cols])
    return buf.getvalue()


def write_tables(rows: list[dict], out: Path) -> list[Path]:
    """``out/results.csv``, and ``out/results.parquet`` when pyarrow is installed; the paths written."""
    paths = [write_text(out / "results.csv", csv_text(rows))]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return paths
    cols = table_columns(rows)
    table = pa.table({c: [row.get(c) for row in rows] for c in cols})
    with atomic_path(out / "results.parquet") as tmp:
        pq.write_table(table, tmp)
    return paths + [out / "results.parquet"]


def read_table(path: Path) -> tuple[list[str], list[dict]]:
    """Columns and rows (strings) of a ``results.csv``; BadInput unless it is a regular UTF-8 file."""
    reader = csv.DictReader(io.StringIO(read_text(path, "sweep results table"), newline=""))
    return list(reader.fieldnames or []), list(reader)
