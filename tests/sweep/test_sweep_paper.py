"""The paper SARSA study's seeds run through the sweep: the shipped spec reproduces study_case's numbers."""

import csv
import dataclasses

import numpy as np
import pytest

from coilbot.cli.sweep import coilbot_group
from coilbot.experiments.paper import CASES, study_case
from coilbot.sweep import shipped_spec
from coilbot.sweep.runner import run_sweep
from coilbot.sweep.spec import load_spec

CLI = coilbot_group()
SEEDS = [0, 1, 2]


def test_shipped_paper_spec_matches_the_study_on_the_4x4_cases(tmp_path):
    spec = load_spec(shipped_spec("paper_sarsa_seeds"), cli=CLI)
    # The 4x4 cases and three seeds of the shipped 5 x 20 trials keep this test to seconds.
    small = dataclasses.replace(spec, trials=tuple(t for t in spec.trials if t.params["board"] == 4
                                                   and t.seed in SEEDS))
    assert len(small.trials) == 6
    summary = run_sweep(small, tmp_path / "paper")
    assert summary.ok == 6
    with open(tmp_path / "paper" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for case in (c for c in CASES if c.n == 4):
        study, _ = study_case(case.title, case.mdp(), case.start(), SEEDS, readings=())
        st = study["learners"]["paper-sarsa"]
        mine = [r for r in rows if r["param.case"] == case.case]
        assert [int(r["seed"]) for r in mine] == SEEDS
        assert [int(r["metric.total_steps"]) for r in mine] == st["total_steps"]
        for key in ("optimal_from_start", "optimal_path", "reaches_goal"):
            assert np.mean([int(r[f"metric.{key}"]) for r in mine]) == st[f"{key}_500"]
        loss = np.median([float(r["metric.value_loss_start"]) for r in mine])
        assert loss == pytest.approx(st["value_loss_median_500"], abs=1e-9)
