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
