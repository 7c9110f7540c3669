"""Configs from parsed files: keys, required fields and value types, checked one way for every config."""

from dataclasses import dataclass, field

import pytest

from coilbot.config import check_keys, from_mapping
from coilbot.deep.dqn import DQNConfig
from coilbot.errors import BadInput


@dataclass(frozen=True)
class Example:
    size: int
    rate: float = 0.5
    name: str = "x"
    on: bool = False
    widths: tuple = (1, 2)
    extra: dict = field(default_factory=dict)
    limit: float | None = None


def test_a_good_table_becomes_the_dataclass_with_json_types_converted():
    cfg = from_mapping(Example, {"size": 3, "rate": 1, "widths": [4, 5], "limit": None}, where="example")
    assert cfg == Example(size=3, rate=1.0, widths=(4, 5))
    assert isinstance(cfg.rate, float) and isinstance(cfg.widths, tuple)
    assert from_mapping(Example, {"size": 3, "limit": 2}, where="example").limit == 2.0


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ([1, 2], "example must be a table of keys, got list"),
        ({"rate": 0.1}, "example: missing key(s) 'size'"),
        ({"size": 1, "rtae": 0.1}, "example: unknown key 'rtae'; did you mean 'rate'?"),
        ({"size": 1, "zzz": 0}, "unknown key 'zzz' (the keys are extra, limit, name, on, rate, size, widths)"),
        ({"size": True}, "example: size must be an integer, got True"),
        ({"size": 2.0}, "example: size must be an integer, got 2.0"),
        ({"size": 1, "rate": "0.1"}, "example: rate must be a number, got '0.1'"),
        ({"size": 1, "on": 1}, "example: on must be true or false, got 1"),
        ({"size": 1, "widths": 3}, "example: widths must be a list, got 3"),
        ({"size": 1, "extra": []}, "example: extra must be a table, got []"),
        ({"size": 1, "limit": "none"}, "example: limit must be a number or null, got 'none'"),
    ],
)
def test_bad_tables_say_what_is_wrong(table, words):
    with pytest.raises(BadInput) as info:
        from_mapping(Example, table, where="example")
    assert words in str(info.value)


def test_check_keys_alone():
    assert check_keys({"a": 1}, ("a", "b"), where="t", required=("a",)) == {"a": 1}
    with pytest.raises(BadInput, match="t: missing key"):
        check_keys({"b": 1}, ("a", "b"), where="t", required=("a",))


def test_dqn_config_reads_its_own_json_and_refuses_wrong_types():
    cfg = DQNConfig(total_steps=1000, hidden=[32], stop_success=0.9)
    assert DQNConfig.from_json(cfg.to_json()) == cfg
    with pytest.raises(BadInput, match="DQN config: lr must be a number, got '1e-3'"):
        DQNConfig.from_json({"lr": "1e-3"})
    with pytest.raises(BadInput, match="my.json: total_steps must be an integer, got 1000.5"):
        DQNConfig.from_json({"total_steps": 1000.5}, source="my.json")
