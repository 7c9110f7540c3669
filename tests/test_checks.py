"""coilbot._checks: one rule and one wording for every scalar check of user input."""

import math

import numpy as np
import pytest

from coilbot import _checks
from coilbot.errors import BadInput


def _message(fn, *args, **kw) -> str:
    with pytest.raises(BadInput) as info:
        fn(*args, **kw)
    return str(info.value)


def test_integers_refuse_bools_and_floats_and_accept_numpy_ints():
    assert _message(_checks.positive_int, True, "max_steps") == "max_steps must be a positive integer, got True"
    assert _message(_checks.positive_int, np.bool_(True),
                    "max_steps").startswith("max_steps must be a positive integer")
    assert _message(_checks.positive_int, 5.0, "episodes") == "episodes must be a positive integer, got 5.0"
    assert _message(_checks.positive_int, "5", "episodes") == "episodes must be a positive integer, got '5'"
    out = _checks.positive_int(np.int64(7), "episodes")
    assert out == 7 and type(out) is int
    assert type(_checks.non_negative_int(np.uint8(0), "m")) is int


def test_integer_bounds_and_their_words():
    assert _message(_checks.positive_int, 0, "frame_stack") == "frame_stack must be a positive integer, got 0"
    assert _message(_checks.non_negative_int, -1, "horizon") == "horizon must be a non-negative integer, got -1"
    assert _message(_checks.integer, 266, "goal", minimum=1,
                    maximum=265) == "goal must be an integer in 1..265, got 266"
    assert _message(_checks.integer, 2, "pixels", minimum=9) == "pixels must be an integer >= 9, got 2"
    assert _checks.integer(265, "goal", minimum=1, maximum=265) == 265
    msg = _message(_checks.positive_int, 0, "--episodes", fix="train for at least one episode")
    assert msg == "--episodes must be a positive integer, got 0; train for at least one episode"


def test_numbers_refuse_nan_inf_bools_and_strings():
    for bad in (math.nan, np.float64("nan"), math.inf, -np.inf):
        assert "reward must be a finite number, got" in _message(_checks.finite_float, bad, "reward")
    assert _message(_checks.finite_float, True, "reward") == "reward must be a finite number, got True"
    assert _message(_checks.finite_float, "1.5", "reward") == "reward must be a finite number, got '1.5'"
    out = _checks.finite_float(np.float32(0.5), "reward")
    assert out == 0.5 and type(out) is float
    assert _checks.finite_float(np.int64(-3), "reward") == -3.0


def test_ranges_name_their_bounds():
    assert _checks.probability(1, "p") == 1.0 and _checks.probability(0.0, "p") == 0.0
    assert _message(_checks.probability, 1.1, "p") == "p must be a number in [0, 1], got 1.1"
    assert _message(_checks.probability, math.nan, "p") == "p must be a number in [0, 1], got nan"
    assert _message(_checks.positive_float, 0.0, "drag",
                    unit="N s/m") == "drag must be a positive finite number (N s/m), got 0.0"
    assert _message(_checks.non_negative_float, -1e-3,
                    "blur") == "blur must be a non-negative finite number, got -0.001"
    # One-sided ranges say "finite": inf is above every bound but still refused.
    assert _message(_checks.positive_float, math.inf, "current", unit="A") == (
        "current must be a positive finite number (A), got inf"
    )
    assert _message(_checks.in_range, -math.inf, "extent", 0.004) == "extent must be a finite number >= 0.004, got -inf"
    assert _message(_checks.in_range, 0, "robot_size", 0, 4,
                    lo_open=True) == "robot_size must be a number in (0, 4], got 0"
    assert _checks.in_range(4, "robot_size", 0, 4, lo_open=True) == 4.0
    assert _message(_checks.in_range, 1.0, "lighting", 0, 1,
                    hi_open=True) == "lighting must be a number in [0, 1), got 1.0"


def test_choice_lists_the_options_and_never_takes_a_bool_for_an_int():
    assert _checks.choice("in-place", "sweep", ("sync", "in-place")) == "in-place"
    assert _checks.choice(None, "render_mode", ("rgb_array", None)) is None
    assert _message(_checks.choice, "human", "render_mode", ("rgb_array", None)) == (
        "render_mode must be one of 'rgb_array', None, got 'human'"
    )
    assert "got True" in _message(_checks.choice, True, "direction", (0, 1))
    assert "got array" in _message(_checks.choice, np.array([1, 2]), "sweep", ("sync",))


def test_entry_points_refuse_the_same_things_with_the_same_words():
    from coilbot.envs.pixels import PixelsEnv
    from coilbot.envs.waypoint import WaypointEnv
    from coilbot.mdp.builders import waypoint_mdp
    from coilbot.planning import value_iteration
    from coilbot.tabular import sarsa

    # envs/discrete.py used to accept max_steps=True; now every entry point refuses it alike.
    for make in (lambda: WaypointEnv(2, max_steps=True), lambda: PixelsEnv(2, max_steps=True)):
        assert _message(make) == "max_steps must be a positive integer, got True"
    mdp = waypoint_mdp(2)
    assert _message(sarsa, mdp, episodes=True) == "episodes must be a positive integer, got True"
    assert _message(value_iteration, mdp, max_iter=True) == "max_iter must be a non-negative integer, got True"


def test_numbers_too_large_for_a_float_and_long_values_stay_one_short_line():
    message = _message(_checks.finite_float, 10**400, "probability")
    assert message.startswith("probability must be a finite number, got 1000") and len(message) < 120
    assert _message(_checks.integer, 10**400, "n", maximum=5).endswith("...")


def test_seeds_lists_and_scalars_from_files():
    assert _message(_checks.seed, -1, "--seed") == "--seed must be a non-negative integer, got -1"
    a, b = _checks.rng(7), np.random.default_rng(7)
    assert a.integers(1000) == b.integers(1000)
    g = np.random.default_rng(1)
    assert _checks.rng(g) is g
    assert _checks.int_list(" 3, -4", "--goal", count=2) == (3, -4)
    assert _message(_checks.int_list, "a,b", "--goal", count=2) == \
        "--goal must be 2 comma-separated integers (e.g. '3,4'), got 'a,b'"
    assert _message(_checks.int_list, "1,2,3", "--goal", count=2).endswith("got '1,2,3'")
    assert _checks.array_scalar(np.float64(0.9), "gamma") == 0.9 and _checks.array_scalar(np.array([3]), "n") == 3
    assert _message(_checks.array_scalar, np.array([0.9, 0.8]), "gamma") == \
        "gamma must be a single number, got an array of shape (2,) and dtype float64"
    assert "dtype <U3" in _message(_checks.array_scalar, np.array("0.9"), "gamma")
    assert "dtype bool" in _message(_checks.array_scalar, np.array(True), "gamma")
