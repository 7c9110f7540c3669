"""The lecture's multilayer perceptron with online error backpropagation (NumPy only).

Notation follows the lecture (chapter "Deep RL", slides MLP and
Error-backprop).  A network has layers ``0..L``; layer ``l`` has ``n_l``
units plus a bias unit ``x_0^{(l)} = 1``, and the bias is weight 0 of each
unit: ``W[l]`` has shape ``(n_l, n_{l-1} + 1)`` with column 0 holding
``w_{j0}^{(l)} = b_j``.

Forward::

    v_j^{(l)} = sum_{i=0}^{n_{l-1}} w_ji^{(l)} x_i^{(l-1)},   x_j^{(l)} = phi(v_j^{(l)})

Backward (one pattern, "online": the weights change after every pattern)::

    output layer:  delta_j^{(L)} = (d_j - x_j^{(L)}) phi'(v_j^{(L)})
    hidden layer:  delta_j^{(l)} = (sum_{m=1}^{n_{l+1}} delta_m^{(l+1)} w_mj^{(l+1)}) phi'(v_j^{(l)})
    update:        w_ji^{(l)} <- w_ji^{(l)} + eta delta_j^{(l)} x_i^{(l-1)}

which is gradient descent on ``E = 1/2 sum_j e_j^2`` with
``dE/dw_ji^{(l)} = -delta_j^{(l)} x_i^{(l-1)}``.

Activations (each with slope ``a`` where the lecture has one):
``linear`` ``phi(v) = v``; ``hardlimiter`` ``phi(v) = 1 if v >= 0 else 0``
(derivative 0 almost everywhere: usable forward, it does not learn);
``sigmoid`` ``1 / (1 + exp(-a v))``, ``phi' = a phi (1 - phi)``;
``tanh`` ``tanh(a v)``, ``phi' = a (1 - phi^2)``; ``relu`` ``max(0, v)``,
``phi' = 1 if v > 0 else 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput

ACTIVATIONS: tuple[str, ...] = ("linear", "hardlimiter", "sigmoid", "tanh", "relu")


def phi(name: str, v: np.ndarray, a: float = 1.0) -> np.ndarray:
    """Activation ``phi(v)`` of induced local fields ``v`` (any shape)."""
    if name == "linear":
        return v.copy()
    if name == "hardlimiter":
        return (v >= 0).astype(float)
    if name == "sigmoid":
        # 1 / (1 + exp(-a v)) written through tanh, which cannot overflow.
        return 0.5 * (1.0 + np.tanh(0.5 * a * v))
    if name == "tanh":
        return np.tanh(a * v)
    if name == "relu":
        return np.maximum(0.0, v)
    raise BadInput(f"unknown activation {name!r}; expected one of {', '.join(ACTIVATIONS)}")


def dphi(name: str, v: np.ndarray, x: np.ndarray, a: float = 1.0) -> np.ndarray:
    """Derivative ``phi'(v)``, written through ``x = phi(v)`` where the lecture does."""
    if name == "linear":
        return np.ones_like(v)
    if name == "hardlimiter":
        return np.zeros_like(v)
    if name == "sigmoid":
        return a * x * (1.0 - x)
    if name == "tanh":
        return a * (1.0 - x**2)
    if name == "relu":
        return (v > 0).astype(float)
    raise BadInput(f"unknown activation {name!r}; expected one of {', '.join(ACTIVATIONS)}")


def forward(weights: Sequence[np.ndarray], x: np.ndarray, acts: Sequence[tuple[str, float]]):
    """Forward pass of one pattern.

    Parameters
    ----------
    weights : sequence of ndarray, ``W[l]`` shape (n_l, n_{l-1} + 1)
        Layer 1..L weights, column 0 the bias.
    x : ndarray, shape (n_0,)
        Input pattern.
    acts : sequence of (name, a)
        Activation of each layer 1..L.

    Returns
    -------
    xs : list of ndarray
        ``xs[l]`` is ``x^{(l)}`` with the bias unit prepended, shape (n_l + 1,)
        (``xs[L]`` too, for uniform indexing).
    vs : list of ndarray
        ``vs[l - 1]`` is ``v^{(l)}``, shape (n_l,).
    """
    xs = [np.concatenate([[1.0], np.asarray(x, dtype=float)])]
    vs = []
    for W, (name, a) in zip(weights, acts):
        v = W @ xs[-1]
        vs.append(v)
        xs.append(np.concatenate([[1.0], phi(name, v, a)]))
    return xs, vs


def deltas(weights, xs, vs, d: np.ndarray, acts) -> list[np.ndarray]:
    """Local gradients ``delta^{(l)}`` of layers 1..L for desired output ``d`` (the delta rules)."""
    L = len(weights)
    out: list[np.ndarray] = [np.empty(0)] * L
    name, a = acts[L - 1]
    xL = xs[L][1:]
    out[L - 1] = (np.asarray(d, dtype=float) - xL) * dphi(name, vs[L - 1], xL, a)
    for l in range(L - 2, -1, -1):
        name, a = acts[l]
        # sum over m = 1..n_{l+1} of delta_m w_mj, for j = 1..n_l (the bias column 0 has no input).
        back = weights[l + 1][:, 1:].T @ out[l + 1]
        out[l] = back * dphi(name, vs[l], xs[l + 1][1:], a)
    return out


def gradient(weights, x, d, acts) -> list[np.ndarray]:
    """``dE/dW[l]`` for one pattern, ``-delta_j x_i`` (for checks against finite differences)."""
    xs, vs = forward(weights, x, acts)
    ds = deltas(weights, xs, vs, d, acts)
    return [-np.outer(dl, xs[l]) for l, dl in enumerate(ds)]


def energy(weights, x, d, acts) -> float:
    """``E = 1/2 sum_j (d_j - x_j^{(L)})^2`` for one pattern."""
    xs, _ = forward(weights, x, acts)
    e = np.asarray(d, dtype=float) - xs[-1][1:]
    return float(0.5 * e @ e)


def online_update(weights, x, d, acts, eta: float) -> float:
    """One presentation: ``w_ji += eta delta_j x_i`` in place on every layer; returns E before the update."""
    xs, vs = forward(weights, x, acts)
    ds = deltas(weights, xs, vs, d, acts)
    e = np.asarray(d, dtype=float) - xs[-1][1:]
    for l, dl in enumerate(ds):
        weights[l] += eta * np.outer(dl, xs[l])
    return float(0.5 * e @ e)


@dataclass
class MLP:
    """A lecture MLP: weights per layer and an activation per layer.

    Parameters
    ----------
    weights : list of ndarray
        ``W[l]`` of shape (n_l, n_{l-1} + 1), bias in column 0.  Updated in
        place by :meth:`train_online`.
    acts : list of (name, a)
        Activation and slope of layers 1..L.
    """

    weights: list
    acts: list

    def __post_init__(self) -> None:
        if len(self.weights) != len(self.acts) or not self.weights:
            raise BadInput(f"need one activation per layer, got {len(self.weights)} layers and {len(self.acts)} "
                           f"activations")
        self.weights = [np.array(W, dtype=float) for W in self.weights]
        for l in range(1, len(self.weights)):
            if self.weights[l].shape[1] != self.weights[l - 1].shape[0] + 1:
                raise BadInput(
                    f"layer {l + 1} weights must have {self.weights[l - 1].shape[0] + 1} columns (bias + units below), "
                    f"got shape {self.weights[l].shape}"
                )
        self.acts = [(str(n), float(a)) for n, a in self.acts]
        for n, _ in self.acts:
            if n not in ACTIVATIONS:
                raise BadInput(f"unknown activation {n!r}; expected one of {', '.join(ACTIVATIONS)}")

    @classmethod
    def random(cls, sizes: Sequence[int], acts, *, seed=None, scale: float = 1.0) -> "MLP":
        """Random weights uniform in ``[-scale, scale] / sqrt(fan_in)``; ``sizes = (n_0, ..., n_L)``."""
        rng = _checks.rng(seed)
        Ws = [rng.uniform(-scale, scale, size=(m, n + 1)) / np.sqrt(n + 1) for n, m in zip(sizes[:-1], sizes[1:])]
        if isinstance(acts, tuple) and len(acts) == 2 and isinstance(acts[0], str):
            acts = [acts] * len(Ws)
        return cls(Ws, list(acts))

    @property
    def sizes(self) -> tuple[int, ...]:
        """Layer widths ``(n_0, n_1, ..., n_L)``, input first."""
        return (self.weights[0].shape[1] - 1, *(W.shape[0] for W in self.weights))

    def __call__(self, x) -> np.ndarray:
        """Network output ``x^{(L)}`` for one pattern (n_0,) or a batch (K, n_0)."""
        x = np.asarray(x, dtype=float)
        if x.ndim == 2:
            return np.stack([self(xi) for xi in x])
        xs, _ = forward(self.weights, x, self.acts)
        return xs[-1][1:]

    def update(self, x, d, eta: float) -> float:
        """One online backpropagation step on pattern ``(x, d)``; returns E before it."""
        return online_update(self.weights, x, d, self.acts, eta)

    def train_online(self, X, D, *, eta: float, epochs: int, seed=None, shuffle: bool = False) -> np.ndarray:
        """Present the K patterns in turn for ``epochs`` epochs (1 epoch = K iterations).

        Returns
        -------
        ndarray, shape (epochs,)
            Sum of E over each epoch.
        """
        X = np.asarray(X, dtype=float)
        D = np.asarray(D, dtype=float).reshape(len(X), -1)
        rng = _checks.rng(seed)
        hist = np.empty(epochs)
        order = np.arange(len(X))
        for e in range(epochs):
            if shuffle:
                rng.shuffle(order)
            hist[e] = sum(self.update(X[k], D[k], eta) for k in order)
        return hist
