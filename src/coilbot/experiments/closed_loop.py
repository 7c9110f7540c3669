"""One closed-loop run on the virtual rig, with its log and video (issue 6, item 7).

The paper's example task, state 138 to state 85 on the 11x11 board, driven
by the value-iteration policy through the whole simulated chain: tracker on
rendered 1280x960 frames -> policy -> actuation pattern -> CoilBoard ->
pyserial on a pty -> firmware twin -> PCA9685/SX1509 registers -> coil
currents -> overdamped physics -> camera.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from coilbot.experiments import md_table
from coilbot.files import atomic_path, write_json, write_text

START, GOAL, BOARD = 138, 85, 11


def _caption(entry) -> str:
    return f"step {entry.step}  state {entry.state}  {entry.action or ''}"


class Recorder:
    """``on_frame`` hook of the closed loops: keeps half-size frames annotated by ``caption(entry)``."""

    def __init__(self, caption=_caption):
        self.frames: list[np.ndarray] = []
        self.caption = caption

    def __call__(self, frame, entry) -> None:
        """Keep a half-size, captioned copy of the frame of one loop step."""
        import cv2

        small = cv2.resize(frame, (frame.shape[1] // 2, frame.shape[0] // 2), interpolation=cv2.INTER_AREA)
        text = self.caption(entry)
        cv2.putText(small, text, (12, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 255), 2, cv2.LINE_AA)
        self.frames.append(small)

    def write_video(self, path: Path, fps: float = 2.0) -> Path | None:
        """Write the kept frames as a Motion-JPEG video at ``path``; ``None`` if there are none."""
        import cv2

        if not self.frames:
            return None
        h, w = self.frames[0].shape[:2]
        with atomic_path(path) as tmp:
            vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
            for f in self.frames:
                vw.write(f)
            vw.release()
        return Path(path)


def log_csv(log) -> str:
    """The step log as CSV text."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["step", "time_s", "state", "x_mm", "y_mm", "action", "true_x_mm", "true_y_mm"])
    for e in log:
        w.writerow([e.step, f"{e.time_s:.3f}", e.state, e.x_mm, e.y_mm, e.action, e.true_x_mm, e.true_y_mm])
    return buf.getvalue()


def _plot(result, lattice, path: Path) -> Path:
    from coilbot import plots

    fig, ax = plots.plt.subplots(figsize=(5.5, 5.5))
    plots.board_axes(ax, lattice, waypoints=False)
    seen = [(e.x_mm, e.y_mm) for e in result.log if e.x_mm is not None]
    true = [(e.true_x_mm, e.true_y_mm) for e in result.log if e.true_x_mm is not None]
    if true:
        ax.plot(*np.array(true).T, "-", color="tab:blue", lw=2, label="true position")
    if seen:
        ax.plot(*np.array(seen).T, "x", color="tab:red", ms=6, label="tracked (camera)", zorder=5)
    plots.mark_start_goal(ax, lattice, result.path[0] if result.path else None, GOAL)
    ax.set_title(f"closed loop {result.path[0] if result.path else '?'} -> {GOAL}: "
                 f"{'reached' if result.reached else result.stop_reason} in {result.steps} moves")
    ax.legend(loc="lower left", fontsize=8)
    return plots.save(fig, path)


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Run the loop once (quick: from state 109, 2 moves) and write JSON, markdown, CSV, a figure and a video."""
    from coilbot.control.loop import VirtualRig, dp_policy
    from coilbot.layout import Lattice

    out = Path(out)
    start = 109 if quick else START
    rec = Recorder()
    with VirtualRig(BOARD, start, seed=0) as rig:
        result = rig.run(dp_policy(BOARD, GOAL), GOAL, max_steps=40, on_frame=rec)
    lat = Lattice(BOARD)
    errs = [float(np.hypot(e.x_mm - e.true_x_mm, e.y_mm - e.true_y_mm)) for e in result.log if e.x_mm is not None]
    doc = {"board": BOARD, "start": start, "goal": GOAL, "policy": "value iteration (deterministic waypoint MDP)",
           **result.as_json(), "max_tracking_error_mm": max(errs) if errs else None,
           "simulated_time_s": result.log[-1].time_s if result.log else 0.0}
    md = [f"# Closed loop on the virtual rig: state {start} -> {GOAL}", "",
          f"{'Reached' if result.reached else 'Stopped (' + result.stop_reason + ')'} after {result.steps} moves, "
          f"{doc['simulated_time_s']:.2f} s simulated; final error {result.final_error_mm:.3f} mm; "
          f"largest tracking error {doc['max_tracking_error_mm']:.4f} mm.", ""]
    log_rows = []
    for e in result.log:
        tracked = "lost" if e.x_mm is None else f"{e.x_mm:.3f}, {e.y_mm:.3f}"
        tru = "" if e.true_x_mm is None else f"{e.true_x_mm:.3f}, {e.true_y_mm:.3f}"
        log_rows.append([e.step, f"{e.time_s:.2f}", e.state, tracked, tru, e.action or ""])
    md.append(md_table(["step", "t (s)", "state", "tracked x, y (mm)", "true x, y (mm)", "action"], log_rows))
    written = [
        write_json(out / "closed_loop.json", doc),
        write_text(out / "closed_loop.md", "\n".join(md) + "\n"),
        write_text(out / "closed_loop.csv", log_csv(result.log)),
        _plot(result, lat, out / "closed_loop.png"),
    ]
    video = rec.write_video(out / "closed_loop.avi")
    if video is not None:
        written.append(video)
    return written
