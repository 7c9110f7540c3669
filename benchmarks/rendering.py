"""Frames per second of the pixel simulator's renderer, against drawing each frame with OpenCV.

coilbot's :class:`~coilbot.envs.rendering.BoardRenderer` copies a
precomputed background and stamps the energised coils, the goal and the
robot by NumPy slicing.  The peer draws the same picture from scratch every
frame with ``cv2.rectangle`` (what a straightforward gym-style simulator
does).  Both render 112×112×3 frames of the 11×11 board at random robot
positions, on one core; the Pixels-v0 ``step`` rate (dynamics + frame) is
printed as well.  Target: ≥ 20,000 frames/s.

    python benchmarks/rendering.py [--frames N]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")


def cv2_renderer(R):
    """The same board drawn from scratch every frame with OpenCV rectangles (geometry precomputed)."""
    import cv2

    from coilbot.envs.rendering import COLOURS, coils_under

    def rect(rows, cols):
        return (cols.start, rows.start), (cols.stop - 1, rows.stop - 1)

    board = []
    for i in range(1, R.n + 1):
        for j in range(1, R.n + 1):
            board.append((*rect(*R.coil_box(i, j, 0.1)), COLOURS["rim"]))
            board.append((*rect(*R.coil_box(i, j, 0.35)), COLOURS["coil"]))
    faces = {(i, j): rect(*R.coil_box(i, j, 0.35)) for i in range(1, R.n + 1) for j in range(1, R.n + 1)}
    under = {(r, c): [faces[ij] for ij in coils_under(R.n, r, c)] for r in range(R.size) for c in range(R.size)}
    sprites = {(r, c): rect(*R.sprite_box(r, c)) for r in range(R.size) for c in range(R.size)}

    def frame(robot, goal):
        img = np.zeros(R.shape, np.uint8)
        for p0, p1, colour in board:
            cv2.rectangle(img, p0, p1, colour, -1)
        for p0, p1 in under[robot]:
            cv2.rectangle(img, p0, p1, COLOURS["active"], -1)
        cv2.rectangle(img, *sprites[goal], COLOURS["goal"], -1)
        cv2.rectangle(img, *sprites[robot], COLOURS["robot"], -1)
        return img

    return frame


def main() -> None:
    import cv2

    from coilbot.envs.pixels import PixelsEnv
    from coilbot.envs.rendering import BoardRenderer

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=50_000)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    R = BoardRenderer(11)
    rng = np.random.default_rng(0)
    pts = rng.integers(0, R.size, size=(args.frames, 2))
    goal = (1, 1)
    # Same picture from both (the benchmark compares like with like).
    cv2_frame = cv2_renderer(R)
    assert np.array_equal(R.frame(tuple(pts[0]), goal), cv2_frame(tuple(int(x) for x in pts[0]), goal))

    t = time.perf_counter()
    for r, c in pts:
        R.frame((int(r), int(c)), goal)
    ours = args.frames / (time.perf_counter() - t)

    m = max(1, args.frames // 5)
    t = time.perf_counter()
    for r, c in pts[:m]:
        cv2_frame((int(r), int(c)), goal)
    peer = m / (time.perf_counter() - t)

    env = PixelsEnv(11)
    env.reset(seed=0)
    acts = rng.integers(9, size=args.frames)
    t = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = env.step(int(a))
        if term or trunc:
            env.reset()
    steps = args.frames / (time.perf_counter() - t)

    print("112x112x3 frames of the 11x11 board, one core")
    print(f"coilbot BoardRenderer.frame : {ours:12,.0f} frames/s  (target >= 20,000)")
    print(f"OpenCV, rectangles per frame: {peer:12,.0f} frames/s")
    print(f"ratio                       : {ours / peer:12.1f}x")
    print(f"Pixels-v0 env.step          : {steps:12,.0f} steps/s (dynamics + frame)")


if __name__ == "__main__":
    main()
