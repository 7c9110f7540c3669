"""``coilbot sweep report``: t-intervals by hand, grouping over seeds, the markdown table and the figure."""

import math

import pytest

from coilbot.cli import main
from coilbot.files import write_json, write_text
from coilbot.sweep.report import interval_text, t_interval

# Seeds 0..2 of setting A give x = 1, 2, 3; setting B has one good seed (x = 5) and one failed.
CSV = """trial_id,seed,status,attempts,param.algo,param.board,metric.x,metric.y,time.seconds
a0,0,ok,1,sarsa,4,1,10.0,0.5
a1,1,ok,1,sarsa,4,2,10.0,0.6
a2,2,ok,2,sarsa,4,3,10.0,0.4
b0,0,ok,1,sarsa,11,5,,0.7
b1,1,failed,3,sarsa,11,,,0.1
"""


def test_t_interval_by_hand():
    # mean 2, s = 1, t_{0.975, 2} = 4.302653 (tables: 4.303): half-width 4.302653 / sqrt(3) = 2.484138.
    mean, hw = t_interval([1, 2, 3])
    assert mean == 2.0 and hw == pytest.approx(4.302652729749464 / math.sqrt(3), rel=1e-9)
    # n = 10, values 0..9: s = 3.02765, t_{0.975, 9} = 2.262157: half-width 2.165903.
    assert t_interval(range(10))[1] == pytest.approx(2.2621571628 * 3.0276503541 / math.sqrt(10), rel=1e-8)
    assert t_interval([10.0, 10.0]) == (10.0, 0.0)
    assert math.isnan(t_interval([5.0])[1])
    assert interval_text(2.0, 2.4841) == "2.0 ± 2.5"
    assert interval_text(2683.2, 2185.4) == "2683 ± 2185"
    assert interval_text(0.123456, 0.0123) == "0.123 ± 0.012"
    assert interval_text(5.0, math.nan) == "5"


def test_report_groups_over_seeds(tmp_path, capsys):
    write_text(tmp_path / "results.csv", CSV)
    write_json(tmp_path / "plan.json", {"command": "learn", "trials": []})
    assert main(["sweep", "report", str(tmp_path)]) == 0
    md = (tmp_path / "report.md").read_text()
    assert md in capsys.readouterr().out
    assert "Same in every setting: algo = sarsa" in md and "`coilbot learn`, 5 trials" in md
    lines = [ln for ln in md.splitlines() if ln.startswith("|")]
    assert lines[0] == "| board | n ok | not ok | x | y |"
    assert lines[2] == "| 4 | 3 | 0 | 2.0 ± 2.5 | 10 ± 0 |"
    assert lines[3] == "| 11 | 1 | 1 | 5 | - |"
    assert (tmp_path / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
