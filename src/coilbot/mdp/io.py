r"""Reading and writing MDP files: JSON (labelled) and NPZ (large, indexed).

JSON (what ``coilbot solve FILE`` reads)::

    {"name": "...", "gamma": 0.9,
     "states": [...labels...], "actions": [...labels...],
     "terminal": [...state labels...],
     "transitions": [[s, a, s_next, probability, reward], ...],
     "policy": {state: action | {action: probability}}}      (optional)

Labels are JSON strings or integers; ``s``, ``a`` and ``s_next`` in
``transitions`` are labels.  Policy keys are JSON strings, matched to state
labels by their text.  Terminal states need no transitions.

NPZ: int64 arrays ``s``, ``a``, ``s_next``, float64 ``p``, ``r`` (one entry
per transition), scalars ``gamma``, ``n_states``, ``n_actions``, optional
int64 ``terminal`` (state indices).  ``s``, ``a``, ``s_next`` and
``terminal`` are 0-based indices; the optional unicode arrays
``state_labels`` (S,) and ``action_labels`` (A,) hold each label as JSON
text (``"138"``, ``"\"off\""``), so an MDP written from a board keeps its
1-based paper state numbers.  Without them the labels are the indices.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from coilbot import _checks, limits
from coilbot.errors import BadInput
from coilbot.files import read_json, read_npz, write_json, write_npz
from coilbot.mdp.model import TabularMDP, label_table, label_text

_REQUIRED_JSON = ("gamma", "states", "actions", "transitions")
_REQUIRED_NPZ = ("s", "a", "s_next", "p", "r", "gamma", "n_states", "n_actions")


def mdp_from_json(obj, *, source: str = "MDP JSON") -> TabularMDP:
    """Build a TabularMDP from a parsed JSON object in the format above."""
    if not isinstance(obj, dict):
        raise BadInput(f"{source}: expected a JSON object with fields {', '.join(_REQUIRED_JSON)}, got "
                       f"{type(obj).__name__}")
    missing = [k for k in _REQUIRED_JSON if k not in obj]
    if missing:
        raise BadInput(f"{source}: missing field(s) {', '.join(repr(m) for m in missing)}; see the MDP file format in "
                       f"the README")
    gamma = _checks.in_range(obj["gamma"], f"{source}: 'gamma'", 0.0, 1.0)
    for key in ("states", "actions"):
        if not isinstance(obj[key], list) or not obj[key]:
            raise BadInput(f"{source}: '{key}' must be a non-empty list of labels")
    states, actions = obj["states"], obj["actions"]
    limits.STATE_ACTIONS.check(len(states) * len(actions),
                               f"{source}: states x actions ({len(states):,} x {len(actions):,})")
    s_idx = _index_table(states, "state", source)
    a_idx = _index_table(actions, "action", source)
    rows = obj["transitions"]
    if not isinstance(rows, list):
        raise BadInput(f"{source}: 'transitions' must be a list of [s, a, s_next, probability, reward]")
    n = len(rows)
    s = np.empty(n, np.int64)
    a = np.empty(n, np.int64)
    s2 = np.empty(n, np.int64)
    p = np.empty(n)
    r = np.empty(n)
    for k, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != 5:
            raise BadInput(f"{source}: transition {k} must be [s, a, s_next, probability, reward], got {row!r}")
        s[k] = _lookup(s_idx, row[0], "state", source, k)
        a[k] = _lookup(a_idx, row[1], "action", source, k)
        s2[k] = _lookup(s_idx, row[2], "state", source, k)
        for val, arr, what in ((row[3], p, "probability"), (row[4], r, "reward")):
            arr[k] = _checks.finite_float(val, f"{source}: transition {k} {what}")
    terminal = obj.get("terminal", [])
    if not isinstance(terminal, list):
        raise BadInput(f"{source}: 'terminal' must be a list of state labels")
    term_idx = [_lookup(s_idx, t, "terminal state", source, None) for t in terminal]
    name = obj.get("name", "mdp")
    return TabularMDP.from_transitions(
        len(states), len(actions), s, a, s2, p, r,
        gamma=gamma, terminal=np.array(term_idx, dtype=np.int64), states=states, actions=actions,
        name=str(name),
    )


def policy_from_json(obj, mdp: TabularMDP, *, source: str = "MDP JSON") -> np.ndarray | None:
    """The optional ``policy`` field as an (S, A) probability matrix, or None.

    States missing from the policy must be terminal.
    """
    if "policy" not in obj or obj["policy"] is None:
        return None
    pol = obj["policy"]
    if not isinstance(pol, dict):
        raise BadInput(f"{source}: 'policy' must map state labels to an action or to {{action: probability}}")
    pi = np.zeros((mdp.n_states, mdp.n_actions))
    given = np.zeros(mdp.n_states, dtype=bool)
    for key, choice in pol.items():
        s = _policy_state(mdp, key, source)
        given[s] = True
        if isinstance(choice, dict):
            for act, prob in choice.items():
                prob = _checks.finite_float(prob, f"{source}: policy probability for state {key!r}, action {act!r}")
                pi[s, _policy_action(mdp, act, source)] += prob
        elif choice is None:
            if not mdp.terminal[s]:
                raise BadInput(f"{source}: policy gives no action (null) for non-terminal state {key!r}")
        else:
            pi[s, _policy_action(mdp, choice, source)] = 1.0
    missing = np.flatnonzero(~given & ~mdp.terminal)
    if missing.size:
        raise BadInput(f"{source}: policy has no action for non-terminal state {mdp.states[missing[0]]!r}")
    sums = pi.sum(axis=1)
    bad = np.flatnonzero((np.abs(sums - 1) > 1e-9) & ~mdp.terminal)
    if bad.size:
        raise BadInput(f"{source}: policy probabilities for state {mdp.states[bad[0]]!r} sum to {sums[bad[0]]:.12g}, "
                       f"expected 1")
    return pi


def mdp_to_json(mdp: TabularMDP, policy=None) -> dict:
    """The JSON object of an MDP (and optionally a deterministic (S,) or (S, A) policy)."""
    T = mdp.transitions
    rows = np.repeat(np.arange(T.shape[0]), np.diff(T.indptr))
    s, a = np.divmod(rows, mdp.n_actions)
    live = ~mdp.terminal[s]
    transitions = [
        [mdp.states[si], mdp.actions[ai], mdp.states[sn], float(pp), float(rr)]
        for si, ai, sn, pp, rr in zip(s[live], a[live], T.indices[live], T.data[live], mdp.rewards[live])
    ]
    obj = {
        "name": mdp.name,
        "gamma": mdp.gamma,
        "states": list(mdp.states),
        "actions": list(mdp.actions),
        "terminal": [mdp.states[k] for k in np.flatnonzero(mdp.terminal)],
        "transitions": transitions,
    }
    if policy is not None:
        pol = np.asarray(policy)
        out = {}
        for k in range(mdp.n_states):
            key = label_text(mdp.states[k])
            if mdp.terminal[k]:
                out[key] = None
            elif pol.ndim == 1:
                out[key] = mdp.actions[int(pol[k])]
            else:
                out[key] = {label_text(mdp.actions[j]): float(pol[k, j]) for j in np.flatnonzero(pol[k])}
        obj["policy"] = out
    return obj


def read_mdp(path: str | os.PathLike) -> TabularMDP:
    """Read an MDP from a ``.json`` or ``.npz`` file."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        return _read_npz(path)
    return mdp_from_json(read_json_file(path), source=str(path))


def read_json_file(path: str | os.PathLike):
    """Parse a JSON file, turning every failure into a one-line BadInput (see :func:`coilbot.files.read_json`)."""
    return read_json(path, "MDP file")


def write_mdp(mdp: TabularMDP, path: str | os.PathLike, *, policy=None) -> Path:
    """Write an MDP atomically as JSON, or as NPZ when the suffix is ``.npz``.

    NPZ keeps the labels as JSON text (``state_labels``, ``action_labels``) and no policy.
    """
    path = Path(path)
    if path.suffix.lower() == ".npz":
        if policy is not None:
            raise BadInput("the NPZ MDP format has no policy field; write JSON to keep a policy")
        T = mdp.transitions
        rows = np.repeat(np.arange(T.shape[0]), np.diff(T.indptr))
        s, a = np.divmod(rows, mdp.n_actions)
        return write_npz(
            path, s=s.astype(np.int64), a=a.astype(np.int64), s_next=T.indices.astype(np.int64),
            p=T.data.astype(np.float64), r=mdp.rewards.astype(np.float64), gamma=np.float64(mdp.gamma),
            n_states=np.int64(mdp.n_states), n_actions=np.int64(mdp.n_actions),
            terminal=np.flatnonzero(mdp.terminal).astype(np.int64),
            state_labels=np.array([json.dumps(x) for x in mdp.states], dtype=str),
            action_labels=np.array([json.dumps(x) for x in mdp.actions], dtype=str),
        )
    return write_json(path, mdp_to_json(mdp, policy), indent=None)


def _read_npz(path: Path) -> TabularMDP:
    data = read_npz(path, "MDP file")
    missing = [k for k in _REQUIRED_NPZ if k not in data]
    if missing:
        raise BadInput(f"{path}: missing array(s) {', '.join(missing)}; see the NPZ MDP format in the README")
    where = f"{path}: array"
    S = _checks.positive_int(_checks.array_scalar(data["n_states"], f"{where} 'n_states'"), f"{where} 'n_states'")
    A = _checks.positive_int(_checks.array_scalar(data["n_actions"], f"{where} 'n_actions'"), f"{where} 'n_actions'")
    limits.STATE_ACTIONS.check(S * A, f"{path}: states x actions ({S:,} x {A:,})")
    gamma = _checks.in_range(_checks.array_scalar(data["gamma"], f"{where} 'gamma'"), f"{where} 'gamma'", 0.0, 1.0)
    columns = {}
    for k in ("s", "a", "s_next", "p", "r", "terminal"):
        if k not in data:
            continue
        arr = data[k]
        integral = k in ("s", "a", "s_next", "terminal")
        if arr.ndim != 1:
            raise BadInput(f"{where} '{k}' must be one-dimensional, got shape {arr.shape}")
        if arr.size and arr.dtype.kind not in ("iu" if integral else "iuf"):
            raise BadInput(f"{where} '{k}' must hold {'integers' if integral else 'numbers'}, got dtype {arr.dtype}")
        columns[k] = arr
    labels = {key: _npz_labels(path, data, key) for key in ("state_labels", "action_labels")}
    return TabularMDP.from_transitions(
        S, A, columns["s"], columns["a"], columns["s_next"], columns["p"], columns["r"], gamma=gamma,
        # an empty array of any dtype is no terminal state (casting an empty complex one would warn)
        terminal=columns["terminal"].astype(np.int64) if "terminal" in columns and columns["terminal"].size
        else np.zeros(0, np.int64), name=path.stem, states=labels["state_labels"], actions=labels["action_labels"],
    )


def _npz_labels(path: Path, data: dict, key: str) -> list | None:
    """The labels in NPZ array ``key`` (JSON text per entry), or None when the file has none."""
    if key not in data:
        return None
    arr = data[key]
    if arr.ndim != 1 or arr.dtype.kind != "U":
        raise BadInput(f"{path}: array '{key}' must be a 1-D unicode array of JSON labels, got {arr.dtype} {arr.shape}")
    try:
        return [json.loads(x) for x in arr.tolist()]
    except json.JSONDecodeError as exc:
        raise BadInput(f"{path}: array '{key}' holds a label that is not JSON text ({exc.msg})") from None


def _index_table(labels: list, what: str, source: str) -> dict:
    try:
        return label_table(labels, what)
    except BadInput as exc:  # the same rule as TabularMDP's, named by the file it came from
        raise BadInput(f"{source}: {exc}") from None


def _lookup(table: dict, label, what: str, source: str, k: int | None) -> int:
    if not (isinstance(label, str) or _checks.is_integer(label)) or label not in table:
        where = f" in transition {k}" if k is not None else ""
        raise BadInput(f"{source}: unknown {what} label {label!r}{where}; it must be listed in 'states'/'actions'")
    return table[label]


def _policy_state(mdp: TabularMDP, key, source: str) -> int:
    try:
        return mdp.state_index(key)
    except BadInput:
        raise BadInput(f"{source}: policy names unknown state {key!r}") from None


def _policy_action(mdp: TabularMDP, act, source: str) -> int:
    try:
        return mdp.action_index(act)
    except BadInput:
        raise BadInput(f"{source}: policy names unknown action {act!r}") from None
