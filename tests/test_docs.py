"""The docs site builds with no warning (mkdocs --strict), and its API reference covers the solvers."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_mkdocs_builds_strict(tmp_path):
    pytest.importorskip("mkdocstrings", reason="the docs site needs the 'docs' extra (installed by make)")
    site = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT, capture_output=True, text=True, timeout=600, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    # the README is the home page, the MDP format page is its section, the walkthrough is included whole
    assert "A quick tour of the CLI" in (site / "index.html").read_text(encoding="utf-8")
    assert "--epsilon" in (site / "mdp-format" / "index.html").read_text(encoding="utf-8")
    assert "evaluate_checkpoint" in (site / "walkthrough" / "index.html").read_text(encoding="utf-8")
    # the API reference is generated from the docstrings, submodules included
    planning = (site / "api" / "planning" / "index.html").read_text(encoding="utf-8")
    assert 'id="coilbot.planning.iteration.value_iteration"' in planning
    assert "MDPtoolbox" in planning  # from value_iteration's module docstring
    # Sphinx roles are shown as code: ":class:`PlanningResult`" -> "PlanningResult" in <code>
    assert "returns a frozen <code>PlanningResult</code>" in planning and ":class:" not in planning
