"""Lecture MLP: the slides' worked numbers, delta rules vs finite differences, XOR."""

import numpy as np
import pytest

from coilbot.deep.mlp import MLP, deltas, dphi, energy, forward, gradient, phi
from coilbot.errors import BadInput

XOR_X = np.array([[0, 0], [0, 1], [1, 0], [1, 1]], dtype=float)
XOR_D = np.array([0, 1, 1, 0], dtype=float)


def test_single_neuron_slide_example():
    # Slide "Model of a neuron": x = (1, 10, -20, 4, -2), w = (0, 0.8, 0.2, -1.0, -0.9) -> v = 1.8.
    W = np.array([[0.0, 0.8, 0.2, -1.0, -0.9]])
    xs, vs = forward([W], [10, -20, 4, -2], [("linear", 1.0)])
    assert vs[0][0] == pytest.approx(1.8)
    assert xs[1][1] == pytest.approx(1.8)
    xs, _ = forward([W], [10, -20, 4, -2], [("hardlimiter", 1.0)])
    assert xs[1][1] == 1.0


def test_activation_values_and_derivatives():
    v = np.array([-2.0, -0.5, 0.0, 0.7, 3.0])
    for name, a in [("sigmoid", 1.0), ("sigmoid", 2.5), ("tanh", 0.7), ("relu", 1.0), ("linear", 1.0)]:
        h = 1e-6
        numeric = (phi(name, v + h, a) - phi(name, v - h, a)) / (2 * h)
        mask = v != 0 if name == "relu" else slice(None)
        assert np.allclose(dphi(name, v, phi(name, v, a), a)[mask], numeric[mask], atol=1e-6)
    assert phi("sigmoid", np.array([0.0]), 3.0)[0] == 0.5
    assert phi("sigmoid", np.array([1.0]), 2.0)[0] == pytest.approx(1 / (1 + np.exp(-2.0)))
    assert np.array_equal(phi("hardlimiter", v), [0, 0, 1, 1, 1])  # sgn with phi(0) = 1, as the lecture
    assert np.isfinite(phi("sigmoid", np.array([-1e4, 1e4]))).all()


def test_three_layer_slide_network_forward():
    # Slide with v1(1) = 5x1 + x2, v2(1) = 2x1 - 3x2, v1(2) = 3x1 - x2, v2(2) = 4x1 + 6x2,
    # v1(3) = -2x1 + x2 (no biases), linear units: x(3) = -2(3a - b) + (4a + 6b) with a, b the layer-1 outputs.
    Ws = [np.array([[0, 5, 1], [0, 2, -3]]), np.array([[0, 3, -1], [0, 4, 6]]), np.array([[0, -2, 1]])]
    x = np.array([1.0, 2.0])
    a, b = 5 * 1 + 2, 2 * 1 - 3 * 2
    expected = -2 * (3 * a - b) + (4 * a + 6 * b)
    out = MLP(Ws, [("linear", 1.0)] * 3)(x)
    assert out[0] == pytest.approx(expected)


@pytest.mark.parametrize("act", [("sigmoid", 1.0), ("sigmoid", 2.0), ("tanh", 1.5), ("relu", 1.0)])
def test_delta_rule_gradient_matches_finite_differences(act):
    net = MLP.random((3, 4, 3, 2), [act, act, ("linear", 1.0)], seed=5, scale=2.0)
    x = np.array([0.3, -1.2, 0.8])
    d = np.array([0.5, -0.2])
    g = gradient(net.weights, x, d, net.acts)
    h = 1e-6
    for l, W in enumerate(net.weights):
        num = np.zeros_like(W)
        for idx in np.ndindex(W.shape):
            old = W[idx]
            W[idx] = old + h
            ep = energy(net.weights, x, d, net.acts)
            W[idx] = old - h
            em = energy(net.weights, x, d, net.acts)
            W[idx] = old
            num[idx] = (ep - em) / (2 * h)
        assert np.allclose(g[l], num, atol=1e-7), l


def test_output_delta_is_sigmoid_formula():
    # delta_j = a x (1 - x) (d - x) for a sigmoid output (slide "Calculation of delta").
    net = MLP.random((2, 2, 1), ("sigmoid", 2.0), seed=1)
    x, d = np.array([1.0, 0.0]), np.array([1.0])
    xs, vs = forward(net.weights, x, net.acts)
    ds = deltas(net.weights, xs, vs, d, net.acts)
    y = xs[2][1]
    assert ds[1][0] == pytest.approx(2.0 * y * (1 - y) * (1 - y))
    # Hidden: delta_j(1) = w_1j(2) delta_1(2) a x_j (1 - x_j).
    for j in range(2):
        xj = xs[1][1 + j]
        assert ds[0][j] == pytest.approx(net.weights[1][0, 1 + j] * ds[1][0] * 2.0 * xj * (1 - xj))


def test_online_update_is_eta_delta_x():
    net = MLP.random((2, 3, 1), ("sigmoid", 1.0), seed=2)
    x, d = np.array([0.4, -0.6]), np.array([0.9])
    before = [W.copy() for W in net.weights]
    g = gradient(net.weights, x, d, net.acts)
    net.update(x, d, 0.8)
    for W0, W1, gl in zip(before, net.weights, g):
        assert np.allclose(W1 - W0, -0.8 * gl)


def test_lecture_trained_xor_weights_reproduce_xor():
    # The lecture's 2-2-2-1 sigmoid (a = 1) network trained with eta = 0.8.  The PDF extraction prints
    # the second row of w(1) as "-4.66, 3. - 06, 3.04"; 3.06 is the reading that makes hidden unit 2 an AND
    # (with -3.06 the network outputs 0.99 for (1,0) and (1,1): not XOR).  Outputs computed by hand:
    # (0,0) -> 0.022, (0,1) -> 0.972, (1,0) -> 0.971, (1,1) -> 0.019.
    W1 = [[-1.87, 5.17, 5.10], [-4.66, 3.06, 3.04]]
    W2 = [[-1.06, 3.69, -5.29], [2.53, -4.47, 3.54]]
    W3 = [[-0.36, 6.49, -6.51]]
    net = MLP([W1, W2, W3], [("sigmoid", 1.0)] * 3)
    out = net(XOR_X).ravel()
    assert np.allclose(out, [0.0220, 0.9715, 0.9714, 0.0185], atol=5e-4)
    assert np.array_equal(out > 0.5, XOR_D > 0.5)
    # Hidden layer 1 computes OR and AND.
    xs, _ = forward(net.weights, [1, 0], net.acts)
    assert xs[1][1] > 0.9 and xs[1][2] < 0.2
    bad = MLP([[W1[0], [-4.66, -3.06, 3.04]], W2, W3], [("sigmoid", 1.0)] * 3)
    assert not np.array_equal(bad(XOR_X).ravel() > 0.5, XOR_D > 0.5)


def test_training_learns_xor_from_random_weights():
    net = MLP.random((2, 2, 2, 1), ("sigmoid", 1.0), seed=0, scale=2.0)
    assert not np.array_equal(net(XOR_X).ravel() > 0.5, XOR_D > 0.5)
    hist = net.train_online(XOR_X, XOR_D, eta=0.8, epochs=5000)
    out = net(XOR_X).ravel()
    assert np.array_equal(out > 0.5, XOR_D > 0.5)
    assert np.abs(out - XOR_D).max() < 0.05
    assert hist[-1] < 1e-2 < hist[0]


def test_bad_shapes_and_names():
    with pytest.raises(BadInput):
        MLP([np.zeros((2, 3)), np.zeros((1, 2))], [("sigmoid", 1.0)] * 2)
    with pytest.raises(BadInput):
        MLP([np.zeros((2, 3))], [("softplus", 1.0)])
