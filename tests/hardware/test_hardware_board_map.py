"""Board maps: shipped 8x8/11x11 maps and validation of the I2C address rules."""

import pytest

from coilbot.errors import BadInput
from coilbot.hardware import protocol as P
from coilbot.hardware.board_map import (
    DRIVER_RATED_CURRENT,
    SUPPLY_RATED_CURRENT,
    board_map_from_dict,
    default_board_map,
    generated_board_map,
    load_board_map,
)


def test_shipped_maps_cover_every_coil_once():
    m8, m11 = default_board_map(8), default_board_map(11)
    assert (len(m8.units), len(m8.coils), m8.mux_address) == (4, 64, None)
    assert (len(m11.units), len(m11.coils), m11.mux_address) == (8, 121, 0x74)
    # 8x8: four 4x4 quadrants; coil (5, 5) is the first coil of unit 3.
    c = m8.coil(5, 5)
    assert (c.unit, c.channel, c.pca9685, c.sx1509) == (3, 0, 0x43, 0x71)
    # 11x11: row-major chunks of 16; coil (11, 11) is the 121st -> unit 7 channel 8 on mux channel 1.
    c = m11.coil(11, 11)
    assert (c.unit, c.channel, c.mux_channel, c.pca9685, c.sx1509) == (7, 8, 1, 0x43, 0x71)
    assert sum(len(u.coils) for u in m11.units) == 121
    assert m11.max_coil_current == 1.0 and m11.max_total_current == 60.0
    assert m11.config_fields(m11.unit(5))[:4] == (0x74, 1, 0x41, 0x3F)


def _base(**over):
    d = {
        "name": "t", "n": 2,
        "units": [{"id": 0, "pca9685": 0x40, "sx1509": 0x3E, "coils": [[1, 1], [1, 2], [2, 1], [2, 2]]}],
    }
    d.update(over)
    return d


def test_valid_small_map():
    m = board_map_from_dict(_base())
    assert m.coil(2, 2).channel == 3 and m.coil(2, 2).sx_pin == 3


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda d: d["units"][0].update(pca9685=0x70), "All-Call"),
        (lambda d: d["units"][0].update(sx1509=0x3D), "SX1509 address"),
        (lambda d: d["units"][0].update(coils=[[1, 1], [1, 2], [2, 1]]), "not wired"),
        (lambda d: d["units"][0].update(coils=[[1, 1], [1, 1], [2, 1], [2, 2]]), "already wired"),
        (lambda d: d["units"][0].update(coils=[[1, 1], [1, 2], [2, 1], [2, 3]]), "1 <= row, col <= 2"),
        (lambda d: d["units"][0].update(sx_pins=[0] * 16), "sx_pins"),
        (lambda d: d["units"][0].update(mux_channel=0), "no [mux]"),
        (lambda d: d.update(mux={"address": 0x70}), "0x71..0x77"),
        (lambda d: d.update(max_total_current=-1), "max_total_current"),
        # Limits above the hardware's ratings, and non-finite numbers.
        (lambda d: d.update(max_coil_current=50), "max_coil_current = 50 A is over the 1.0 A per-coil rating of the "
                                                  "DRV8838"),
        (lambda d: d.update(max_coil_current=1.01), "over the 1.0 A per-coil rating"),
        (lambda d: d.update(max_total_current=60.5), "max_total_current = 60.5 A is over the 60.0 A rating of the "
                                                     "supply"),
        (lambda d: d.update(max_total_current=float("inf")), "max_total_current must be a positive finite number"),
        (lambda d: d.update(max_coil_current=float("nan")), "max_coil_current must be a positive finite number"),
        (lambda d: d.update(full_scale_current=float("inf")), "full_scale_current must be a positive finite number"),
        (lambda d: d.update(colour="red"), "unknown key 'colour'"),
        (lambda d: d.update(max_coil_curent=0.5), "unknown key 'max_coil_curent'; did you mean 'max_coil_current'?"),
        (lambda d: d.pop("units"), "missing key"),
        (lambda d: d["units"][0].pop("sx1509"), "lacks the key"),
    ],
)
def test_invalid_maps_are_rejected(change, words):
    d = _base()
    change(d)
    with pytest.raises(BadInput, match=words.replace("[", r"\[").replace("(", r"\(")) as info:
        board_map_from_dict(d)
    assert "\n" not in str(info.value)


def test_limits_at_the_ratings_are_accepted_and_give_the_firmware_ceilings():
    m = board_map_from_dict(_base(max_coil_current=DRIVER_RATED_CURRENT, max_total_current=SUPPLY_RATED_CURRENT))
    assert (DRIVER_RATED_CURRENT, SUPPLY_RATED_CURRENT) == (1.0, 60.0)  # paper, section II.B
    # Full scale 1 A: the ratings are 4095 counts per coil and 60 * 4095 = 245700 in total,
    # the firmware's compile-time ceilings.
    assert m.duty_limits == (4095, 245700) == (P.CEILING_COIL_DUTY, P.CEILING_TOTAL_DUTY)
    assert default_board_map(8).duty_limits == default_board_map(11).duty_limits == (4095, 245700)


def test_duty_conversion_and_limits_in_counts():
    m = board_map_from_dict(_base(full_scale_current=2.0, max_coil_current=1.0, max_total_current=30.0))
    # 1 A of a 2 A full scale: 0.5 * 4095 = 2047.5 -> 2048 (round half to even); 30 A: 15 * 4095 = 61425.
    assert m.duty_limits == (2048, 61425)
    assert (m.duty(0.3), m.duty(-0.3), m.duty(5.0), m.duty(0.0)) == (614, 614, 4095, 0)  # 0.15 * 4095 = 614.25


def test_address_clash_on_a_mux_channel_and_with_the_mux():
    units = [
        {"id": 0, "mux_channel": 0, "pca9685": 0x40, "sx1509": 0x3E, "coils": [[1, 1], [1, 2]]},
        {"id": 1, "mux_channel": 0, "pca9685": 0x40, "sx1509": 0x3F, "coils": [[2, 1], [2, 2]]},
    ]
    with pytest.raises(BadInput, match="0x40 used twice on the mux channel 0"):
        board_map_from_dict(_base(mux={"address": 0x74}, units=units))
    units[1]["mux_channel"] = 1  # same addresses on different channels: fine
    assert len(board_map_from_dict(_base(mux={"address": 0x74}, units=units)).units) == 2
    units[1]["pca9685"] = 0x74  # the mux's own address is on every channel
    with pytest.raises(BadInput, match="0x74 used twice"):
        board_map_from_dict(_base(mux={"address": 0x74}, units=units))


def test_load_errors(tmp_path):
    with pytest.raises(BadInput, match="no shipped board map"):
        load_board_map("9x9")
    with pytest.raises(BadInput, match="does not exist"):
        load_board_map(tmp_path / "x.toml")
    p = tmp_path / "bad.toml"
    p.write_text("n = [\n")
    with pytest.raises(BadInput, match="not valid TOML"):
        load_board_map(p)
    p.write_text('n = 1\n[[units]]\nid = 0\npca9685 = 0x40\nsx1509 = 0x3E\ncoils = [[1, 1]]\n')
    assert load_board_map(p).coil(1, 1).unit == 0


def test_rectangular_maps_by_rows_and_cols():
    m = board_map_from_dict({"name": "r", "rows": 1, "cols": 4, "units": [
        {"id": 0, "pca9685": 0x40, "sx1509": 0x3E, "coils": [[1, 1], [1, 2], [1, 3], [1, 4]]}]})
    assert (m.rows, m.cols) == (1, 4) and m.coil(1, 4).channel == 3
    with pytest.raises(BadInput, match=r"'r' is 1x4 \(rows x cols\), not square"):
        _ = m.n
    with pytest.raises(BadInput, match=r"coil must be \[row, col\] with 1 <= row <= 1 and 1 <= col <= 4, got \[2, 1\]"):
        board_map_from_dict({"name": "r", "rows": 1, "cols": 4, "units": [
            {"id": 0, "pca9685": 0x40, "sx1509": 0x3E, "coils": [[1, 1], [2, 1]]}]})
    with pytest.raises(BadInput, match="give 'n' .* or 'rows' and 'cols', not both"):
        board_map_from_dict(_base(rows=2, cols=2))
    with pytest.raises(BadInput, match="needs 'n' .* or 'rows' and 'cols'"):
        board_map_from_dict({"name": "r", "rows": 2, "units": []})


def test_generated_maps_lay_coils_out_as_the_shipped_11x11():
    assert generated_board_map(11, 11).units == default_board_map(11).units
    assert generated_board_map(11, 11).mux_address == default_board_map(11).mux_address == 0x74
    g = generated_board_map(8, 12, max_coil_current=0.8, max_total_current=40.0)
    # 96 coils row by row: 6 units, four on mux channel 0 and two on channel 1
    assert [len(u.coils) for u in g.units] == [16] * 6 and [u.mux_channel for u in g.units] == [0, 0, 0, 0, 1, 1]
    assert g.coil(2, 5).unit == 1 and g.coil(2, 5).channel == 0  # the 17th coil
    assert (g.max_coil_current, g.max_total_current) == (0.8, 40.0)
    small = generated_board_map(2, 3)
    assert small.mux_address is None and small.units[0].coils == ((1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3))
    with pytest.raises(BadInput, match="firmware drives at most"):
        generated_board_map(12, 12)
