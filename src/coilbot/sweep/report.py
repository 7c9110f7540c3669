"""``coilbot sweep report DIR``: mean and confidence interval of each metric per setting.

A setting is one combination of the ``param.*`` columns; its trials differ
only by seed.  Over the successful trials of a setting, each metric gets
its mean and the half-width of the two-sided 95 % Student-t interval,
``t_{0.975, n-1} * s / sqrt(n)`` (``s`` the sample standard deviation;
none for n = 1).  Writes ``DIR/report.md`` (one markdown table) and
``DIR/report.png`` (one panel per metric, mean with the interval as an
error bar, one point per setting).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coilbot.errors import BadInput
from coilbot.experiments import md_table
from coilbot.files import read_json, write_text
from coilbot.sweep.results import read_table

CONFIDENCE = 0.95


def t_interval(values, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """(mean, half-width of the two-sided Student-t interval); half-width NaN below two values."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    mean = float(x.mean())
    if x.size < 2:
        return mean, math.nan
    sd = float(x.std(ddof=1))
    return mean, float(stats.t.ppf(0.5 + confidence / 2, x.size - 1) * sd / math.sqrt(x.size))


@dataclass(frozen=True)
class SettingSummary:
    """One setting: its parameter values, trial counts, and per metric ``(mean, half-width, n)``."""

    params: dict
    ok: int
    not_ok: int
    metrics: dict


def summarize(columns: list[str], rows: list[dict]) -> list[SettingSummary]:
    """Group the rows by their ``param.*`` values (first-appearance order) and summarise each metric."""
    pcols = [c for c in columns if c.startswith("param.")]
    mcols = [c for c in columns if c.startswith("metric.")]
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(tuple(row[c] for c in pcols), []).append(row)
    out = []
    for key, members in groups.items():
        ok = [r for r in members if r["status"] == "ok"]
        metrics = {}
        for c in mcols:
            values = [float(r[c]) for r in ok if r[c] != ""]
            if values:
                metrics[c.removeprefix("metric.")] = (*t_interval(values), len(values))
        out.append(SettingSummary({c.removeprefix("param."): v for c, v in zip(pcols, key)}, len(ok),
                                  len(members) - len(ok), metrics))
    return out


def interval_text(mean: float, half_width: float) -> str:
    """``"mean ± hw"``, the half-width to two significant digits and the mean to the same decimal place."""
    if math.isnan(half_width):
        return f"{mean:.4g}"
    if half_width == 0:
        return f"{mean:.4g} ± 0"
    decimals = min(6, max(0, 1 - math.floor(math.log10(half_width))))
    return f"{mean:.{decimals}f} ± {half_width:.{decimals}f}"


def _interval_text(m: tuple | None) -> str:
    return "-" if m is None else interval_text(m[0], m[1])


def report_markdown(title: str, settings: list[SettingSummary]) -> str:
    """The report: which options vary, then one row per setting, one column per metric."""
    keys = list(settings[0].params) if settings else []
    varying = [k for k in keys if len({s.params[k] for s in settings}) > 1]
    constant = [f"{k} = {settings[0].params[k]}" for k in keys if k not in varying]
    metrics = list(dict.fromkeys(m for s in settings for m in s.metrics))
    lines = [f"# {title}", "",
             f"{len(settings)} setting(s); each cell is the mean over the setting's successful seeds ± the "
             f"half-width of the {CONFIDENCE:.0%} Student-t interval (scipy.stats.t; none when n = 1).", ""]
    if constant:
        lines += ["Same in every setting: " + ", ".join(constant), ""]
    header = [*varying, "n ok", "not ok", *metrics]
    body = [[*(s.params[k] for k in varying), s.ok, s.not_ok, *(_interval_text(s.metrics.get(m)) for m in metrics)]
            for s in settings]
    lines.append(md_table(header, body, align="l" * len(varying) + "r" * (2 + len(metrics))))
    return "\n".join(lines) + "\n"


def plot_intervals(settings: list[SettingSummary], path: Path) -> Path:
    """One panel per metric: mean ± t-interval half-width per setting (through :mod:`coilbot.plots`)."""
    from coilbot.plots import plt, save

    keys = list(settings[0].params) if settings else []
    varying = [k for k in keys if len({s.params[k] for s in settings}) > 1]
    labels = [", ".join(f"{k}={s.params[k]}" for k in varying) or "all" for s in settings]
    metrics = list(dict.fromkeys(m for s in settings for m in s.metrics)) or ["(no metrics)"]
    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows + 0.3 * len(varying)), squeeze=False)
    x = np.arange(len(settings))
    for ax, m in zip(axes.flat, metrics):
        vals = [s.metrics.get(m, (math.nan, math.nan, 0)) for s in settings]
        mean = np.array([v[0] for v in vals])
        hw = np.nan_to_num(np.array([v[1] for v in vals]))
        ax.errorbar(x, mean, yerr=hw, fmt="o", capsize=3, color="tab:blue")
        ax.set_title(m, fontsize=9)
        ax.set_xlim(-0.5, len(settings) - 0.5)
        ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=7)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    fig.suptitle(f"mean ± {CONFIDENCE:.0%} t-interval over seeds", fontsize=10)
    fig.tight_layout()
    return save(fig, path, dpi=100)


def write_report(sweep_dir: Path) -> tuple[str, list[Path]]:
    """Write ``report.md`` and ``report.png`` for the sweep in ``sweep_dir``; return (markdown, paths)."""
    sweep_dir = Path(sweep_dir)
    table = sweep_dir / "results.csv"
    if not table.is_file():
        raise BadInput(f"{sweep_dir} holds no results.csv; give the --out folder of a `coilbot sweep` run")
    columns, rows = read_table(table)
    if "status" not in columns or not rows:
        raise BadInput(f"{table} has no trials (or is not a sweep results table)")
    try:  # through read_json: a FIFO in its place is refused, not read
        command = str(read_json(sweep_dir / "plan.json", "sweep plan")["command"])
    except (BadInput, KeyError, TypeError):
        command = "?"
    settings = summarize(columns, rows)
    title = f"Sweep {sweep_dir.name}: `coilbot {command}`, {len(rows)} trials"
    text = report_markdown(title, settings)
    return text, [write_text(sweep_dir / "report.md", text), plot_intervals(settings, sweep_dir / "report.png")]
