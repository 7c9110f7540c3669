"""PettingZoo's own API, seed and render tests on the three multi-robot environments."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test, seed_test

from coilbot.envs.multi import aec_env, parallel_env

CASES = {
    "waypoint-4x4": ("waypoint", dict(board=4, separation=3)),
    "waypoint-11x11-4-penalise": ("waypoint", dict(board=11, n_robots=4, on_conflict="penalise")),
    "waypoint-end-fixed": ("waypoint", dict(board=4, separation=3, on_conflict="end", starts=(1, 41), goals=(41, 1))),
    "pixels-4x4": ("pixels", dict(board=4, separation=3)),
    "pixels-11x11-gray": ("pixels", dict(board=11, grayscale=True, max_steps=30)),
    "physics-patterns": ("physics", dict(board=4, separation=3, max_steps=4)),
    "physics-currents": ("physics", dict(board=4, separation=3, actions="currents", max_steps=4)),
}


def _cycles(name: str) -> int:
    return 8 if name == "physics" else 200


@pytest.mark.parametrize("case", list(CASES))
def test_parallel_api(case):
    name, kw = CASES[case]
    parallel_api_test(parallel_env(name, **kw), num_cycles=_cycles(name))


@pytest.mark.parametrize("case", list(CASES))
def test_aec_api(case):
    name, kw = CASES[case]
    api_test(aec_env(name, **kw), num_cycles=_cycles(name) // 4)


@pytest.mark.parametrize("case", list(CASES))
def test_seeds(case):
    name, kw = CASES[case]
    parallel_seed_test(lambda: parallel_env(name, **kw), num_cycles=_cycles(name) // 2)
    seed_test(lambda: aec_env(name, **kw), num_cycles=_cycles(name) // 2)


@pytest.mark.parametrize("case", list(CASES))
def test_render(case):
    name, kw = CASES[case]

    # render_test first builds one env with render_mode="human" and only then tests the modes the
    # env declares; coilbot draws no window, so that first env is built without rendering.
    def make(render_mode=None):
        return aec_env(name, render_mode=None if render_mode == "human" else render_mode, **kw)

    render_test(make, custom_tests={"ansi": lambda text: text.count("\n") == 2 * kw["board"] + 1})


def test_same_seed_same_episode_different_seed_different_task():
    def starts(seed):
        env = parallel_env("waypoint", board=11, n_robots=3)
        obs, _ = env.reset(seed=seed)
        return np.stack([obs[a] for a in env.agents])

    assert np.array_equal(starts(5), starts(5))
    assert not np.array_equal(starts(5), starts(6))
