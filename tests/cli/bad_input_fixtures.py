"""The files the bad-input cases point at: broken MDPs, NPZ files, board maps, checkpoints and runs.

:func:`build` writes them once per test session into one directory; cases refer to them as
``{F}/name``.  Each is broken in one way (the name says how) next to a good one of each kind,
so a case fails for the reason it names and not for another.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import zipfile
from pathlib import Path

import numpy as np

#: A three-state MDP that solves: a -go-> b -go-> T, with a policy.
GOOD_MDP = {
    "name": "tiny", "gamma": 0.9, "states": ["a", "b", "T"], "actions": ["go", "stay"], "terminal": ["T"],
    "transitions": [["a", "go", "b", 1, -1], ["a", "stay", "a", 1, -2], ["b", "go", "T", 1, 10],
                    ["b", "stay", "b", 1, -2]],
    "policy": {"a": "go", "b": "go", "T": None},
}


_DROP = object()


def _changed(base: dict, changes: dict) -> dict:
    """``base`` with each key of ``changes`` set to its value, or removed where the value is ``_DROP``."""
    out = dict(base)
    for key, value in changes.items():
        if value is _DROP:
            out.pop(key)
        else:
            out[key] = value
    return out


def _mdp(**changes) -> dict:
    return _changed(json.loads(json.dumps(GOOD_MDP)), changes)
_T = GOOD_MDP["transitions"]


def _rows(*replace) -> list:
    """The good transitions with row k replaced: _rows((k, row), ...)."""
    rows = [list(r) for r in _T]
    for k, row in replace:
        rows[k] = row
    return rows


#: name -> JSON document (dict/list/...), or str/bytes written verbatim.
MDP_JSON = {
    "good.json": GOOD_MDP,
    "not_json.json": "{",
    "empty.json": "",
    "bom.json": b"\xef\xbb\xbf" + json.dumps(GOOD_MDP).encode(),
    "latin1.json": b'{"name": "caf\xe9", "gamma": 0.9}',
    "list.json": [1, 2, 3],
    "string.json": "\"an mdp\"",
    "null.json": "null",
    "no_gamma.json": _mdp(gamma=_DROP),
    "no_states.json": _mdp(states=_DROP),
    "no_actions.json": _mdp(actions=_DROP),
    "no_transitions.json": _mdp(transitions=_DROP),
    "gamma_string.json": _mdp(gamma="0.9"),
    "gamma_nan.json": json.dumps(GOOD_MDP).replace('"gamma": 0.9', '"gamma": NaN'),
    "gamma_big.json": _mdp(gamma=1.5),
    "gamma_negative.json": _mdp(gamma=-0.1),
    "gamma_bool.json": _mdp(gamma=True),
    "gamma_list.json": _mdp(gamma=[0.9]),
    "gamma_digits.json": json.dumps(GOOD_MDP).replace('"gamma": 0.9', '"gamma": ' + "9" * 400),
    "states_empty.json": _mdp(states=[]),
    "states_string.json": _mdp(states="abc"),
    "state_float.json": _mdp(states=["a", "b", "T", 1.5]),
    "state_null.json": _mdp(states=["a", "b", "T", None]),
    "state_list.json": _mdp(states=["a", "b", "T", [1]]),
    "state_dup.json": _mdp(states=["a", "b", "T", "a"]),
    "state_collide.json": {"gamma": 0.9, "states": [1, "1", "T"], "actions": ["x"], "terminal": ["T"],
                           "transitions": [[1, "x", "T", 1, 0], ["1", "x", "T", 1, 0]]},
    "action_collide.json": {"gamma": 0.9, "states": ["s", "T"], "actions": [0, "0"], "terminal": ["T"],
                            "transitions": [["s", 0, "T", 1, 0], ["s", "0", "T", 1, 0]]},
    "label_digits.json": '{"gamma": 0.9, "states": [' + "7" * 400 + ', "T"], "actions": ["x"], "terminal": ["T"], '
                         '"transitions": []}',
    "transitions_dict.json": _mdp(transitions={"a": "b"}),
    "row_short.json": _mdp(transitions=_rows((0, ["a", "go", "b", 1]))),
    "row_dict.json": _mdp(transitions=_rows((0, {"s": "a"}))),
    "row_unknown_state.json": _mdp(transitions=_rows((0, ["zz", "go", "b", 1, -1]))),
    "row_unknown_next.json": _mdp(transitions=_rows((0, ["a", "go", "zz", 1, -1]))),
    "row_unknown_action.json": _mdp(transitions=_rows((0, ["a", "fly", "b", 1, -1]))),
    "row_list_label.json": _mdp(transitions=_rows((0, [["a"], "go", "b", 1, -1]))),
    "p_string.json": _mdp(transitions=_rows((0, ["a", "go", "b", "1", -1]))),
    "p_nan.json": json.dumps(_mdp(transitions=_rows((0, ["a", "go", "b", 1, -1])))).replace(
        '["a", "go", "b", 1, -1]', '["a", "go", "b", NaN, -1]'),
    "p_inf.json": json.dumps(GOOD_MDP).replace('["a", "go", "b", 1, -1]', '["a", "go", "b", 1e400, -1]'),
    "p_digits.json": json.dumps(GOOD_MDP).replace('["a", "go", "b", 1, -1]', '["a", "go", "b", ' + "1" * 400 + ', -1]'),
    "p_negative.json": _mdp(transitions=_rows((0, ["a", "go", "b", -1, -1]))),
    "p_sum.json": _mdp(transitions=_rows((0, ["a", "go", "b", 0.5, -1]))),
    "p_bool.json": _mdp(transitions=_rows((0, ["a", "go", "b", True, -1]))),
    "r_nan.json": json.dumps(GOOD_MDP).replace('["a", "go", "b", 1, -1]', '["a", "go", "b", 1, NaN]'),
    "r_string.json": _mdp(transitions=_rows((0, ["a", "go", "b", 1, "big"]))),
    "r_infinity.json": json.dumps(GOOD_MDP).replace('["a", "go", "b", 1, -1]', '["a", "go", "b", 1, -Infinity]'),
    "row_dup.json": _mdp(transitions=_T + [["a", "go", "b", 1, -1]]),
    "terminal_string.json": _mdp(terminal="T"),
    "terminal_unknown.json": _mdp(terminal=["Z"]),
    "deep_field.json": '{"gamma": 0.9, "states": ' + "[" * 5000 + "]" * 5000 + "}",
    "deep_doc.json": "[" * 100_000 + "]" * 100_000,
    "too_many_pairs.json": {"gamma": 0.9, "states": [f"s{k}" for k in range(4000)],
                            "actions": [f"a{k}" for k in range(4000)], "transitions": []},
    "policy_list.json": _mdp(policy=["go"]),
    "policy_unknown_state.json": _mdp(policy={"a": "go", "b": "go", "zz": "go"}),
    "policy_unknown_action.json": _mdp(policy={"a": "fly", "b": "go"}),
    "policy_action_list.json": _mdp(policy={"a": ["go"], "b": "go"}),
    "policy_sum.json": _mdp(policy={"a": {"go": 0.5}, "b": "go"}),
    "policy_p_nan.json": json.dumps(_mdp(policy={"a": {"go": 1}, "b": "go"})).replace('{"go": 1}', '{"go": NaN}'),
    "policy_p_string.json": _mdp(policy={"a": {"go": "1"}, "b": "go"}),
    "policy_null.json": _mdp(policy={"a": None, "b": "go"}),
    "policy_missing.json": _mdp(policy={"a": "go"}),
    "no_policy.json": _mdp(policy=_DROP),
    # gamma = 1, a and b pay +1 for looping, and T is reachable from both: values grow without bound.
    "cycle.json": {"gamma": 1.0, "states": ["a", "b", "T"], "actions": ["loop", "exit"], "terminal": ["T"],
                   "transitions": [["a", "loop", "b", 1, 1], ["b", "loop", "a", 1, 1], ["a", "exit", "T", 1, 0],
                                   ["b", "exit", "T", 1, 0]],
                   "policy": {"a": "loop", "b": "loop"}},
    # rewards near the float64 range: inf - inf = NaN by the second sweep.
    "huge_rewards.json": {"gamma": 0.9, "states": ["a", "T"], "actions": ["x", "y"], "terminal": ["T"],
                          "transitions": [["a", "x", "a", 1, 1e308], ["a", "y", "T", 1, -1e308]],
                          "policy": {"a": "x"}},
    "no_terminal_reachable.json": {"gamma": 1.0, "states": ["a", "b"], "actions": ["x"],
                                   "transitions": [["a", "x", "b", 1, -1], ["b", "x", "a", 1, -1]]},
    # Policy iteration starts from the best immediate reward (stay, 0) and needs a second round for "go".
    "pi_two_rounds.json": {"gamma": 0.9, "states": ["a", "b", "T"], "actions": ["go", "stay"], "terminal": ["T"],
                           "transitions": [["a", "go", "b", 1, -1], ["a", "stay", "a", 1, 0], ["b", "go", "T", 1, 10],
                                           ["b", "stay", "b", 1, 0]]},
    # gamma close to 1: converging, but only after far more sweeps than COILBOT_MAX_SWEEPS=5 allows.
    "slow.json": {"gamma": 0.999, "states": ["a", "T"], "actions": ["x", "y"], "terminal": ["T"],
                  "transitions": [["a", "x", "a", 1, 1], ["a", "y", "T", 1, 0]]},
}


def _npz_arrays(**changes) -> dict:
    base = dict(s=np.array([0, 0, 1, 1]), a=np.array([0, 1, 0, 1]), s_next=np.array([1, 0, 2, 1]), p=np.ones(4),
                r=np.array([-1.0, -2.0, 10.0, -2.0]), gamma=np.float64(0.9), n_states=np.int64(3),
                n_actions=np.int64(2), terminal=np.array([2]))
    return _changed(base, changes)


def _header_bomb() -> bytes:
    """A zip with one member whose .npy header declares 500 million float64 (4 GB) in a few hundred bytes."""
    buf = io.BytesIO()
    header = np.lib.format.header_data_from_array_1_0(np.zeros(1))
    header["shape"] = (500_000_000,)
    np.lib.format.write_array_header_1_0(buf, header)
    buf.write(b"\0" * 8)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for name, arr in _npz_arrays(p=_DROP).items():
            with z.open(f"{name}.npy", "w") as fh:
                np.lib.format.write_array(fh, np.asarray(arr))
        z.writestr("p.npy", buf.getvalue())
    return out.getvalue()


def _object_member() -> bytes:
    out = io.BytesIO()
    np.savez(out, **_npz_arrays(p=np.array([1.0, 1.0, 1.0, {"x": 1}], dtype=object)), allow_pickle=True)
    return out.getvalue()


def _text_member() -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        z.writestr("p.txt", "1,1,1,1")
    return out.getvalue()


#: name -> dict of arrays (written with np.savez), or bytes written verbatim.
MDP_NPZ = {
    "good.npz": _npz_arrays(),
    "garbage.npz": b"PK\x03\x04 this is not a zip",
    "empty.npz": b"",
    "json_text.npz": json.dumps(GOOD_MDP).encode(),
    "no_p.npz": _npz_arrays(p=_DROP),
    "gamma_pair.npz": _npz_arrays(gamma=np.array([0.9, 0.8])),
    "gamma_text.npz": _npz_arrays(gamma=np.array("0.9")),
    "gamma_nan.npz": _npz_arrays(gamma=np.float64("nan")),
    "gamma_big.npz": _npz_arrays(gamma=np.float64(2.0)),
    "n_states_text.npz": _npz_arrays(n_states=np.array("three")),
    "n_states_float.npz": _npz_arrays(n_states=np.float64(3.5)),
    "n_states_zero.npz": _npz_arrays(n_states=np.int64(0)),
    "n_states_negative.npz": _npz_arrays(n_states=np.int64(-3)),
    "n_states_huge.npz": _npz_arrays(n_states=np.int64(10**12)),
    "n_actions_huge.npz": _npz_arrays(n_actions=np.int64(2**40)),
    "n_states_array.npz": _npz_arrays(n_states=np.array([3, 3])),
    "p_text.npz": _npz_arrays(p=np.array(["1", "1", "1", "1"])),
    "p_complex.npz": _npz_arrays(p=np.ones(4, dtype=complex)),
    "p_negative.npz": _npz_arrays(p=np.array([-1.0, 1.0, 1.0, 1.0])),
    "p_sum.npz": _npz_arrays(p=np.array([0.5, 1.0, 1.0, 1.0])),
    "p_nan.npz": _npz_arrays(p=np.array([np.nan, 1.0, 1.0, 1.0])),
    "r_inf.npz": _npz_arrays(r=np.array([np.inf, 1.0, 1.0, 1.0])),
    "s_float.npz": _npz_arrays(s=np.array([0.0, 0.0, 1.0, 1.0])),
    "s_bool.npz": _npz_arrays(s=np.array([False, False, True, True])),
    "s_2d.npz": _npz_arrays(s=np.array([[0, 0], [1, 1]])),
    "s_out_of_range.npz": _npz_arrays(s=np.array([0, 0, 1, 7])),
    "a_negative.npz": _npz_arrays(a=np.array([0, 1, 0, -1])),
    "lengths.npz": _npz_arrays(r=np.ones(3)),
    "duplicate.npz": _npz_arrays(s=np.array([0, 0, 1, 1]), a=np.array([0, 0, 0, 1]), s_next=np.array([1, 1, 2, 1])),
    "terminal_out_of_range.npz": _npz_arrays(terminal=np.array([9])),
    "header_bomb.npz": _header_bomb(),
    "object_member.npz": _object_member(),
    "text_member.npz": _text_member(),
    "zeros.npz": {"s": np.zeros(1_000_000, dtype=np.int64)},  # 8 MB of zeros in a few kB: refused under a 1 MB limit
}


def _units(n: int, **unit) -> list[dict]:
    coils = [[r, c] for r in range(1, n + 1) for c in range(1, n + 1)]
    return [{"id": 0, "pca9685": 0x40, "sx1509": 0x3E, "coils": coils, **unit}]


def _toml(doc: dict) -> str:
    """A tiny TOML writer for the board-map documents below (tables of scalars, lists, one [mux], [[units]])."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, float) and v != v:
            return "nan"
        if isinstance(v, float) and abs(v) == float("inf"):
            return "inf" if v > 0 else "-inf"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return str(v)

    lines = [f"{k} = {value(v)}" for k, v in doc.items() if k not in ("units", "mux") or v == []]
    if "mux" in doc:
        lines.append("[mux]")
        lines += [f"{k} = {value(v)}" for k, v in doc["mux"].items()]
    for unit in doc.get("units", []):
        lines.append("[[units]]")
        lines += [f"{k} = {value(v)}" for k, v in unit.items()]
    return "\n".join(lines) + "\n"


def _map(**changes) -> str:
    return _toml(_changed({"name": "test 2x2", "n": 2, "units": _units(2)}, changes))


#: name -> TOML text (or bytes).
BOARD_MAPS = {
    "good.toml": _map(),
    "latin1.toml": b'name = "caf\xe9"\nn = 2\n',
    "not_toml.toml": "n = = 2\n",
    "n_huge.toml": _map(n=30_000),
    "n_digits.toml": _map(n=int("9" * 40)),
    "n_zero.toml": _map(n=0),
    "n_string.toml": _map(n="2"),
    "n_float.toml": _map(n=2.0),
    "no_n.toml": _map(n=_DROP),
    "no_units.toml": _map(units=_DROP),
    "units_empty.toml": _map(units=[]),
    "unit_no_id.toml": _toml({"n": 2, "units": [{"pca9685": 0x40, "sx1509": 0x3E, "coils": [[1, 1]]}]}),
    "unit_id_list.toml": _map(units=_units(2, id=[1])),
    "unit_id_big.toml": _map(units=_units(2, id=99)),
    "pca_range.toml": _map(units=_units(2, pca9685=0x20)),
    "pca_allcall.toml": _map(units=_units(2, pca9685=0x70)),
    "pca_string.toml": _map(units=_units(2, pca9685="0x40")),
    "sx_address.toml": _map(units=_units(2, sx1509=0x10)),
    "sx_pins_short.toml": _map(units=_units(2, sx_pins=[0, 1, 2])),
    "sx_pins_text.toml": _map(units=_units(2, sx_pins=[0, "a"] + list(range(2, 16)))),
    "coil_range.toml": _map(units=_units(2, coils=[[1, 1], [1, 2], [2, 1], [2, 3]])),
    "coil_twice.toml": _map(units=_units(2, coils=[[1, 1], [1, 2], [2, 1], [1, 1]])),
    "coil_missing.toml": _map(units=_units(2, coils=[[1, 1], [1, 2], [2, 1]])),
    "coil_shape.toml": _map(units=_units(2, coils=[[1, 1, 1], [1, 2], [2, 1], [2, 2]])),
    "coil_text.toml": _map(units=_units(2, coils="all")),
    "coils_17.toml": _map(n=5, units=_units(5)),
    "coil_limit_50A.toml": _map(max_coil_current=50.0),
    "total_limit_inf.toml": _map(max_total_current=float("inf")),
    "total_limit_nan.toml": _map(max_total_current=float("nan")),
    "full_scale_negative.toml": _map(full_scale_current=-1.0),
    "full_scale_text.toml": _map(full_scale_current="1"),
    "unknown_key.toml": _map(colour="green"),
    "mux_no_address.toml": _map(mux={"channels": 8}),
    "mux_address.toml": _map(mux={"address": 0x70}),
    "mux_channel_no_mux.toml": _map(units=_units(2, mux_channel=0)),
    "units_9.toml": _toml({"n": 2, "units": [{"id": k, "pca9685": 0x40 + k, "sx1509": 0x3E, "coils": [[1, 1]]}
                                             for k in range(9)]}),
}


def build_checkpoint(directory: Path) -> None:
    """A valid DQN checkpoint for coilbot/Lattice-v0 on a 2x2 board (untrained weights), flat layout."""
    from coilbot.deep.dqn import DQNConfig, build_network, make_env, save_checkpoint

    cfg = DQNConfig(env_id="coilbot/Lattice-v0", env_kwargs={"n": 2}, total_steps=60, learning_starts=10,
                    eps_steps=50, eval_every=30, eval_episodes=2, checkpoint_every=30, buffer_size=100,
                    hidden=[8], target_update=10)
    q = build_network(cfg, make_env(cfg))
    save_checkpoint(directory, cfg, q, meta={"step": 0, "episode": 0, "wall_s": 0.0, "final_eval": None})


def _edit_config(directory: Path, edit) -> None:
    path = directory / "config.json"
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))


def _set(**changes):
    def edit(doc):
        doc["config"].update(changes)
    return edit


#: name -> how a copy of the good checkpoint is broken (a function of the directory).
CHECKPOINTS = {
    "ckpt_good": lambda d: None,
    "ckpt_empty": lambda d: [p.unlink() for p in d.iterdir()],
    "ckpt_no_model": lambda d: (d / "model.safetensors").unlink(),
    "ckpt_model_truncated": lambda d: os.truncate(d / "model.safetensors", 100),
    "ckpt_model_garbage": lambda d: (d / "model.safetensors").write_bytes(b"\x07" * 64),
    "ckpt_model_empty": lambda d: (d / "model.safetensors").write_bytes(b""),
    "ckpt_model_huge_header": lambda d: (d / "model.safetensors").write_bytes((2**62).to_bytes(8, "little") + b"{}"),
    "ckpt_model_dir": lambda d: ((d / "model.safetensors").unlink(), (d / "model.safetensors").mkdir()),
    "ckpt_config_invalid": lambda d: (d / "config.json").write_text("{not json"),
    "ckpt_config_list": lambda d: (d / "config.json").write_text("[1, 2]"),
    "ckpt_config_string": lambda d: (d / "config.json").write_text('"config"'),
    "ckpt_config_latin1": lambda d: (d / "config.json").write_bytes(b'{"config": {"env_id": "caf\xe9"}}'),
    "ckpt_config_deep": lambda d: (d / "config.json").write_text("[" * 50_000 + "]" * 50_000),
    "ckpt_config_digits": lambda d: (d / "config.json").write_text('{"config": {"seed": ' + "1" * 400 + "}}"),
    "ckpt_config_dir": lambda d: ((d / "config.json").unlink(), (d / "config.json").mkdir()),
    "ckpt_no_config_key": lambda d: _edit_config(d, lambda doc: doc.pop("config")),
    "ckpt_config_not_object": lambda d: _edit_config(d, lambda doc: doc.update(config=[1])),
    "ckpt_meta_list": lambda d: _edit_config(d, lambda doc: doc.update(meta=[1])),
    "ckpt_unknown_key": lambda d: _edit_config(d, _set(learning_rate=0.1)),
    "ckpt_other_env": lambda d: _edit_config(d, _set(env_id="coilbot/Waypoint-v0")),
    "ckpt_pendulum": lambda d: _edit_config(d, _set(env_id="Pendulum-v1", env_kwargs={})),
    "ckpt_unknown_env": lambda d: _edit_config(d, _set(env_id="NoSuchEnv-v3")),
    "ckpt_env_kwarg": lambda d: _edit_config(d, _set(env_kwargs={"n": 2, "bogus": 1})),
    "ckpt_env_board": lambda d: _edit_config(d, _set(env_kwargs={"n": 10**6})),
    "ckpt_env_board_text": lambda d: _edit_config(d, _set(env_kwargs={"n": "two"})),
    "ckpt_env_kwargs_list": lambda d: _edit_config(d, _set(env_kwargs=[1])),
    "ckpt_hidden_shape": lambda d: _edit_config(d, _set(hidden=[4])),
    "ckpt_hidden_layers": lambda d: _edit_config(d, _set(hidden=[8, 8])),
    "ckpt_dueling": lambda d: _edit_config(d, _set(dueling=False)),
    "ckpt_lr_nan": lambda d: (d / "config.json").write_text(
        (d / "config.json").read_text().replace('"lr": 0.0005', '"lr": NaN')),
    "ckpt_lr_text": lambda d: _edit_config(d, _set(lr="fast")),
    "ckpt_threads": lambda d: _edit_config(d, _set(threads=100_000)),
    "ckpt_negative_steps": lambda d: _edit_config(d, _set(total_steps=-5)),
    "ckpt_double_text": lambda d: _edit_config(d, _set(double="yes")),
    "ckpt_lecture_no_npz": lambda d: (d / "config.json").write_text(json.dumps(
        {"kind": "lecture", "env_id": "coilbot/Lattice-v0", "env_kwargs": {"n": 2}, "acts": [["sigmoid", 1]]})),
}


def build_run(directory: Path) -> None:
    """A short real training run (Lattice-v0, 2x2) with its checkpoint set, to resume from."""
    import torch

    from coilbot.deep.dqn import DQNConfig, train

    torch.set_num_threads(1)
    cfg = DQNConfig(env_id="coilbot/Lattice-v0", env_kwargs={"n": 2}, total_steps=60, learning_starts=10,
                    eps_steps=50, eval_every=30, eval_episodes=2, checkpoint_every=30, buffer_size=100,
                    hidden=[8], target_update=10)
    train(cfg, directory, progress=False)


def _current(d: Path) -> Path:
    return d / (d / "checkpoint").read_text().strip()


#: name -> how a copy of the good run directory is broken.
RUNS = {
    "run_good": lambda d: None,
    "run_pointer_garbage": lambda d: (d / "checkpoint").write_text("../../etc\n"),
    "run_pointer_missing_dir": lambda d: (d / "checkpoint").write_text("ckpt-000999999\n"),
    "run_pointer_fifo": lambda d: ((d / "checkpoint").unlink(), os.mkfifo(d / "checkpoint")),
    "run_state_garbage": lambda d: (_current(d) / "train_state.pt").write_bytes(b"\x80\x02garbage"),
    "run_state_truncated": lambda d: os.truncate(_current(d) / "train_state.pt", 200),
    "run_state_missing": lambda d: (_current(d) / "train_state.pt").unlink(),
    "run_state_foreign": lambda d: __import__("torch").save({"weights": [1, 2, 3]}, _current(d) / "train_state.pt"),
    "run_state_other_net": lambda d: _edit_state(d, lambda st: st.update(q={"w": __import__("torch").zeros(3)})),
    "run_state_rng": lambda d: _edit_state(d, lambda st: st.update(rng="{not json")),
    "run_state_step_text": lambda d: _edit_state(d, lambda st: st.update(step="sixty")),
    "run_inconsistent": lambda d: _edit_state(d, lambda st: st.update(step=30)),
    "run_log_garbage": lambda d: (_current(d) / "train.csv").write_text("step,episode\n1,2\n"),
    "run_log_number": lambda d: (_current(d) / "eval.csv").write_text(
        "step,episodes,success_rate,mean_steps,mean_return,wall_s\n30,2,zero,1,1,1\n"),
}


def _edit_state(d: Path, edit) -> None:
    import torch

    path = _current(d) / "train_state.pt"
    st = torch.load(path, weights_only=True)
    edit(st)
    torch.save(st, path)


#: name -> JSON for `run --policy` and `run --intrinsics`.
RUN_FILES = {
    "run_policy_list.json": [1, 2],
    "run_policy_unknown_states.json": {"policy": {"x": "NE", "y": "SW"}},
    "run_policy_bad_action.json": {"policy": {"1": "UP"}},
    "run_policy_probs_text.json": {"policy": {"1": {"NE": "most"}}},
    "run_policy_probs_empty.json": {"policy": {"1": {}}},
    "run_policy_deep.json": "[" * 50_000 + "]" * 50_000,
    "run_policy_digits.json": '{"policy": {"1": ' + "3" * 400 + "}}",
    "intrinsics_list.json": [1, 2, 3],
    "intrinsics_no_k.json": {"dist": [0, 0, 0, 0, 0]},
    "intrinsics_k_shape.json": {"K": [[1, 0], [0, 1]], "dist": [0, 0, 0, 0, 0]},
    "intrinsics_k_nan.json": '{"K": [[NaN, 0, 0], [0, 1, 0], [0, 0, 1]], "dist": [0, 0, 0, 0, 0]}',
    "intrinsics_k_text.json": {"K": "identity", "dist": [0]},
}

#: A valid sweep spec body (learn on a 2x2 board, one seed) that the broken specs below extend.
_LEARN = 'command = "learn"\nseeds = [0]\n[fixed]\nalgo = "sarsa"\nboard = 2\n'
#: Sweep specs for `coilbot sweep`.
SWEEP_FILES = {
    "sweep_latin1.toml": b'command = "caf\xe9"\n',
    "sweep_not_toml.toml": "command = = 1\n",
    "sweep_duplicate_key.toml": 'command = "learn"\ncommand = "learn"\n',
    "sweep_no_command.toml": "seeds = [0]\n",
    "sweep_command_number.toml": "command = 3\n",
    "sweep_command_unknown.toml": 'command = "frobnicate"\n',
    "sweep_command_hw.toml": 'command = "hw"\n',
    "sweep_unknown_key.toml": 'command = "learn"\ncolour = 1\n',
    "sweep_no_seeds.toml": 'command = "learn"\n[fixed]\nalgo = "sarsa"\nboard = 2\n',
    "sweep_seeds_negative.toml": _LEARN.replace("seeds = [0]", "seeds = [-1]"),
    "sweep_seeds_twice.toml": _LEARN.replace("seeds = [0]", "seeds = [1, 1]"),
    "sweep_seeds_text.toml": _LEARN.replace("seeds = [0]", 'seeds = "all"'),
    "sweep_seeds_huge.toml": _LEARN.replace("seeds = [0]", "seeds = {start = 0, count = 1000000000000}"),
    "sweep_seeds_range_keys.toml": _LEARN.replace("seeds = [0]", "seeds = {first = 0, count = 2}"),
    "sweep_retries.toml": "retries = -1\n" + _LEARN,
    "sweep_timeout.toml": "timeout = 0\n" + _LEARN,
    "sweep_launcher.toml": 'launcher = "srun"\n' + _LEARN,
    "sweep_unknown_option.toml": _LEARN + "colour = 1\n",
    "sweep_owned_option.toml": _LEARN + "seed = 1\n",
    "sweep_option_type.toml": _LEARN + 'episodes = "many"\n',
    "sweep_refused_trial.toml": _LEARN + 'case = "wobbly"\n',
    "sweep_grid_empty.toml": _LEARN + "[grid]\n",
    "sweep_grid_not_list.toml": _LEARN + "[grid]\nepisodes = 5\n",
    "sweep_grid_empty_list.toml": _LEARN + "[grid]\nepisodes = []\n",
    "sweep_grid_twice.toml": _LEARN + "[grid]\nepisodes = [5, 5]\n",
    "sweep_grid_overlap.toml": _LEARN + "[grid]\nboard = [2, 3]\n",
    "sweep_grid_huge.toml": _LEARN + "[grid]\n" + "".join(
        f"{k} = [{', '.join(str(v / 1000) for v in range(1, 1000))}]\n" for k in ("alpha", "epsilon", "step-reward")),
    "sweep_grid_and_random.toml": _LEARN + "[grid]\nepisodes = [5]\n[random]\nseed = 0\nsamples = 2\n",
    "sweep_random_huge.toml": _LEARN + "[random]\nseed = 0\n"
                                   "samples = 1000000000000\n[random.space]\nalpha = {uniform = [0.1, 0.5]}\n",
    "sweep_random_no_space.toml": _LEARN + "[random]\nseed = 0\n"
                                   "samples = 2\n",
    "sweep_random_bad_range.toml": _LEARN + "[random]\nseed = 0\n"
                                   "samples = 2\n[random.space]\nalpha = {uniform = [0.5, 0.1]}\n",
    "sweep_random_bad_kind.toml": _LEARN + "[random]\nseed = 0\n"
                                   "samples = 2\n[random.space]\nalpha = {normal = [0.5, 0.1]}\n",
    "sweep_random_int_kind.toml": _LEARN + "[random]\nseed = 0\n"
                                   "samples = 2\n[random.space]\nepisodes = {uniform = [1.5, 9.5]}\n",
    "sweep_cases_empty.toml": _LEARN.replace("[fixed]", "cases = []\n[fixed]"),
    "sweep_case_empty.toml": 'command = "learn"\nseeds = [0]\n[fixed]\nalgo = "sarsa"\n[[cases]]\n',
    "sweep_case_overlap.toml": _LEARN + "[[cases]]\nboard = 3\n",
    "sweep_cases_twice.toml": 'command = "learn"\nseeds = [0]\n[fixed]\nalgo = "sarsa"\n[[cases]]\nboard = '
                              '2\n[[cases]]\nboard = 2\n',
}


#: name -> ``results.csv`` of a sweep folder for `coilbot sweep report` (None: a FIFO in its place).
SWEEP_REPORTS = {
    "sweep_report_header_only": "trial,status\n",
    "sweep_report_binary": b"\xff\xfe\x00garbage\n",
    "sweep_report_no_status": "a,b\n1,2\n",
    "sweep_report_big": "trial,command,status,seed\n" + "x,learn,ok,0\n" * 100,
    "sweep_report_fifo": None,
}


def _write(path: Path, content) -> None:
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, str):
        path.write_text(content)
    elif path.suffix == ".npz":
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **content)
    else:
        path.write_text(json.dumps(content))


def build(root: Path) -> Path:
    """Write every fixture under ``root``; return it."""
    root.mkdir(parents=True, exist_ok=True)
    for table in (MDP_JSON, MDP_NPZ, BOARD_MAPS, RUN_FILES, SWEEP_FILES):
        for name, content in table.items():
            _write(root / name, content)
    os.mkfifo(root / "fifo.json")
    os.mkfifo(root / "fifo.npz")
    os.mkfifo(root / "fifo.toml")
    (root / "adir.json").mkdir()
    (root / "adir.toml").mkdir()
    for name, table in SWEEP_REPORTS.items():  # sweep folders whose results table is broken
        (root / name).mkdir()
        if table is None:
            os.mkfifo(root / name / "results.csv")
        else:
            _write(root / name / "results.csv", table)
    for make, breakers in ((build_checkpoint, CHECKPOINTS), (build_run, RUNS)):
        good, *broken = breakers
        make(root / good)
        for name in broken:  # a copy of the good one, broken one way
            shutil.copytree(root / good, root / name)
            breakers[name](root / name)
    return root
