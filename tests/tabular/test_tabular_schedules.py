"""Schedules and epsilon-greedy choice, by hand."""

import math

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.tabular import (
    constant,
    epsilon_greedy,
    epsilon_greedy_probs,
    exponential,
    inverse_episode,
    inverse_step,
    inverse_visits,
    linear,
    paper_alpha,
    paper_epsilon,
)
from coilbot.tabular.rng import CounterStream, stream_key
from coilbot.tabular.schedules import MODE_EPISODE, MODE_INVERSE_STEP, MODE_INVERSE_VISITS, as_schedule


def test_paper_schedules():
    # eps = exp(-3 e / E), alpha = exp(-4 e / E), episodes e = 1..E (paper eqs. 15-16).
    eps, alpha = paper_epsilon().per_episode(500), paper_alpha().per_episode(500)
    assert eps[0] == pytest.approx(math.exp(-3 / 500)) and eps[-1] == pytest.approx(math.exp(-3))
    assert alpha[249] == pytest.approx(math.exp(-2)) and alpha[-1] == pytest.approx(math.exp(-4))


def test_other_kinds():
    np.testing.assert_array_equal(constant(0.3).per_episode(3), [0.3, 0.3, 0.3])
    np.testing.assert_allclose(linear(1.0, 0.0, 0.5).per_episode(4), [0.5, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(linear(0.5, 0.1).per_episode(4), [0.4, 0.3, 0.2, 0.1])
    np.testing.assert_allclose(inverse_episode().per_episode(4), [1, 1 / 2, 1 / 3, 1 / 4])
    np.testing.assert_allclose(exponential(1.0, floor=0.5).per_episode(2), [math.exp(-0.5), 0.5])
    assert constant(0.1).mode == MODE_EPISODE
    assert inverse_step().mode == MODE_INVERSE_STEP and inverse_visits().mode == MODE_INVERSE_VISITS
    with pytest.raises(BadInput, match=r"\[0, 1\]"):
        as_schedule(linear(1.0, -0.5), "epsilon")
    with pytest.raises(BadInput, match="number or a Schedule"):
        as_schedule("0.1", "alpha")


def test_epsilon_greedy_probabilities_and_draws():
    q = np.array([1.0, 3.0, 3.0, 0.0])
    np.testing.assert_allclose(epsilon_greedy_probs(q, 0.2), [0.05, 0.45, 0.45, 0.05])
    # Exploring branch: floor(u_pick * A); greedy branch: the tie picked by u_pick.
    assert epsilon_greedy(q, 0.2, 0.1, 0.99) == 3
    assert epsilon_greedy(q, 0.2, 0.5, 0.25) == 1 and epsilon_greedy(q, 0.2, 0.5, 0.75) == 2
    rng = CounterStream(stream_key(0))
    picks = np.bincount([epsilon_greedy(q, 0.2, rng.uniform(), rng.uniform()) for _ in range(40_000)], minlength=4)
    np.testing.assert_allclose(picks / 40_000, [0.05, 0.45, 0.45, 0.05], atol=0.01)
