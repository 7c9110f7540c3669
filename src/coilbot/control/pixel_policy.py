"""A DQN checkpoint as a closed-loop policy: ``coilbot run --policy CHECKPOINT``.

The checkpoint's own config says what the network sees:

* trained on ``coilbot/CameraPixels-v0`` (:mod:`coilbot.control.camera_env`):
  the camera frame itself, warped to the top-down view through the
  tracker's calibration (:class:`~coilbot.control.camera_env.BoardView`)
  with the goal marked, exactly as in training;
* trained on ``coilbot/Pixels-v0`` with ``states="waypoint"`` (the
  baseline): the rendered frame of the tracked state (``env.frame_of``).

Either way its actions are the waypoint moves (NE, SE, SW, NW, STAY) the
loop knows coil patterns for; a lattice checkpoint (9 compass moves) is
refused.  :func:`~coilbot.control.loop.run_loop` hands every frame to
:meth:`CheckpointPolicy.observe` before it asks for the action.
"""

from __future__ import annotations

import numpy as np

from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, Lattice


class CheckpointPolicy:
    """``state number -> action name`` from a DQN checkpoint directory (see the module docstring).

    Parameters
    ----------
    path : path
        Checkpoint directory (``config.json`` + ``model.safetensors``).
    lattice : Lattice
        The rig's board.
    goal : int
        Goal, paper state number.
    """

    def __init__(self, path, lattice: Lattice, goal: int):
        from coilbot.control.camera_env import CameraPixelsEnv
        from coilbot.deep import checkpoint
        from coilbot.deep.dqn import load_checkpoint, make_env

        self.cfg, self.q, _ = load_checkpoint(checkpoint.resolve(path))  # a run directory or a flat checkpoint
        self.env = make_env(self.cfg)
        task = getattr(self.env, "task", None)
        if task is None or tuple(task.actions) != tuple(WAYPOINT_ACTIONS):
            raise BadInput(f"--policy {path}: the checkpoint was trained on {self.cfg.env_id} with "
                           f"{self.cfg.env_kwargs}, not on the waypoint moves {', '.join(WAYPOINT_ACTIONS)}; "
                           "train it on coilbot/CameraPixels-v0 or Pixels-v0 with states='waypoint'")
        if self.env.n != lattice.n:
            raise BadInput(f"--policy {path} was trained on a {self.env.n}x{self.env.n} board, the rig has "
                           f"{lattice.n}x{lattice.n}; give --board {self.env.n} or another checkpoint")
        self.lattice = lattice
        self.goal = self.state_index(goal)
        self.camera = isinstance(self.env, CameraPixelsEnv)  # act on the camera frame, not a rendering
        self._frame = None
        self._view = None

    def state_index(self, number: int) -> int:
        """The env's state index of paper waypoint ``number``."""
        r, c = self.lattice.waypoint_point(number)
        hit = np.flatnonzero((self.env.points[:, 0] == r) & (self.env.points[:, 1] == c))
        return int(hit[0])

    def observe(self, frame: np.ndarray, tracker) -> None:
        """Keep the latest camera frame (and the view of the tracker's calibration, built once)."""
        self._frame = frame
        if self.camera and (self._view is None or self._view[0] is not tracker.calibration):
            from coilbot.control.camera_env import BoardView

            self._view = (tracker.calibration, BoardView(self.lattice, tracker.calibration, self.env.pixels))

    def observation(self, state: int) -> np.ndarray:
        """What the network sees at tracked paper state ``state``: (P, P, C) uint8."""
        if not self.camera:
            return self.env.frame_of(self.state_index(state), self.goal)
        if self._frame is None or self._view is None:
            raise BadInput("a camera checkpoint needs the camera frame: the loop calls observe(frame, tracker) first")
        view = self._view[1]
        img = view.warp(self._frame)
        return view.mark_goal(img, self.env.point_of(self.goal))

    def __call__(self, state: int) -> str:
        """The network's greedy action for the last observed frame (``state`` is the tracked waypoint)."""
        import torch

        obs = self.observation(state)
        with torch.inference_mode():
            a = int(self.q(torch.as_tensor(obs).unsqueeze(0)).argmax(dim=1)[0])
        return self.env.task.actions[a]
