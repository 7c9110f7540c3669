"""What every tabular learner shares: the problem, the samplers, the result.

A learner takes a :class:`~coilbot.mdp.model.TabularMDP` or a Gymnasium
environment id (or instance) with discrete spaces.  An environment whose
``unwrapped`` has toy-text's transition table ``P``, or a coilbot board env
(its ``mdp``, labels kept: paper state numbers), is turned into a
TabularMDP and learned on by the compiled kernels; any other is stepped
through its own ``step`` by the reference loops.

Episodes start from a start rule: a fixed state (by label), a distribution
over states (S,), or by default the environment's ``initial_state_distrib``
when it has one, else uniformly over the non-terminal states.  An episode
ends on entering a terminal state or after ``max_steps`` steps (default
:data:`DEFAULT_MAX_STEPS`), whichever comes first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coilbot import _checks, limits
from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP, sample_index
from coilbot.mdp.policy import as_policy_matrix, greedy_from_q
from coilbot.tabular.rng import stream_key

#: Step cap of one episode unless the caller gives ``max_steps``.
DEFAULT_MAX_STEPS = 10_000


@dataclass(frozen=True, eq=False)
class LearnResult:
    """Outcome of one learning run (one seed).

    Attributes
    ----------
    algo : str
        Learner name.
    Q : ndarray, shape (S, A), or None
        Action values (None for state-value prediction).
    V : ndarray, shape (S,)
        State values: ``max_a Q`` for control, the estimate for prediction.
    policy : ndarray of int, shape (S,)
        Greedy action index per state (ties -> first action; terminal -> 0).
    returns : ndarray, shape (E,)
        Undiscounted sum of rewards of each episode (the online return).
    lengths : ndarray of int, shape (E,)
        Steps of each episode.
    seed : int or None
        Seed of the run.
    states, actions : tuple
        Labels of the MDP (indices for a stepped environment).
    snapshots : dict
        Episode count -> Q (S, A) after that many episodes, when asked for.
    """

    algo: str
    Q: np.ndarray | None
    V: np.ndarray
    policy: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray
    seed: int | None
    states: tuple
    actions: tuple
    snapshots: dict = field(default_factory=dict)

    @property
    def total_steps(self) -> int:
        """Time steps over all episodes."""
        return int(self.lengths.sum())

    def policy_labels(self) -> dict:
        """``{state label: action label}`` of the greedy policy."""
        return {s: self.actions[int(a)] for s, a in zip(self.states, self.policy)}


def check_run(episodes, max_steps) -> tuple[int, int]:
    """``(episodes, max_steps)`` of a learner, each a positive integer, episodes within :data:`coilbot.limits.EPISODES`.

    Every learner keeps a return and a length per episode, so the episode count sizes arrays.
    """
    E = limits.EPISODES.check(_checks.positive_int(episodes, "episodes"), "episodes")
    return E, _checks.positive_int(max_steps, "max_steps")


def make_result(algo, Q, V, returns, lengths, seed, problem, snapshots=None) -> LearnResult:
    """Freeze the arrays of one run into a :class:`LearnResult`; BadInput if the learned values are not finite.

    Rewards near the float64 range make returns and values overflow to inf (and inf - inf to
    NaN): refused here, once per run, rather than handed on as numbers.
    """
    for name, arr in (("Q", Q), ("V", V), ("returns", returns)):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise BadInput(f"{algo}: learned {name} holds NaN or infinite values (the rewards overflow float64); "
                           "scale the rewards down")
    terminal = problem.terminal
    if Q is not None:
        Q = np.array(Q, dtype=np.float64)
        V = Q.max(axis=1)
        V[terminal] = 0.0
        # Exact first maximum (tol=0): near-ties of a learned table are noise, not ties.
        policy = greedy_from_q(Q, terminal, tol=0.0)[0]
    else:
        V = np.array(V, dtype=np.float64)
        policy = np.zeros(problem.n_states, dtype=np.int64)
    arrays = [a for a in (Q, V, policy) if a is not None]
    returns = np.asarray(returns, dtype=np.float64)
    lengths = np.asarray(lengths, dtype=np.int64)
    snaps = {int(k): np.array(v) for k, v in (snapshots or {}).items()}
    for a in arrays + [returns, lengths] + list(snaps.values()):
        a.setflags(write=False)
    return LearnResult(algo, Q, V, policy, returns, lengths, seed, problem.states, problem.actions, snaps)


# -- problems -------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Problem:
    """A learning problem: a TabularMDP (compiled path) or a stepped env.

    Attributes
    ----------
    mdp : TabularMDP or None
        The model, when there is one.
    env : gymnasium.Env or None
        The environment to step, when there is no model.
    start_p : ndarray, shape (S,)
        Start-state distribution.
    gamma : float
        Discount factor.
    """

    mdp: TabularMDP | None
    env: object | None
    start_p: np.ndarray
    gamma: float
    n_states: int
    n_actions: int
    terminal: np.ndarray
    states: tuple
    actions: tuple

    @property
    def start_cum(self) -> np.ndarray:
        """Cumulative start distribution (S,) for one-uniform sampling."""
        return np.cumsum(self.start_p)

    def policy_matrix(self, policy) -> np.ndarray:
        """``policy`` as (S, A) probabilities, by :func:`~coilbot.mdp.policy.as_policy_matrix`."""
        return as_policy_matrix(policy, self.mdp if self.mdp is not None else (self.n_states, self.n_actions))


def resolve(problem, *, gamma: float | None = None, start=None) -> Problem:
    """Turn a TabularMDP, a Gymnasium id or an env into a :class:`Problem`.

    Parameters
    ----------
    problem : TabularMDP, str or gymnasium.Env
        What to learn on.
    gamma : float, optional
        Discount; default the MDP's own, or 1.0 for a Gymnasium environment.
    start : state label, array_like (S,), or None
        Start rule (see the module docstring).
    """
    if isinstance(problem, Problem):
        return problem
    env = None
    init = None
    if isinstance(problem, TabularMDP):
        mdp = problem if gamma is None else problem.with_gamma(gamma)
    else:
        import gymnasium

        if isinstance(problem, str):
            try:
                env = gymnasium.make(problem)
            except gymnasium.error.Error as exc:
                raise BadInput(f"cannot make Gymnasium environment {problem!r}: {exc}") from None
        elif isinstance(problem, gymnasium.Env):
            env = problem
        else:
            raise BadInput(f"expected a TabularMDP, a Gymnasium id or a Gymnasium env, got {type(problem).__name__}")
        spaces = gymnasium.spaces
        if not isinstance(env.observation_space, spaces.Discrete) or not isinstance(env.action_space, spaces.Discrete):
            raise BadInput(f"tabular learners need Discrete observation and action spaces, got {env.observation_space} "
                           f"and {env.action_space}")
        g = 1.0 if gamma is None else gamma
        P = getattr(env.unwrapped, "P", None)
        init = getattr(env.unwrapped, "initial_state_distrib", None)
        own = getattr(env.unwrapped, "mdp", None)
        if isinstance(own, TabularMDP) and own.n_states == env.observation_space.n:
            # coilbot's board envs sample their own TabularMDP: learn on it, with its labels (paper numbers).
            mdp, env = own.with_gamma(g), None
        elif isinstance(P, dict) and P:
            mdp = TabularMDP.from_gymnasium(P, gamma=g, name=str(getattr(env.spec, "id", "gymnasium")))
            env = None
        else:
            S, A = int(env.observation_space.n), int(env.action_space.n)
            if start is not None:
                raise BadInput("this environment has no transition table P, so its own reset picks the start; drop "
                               "start")
            # The env's reset decides the start; start_p is only a placeholder.
            return Problem(None, env, np.full(S, 1.0 / S), float(g), S, A, np.zeros(S, dtype=bool),
                           tuple(range(S)), tuple(range(A)))
    S, A = mdp.n_states, mdp.n_actions
    return Problem(mdp, None, _start_p(start, mdp, S, init), mdp.gamma, S, A, mdp.terminal, mdp.states, mdp.actions)


def _start_p(start, mdp, S, init) -> np.ndarray:
    terminal = mdp.terminal if mdp is not None else np.zeros(S, dtype=bool)
    if start is None:
        if init is not None and np.shape(init) == (S,):
            p = np.asarray(init, dtype=np.float64)
        else:
            if terminal.all():
                raise BadInput("every state is terminal: there is nowhere to start an episode")
            p = (~terminal).astype(np.float64)
            p /= p.sum()
        return p
    arr = np.asarray(start)
    if arr.ndim == 1 and arr.dtype.kind == "f":
        if arr.shape != (S,) or np.any(arr < 0) or not np.isclose(arr.sum(), 1.0):
            raise BadInput(f"a start distribution must be {S} non-negative probabilities summing to 1, got shape "
                           f"{arr.shape}")
        return arr.astype(np.float64)
    k = mdp.state_index(start) if mdp is not None else int(start)
    if not 0 <= k < S:
        raise BadInput(f"start state must be in 0..{S - 1}, got {start!r}")
    p = np.zeros(S)
    p[k] = 1.0
    return p


class MDPModel:
    """Samples a TabularMDP one step at a time from uniforms (the reference's world)."""

    def __init__(self, problem: Problem) -> None:
        self.mdp = problem.mdp
        self.start_cum = problem.start_cum

    def reset(self, u: float) -> int:
        """Start state from one uniform."""
        return sample_index(self.start_cum, 0, len(self.start_cum), u)

    def step(self, s: int, a: int, u: float) -> tuple[int, float, bool, bool]:
        """``(s', r, terminated, truncated)`` of action ``a`` in ``s`` from one uniform."""
        s2, r = self.mdp.sample(s, a, u)
        return s2, r, bool(self.mdp.terminal[s2]), False


class EnvModel:
    """Steps a Gymnasium environment; the uniforms are drawn but unused.

    The environment's own randomness is seeded once, on the first reset,
    from ``seed``.
    """

    def __init__(self, problem: Problem, seed: int) -> None:
        self.env = problem.env
        self.seed = int(seed) % 2**32
        self.fresh = True

    def reset(self, u: float) -> int:
        """A fresh episode's start state (the env is seeded on the first reset only)."""
        obs, _ = self.env.reset(seed=self.seed if self.fresh else None)
        self.fresh = False
        return int(obs)

    def step(self, s: int, a: int, u: float) -> tuple[int, float, bool, bool]:
        """One env step: next state, reward, terminated, truncated."""
        obs, r, terminated, truncated, _ = self.env.step(int(a))
        return int(obs), float(r), bool(terminated), bool(truncated)


def reference_world(problem: Problem, seed: int | None, key: int):
    """What a reference loop learns in for one run: the MDP sampled from uniforms, or the env stepped.

    A stepped environment is seeded from ``seed`` (the stream ``key`` when the
    run's seed was a Generator).
    """
    if problem.mdp is not None:
        return MDPModel(problem)
    return EnvModel(problem, seed if seed is not None else int(key))


def seed_keys(seed, seeds) -> tuple[list, np.ndarray]:
    """Seeds of the runs and their stream keys (uint64 array)."""
    if seeds is None:
        seeds = [seed]
    seeds = list(seeds)
    if not seeds:
        raise BadInput("seeds must name at least one seed")
    limits.SEEDS.check(len(seeds), "number of seeds")
    keys = [stream_key(s) for s in seeds]
    plain = [int(s) if not isinstance(s, np.random.Generator) else None for s in seeds]
    return plain, np.array(keys, dtype=np.uint64)


def check_engine(engine: str, problem: Problem) -> str:
    """``"compiled"`` or ``"reference"``; a stepped environment always uses the reference."""
    _checks.choice(engine, "engine", ("auto", "compiled", "reference"))
    if problem.mdp is None:
        if engine == "compiled":
            raise BadInput("this environment has no transition table P; use engine='reference' (it steps the env)")
        return "reference"
    return "reference" if engine == "reference" else "compiled"
