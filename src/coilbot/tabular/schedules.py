"""Step-size and exploration schedules, and ε-greedy action choice.

A :class:`Schedule` gives a learning rate α or an exploration rate ε.  Most
kinds depend only on the episode number ``e`` (1-based, ``e = 1..E`` as in
the paper's ``ε = exp(-3 e / E)``); they are evaluated once per run into an
array of E values that the reference and the compiled learners share, so
both see identical numbers.  Two step-size kinds depend on the step instead:

* ``"inverse-step"``: ``α = 1 / max(k, 1)`` with ``k`` the 0-based step index
  within the episode, so ``α_0 = α_1 = 1, α_2 = 1/2, α_3 = 1/3`` — the
  lecture's worked Q-learning example on the 3×3 grid;
* ``"inverse-visits"``: ``α = 1 / N(s, a)`` with ``N`` counting this visit
  (a sample average of the targets, the classic Robbins–Monro choice).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput

#: Kinds that evaluate per episode, and the two step-dependent kinds.
EPISODE_KINDS = ("constant", "exponential", "linear", "inverse-episode")
STEP_KINDS = ("inverse-step", "inverse-visits")

#: Codes the compiled kernels use for how α is found at a step.
MODE_EPISODE, MODE_INVERSE_STEP, MODE_INVERSE_VISITS = 0, 1, 2


@dataclass(frozen=True)
class Schedule:
    """A schedule for α or ε.

    Parameters
    ----------
    kind : str
        ``"constant"`` (``start``), ``"exponential"``
        (``max(floor, start * exp(-rate * e / E))``), ``"linear"`` (from
        ``start`` to ``end`` over the first ``fraction * E`` episodes, then
        ``end``), ``"inverse-episode"`` (``start / e``), ``"inverse-step"``,
        ``"inverse-visits"`` (see the module docstring).
    start, end, rate, floor, fraction : float
        Parameters of the kinds above.
    """

    kind: str = "constant"
    start: float = 1.0
    end: float = 0.0
    rate: float = 1.0
    floor: float = 0.0
    fraction: float = 1.0

    def __post_init__(self) -> None:
        _checks.choice(self.kind, "schedule kind", EPISODE_KINDS + STEP_KINDS)
        _checks.fields(self, ("start", "end", "rate", "floor", "fraction"), _checks.finite_float, "schedule")
        if self.kind == "linear" and not self.fraction > 0:
            raise BadInput(f"a linear schedule needs fraction > 0, got {self.fraction!r}")

    @property
    def mode(self) -> int:
        """How a kernel finds the value at a step (``MODE_*`` codes)."""
        if self.kind == "inverse-step":
            return MODE_INVERSE_STEP
        if self.kind == "inverse-visits":
            return MODE_INVERSE_VISITS
        return MODE_EPISODE

    def per_episode(self, n_episodes: int) -> np.ndarray:
        """Values for episodes ``e = 1..E``, shape (E,).

        Step-dependent kinds return ones (unused by the learners).
        """
        E = int(n_episodes)
        e = np.arange(1, E + 1, dtype=np.float64)
        if self.kind == "constant" or self.kind in STEP_KINDS:
            v = np.full(E, float(self.start) if self.kind == "constant" else 1.0)
        elif self.kind == "exponential":
            v = np.maximum(self.floor, self.start * np.exp(-self.rate * e / E))
        elif self.kind == "linear":
            x = np.minimum(1.0, e / (self.fraction * E))
            v = self.start + (self.end - self.start) * x
        else:  # inverse-episode
            v = self.start / e
        return v

    def describe(self) -> str:
        """Short text for tables and logs."""
        if self.kind == "constant":
            return f"{self.start:g}"
        if self.kind == "exponential":
            fl = f", floor {self.floor:g}" if self.floor else ""
            return f"{self.start:g}*exp(-{self.rate:g} e/E){fl}"
        if self.kind == "linear":
            return f"linear {self.start:g}->{self.end:g} over {self.fraction:g}E"
        if self.kind == "inverse-episode":
            return f"{self.start:g}/e"
        return "1/k (step in episode)" if self.kind == "inverse-step" else "1/N(s,a)"


def constant(value: float) -> Schedule:
    """A constant α or ε."""
    return Schedule("constant", start=float(value))


def exponential(rate: float, start: float = 1.0, floor: float = 0.0) -> Schedule:
    """``max(floor, start * exp(-rate * e / E))``."""
    return Schedule("exponential", start=float(start), rate=float(rate), floor=float(floor))


def linear(start: float, end: float, fraction: float = 1.0) -> Schedule:
    """From ``start`` to ``end`` over the first ``fraction`` of the episodes."""
    return Schedule("linear", start=float(start), end=float(end), fraction=float(fraction))


def inverse_episode(start: float = 1.0) -> Schedule:
    """``start / e`` (GLIE exploration: ε = 1/t in the paper's words)."""
    return Schedule("inverse-episode", start=float(start))


def inverse_step() -> Schedule:
    """α = 1/k, k the step index within the episode (the lecture's example)."""
    return Schedule("inverse-step")


def inverse_visits() -> Schedule:
    """α = 1/N(s, a), N the visit count including this visit."""
    return Schedule("inverse-visits")


def paper_epsilon() -> Schedule:
    """The paper's ε = exp(-3 e / E) (its eq. 15)."""
    return exponential(3.0)


def paper_alpha() -> Schedule:
    """The paper's α = exp(-4 e / E) (its eq. 16)."""
    return exponential(4.0)


def as_schedule(value, what: str, *, allow_step: bool = True) -> Schedule:
    """A Schedule from a Schedule or a number (constant), checked for range."""
    sched = value if isinstance(value, Schedule) else None
    if sched is None:
        if not _checks.is_number(value):
            _checks.fail(what, "a number or a Schedule", value)
        sched = constant(float(value))
    if not allow_step and sched.kind in STEP_KINDS:
        raise BadInput(f"{what} cannot use the step-dependent schedule {sched.kind!r}; use a per-episode kind")
    ends = [sched.start, sched.end if sched.kind == "linear" else sched.start]
    vals = sched.per_episode(1) if sched.kind in STEP_KINDS else np.array(ends)
    if np.any(vals < 0) or np.any(vals > 1):
        raise BadInput(f"{what} must stay within [0, 1], got schedule {sched.describe()}")
    return sched


# -- ε-greedy -----------------------------------------------------------------


def greedy_ties(q_s: np.ndarray) -> list[int]:
    """Actions whose value equals the maximum of ``q_s`` (A,), in order."""
    best = max(q_s)
    return [a for a, q in enumerate(q_s) if q == best]


def argmax_random(q_s: np.ndarray, u: float) -> int:
    """A greedy action, ties broken by the uniform draw ``u`` in [0, 1)."""
    ties = greedy_ties(q_s)
    return ties[int(u * len(ties))]


def epsilon_greedy(q_s: np.ndarray, epsilon: float, u_explore: float, u_pick: float) -> int:
    """ε-greedy action from two uniform draws.

    With probability ε (``u_explore < ε``) a uniformly random action
    ``floor(u_pick * A)``; otherwise a greedy action, ties broken by
    ``u_pick``.  Always two draws, so the random stream stays aligned
    whichever branch is taken.
    """
    if u_explore < epsilon:
        return int(u_pick * len(q_s))
    return argmax_random(q_s, u_pick)


def epsilon_greedy_probs(q_s: np.ndarray, epsilon: float) -> np.ndarray:
    """Probabilities (A,) of :func:`epsilon_greedy`: ε/A each, plus (1-ε)/ties on the greedy ones."""
    A = len(q_s)
    p = np.full(A, epsilon / A)
    ties = greedy_ties(q_s)
    p[ties] += (1.0 - epsilon) / len(ties)
    return p
