"""`coilbot solve FILE` on files it has never seen, and on bad files."""

import json
from pathlib import Path

import numpy as np
import pytest

from coilbot.cli import main
from coilbot.mdp.io import read_mdp, write_mdp
from coilbot.mdp.model import TabularMDP

DATA = Path(__file__).resolve().parents[1] / "data"
S_B_41 = DATA / "sutton_barto_4_1.json"
PUTERMAN = DATA / "puterman_two_state.json"

# Sutton & Barto (2018), Figure 4.1, k = ∞: values of the equiprobable random policy.
FIG_4_1 = [0, -14, -20, -22, -14, -18, -20, -20, -20, -20, -18, -14, -22, -20, -14, 0]


def run_json(capsys, *args):
    rc = main(["solve", *map(str, args), "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


def test_evaluate_reproduces_figure_4_1(capsys):
    res = run_json(capsys, S_B_41, "--method", "evaluate", "--tol", "1e-10")
    assert res["method"] == "evaluate"
    np.testing.assert_allclose(list(res["V"].values()), FIG_4_1, atol=1e-8)
    assert res["policy"]["T1"] is None and res["iterations"] == len(res["deltas"])


def test_evaluate_trace_matches_figure_4_1_sweeps(capsys):
    res = run_json(capsys, S_B_41, "--method", "evaluate", "--max-iter", "3", "--trace")
    trace = [list(v.values()) for v in res["trace"]]
    assert len(trace) == 4 and res["iterations"] == 3 and res["converged"] is False
    # Figure 4.1, k = 1: -1 everywhere; k = 2: -1.75 next to a terminal corner, -2 elsewhere
    # (the figure rounds -1.75 to -1.7); k = 3: -2.4375 (printed -2.4), -2.9375 (-2.9), -3.
    np.testing.assert_allclose(trace[1][1:15], -1.0)
    assert trace[2][1] == pytest.approx(-1.75) and trace[2][2] == pytest.approx(-2.0)
    assert trace[3][1] == pytest.approx(-2.4375) and trace[3][2] == pytest.approx(-2.9375)
    assert trace[3][3] == pytest.approx(-3.0)


@pytest.mark.parametrize("method", ["value-iteration", "q-iteration", "policy-iteration", "modified-policy-iteration"])
@pytest.mark.parametrize("sweep", ["sync", "in-place"])
def test_optimal_methods_on_figure_4_1_grid(capsys, method, sweep):
    res = run_json(capsys, S_B_41, "--method", method, "--sweep", sweep)
    # Optimal values: minus the Manhattan distance to the nearer terminal corner.
    expected = [-min(r + c, 6 - r - c) for r in range(4) for c in range(4)]
    np.testing.assert_allclose(list(res["V"].values()), expected, atol=1e-9)
    assert res["policy"]["1"] == "left" and res["policy"]["14"] == "right"
    # State 5 (row 1, col 1): up and left tie; the first in label order ("up") is reported.
    assert res["policy"]["5"] == "up"
    # Q(5, down) = -1 + V*(9) = -1 - 3.
    assert res["Q"]["5"]["down"] == pytest.approx(-4.0)


def test_puterman_two_state(capsys):
    # Puterman Section 6.4 example with λ = 0.95: v*(s2) = -1/(1-0.95) = -20,
    # v*(s1) = max(5 + .95(.5 v1 + .5 v2), 10 + .95 v2) = -8.571428..., from
    # v1 = (5 - 9.5)/(1 - .475) for a1 (better than 10 - 19 = -9 for a2).
    for method in ("value-iteration", "policy-iteration"):
        res = run_json(capsys, PUTERMAN, "--method", method, "--tol", "1e-12")
        assert res["V"]["s2"] == pytest.approx(-20.0, abs=1e-8)
        assert res["V"]["s1"] == pytest.approx(-4.5 / 0.525, abs=1e-8)
        assert res["policy"]["s1"] == "a1"


def test_gamma_override(capsys):
    res = run_json(capsys, PUTERMAN, "--method", "value-iteration", "--gamma", "0.5", "--tol", "1e-12")
    assert res["V"]["s2"] == pytest.approx(-2.0)
    # v1 = max(5 + .5(.5 v1 - 1), 10 - 1): a1 gives v1 = 4.5/0.75 = 6, a2 gives 9.
    assert res["V"]["s1"] == pytest.approx(9.0) and res["policy"]["s1"] == "a2"


def test_max_iter_and_table_output(capsys):
    rc = main(["solve", str(S_B_41), "--method", "value-iteration", "--max-iter", "2"])
    out, _ = capsys.readouterr()
    assert rc == 0 and "2 iteration(s)" in out and "stopped by --max-iter" in out


def test_integer_labels_round_trip_and_npz(tmp_path, capsys):
    m = read_mdp(S_B_41)
    npz = tmp_path / "grid.npz"
    write_mdp(m, npz)
    back = read_mdp(npz)
    np.testing.assert_allclose(back.dense_P(), m.dense_P())
    np.testing.assert_allclose(back.R, m.R)
    # NPZ keeps the labels (as JSON text), so solving it names the states as the JSON file does.
    assert back.terminal.tolist() == m.terminal.tolist() and back.states == m.states and back.actions == m.actions
    res = run_json(capsys, npz, "--method", "value-iteration")
    assert res["V"]["6"] == pytest.approx(-3.0)
    # An NPZ without label arrays (the 0.1 format) is labelled by its 0-based indices.
    with np.load(npz) as z:
        bare = {k: z[k] for k in z.files if not k.endswith("_labels")}
    np.savez(tmp_path / "bare.npz", **bare)
    assert read_mdp(tmp_path / "bare.npz").states == tuple(range(16))


def test_json_round_trip_keeps_labels_and_policy(tmp_path):
    m = TabularMDP.from_dense(np.array([[[0.5, 0.5], [0, 1.0]]]), np.array([[1.0], [2.0]]), gamma=0.8,
                              states=[7, "x"], actions=["go"], terminal=[1])
    path = tmp_path / "m.json"
    write_mdp(m, path, policy=[0, 0])
    obj = json.loads(path.read_text())
    assert obj["states"] == [7, "x"] and obj["terminal"] == ["x"] and obj["policy"] == {"7": "go", "x": None}
    back = read_mdp(path)
    assert back.states == (7, "x")
    np.testing.assert_allclose(back.R, m.R)


def _write(tmp_path, obj, name="bad.json"):
    path = tmp_path / name
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return path


GOOD = {"gamma": 0.9, "states": ["a", "b"], "actions": ["go"], "terminal": ["b"],
        "transitions": [["a", "go", "b", 1.0, 1.0]]}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("{not json", "not valid JSON"),
        ({"states": ["a"]}, "missing field(s) 'gamma', 'actions', 'transitions'"),
        (dict(GOOD, transitions=[["a", "go", "b", 0.7, 1.0]]), "state 'a', action 'go' sum to 0.7"),
        (dict(GOOD, transitions=[["a", "go", "zz", 1.0, 1.0]]), "unknown state label 'zz' in transition 0"),
        (dict(GOOD, transitions=[["a", "fly", "b", 1.0, 1.0]]), "unknown action label 'fly'"),
        (dict(GOOD, gamma=1.5), "'gamma' must be a number in [0, 1], got 1.5"),
        (dict(GOOD, gamma=-0.1), "'gamma' must be a number in [0, 1], got -0.1"),
        (dict(GOOD, gamma="0.9"), "'gamma' must be a number in [0, 1], got '0.9'"),
        (dict(GOOD, states=["a", "a"]), "duplicate state label 'a'"),
        (dict(GOOD, transitions=[["a", "go", "b", "1", 1.0]]), "transition 0 probability must be a finite number, got "
                                                               "'1'"),
        (dict(GOOD, transitions=[["a", "go", "b", 1.0]]), "must be [s, a, s_next, probability, reward]"),
        (dict(GOOD, terminal=["q"]), "unknown terminal state label 'q'"),
        (dict(GOOD, policy={"a": "fly"}), "policy names unknown action 'fly'"),
    ],
)
def test_bad_files_one_line_exit_2(tmp_path, capsys, change, message):
    path = _write(tmp_path, change)
    rc = main(["solve", str(path), "--method", "evaluate" if "policy" in str(change) else "value-iteration"])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("coilbot: error: ")
    assert message in err


def test_missing_file_and_missing_policy(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "nope.json")]) == 2
    assert "no such file" in capsys.readouterr().err
    path = _write(tmp_path, GOOD)
    assert main(["solve", str(path), "--method", "evaluate"]) == 2
    assert "needs a 'policy' field" in capsys.readouterr().err


def test_unknown_method_is_a_usage_error(capsys):
    assert main(["solve", str(S_B_41), "--method", "simplex"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--method" in err


def test_subprocess_exit_status_and_no_traceback(tmp_path):
    import subprocess
    import sys

    path = _write(tmp_path, dict(GOOD, gamma=3))
    proc = subprocess.run([sys.executable, "-m", "coilbot.cli", "solve", str(path)], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "gamma" in proc.stderr


def test_epsilon_is_mdptoolbox_span_rule(tmp_path, capsys):
    # MDPtoolbox's `small` example (its ValueIteration docstring): P[a][s][s'], R[s][a], γ = 0.9.
    # With ε = 0.01 MDPtoolbox stops after 26 sweeps at V = (40.048625392716815, 33.65371175967546):
    # the span of the last change is then below ε(1-γ)/γ = 0.00111.
    P, R = [[[0.5, 0.5], [0.8, 0.2]], [[0.0, 1.0], [0.1, 0.9]]], [[5, 10], [-1, 2]]
    doc = {"gamma": 0.9, "states": [0, 1], "actions": [0, 1],
           "transitions": [[s, a, t, P[a][s][t], R[s][a]] for s in range(2) for a in range(2) for t in range(2)
                           if P[a][s][t] > 0]}
    path = tmp_path / "small.json"
    path.write_text(json.dumps(doc))
    res = run_json(capsys, path, "--epsilon", "0.01")
    assert res["iterations"] == 26 and res["converged"] is True
    assert list(res["V"].values()) == pytest.approx([40.048625392716815, 33.65371175967546], abs=1e-12)
    assert res["policy"] == {"0": 1, "1": 0}
    # A looser ε stops earlier; --tol alone runs to 1e-10.
    assert run_json(capsys, path, "--epsilon", "1")["iterations"] < 26 < run_json(capsys, path)["iterations"]
    assert main(["solve", str(path), "--method", "policy-iteration", "--epsilon", "0.01"]) == 2
    assert "--epsilon" in capsys.readouterr().err
    assert main(["solve", str(path), "--epsilon", "0"]) == 2
    assert "epsilon must be a positive" in capsys.readouterr().err
