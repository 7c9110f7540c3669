"""Shared fixtures for the whole suite (the tests mirror ``src/coilbot``: tests/mdp, tests/planning, ...)."""

import pytest


@pytest.fixture(autouse=True)
def no_periodic_progress(monkeypatch):
    """Commands print a progress line every few seconds off a terminal; on a slow machine a test's command
    may run long enough to print one, and tests that check stderr line for line would then depend on the
    machine's speed. The progress tests set their own interval."""
    monkeypatch.setenv("COILBOT_PROGRESS_INTERVAL", "3600")
