"""Board renderer: geometry, colours, sprites and the fast path == slow path."""

import numpy as np
import pytest

from coilbot.envs.rendering import COLOURS, BoardRenderer, coils_under
from coilbot.errors import BadInput


def test_coils_under_centre_edge_corner():
    # Centre of coil (1,1) is lattice (1,1); corner (2,2) touches coils (1,1),(1,2),(2,1),(2,2);
    # edge midpoint (1,2) lies between coils (1,1) and (1,2); board corner (0,0) has one coil.
    assert coils_under(11, 1, 1) == [(1, 1)]
    assert coils_under(11, 2, 2) == [(1, 1), (1, 2), (2, 1), (2, 2)]
    assert coils_under(11, 1, 2) == [(1, 1), (1, 2)]
    assert coils_under(11, 0, 0) == [(1, 1)]
    assert coils_under(11, 22, 22) == [(11, 11)]


def test_frame_shape_dtype_and_colours():
    R = BoardRenderer(11)
    f = R.frame((5, 7), (1, 1))
    assert f.shape == (112, 112, 3) and f.dtype == np.uint8
    # Robot sprite centre: lattice (5, 7) -> pixel ((5 + 0.5) * 112/23, (7 + 0.5) * 112/23) = (26.8, 36.5).
    assert tuple(f[26, 36]) == COLOURS["robot"]
    # Goal at lattice (1, 1) -> pixel (7.3, 7.3).
    assert tuple(f[7, 7]) == COLOURS["goal"]
    # Exactly one robot-coloured blob of about one lattice step squared (4.87 px)^2.
    n_robot = np.all(f == COLOURS["robot"], axis=-1).sum()
    assert 16 <= n_robot <= 36
    # Coil (3, 4) holds a robot at its centre (5, 7): its face is shaded active somewhere.
    rows, cols = R.coil_box(3, 4, inset=0.35)
    face = f[rows, cols]
    assert np.any(np.all(face == COLOURS["active"], axis=-1))
    # A coil far away shows the plain face colour.
    rows, cols = R.coil_box(10, 10, inset=0.35)
    assert np.all(f[rows, cols] == COLOURS["coil"])


def test_every_position_gives_a_distinct_frame():
    R = BoardRenderer(4)
    frames = {R.frame((r, c), (1, 1)).tobytes() for r in range(9) for c in range(9) if (r, c) != (1, 1)}
    assert len(frames) == 80


def test_fractional_position_matches_grid_position_when_integral_valued():
    R = BoardRenderer(5)
    assert np.array_equal(R.frame((3.0, 4.0), (1, 1)), R.frame((3, 4), (1, 1)))


def test_explicit_coil_levels_shade_proportionally():
    R = BoardRenderer(3)
    levels = np.zeros((3, 3))
    levels[0, 0], levels[2, 2] = 1.0, -0.5
    f = R.frame((3, 3), None, coils=levels)
    rows, cols = R.coil_box(1, 1, inset=0.35)
    assert tuple(f[rows, cols][0, 0]) == COLOURS["active"]
    rows, cols = R.coil_box(3, 3, inset=0.35)
    face, rep = np.array(COLOURS["coil"]), np.array(COLOURS["repel"])
    assert np.array_equal(f[rows, cols][0, 0], np.round(face + 0.5 * (rep - face)).astype(np.uint8))


def test_grayscale_is_luma_of_colours():
    R = BoardRenderer(11, grayscale=True)
    f = R.frame((5, 7), (1, 1))
    assert f.shape == (112, 112, 1)
    assert f[26, 36, 0] == 255
    assert f[7, 7, 0] == round(0.587 * 230 + 0.114 * 40)


def test_out_buffer_and_background_untouched():
    R = BoardRenderer(4)
    bg = R.background.copy()
    buf = np.empty(R.shape, np.uint8)
    g = R.frame((2, 2), (7, 7), out=buf)
    assert g is buf and np.array_equal(buf, R.frame((2, 2), (7, 7)))
    assert np.array_equal(R.background, bg)


def test_bad_sizes():
    with pytest.raises(BadInput):
        BoardRenderer(11, pixels=10)
    with pytest.raises(BadInput):
        BoardRenderer(0)
