"""Waypoint-v0, Lattice-v0, Pixels-v0: env checkers, determinism, dynamics against the MDP."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import coilbot.envs  # noqa: F401
from coilbot.envs.pixels import PixelsEnv
from coilbot.errors import BadInput
from coilbot.layout import LATTICE_ACTIONS, Lattice
from coilbot.mdp.builders import lattice_mdp, motion_mdp, waypoint_mdp
from coilbot.mdp.task import BoardTask

IDS = [
    ("coilbot/Waypoint-v0", {"n": 4}),
    ("coilbot/Waypoint-v0", {"n": 4, "case": "stochastic", "start": "random"}),
    ("coilbot/Lattice-v0", {"n": 4}),
    ("coilbot/Pixels-v0", {"n": 4}),
    ("coilbot/Pixels-v0", {"n": 11, "goal": "random", "grayscale": True, "frame_stack": 2}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), IDS)
def test_env_checkers(env_id, kwargs):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=UserWarning)  # the checkers warn on soft failures
        check_env(env.unwrapped, skip_render_check=False)
    sb3_check_env(env.unwrapped, warn=True)


def _rollout(env, seed, steps=60):
    out = []
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(int(rng.integers(env.action_space.n)))
        out.append((np.asarray(obs).tobytes(), r, term, trunc))
        if term or trunc:
            obs, _ = env.reset()
    return out


@pytest.mark.parametrize(("env_id", "kwargs"), IDS)
def test_deterministic_under_seed(env_id, kwargs):
    a = _rollout(gym.make(env_id, **kwargs).unwrapped, 3)
    b = _rollout(gym.make(env_id, **kwargs).unwrapped, 3)
    c = _rollout(gym.make(env_id, **kwargs).unwrapped, 4)
    assert a == b
    assert a != c


def test_mdp_sample_draws_the_row_distribution():
    mdp = lattice_mdp(3, "stochastic")
    lat = Lattice(3)
    s, a = lat.point_index(3, 3), LATTICE_ACTIONS.index("N")
    u = np.random.default_rng(0).random(40_000)
    draws = np.array([mdp.sample(s, a, x)[0] for x in u])
    succ, probs, _ = mdp.successors(s, a)
    for s2, p in zip(succ, probs):
        assert abs(np.mean(draws == s2) - p) < 0.01
    # N from (3,3): 0.8 to (2,3), 0.1 stay, 0.05 to each of NW (2,2) and NE (2,4).
    assert dict(zip(succ.tolist(), probs.tolist())) == pytest.approx(
        {lat.point_index(2, 3): 0.8, s: 0.1, lat.point_index(2, 2): 0.05, lat.point_index(2, 4): 0.05}
    )


def test_waypoint_env_follows_the_paper_mdp():
    env = gym.make("coilbot/Waypoint-v0", n=4).unwrapped
    mdp = waypoint_mdp(4)
    obs, _ = env.reset(seed=0)
    lat = Lattice(4)
    assert obs == lat.waypoint_number(7, 7) - 1  # start: centre of coil (4, 4)
    # NW three times: (7,7) -> (6,6) -> (5,5) -> (4,4); reward -5 each.
    nw = mdp.action_index("NW")
    for r_c in [(6, 6), (5, 5), (4, 4)]:
        obs, r, term, trunc, _ = env.step(nw)
        assert obs == lat.waypoint_number(*r_c) - 1 and r == -5.0 and not term
    for _ in range(3):
        obs, r, term, trunc, info = env.step(nw)
    assert obs == lat.waypoint_number(1, 1) - 1 and r == 500.0 and term and info["is_success"]


def test_lattice_env_edge_is_terminal_failure():
    env = gym.make("coilbot/Lattice-v0", n=4, start=(0, 3)).unwrapped
    env.reset(seed=0)
    obs, r, term, trunc, info = env.step(LATTICE_ACTIONS.index("N"))
    assert obs == 81 and r == -1.0 and term and not info["is_success"]


def test_motion_mdp_matches_lattice_mdp_away_from_the_goal():
    for case in ("deterministic", "stochastic"):
        mt = motion_mdp(BoardTask(4, case, "lattice"))
        mdp = lattice_mdp(4, case, goal=(1, 1))
        goal = Lattice(4).point_index(1, 1)
        for s in range(81):
            for a in range(9):
                if s == goal:
                    # The goal-free motion still moves from (1,1): N goes to (0,1) deterministically.
                    continue
                assert np.array_equal(mt.successors(s, a)[0], mdp.successors(s, a)[0])
                assert np.array_equal(mt.successors(s, a)[1], mdp.successors(s, a)[1])
        assert np.array_equal(mt.successors(goal, LATTICE_ACTIONS.index("N"))[0][:1], [1]) or case == "stochastic"
        assert not mt.terminal[:81].any() and mt.terminal[81]


def test_pixels_rewards_equal_the_mdp_rewards_for_a_fixed_goal():
    env = PixelsEnv(4, case="stochastic", goal=(3, 5))
    mdp = lattice_mdp(4, "stochastic", goal=(3, 5))
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    for _ in range(300):
        s = env.s
        a = int(rng.integers(9))
        _, r, term, trunc, info = env.step(a)
        succ, _, rew = mdp.successors(s, a)
        assert r == pytest.approx(rew[list(succ).index(env.s)])
        assert term == bool(mdp.terminal[env.s])
        if term or trunc:
            env.reset()


def test_pixels_observation_render_stack_and_truncation():
    env = PixelsEnv(4, frame_stack=3, max_steps=5, render_mode="rgb_array", start=(7, 7))
    obs, info = env.reset(seed=0)
    assert obs.shape == (112, 112, 9) and env.s == Lattice(4).point_index(7, 7) and info["point"] == (7, 7)
    assert np.array_equal(obs[..., :3], obs[..., 6:])
    stay = LATTICE_ACTIONS.index("STAY")
    north = LATTICE_ACTIONS.index("N")
    obs2, r, term, trunc, _ = env.step(north)
    assert np.array_equal(obs2[..., :6], obs[..., 3:]) and not np.array_equal(obs2[..., 6:], obs[..., 6:])
    assert np.array_equal(env.render(), obs2[..., 6:])
    for _ in range(4):
        obs, r, term, trunc, _ = env.step(stay)
    assert trunc and not term and r == -0.01


def test_random_goal_and_starts_cover_the_board():
    env = PixelsEnv(2, goal="random")
    goals, starts = set(), set()
    for k in range(400):
        _, info = env.reset(seed=k)
        assert info["point"] != info["goal"] and env.s == Lattice(2).point_index(*info["point"])
        goals.add(info["goal"])
        starts.add(info["point"])
    every = {(r, c) for r in range(5) for c in range(5)}
    assert goals == every and starts == every


def test_bad_arguments():
    with pytest.raises(BadInput):
        PixelsEnv(4, goal=(1, 1), start=(1, 1))
    with pytest.raises(BadInput):
        PixelsEnv(4, frame_stack=0)
    with pytest.raises(BadInput):
        PixelsEnv(4).step(9)


def test_symmetries_map_frames_and_dynamics_exactly():
    from coilbot.deep.dqn import apply_symmetry

    env = PixelsEnv(3, goal="random")
    L = 7
    syms = env.symmetries()
    assert len(syms) == 8 and len({(k, f) for k, f, _ in syms}) == 8
    rng = np.random.default_rng(0)
    for k, flip, perm in syms:
        assert sorted(perm.tolist()) == list(range(9)) and perm[LATTICE_ACTIONS.index("STAY")] == 8
        for _ in range(30):
            s, g, a = int(rng.integers(L * L)), int(rng.integers(L * L)), int(rng.integers(9))
            s2 = env.motion.sample(s, a, 0.0)[0]
            env.s, env.goal = s, g
            f0 = env._frame()
            env.s = s2
            f1 = env._frame()
            b = apply_symmetry({"obs": f0[None], "next_obs": f1[None], "action": np.array([a])}, k, flip, perm)
            # The transformed state, goal and successor render to exactly the transformed frames.
            def move(p, k=k, flip=flip):
                if p == L * L:
                    return p
                r, c = divmod(p, L)
                if flip:
                    c = L - 1 - c
                for _ in range(k):
                    r, c = L - 1 - c, r
                return r * L + c
            env.s, env.goal = move(s), move(g)
            assert np.array_equal(env._frame(), b["obs"][0])
            assert env.motion.sample(move(s), int(b["action"][0]), 0.0)[0] == move(s2)
            env.s = move(s2)
            assert np.array_equal(env._frame(), b["next_obs"][0])
    # A fixed goal at (1, 1) keeps the identity and the transpose only.
    fixed = PixelsEnv(3).symmetries()
    assert [(k, f) for k, f, _ in fixed] == [(0, False), (1, True)]
    assert fixed[1][2][LATTICE_ACTIONS.index("N")] == LATTICE_ACTIONS.index("W")


def test_rectangular_boards_in_the_discrete_envs():
    # Waypoint-v0 and Lattice-v0 on 3 x 5 coils: 4 * 6 + 15 = 39 waypoints, a 7 x 11 lattice; the
    # default start is the centre of the bottom-right coil (3, 5), lattice (5, 9).
    lat = Lattice(3, 5)
    env = gym.make("coilbot/Waypoint-v0", n=lat).unwrapped
    check_env(env)
    assert env.observation_space.n == 40 and env.mdp.name == "waypoint-3x5-deterministic"
    s, _ = env.reset(seed=0)
    assert env.mdp.states[s] == lat.waypoint_number(5, 9)
    s, r, *_ = env.step(env.mdp.action_index("NW"))
    assert env.mdp.states[s] == lat.waypoint_number(4, 8) and r == -5.0
    grid = gym.make("coilbot/Lattice-v0", n=lat).unwrapped
    assert grid.observation_space.n == 7 * 11 + 1 and grid.mdp.states[11] == "1,0"
    with pytest.raises(BadInput, match="rendering draws square boards only, this one is 3x5"):
        gym.make("coilbot/Waypoint-v0", n=lat, render_mode="rgb_array")
    with pytest.raises(BadInput, match="square boards only, this one is 3x5"):
        PixelsEnv(n=lat)
