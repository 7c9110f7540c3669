"""The plotting module: board coordinates, policy arrows, atomic saves, and the one backend setup."""

from pathlib import Path

import numpy as np
import pytest

from coilbot import plots
from coilbot.layout import Lattice


def test_board_xy_is_lattice_position_in_mm():
    lat = Lattice(11)
    # Coil (1, 1) (lattice (1, 1)) is 5 pitches left of and above the board centre: x = (1 - 11) * 2.52 mm.
    assert plots.board_xy(lat, [(1, 1), (11, 11), (22, 0)]) == pytest.approx(
        np.array([[-25.2, 25.2], [0.0, 0.0], [-27.72, -27.72]]))


def test_board_policy_points_along_the_move_and_marks_stay():
    lat = Lattice(1)  # 5 waypoints in paper order: (0, 0), (0, 2), (1, 1), (2, 0), (2, 2)
    fig, ax = plots.plt.subplots()
    try:
        stay = plots.board_policy(ax, lat, ["SE", "SW", "NE", "NW", "STAY"], live=[True, True, True, True, True],
                                  length=1.0)
        q = ax.collections[0]
        # Half a pitch (2.52 mm) per lattice step; r grows downwards, so SE is (+x, -y) and NE (+x, +y).
        assert np.column_stack([q.U, q.V]) == pytest.approx(2.52 * np.array([[1, -1], [-1, -1], [1, 1], [-1, 1]]))
        assert np.column_stack([q.X, q.Y]) == pytest.approx(plots.board_xy(lat, lat.waypoints[:4]))
        assert stay.tolist() == [False, False, False, False, True]
        dead = plots.board_policy(ax, lat, ["STAY"] * 5, live=[False, True, False, False, False])
        assert dead.tolist() == [False, True, False, False, False]
    finally:
        plots.plt.close(fig)


def test_save_is_atomic_and_closes_the_figure(tmp_path):
    fig, ax = plots.plt.subplots()
    plots.board_axes(ax, Lattice(2), obstacles=[3])
    out = plots.save(fig, tmp_path / "board.png", dpi=50)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plots.plt.fignum_exists(fig.number)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["board.png"]
    # A failing save leaves the earlier file as it was and no temporary file behind.
    before = out.read_bytes()
    fig, _ = plots.plt.subplots()
    with pytest.raises(ValueError):
        plots.save(fig, tmp_path / "board.png", dpi=-1)
    plots.plt.close(fig)
    assert out.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["board.png"]


def test_only_plots_sets_up_matplotlib():
    here = Path(plots.__file__).resolve()
    others = [p for p in here.parent.rglob("*.py") if p != here]
    offenders = [p.name for p in others
                 if any(s in p.read_text(encoding="utf-8") for s in ("matplotlib.use(", "import matplotlib.pyplot"))]
    assert others and offenders == []


def test_path_animation_shows_the_energised_coils_and_enough_frames(tmp_path):
    from PIL import Image

    from coilbot.actuation import pattern_for_move, simulate_path
    from coilbot.cli.simulate import render_gif
    from coilbot.layout import CoilArray
    from coilbot.physics.simulator import NO_NOISE, Simulator

    sim = Simulator(CoilArray(3))
    lat = sim.coils.lattice
    points = [lat.coil_centre(3, 3), (4, 4), lat.coil_centre(2, 2)]  # two NW moves
    run = simulate_path(sim, points, noise=NO_NOISE, seed=0)
    pats = [pattern_for_move(sim.coils, p, a) for p, a in zip(points[:-1], run.actions)]
    # frame times: speed / fps apart, but never fewer than 12 a move; the end last
    t = plots.path_frame_times([0.0, 0.5, 3.5], fps=10, speed=2.0)
    assert len(t) == 12 + 15 + 1 and t[0] == 0 and t[12] == 0.5 and t[-1] == 3.5 and np.all(np.diff(t) > 0)
    fig, draw, times = plots.path_animation(lat, run, pats, max_current=sim.coils.max_current, fps=10, speed=2.0)
    try:
        assert len(times) >= 2 * 12 + 1 and times[-1] == pytest.approx(run.times[-1])
        ax = fig.axes[0]
        coils = ax.images[0]
        assert coils.get_clim() == (-sim.coils.max_current, sim.coils.max_current)
        assert fig.axes[1].get_ylabel() == "coil current (A)"  # the colour bar
        first = pats[0].as_grid(3, 3)
        k = int(np.searchsorted(times, 0.5 * pats[0].durations[0]))  # inside the first phase of the first move
        draw(k)
        np.testing.assert_array_equal(coils.get_array(), first[0])
        assert np.count_nonzero(first[0]) > 0
        second = pats[1].as_grid(3, 3)
        k = int(np.searchsorted(times, sum(pats[0].durations) + 0.5 * pats[1].durations[0]))
        draw(k)
        np.testing.assert_array_equal(coils.get_array(), second[0])
        assert not np.array_equal(first[0], second[0])
        draw(len(times) - 1)  # after the last phase every coil is off
        assert not np.any(coils.get_array())
        texts = [t.get_text() for t in ax.texts]
        assert any(s.startswith("start ") for s in texts) and any(s.startswith("goal ") for s in texts)
    finally:
        plots.plt.close(fig)
    gif = render_gif(sim, run, tmp_path / "move.gif")
    with Image.open(gif) as im:
        assert im.n_frames == len(times)
