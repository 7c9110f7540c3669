"""Bad-input suite: print how many cases were tried and passed, per command and per loader."""

from __future__ import annotations

import collections
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bad_input_cases, bad_input_fixtures

_RESULTS: dict[str, list[str]] = collections.defaultdict(list)


def pytest_runtest_logreport(report):
    setup_failed = report.when == "setup" and report.failed
    if "test_bad_input[" not in report.nodeid or report.when != "call" and not setup_failed:
        return
    import bad_input_cases

    k = int(report.nodeid.rsplit("-", 1)[1].rstrip("]"))
    _RESULTS[bad_input_cases.cases()[k][0]].append(report.outcome)


def pytest_terminal_summary(terminalreporter):
    if not _RESULTS:
        return
    by_command, by_loader = collections.Counter(), collections.Counter()
    passed_command, passed_loader = collections.Counter(), collections.Counter()
    for group, outcomes in _RESULTS.items():
        command, _, loader = group.partition(":")
        for outcome in outcomes:
            by_command[command] += 1
            passed_command[command] += outcome == "passed"
            if loader:
                by_loader[loader] += 1
                passed_loader[loader] += outcome == "passed"
    write = terminalreporter.write_line
    write("")
    write("bad-input cases tried / passed, per command:")
    for command in sorted(by_command):
        write(f"  {command:<12} {by_command[command]:>4} / {passed_command[command]:>4}")
    write(f"  {'total':<12} {sum(by_command.values()):>4} / {sum(passed_command.values()):>4}")
    write("of which through a loader:")
    for loader in sorted(by_loader):
        write(f"  {loader:<12} {by_loader[loader]:>4} / {passed_loader[loader]:>4}")
