"""What the lab drives: a board, a camera and a tracker, simulated or real.

:class:`Rig` is the plain bundle :class:`~coilbot.lab.session.LabSession`
runs; :func:`virtual_rig` builds it from :class:`coilbot.control.loop.VirtualRig`
(physics, virtual board on a pty, simulated camera) and :func:`hardware_rig`
from a serial port, an OpenCV camera and the camera's intrinsics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from coilbot.errors import BadInput
from coilbot.layout import Lattice

#: The simulated camera renders at this fraction of its 1280x960 sensor: an operator view
#: needs no more, and a half-size frame costs a quarter of the rendering and tracking time.
SIM_CAMERA_SCALE = 0.5


@dataclass
class Rig:
    """A board, a camera and a calibrated tracker of one coil array.

    Attributes
    ----------
    lattice : Lattice
    board_map : BoardMap
    board : CoilBoard
        Open and configured.
    camera : Camera
    tracker : Tracker
        Calibrated.
    advance : callable
        ``advance(seconds)``: let simulated time pass under the present currents (a
        no-op on hardware, where time passes by itself).
    truth : callable or None
        True robot position (m) in simulation, for the log.
    virtual : VirtualBoard or None
        The simulated controller, whose chip registers say what the coils carry.
    period : float
        Minimum time per loop step, s (1.0 for the paper's 1 Hz camera on hardware).
    """

    lattice: Lattice
    board_map: object
    board: object
    camera: object
    tracker: object
    advance: Callable[[float], None]
    truth: Callable[[], object] | None = None
    virtual: object | None = None
    period: float = 0.0
    closers: list[Callable[[], None]] = field(default_factory=list, repr=False)

    @property
    def simulated(self) -> bool:
        """Whether this is the virtual rig (virtual board, simulated camera)."""
        return self.virtual is not None

    def close(self) -> None:
        """Close the board (ALL_OFF) and everything else the rig opened, last opened first."""
        while self.closers:
            self.closers.pop()()


def _same_size(board_map, n: int) -> None:
    if board_map is not None and board_map.n != n:
        raise BadInput(f"the board map {board_map.name!r} is a {board_map.n}x{board_map.n} board but --board is {n}; "
                       "give the same size")


def simulated_camera(lattice: Lattice, *, seed: int = 0, scale: float = SIM_CAMERA_SCALE):
    """The simulated overhead camera at ``scale`` of its sensor size, without sensor noise.

    Sensor noise is most of a frame's rendering time and adds nothing an operator needs to see;
    the closed-loop experiments keep it.
    """
    from coilbot.hardware.camera import CameraModel, SimulatedCamera

    full = CameraModel()
    K = full.K.copy()
    K[:2] *= scale
    model = CameraModel(width=round(full.width * scale), height=round(full.height * scale), K=K,
                        dist=full.dist, R=full.R, t=full.t)
    return SimulatedCamera(lattice, model=model, seed=seed, noise=0.0)


def warm_up_physics(plant) -> None:
    """Compile (or load from numba's cache) the physics kernels of ``plant`` now, with every coil off.

    The first simulated phase with a coil on otherwise compiles them inside the lab's loop: a
    second or more (tens of seconds on a fresh install) without a frame while a coil is on, which
    the session's supervisor rightly takes for a stalled loop and stops.  The plant itself, its
    position, time and random stream, is left as it was.
    """
    from coilbot.physics.simulator import NO_NOISE

    coil_xy = plant.sim.coils.coil_xy(np.array([1]), np.array([1]))
    plant.sim.run(plant.xy, coil_xy, np.ones((1, 1)), [1e-3], noise=plant.noise or NO_NOISE,
                  seed=np.random.default_rng(0))


def virtual_rig(n: int = 11, start: int | None = None, *, seed: int = 0, board_map=None) -> Rig:
    """The simulated rig of ``coilbot run --port virtual --camera sim``, with the lab's camera.

    Parameters
    ----------
    n : int
        Coils per side (a shipped board map, or ``board_map``).
    start : int, optional
        Paper state number where the robot is put (default: the centre of coil (n, n)).
    seed : int
        Seeds the physics noise.
    board_map : BoardMap, optional
    """
    from coilbot.control.loop import VirtualRig
    from coilbot.mdp.builders import paper_start

    _same_size(board_map, n)
    lattice = Lattice(n)
    start = lattice.waypoint_number(*paper_start(n)) if start is None else start
    lattice.waypoint_point(start)  # BadInput when out of range
    vr = VirtualRig(n, start, seed=seed, camera=simulated_camera(lattice, seed=seed), board_map=board_map)
    try:
        vr.__enter__()
        warm_up_physics(vr.plant)
    except BaseException:
        vr.__exit__(None, None, None)
        raise
    return Rig(lattice=vr.lattice, board_map=vr.board_map, board=vr.board, camera=vr.camera, tracker=vr.tracker,
               advance=vr.plant.advance, truth=vr.plant.position, virtual=vr.virtual,
               closers=[lambda: vr.__exit__(None, None, None)])


def hardware_rig(port: str, camera: str, K, dist, *, n: int = 11, board_map=None) -> Rig:
    """The real rig: the controller on ``port``, the camera ``camera`` (index, file or URL).

    The tracker is calibrated on the camera's first frame (the four fiducials must be in view).
    """
    from coilbot.hardware.board import CoilBoard
    from coilbot.hardware.board_map import default_board_map
    from coilbot.hardware.camera import OpenCVCamera
    from coilbot.hardware.tracker import Tracker

    _same_size(board_map, n)
    lattice = Lattice(n)
    bm = board_map or default_board_map(n)
    cam = OpenCVCamera(camera)
    closers = [cam.close]
    try:
        tracker = Tracker(lattice, np.asarray(K, float), np.asarray(dist, float))
        tracker.calibrate(cam.read())
        board = CoilBoard.open(port, bm)
    except BaseException:
        cam.close()
        raise
    closers.append(board.close)
    return Rig(lattice=lattice, board_map=bm, board=board, camera=cam, tracker=tracker, advance=lambda seconds: None,
               period=1.0, closers=closers)
