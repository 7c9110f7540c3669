"""Fuzzing the loaders of user files: any input gives a valid result or BadInput, never another exception.

Three loaders read what a user hands coilbot: the MDP reader (JSON and NPZ,
:func:`coilbot.mdp.io.read_mdp`, with the policy of a JSON file), and the DQN checkpoint
reader (:func:`coilbot.deep.dqn.load_checkpoint`, and :func:`~coilbot.deep.dqn.resume_training`
for the train state).  Each is fed documents built from scratch, documents with one field
replaced by an arbitrary JSON value or array, and good files with bytes flipped, inserted,
deleted or cut off.  ``COILBOT_FUZZ_EXAMPLES`` sets the examples per test (200 by default;
``benchmarks/fuzz_loaders.py`` runs 10,000 of each).
"""

from __future__ import annotations

import io
import json
import os
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilbot.errors import BadInput
from coilbot.mdp.io import policy_from_json, read_mdp
from coilbot.mdp.model import TabularMDP

EXAMPLES = int(os.environ.get("COILBOT_FUZZ_EXAMPLES", "200"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                       HealthCheck.data_too_large])

GOOD_MDP = {
    "name": "tiny", "gamma": 0.9, "states": ["a", "b", "T"], "actions": ["go", "stay"], "terminal": ["T"],
    "transitions": [["a", "go", "b", 1, -1], ["a", "stay", "a", 1, -2], ["b", "go", "T", 1, 10],
                    ["b", "stay", "b", 1, -2]],
    "policy": {"a": "go", "b": {"go": 0.5, "stay": 0.5}, "T": None},
}

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True),
                    st.text(max_size=6), st.sampled_from(["a", "b", "T", "go", "stay", 0, 1, -1, 0.5, 1e308]))
json_values = st.recursive(scalars, lambda kids: st.one_of(st.lists(kids, max_size=5),
                                                           st.dictionaries(st.text(max_size=4), kids, max_size=4)),
                           max_leaves=20)


@st.composite
def mutated_bytes(draw, base: bytes) -> bytes:
    """``base`` with a few bytes flipped, inserted or deleted, or cut off."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "cut"]))
        pos = draw(st.integers(0, max(len(data) - 1, 0)))
        if op == "flip" and data:
            data[pos] ^= 1 << draw(st.integers(0, 7))
        elif op == "insert":
            data[pos:pos] = draw(st.binary(min_size=1, max_size=4))
        elif op == "delete" and data:
            del data[pos:pos + draw(st.integers(1, 8))]
        elif op == "cut":
            del data[pos:]
    return bytes(data)


@st.composite
def mdp_documents(draw):
    """The good MDP with one or two fields (or parts of a field) replaced by arbitrary JSON values."""
    doc = json.loads(json.dumps(GOOD_MDP))
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(["name", "gamma", "states", "actions", "terminal", "transitions", "policy", "row",
                                    "cell", "cell", "label", "label", "choice", "choice", "drop"]))
        if key == "row" and isinstance(doc.get("transitions"), list) and doc["transitions"]:
            # (an earlier round may have replaced or shortened the list)
            doc["transitions"][draw(st.integers(0, len(doc["transitions"]) - 1))] = draw(json_values)
        elif key == "cell" and isinstance(doc.get("transitions"), list) and len(doc["transitions"]) == 4:
            row = doc["transitions"][draw(st.integers(0, 3))]
            if isinstance(row, list) and len(row) == 5:
                row[draw(st.integers(0, 4))] = draw(json_values)
        elif key == "label" and isinstance(doc.get("states"), list) and isinstance(doc.get("actions"), list):
            labels = doc[draw(st.sampled_from(["states", "actions"]))]
            if labels:
                labels[draw(st.integers(0, len(labels) - 1))] = draw(scalars)
        elif key == "choice" and isinstance(doc.get("policy"), dict):
            doc["policy"][draw(st.sampled_from(["a", "b", "T", "zz"]))] = draw(json_values)
        elif key == "drop":
            doc.pop(draw(st.sampled_from(sorted(doc))), None)
        else:
            doc[key] = draw(json_values)
    return doc


def _read(path):
    """read_mdp, then the policy for JSON: a TabularMDP (and policy) or BadInput, nothing else."""
    try:
        mdp = read_mdp(path)
    except BadInput:
        return None
    assert isinstance(mdp, TabularMDP)
    if path.suffix == ".json":
        try:
            policy_from_json(json.loads(path.read_text()), mdp, source=str(path))
        except BadInput:
            pass
    return mdp


@FUZZ
@given(doc=st.one_of(mdp_documents(), json_values))
def test_mdp_json_documents(doc, tmp_path):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(doc))  # NaN and Infinity as JSON's literals, which the reader must refuse itself
    _read(path)


@FUZZ
@given(data=mutated_bytes(json.dumps(GOOD_MDP).encode()))
def test_mdp_json_bytes(data, tmp_path):
    path = tmp_path / "m.json"
    path.write_bytes(data)
    _read(path)


GOOD_NPZ = dict(s=np.array([0, 0, 1, 1]), a=np.array([0, 1, 0, 1]), s_next=np.array([1, 0, 2, 1]), p=np.ones(4),
                r=np.array([-1.0, -2.0, 10.0, -2.0]), gamma=np.float64(0.9), n_states=np.int64(3),
                n_actions=np.int64(2), terminal=np.array([2]))

arrays = st.one_of(
    st.builds(np.array, st.lists(st.integers(-5, 2**40), max_size=6)),
    st.builds(np.array, st.lists(st.floats(allow_nan=True, width=64), max_size=6)),
    st.builds(lambda x: np.array(x, dtype=bool), st.lists(st.booleans(), max_size=6)),
    st.builds(np.array, st.lists(st.text(max_size=3), min_size=1, max_size=4)),
    st.builds(lambda x: np.array(x).reshape(-1, 2), st.lists(st.integers(0, 3), min_size=2, max_size=2)),
    st.builds(np.int64, st.integers(-2**62, 2**62)), st.builds(np.float64, st.floats(allow_nan=True)),
    st.builds(lambda x: np.array(x, dtype=complex), st.lists(st.floats(0, 1), max_size=4)),
)


@st.composite
def npz_files(draw) -> bytes:
    members = dict(GOOD_NPZ)
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(sorted(GOOD_NPZ) + ["extra"]))
        if draw(st.booleans()) and key in members:
            members.pop(key)
        else:
            members[key] = draw(arrays)
    buf = io.BytesIO()
    np.savez(buf, **members)
    return buf.getvalue()


def _npz_bytes(arrs: dict) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrs)
    return buf.getvalue()


@FUZZ
@given(data=st.one_of(npz_files(), mutated_bytes(_npz_bytes(GOOD_NPZ))))
def test_mdp_npz_files(data, tmp_path):
    path = tmp_path / "m.npz"
    path.write_bytes(data)
    _read(path)


# -- checkpoints ------------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def good_checkpoint(tmp_path_factory):
    import torch

    from coilbot.deep import checkpoint
    from coilbot.deep.dqn import DQNConfig, train

    torch.set_num_threads(1)
    run = tmp_path_factory.mktemp("fuzz-run")
    cfg = DQNConfig(env_id="coilbot/Lattice-v0", env_kwargs={"n": 2}, total_steps=40, learning_starts=10,
                    eps_steps=20, eval_every=40, eval_episodes=2, checkpoint_every=40, buffer_size=64,
                    hidden=[8], target_update=10)
    train(cfg, run, progress=False)
    d = checkpoint.current(run)
    return {name: (d / name).read_bytes() for name in ("config.json", "model.safetensors", "train_state.pt")}


config_fields = st.sampled_from(["env_id", "env_kwargs", "total_steps", "seed", "double", "dueling", "n_step", "gamma",
                                 "lr", "optimizer", "loss", "max_grad_norm", "batch_size", "buffer_size", "hidden",
                                 "threads", "eps_start", "eps_end", "stop_success", "her", "augment", "bogus"])


@st.composite
def checkpoint_files(draw, good: dict) -> dict:
    """The good checkpoint's files, with its config changed in a field or its bytes mutated, or its weights mutated."""
    files = dict(good)
    what = draw(st.sampled_from(["config field", "config bytes", "weights", "meta", "config doc"]))
    if what == "config field":
        doc = json.loads(good["config.json"])
        doc["config"][draw(config_fields)] = draw(json_values)
        files["config.json"] = json.dumps(doc).encode()
    elif what == "config bytes":
        files["config.json"] = draw(mutated_bytes(good["config.json"]))
    elif what == "weights":
        files["model.safetensors"] = draw(mutated_bytes(good["model.safetensors"]))
    elif what == "meta":
        doc = json.loads(good["config.json"])
        doc["meta"] = draw(json_values)
        files["config.json"] = json.dumps(doc).encode()
    else:
        files["config.json"] = json.dumps(draw(json_values)).encode()
    return files


def _write_dir(d, files: dict) -> None:
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()
    for name, data in files.items():
        (d / name).write_bytes(data)


@FUZZ
@given(data=st.data())
def test_checkpoint_loader(data, good_checkpoint, tmp_path):
    from coilbot.deep.dqn import load_checkpoint

    files = data.draw(checkpoint_files(good_checkpoint))
    d = tmp_path / "ckpt"
    _write_dir(d, files)
    try:
        cfg, q, meta = load_checkpoint(d)
    except BadInput:
        return
    assert isinstance(meta, dict) and cfg.env_id and sum(p.numel() for p in q.parameters()) > 0


@FUZZ
@given(data=st.data())
def test_train_state_loader(data, good_checkpoint, tmp_path):
    import numpy as np

    from coilbot.deep.dqn import DQNConfig, Learner, make_env, read_config, resume_training

    files = dict(good_checkpoint)
    files["train_state.pt"] = data.draw(mutated_bytes(good_checkpoint["train_state.pt"]))
    d = tmp_path / "ckpt"
    _write_dir(d, files)
    cfg, _ = read_config(d / "config.json")
    assert isinstance(cfg, DQNConfig)
    learner = Learner.build(cfg, make_env(cfg))
    try:
        counters = resume_training(d, learner, np.random.default_rng(0))
    except BadInput:
        return
    assert counters["step"] >= 0 and counters["episode"] >= 0
