"""Board files: the paper's board reproduces today's defaults, every field is read and checked."""

import dataclasses
import textwrap

import numpy as np
import pytest

from coilbot.actuation import DEFAULT_PARAMS
from coilbot.boardfile import Board, board_toml, load_board, paper_board
from coilbot.errors import BadInput
from coilbot.hardware.board_map import (
    DRIVER_RATED_CURRENT,
    SUPPLY_RATED_CURRENT,
    generated_board_map,
    load_board_map,
)
from coilbot.layout import CoilArray
from coilbot.physics.robot import N50_THIN_DISC, N52_DISC, Robot
from coilbot.physics.simulator import DEFAULT_DRAG, Simulator, oil_drag
from coilbot.physics.table import table_key


def _write(tmp_path, text: str, name: str = "board.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_the_paper_board_file_loads_back_to_todays_defaults_field_by_field(tmp_path):
    path = _write(tmp_path, board_toml(paper_board()))
    board = load_board(path)
    assert board == paper_board() and board.source == str(path)
    # every field of the coil array, the magnet and the robot is today's default
    for got, default in ((board.coils, CoilArray(11)), (board.robot, Robot()), (board.robot.magnet, N52_DISC)):
        for f in dataclasses.fields(default):
            assert getattr(got, f.name) == getattr(default, f.name), f.name
    assert board.drag == DEFAULT_DRAG == 0.1
    assert board.coils.max_current == DRIVER_RATED_CURRENT and board.max_total_current == SUPPLY_RATED_CURRENT
    assert board.pattern_current == 1.0 and board.params() == DEFAULT_PARAMS
    assert board.board_map == load_board_map("11x11") and board.virtual_map() == load_board_map("11x11")
    assert board.viscosity is None and board.film is None
    sim = board.simulator()
    assert table_key(sim.coils, sim.robot, sim.spec) == table_key(CoilArray(11), Robot(), sim.spec)
    assert (sim.drag, sim.friction, sim.dt) == (Simulator(CoilArray(11)).drag, 0.0, 2e-3)


def test_a_rectangular_two_layer_board_from_dimensions_grade_and_oil(tmp_path):
    path = _write(tmp_path, """\
        format = 1
        name = "lab 8x12"
        [coils]
        rows = 8
        cols = 12
        pitch_mm = 6.0
        size_mm = 5.8
        turns = 6
        trace_width_mm = 0.3
        trace_gap_mm = 0.12
        layers = 2
        layer_spacing_mm = 1.2
        second_layer = "opposite"
        [magnet]
        diameter_mm = 3.0
        thickness_mm = 1
        grade = "n42"
        orientation = "south-up"
        gap_mm = 0.35
        [fluid]
        viscosity_Pa_s = 0.0485
        film_um = 10
        density_kg_m3 = 960
        [limits]
        max_coil_current_A = 0.8
        max_total_current_A = 40
        pattern_current_A = 0.6
        """)
    b = load_board(path)
    c = b.coils
    assert (c.rows, c.cols, c.turns, c.layers, c.layer_sense) == (8, 12, 6, 2, -1)
    # mm read as decimals and converted once: exactly the SI literals
    assert (c.pitch, c.coil_size, c.trace_width, c.trace_gap, c.layer_spacing) == (6.0e-3, 5.8e-3, 0.3e-3, 0.12e-3,
                                                                                  1.2e-3)
    mg = b.robot.magnet
    assert (mg.diameter, mg.thickness, mg.remanence, mg.grade, mg.density) == (3.0e-3, 1e-3, 1.30, "N42", 7500.0)
    assert (b.robot.gap, b.robot.polarity, b.robot.fluid_density) == (0.35e-3, -1, 960.0)
    # drag = mu (pi a^2 / h + 32 a / 3) = 0.0485 * (pi * 1.5e-3^2 / 10e-6 + 0.016) = 0.035058 N s/m
    assert b.drag == oil_drag(0.0485, 1.5e-3, 10e-6) == pytest.approx(0.0485 * (np.pi * 0.225 + 0.016), rel=1e-12)
    assert (b.viscosity, b.film) == (0.0485, 10e-6)
    assert (c.max_current, b.max_total_current, b.pattern_current) == (0.8, 40.0, 0.6)
    p = b.params()
    assert p.current == 0.6
    assert p.pull_time == pytest.approx(DEFAULT_PARAMS.pull_time / 0.6 * b.drag / DEFAULT_DRAG, rel=1e-12)
    # no wiring given: a virtual rig gets the generated map at the board's limits
    assert b.board_map is None
    assert b.virtual_map() == generated_board_map(8, 12, max_coil_current=0.8, max_total_current=40.0)
    # and the file this writes reads back equal
    assert load_board(_write(tmp_path, board_toml(b), "again.toml")) == b


def test_a_preset_magnet_and_an_embedded_or_named_map(tmp_path):
    one_unit = """\
        [map]
        name = "one unit"
        [[map.units]]
        id = 0
        pca9685 = 0x40
        sx1509 = 0x3e
        coils = [[1, 1], [1, 2], [1, 3], [2, 1], [2, 2], [2, 3]]
        """
    b = load_board(_write(tmp_path, "format = 1\n[coils]\nrows = 2\ncols = 3\n[magnet]\npreset = \"n50-thin\"\n"
                          + textwrap.dedent(one_unit)))
    assert b.robot.magnet == N50_THIN_DISC and b.drag == DEFAULT_DRAG
    m = b.board_map
    assert (m.rows, m.cols, m.max_coil_current, m.max_total_current) == (2, 3, 1.0, 60.0)
    assert b.virtual_map() is m
    # a map by name (shipped) or by file, relative to the board file
    text = "format = 1\nmap = \"8x8\"\n[coils]\nrows = 8\ncols = 8\n"
    assert load_board(_write(tmp_path, text)).board_map == load_board_map("8x8")
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "wiring.toml").write_text(load_board_map_text(), encoding="utf-8")
    (sub / "board.toml").write_text("format = 1\nmap = \"wiring.toml\"\n[coils]\nrows = 8\ncols = 8\n")
    assert load_board(sub / "board.toml").board_map == load_board_map("8x8")


def load_board_map_text() -> str:
    from importlib import resources

    return resources.files("coilbot").joinpath("data", "boards", "8x8.toml").read_text(encoding="utf-8")


BASE = "format = 1\n[coils]\nrows = 4\ncols = 6\n"


@pytest.mark.parametrize(("text", "message"), [
    ("[coils]\nrows = 4\ncols = 6\n", r"format must be 1 .*got 'nothing'; start from `coilbot board init`"),
    ("format = 2\n[coils]\nrows = 4\ncols = 6\n", "format must be 1"),
    ("format = 1\n", r"needs a \[coils\] table with rows and cols"),
    ("format = 1\n[coils]\nrows = 4\n", r"\[coils\] needs 'cols'"),
    (BASE + "pich_mm = 5.0\n", r"\[coils\]: unknown key 'pich_mm'; did you mean 'pitch_mm'\? \(the keys are cols, "),
    ("format = 1\ncolour = 'red'\n[coils]\nrows = 4\ncols = 6\n", r"toml: unknown key 'colour'"),
    ("format = 1\ncoils = 4\n", r"\[coils\] must be a table of keys, got int"),
    (BASE + "pitch_mm = -5.0\n", r"\[coils\] pitch_mm must be a positive finite number \(mm\), got -5.0"),
    (BASE + "pitch_mm = true\n", r"\[coils\] pitch_mm must be a positive finite number \(mm\), got True"),
    (BASE + "pitch_mm = 'wide'\n", r"\[coils\] pitch_mm must be a positive finite number \(mm\), got 'wide'"),
    (BASE + "turns = 2.5\n", r"\[coils\] turns must be a positive integer, got 2.5"),
    (BASE + "size_mm = 6.0\n", "coil_size 0.006 m exceeds the pitch 0.00504 m"),
    (BASE + "layers = 3\n", r"\[coils\] layers must be an integer in 1..2"),
    (BASE + "layer_spacing_mm = 1.6\n", "describe a second layer; set layers = 2"),
    (BASE + "layers = 2\nsecond_layer = 'reverse'\n", r"second_layer must be one of 'same', 'opposite'"),
    (BASE + "[magnet]\npreset = 'n52'\ndiameter_mm = 3.0\n", "gives a preset and diameter_mm"),
    (BASE + "[magnet]\npreset = 'n55'\n", r"\[magnet\] preset must be one of 'n52', 'n50-thin'"),
    (BASE + "[magnet]\ndiameter_mm = 3.0\ngrade = 'N52'\n", "needs 'thickness_mm'"),
    (BASE + "[magnet]\ndiameter_mm = 3.0\nthickness_mm = 1.0\n", "exactly one of 'grade'"),
    (BASE + "[magnet]\ndiameter_mm = 3.0\nthickness_mm = 1.0\ngrade = 'N60'\n", "magnet grade must be one of N35"),
    (BASE + "[magnet]\norientation = 'up'\n", r"orientation must be one of 'north-up', 'south-up'"),
    (BASE + "[fluid]\ndrag_N_s_per_m = 0.1\nviscosity_Pa_s = 0.1\n", "give one of them"),
    (BASE + "[fluid]\nviscosity_Pa_s = 0.1\n", "needs film_um"),
    (BASE + "[limits]\nmax_coil_current_A = 1.5\n", "is over the DRV8838 drivers' rating of 1.0 A"),
    (BASE + "[limits]\nmax_total_current_A = 61\n", "is over the supply's rating of 60.0 A"),
    (BASE + "[limits]\nmax_coil_current_A = 0.5\npattern_current_A = 0.8\n", "pattern current must be a number in"),
    (BASE + "[magnet]\ngap_mm = nan\n", r"gap_mm must be a positive finite number \(mm\), got nan"),
    ("format = 1\nmap = \"8x8\"\n[coils]\nrows = 4\ncols = 6\n", "is 8x8, the coils 4x6"),
    ("format = 1\nmap = 7\n[coils]\nrows = 4\ncols = 6\n", "map must be a"),
])
def test_bad_board_files_are_refused_in_one_line_naming_the_file_and_field(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(BadInput, match=message) as info:
        load_board(path)
    msg = str(info.value)
    assert msg.startswith(f"board file {path}: ") and "\n" not in msg


def test_a_map_must_agree_with_the_boards_limits_and_takes_its_size_from_the_coils(tmp_path):
    text = "format = 1\n[coils]\nrows = 2\ncols = 3\n[limits]\nmax_coil_current_A = 0.5\n[map]\n" \
           "max_coil_current = 1.0\n[[map.units]]\nid = 0\npca9685 = 0x40\nsx1509 = 0x3e\n" \
           "coils = [[1, 1], [1, 2], [1, 3], [2, 1], [2, 2], [2, 3]]\n"
    with pytest.raises(BadInput, match=r"map's max coil current 1.0 A differs from the board's 0.5 A"):
        load_board(_write(tmp_path, text))
    agreed = load_board(_write(tmp_path, text.replace("max_coil_current = 1.0\n", "")))
    assert (agreed.board_map.rows, agreed.board_map.cols, agreed.board_map.max_coil_current) == (2, 3, 0.5)
    with pytest.raises(BadInput, match="5 coils are not wired"):
        load_board(_write(tmp_path, text.replace(", [1, 2], [1, 3], [2, 1], [2, 2], [2, 3]", "")))


def test_files_that_cannot_be_read_are_refused(tmp_path):
    with pytest.raises(BadInput, match=r"does not exist; write one with `coilbot board init --out nope.toml`"):
        load_board(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("format = = 1\n")
    with pytest.raises(BadInput, match="is not valid TOML"):
        load_board(bad)


def test_a_board_refuses_limits_above_the_ratings_when_built_in_code():
    with pytest.raises(BadInput, match="over the 1.0 A rating"):
        Board("x", CoilArray(4, max_current=2.0), Robot())
    with pytest.raises(BadInput, match="max total current must be a number in"):
        Board("x", CoilArray(4), Robot(), max_total_current=100.0)
