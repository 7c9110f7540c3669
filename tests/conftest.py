"""Shared fixtures for the whole suite (the tests mirror ``src/coilbot``: tests/mdp, tests/planning, ...)."""

from pathlib import Path

import pytest

#: The repository root and the suite's data files (hand-written MDPs of the textbooks).
ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"


@pytest.fixture(autouse=True)
def no_periodic_progress(monkeypatch):
    """Commands print a progress line every few seconds off a terminal; on a slow machine a test's command
    may run long enough to print one, and tests that check stderr line for line would then depend on the
    machine's speed. The progress tests set their own interval."""
    monkeypatch.setenv("COILBOT_PROGRESS_INTERVAL", "3600")


@pytest.fixture
def repo_root() -> Path:
    """The repository root (README, firmware, docs)."""
    return ROOT


@pytest.fixture
def test_data() -> Path:
    """``tests/data``: small MDP files with known solutions."""
    return DATA
