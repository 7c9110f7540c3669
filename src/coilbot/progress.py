"""Progress of long computations, reported through the standard :mod:`logging` module.

Library code never prints: it opens a :class:`Task` (or wraps a loop in
:func:`track`) and advances it; each change is a ``logging`` record of the
``coilbot`` logger at INFO level carrying the task's state.  Nobody
listens by default (the logger is then below its effective WARNING level,
and a task costs one level check per update).

The CLI installs the listener with :func:`setup`:

* on a terminal, a rich progress bar per running task, and log lines
  through ``rich.logging.RichHandler`` above the bars;
* otherwise (under ``nohup``, a batch scheduler, a pipe) plain log lines,
  ``coilbot: <task>: 120/400 (30%), 12.0 s elapsed, ~28 s left``: one
  every :data:`INTERVAL` seconds while a task runs, however rarely it
  advances (``COILBOT_PROGRESS_INTERVAL`` sets the seconds), and one when
  it ends; a task quicker than that prints nothing.

``--verbose`` adds DEBUG records, ``--quiet`` keeps warnings and errors only
(no progress).
"""

from __future__ import annotations

import itertools
import logging
import os
import sys
import threading
import time

LOGGER = logging.getLogger("coilbot")

#: Seconds between two progress lines of one task when stderr is not a terminal.
INTERVAL = 10.0

_ids = itertools.count()


class Task:
    """One long computation of ``total`` units (None: unknown), reported as it advances.

    Use as a context manager; :meth:`advance` after each unit or chunk.
    ``note`` is a short status shown beside the count (a success rate ...).
    """

    def __init__(self, description: str, total: int | None, *, logger: logging.Logger = LOGGER):
        self.description, self.total, self.done, self.note = description, total, 0, ""
        self.logger = logger
        self.id = next(_ids)
        self.started = time.monotonic()
        self._emit("start")

    def advance(self, units: int = 1, note: str | None = None) -> None:
        """``units`` more done."""
        self.update(self.done + units, note)

    def update(self, done: int, note: str | None = None) -> None:
        """``done`` units done so far."""
        self.done = int(done)
        if note is not None:
            self.note = note
        self._emit("update")

    def close(self) -> None:
        """Report the task finished."""
        self._emit("end")

    def __enter__(self) -> "Task":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _emit(self, event: str) -> None:
        if not self.logger.isEnabledFor(logging.INFO):
            return
        total = "?" if self.total is None else self.total
        self.logger.info("%s: %s/%s", self.description, self.done, total,
                         extra={"coilbot_progress": (event, self.id, self.description, self.done, self.total,
                                                     self.note, time.monotonic() - self.started)})


def track(iterable, description: str, total: int | None = None, *, logger: logging.Logger = LOGGER):
    """Iterate over ``iterable`` as one :class:`Task` (``total`` defaults to ``len(iterable)``)."""
    if total is None and hasattr(iterable, "__len__"):
        total = len(iterable)
    with Task(description, total, logger=logger) as task:
        for item in iterable:
            yield item
            task.advance()


def progress_line(description: str, done: int, total: int | None, note: str, elapsed: float) -> str:
    """``task: 120/400 (30%), 12.0 s elapsed, ~28 s left[, note]`` (the plain progress line)."""
    if total:
        left = f", ~{elapsed * (total - done) / done:.0f} s left" if 0 < done < total else ""
        text = f"{description}: {done}/{total} ({100 * done / total:.0f}%), {elapsed:.1f} s elapsed{left}"
    else:
        text = f"{description}: {done} done, {elapsed:.1f} s elapsed"
    return text + (f", {note}" if note else "")


class PlainHandler(logging.Handler):
    """Log lines on a stream that is not a terminal; a progress line per running task every ``interval`` s.

    A ticker thread writes the lines, so a task that advances rarely (or
    not at all for a while) still shows it is alive.
    """

    def __init__(self, stream, interval: float):
        super().__init__()
        self.stream, self.interval = stream, float(interval)
        self._active: dict[int, dict] = {}  # task id -> its last state and when its last line was written
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None
        self.setFormatter(logging.Formatter("coilbot: %(message)s"))

    def emit(self, record: logging.LogRecord) -> None:
        """Write a log record, or a progress line when the task's interval has passed."""
        state = getattr(record, "coilbot_progress", None)
        if state is None:
            self._write(self.format(record))
            return
        event, task_id, description, done, total, note, elapsed = state
        now = time.monotonic()
        if event == "start":
            self._active[task_id] = {"description": description, "done": done, "total": total, "note": note,
                                     "t0": now - elapsed, "last": now, "lines": 0}
            self._start_ticker()
            return
        task = self._active.get(task_id)
        if task is None:
            return
        task.update(done=done, total=total, note=note)
        if event == "end":
            del self._active[task_id]
            if task["lines"]:
                self._line(task, now, " (done)")
        elif now - task["last"] >= self.interval:
            self._line(task, now)

    def _line(self, task: dict, now: float, suffix: str = "") -> None:
        task["last"], task["lines"] = now, task["lines"] + 1
        text = progress_line(task["description"], task["done"], task["total"], task["note"], now - task["t0"])
        self._write(f"coilbot: {text}{suffix}")

    def _write(self, text: str) -> None:
        with self.lock:
            self.stream.write(text + "\n")
            self.stream.flush()

    def _start_ticker(self) -> None:
        if self._ticker is None:
            self._ticker = threading.Thread(target=self._tick, name="coilbot-progress", daemon=True)
            self._ticker.start()

    def _tick(self) -> None:
        while not self._stop.wait(min(1.0, self.interval / 4)):
            now = time.monotonic()
            for task in list(self._active.values()):
                if now - task["last"] >= self.interval:
                    self._line(task, now)

    def close(self) -> None:
        """Stop the ticker thread."""
        self._stop.set()
        super().close()


class RichHandler(logging.Handler):
    """A rich progress bar per running task on a terminal; other records through ``rich.logging.RichHandler``."""

    def __init__(self, stream):
        super().__init__()
        self.stream = stream
        self._progress = None
        self._log = None
        self._tasks: dict[int, int] = {}

    def _start(self) -> None:
        from rich.console import Console
        from rich.logging import RichHandler as _Rich
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        console = Console(file=self.stream)
        self._log = _Rich(console=console, show_path=False)
        self._progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                  TimeRemainingColumn(), TextColumn("{task.fields[note]}"),
                                  console=console, transient=True)

    def emit(self, record: logging.LogRecord) -> None:
        """Write a log record above the bar, or update the task's bar."""
        if self._progress is None:
            self._start()
        state = getattr(record, "coilbot_progress", None)
        if state is None:
            self._log.handle(record)
            return
        event, task_id, description, done, total, note, _ = state
        if event == "start":
            if not self._tasks:
                self._progress.start()
            self._tasks[task_id] = self._progress.add_task(description, total=total, completed=done, note=note)
        elif task_id in self._tasks:
            self._progress.update(self._tasks[task_id], completed=done, note=note)
            if event == "end":
                self._progress.remove_task(self._tasks.pop(task_id))
                if not self._tasks:
                    self._progress.stop()

    def close(self) -> None:
        """Stop the bar."""
        if self._progress is not None and self._tasks:
            self._progress.stop()
        super().close()


def setup(verbosity: int = 0, stream=None) -> logging.Handler:
    """Show coilbot's log and progress on ``stream`` (default stderr); returns the installed handler.

    ``verbosity`` -1 (``--quiet``): warnings and errors only; 0: progress and
    INFO; 1 (``--verbose``): DEBUG too.  Replaces a handler installed before.
    """
    stream = sys.stderr if stream is None else stream
    teardown()
    isatty = getattr(stream, "isatty", None)
    if isatty is not None and isatty():
        handler: logging.Handler = RichHandler(stream)
    else:
        handler = PlainHandler(stream, float(os.environ.get("COILBOT_PROGRESS_INTERVAL", INTERVAL)))
    LOGGER.addHandler(handler)
    LOGGER.setLevel({-1: logging.WARNING, 0: logging.INFO}.get(verbosity, logging.DEBUG))
    LOGGER.propagate = False
    return handler


def teardown() -> None:
    """Remove the handler of :func:`setup` (stopping its bars and ticker); library code is silent again."""
    for h in [h for h in LOGGER.handlers if isinstance(h, (PlainHandler, RichHandler))]:
        LOGGER.removeHandler(h)
        h.close()
    LOGGER.setLevel(logging.NOTSET)
    LOGGER.propagate = True
