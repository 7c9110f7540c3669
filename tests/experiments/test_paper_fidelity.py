"""The fidelity table: its quotes are the paper's words, its lookups and verdicts do what they say."""

import json
import re

import pytest

from coilbot.experiments import fidelity, paper
from coilbot.experiments.fidelity import NotComputed, Row, const, lookup, verdict


def _norm(text: str) -> str:
    return re.sub(r"\s+", " ", text).strip()


def test_every_paper_number_is_in_its_quote():
    for row in fidelity.ROWS:
        assert _norm(row.paper) in _norm(row.quote), row.quantity


@pytest.mark.skipif(not fidelity.PAPER_TEXT.is_file(), reason="the paper's text (shared/seeds) is not on this machine")
def test_every_quote_is_verbatim_in_the_paper():
    text = _norm(fidelity.PAPER_TEXT.read_text())
    for row in fidelity.ROWS:
        assert _norm(row.quote) in text, row.quote


def test_the_published_sarsa_totals_are_the_studys():
    spread = {row.paper for row in fidelity.ROWS if row.rule == "spread"}
    assert spread == {str(c.paper_total_steps) for c in paper.CASES} == {"28143", "26875", "60463", "5149", "8544"}


def test_lookup_reads_dotted_keys_and_says_what_is_missing(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "r.json").write_text(json.dumps({"a": {"b": [10, {"c": 2.5}]}, "sd": 0.5}))
    assert lookup("sub/r.json", "a.b.0")(tmp_path) == 10
    assert lookup("sub/r.json", "a.b.-1.c", scale=2.0)(tmp_path) == 5.0
    assert lookup("sub/r.json", "a.b.1.c", sd_key="sd")(tmp_path) == (2.5, 0.5)
    with pytest.raises(NotComputed, match="sub/r.json has no a.x"):
        lookup("sub/r.json", "a.x")(tmp_path)
    with pytest.raises(NotComputed, match="other.json not written"):
        lookup("other.json", "a")(tmp_path)


def _row(paper_value, rule="equal", why="because"):
    return Row("S", "q", paper_value, paper_value, const(lambda: None), rule=rule, why=why)


def test_verdict_rules():
    assert verdict(_row("5.04"), 5.04) == ("match", "")
    assert verdict(_row("5"), 6) == ("mismatch", "because")
    assert verdict(_row("N52"), "n52") == ("match", "")
    # spread: 28143 against 28231 +- 1169 is -0.1 sd (a match); against 35000 +- 2000, -3.4 sd.
    status, reason = verdict(_row("28143", "spread"), (28231.0, 1169.0))
    assert status == "match" and reason == "paper's run -0.1 sd from our mean"
    status, reason = verdict(_row("28143", "spread"), (35000.0, 2000.0))
    assert status == "mismatch" and reason == "paper's run -3.4 sd from our mean; because"
    assert verdict(_row("a second", ("range", 0.5, 2.0)), 1.14)[0] == "match"
    assert verdict(_row("a second", ("range", 0.5, 2.0)), 2.5)[0] == "mismatch"
    assert verdict(_row("nine", ("holds", "Nine coils are needed")), "Four coils suffice: ...")[0] == "mismatch"
    assert verdict(_row("x", "n/a"), 1) == ("not comparable", "because")
    assert verdict(_row("x", "figure"), "fig.png") == ("drawn", "")


def test_without_results_only_the_codes_constants_are_filled(tmp_path):
    table = fidelity.evaluate(tmp_path)
    assert len(table) == len(fidelity.ROWS) and all(r["verdict"] in fidelity.VERDICTS for r in table)
    by = {r["quantity"]: r for r in table}
    for quantity in ("coils per side", "coil size (mm)", "turns per coil", "trace width (mm)", "magnet diameter (mm)",
                     "magnet grade", "coils per control unit", "control units, 64-coil board",
                     "control units, 121-coil board", "current per coil (A)", "supply current (A)", "camera rate (Hz)",
                     "waypoint states", "DP actions", "reward off the board", "reward at the goal",
                     "reward per transition, case 1", "reward per transition, case 2", "discount",
                     "pixel simulator states", "observation (pixels)", "DQN actions", "network", "optimiser",
                     "epsilon schedule", "alpha schedule"):
        assert by[quantity]["verdict"] == "match", quantity
    # The paper gives the magnet twice; coilbot follows II.B.
    assert by["magnet thickness (mm), first description"]["verdict"] == "mismatch"
    assert by["total steps, 11x11 deterministic case 1"]["verdict"] == "not yet computed"
    assert by["robot separation for independent motion (mm)"]["reason"] == "multi_robot.json not written"


def test_reproduce_writes_the_table_from_other_steps_files(tmp_path):
    (tmp_path / "paper_nine_coils.json").write_text(json.dumps({"coils_needed": 4}))
    (tmp_path / "multi_robot.json").write_text(json.dumps({"separation_mm": {"rest": 15.12}}))
    written = fidelity.reproduce(tmp_path, quick=True, full=False)
    assert sorted(p.name for p in written) == ["paper_fidelity.json", "paper_fidelity.md"]
    rows = {r["quantity"]: r for r in json.loads((tmp_path / "paper_fidelity.json").read_text())["rows"]}
    nine = rows["coils a centre -> corner move needs"]
    assert (nine["paper"], nine["ours"], nine["verdict"]) == ("nine", "4", "mismatch")
    sep = rows["robot separation for independent motion (mm)"]
    assert (sep["paper"], sep["verdict"]) == ("15", "match") and sep["ours"].startswith("15.1")
    md = (tmp_path / "paper_fidelity.md").read_text()
    assert "| II.A | coils a centre -> corner move needs | nine |" in md
