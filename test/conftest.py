"""Session set-up for the test suite.

Paths and ROS environment, the required-dependency check (required_deps.py), the `selftest` marker
and the product / selftest counts printed at the end.
"""
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))
os.environ.setdefault("ROS_DOMAIN_ID", "87")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_PYTHON_CHECK_FIELDS", "1")

import pytest  # noqa: E402

import required_deps  # noqa: E402

# Test files that test only the oracles or the test harness, not the product: counted apart
# (marker `selftest`; `-m "not selftest"` runs the product's tests alone). Any file named
# test_oracle*.py is one too.
SELFTEST_FILES = {
    "test_oracle_lagrange.py": "the sympy Lagrange oracle on its own",
    "test_printed_equations.py": "the transcribed printed equations against the oracle",
    "test_no_silent_skips.py": "this conftest's dependency check and counts",
}


def pytest_configure(config):
    """Stop before collection when a required test dependency is missing (required_deps.py)."""
    config.addinivalue_line(
        "markers", "selftest: tests only the oracles or the test helpers (counted apart)")
    config.pluginmanager.register(_Ledger(), "rotor_dynamics_ledger")
    absent = required_deps.missing()
    if absent and not required_deps.allow_skips():
        raise pytest.UsageError(required_deps.message(absent))


def _is_selftest(item) -> bool:
    name = item.path.name
    return name in SELFTEST_FILES or name.startswith("test_oracle")


@pytest.hookimpl(tryfirst=True)   # before -m deselects on the marker
def pytest_collection_modifyitems(config, items):
    for item in items:
        if _is_selftest(item):
            item.add_marker(pytest.mark.selftest)


class _Ledger:
    """Counts the product's tests and the selftests, and fails a run that skipped silently."""

    def __init__(self):
        self.groups = None     # nodeid -> "product" | "selftest", of the selected tests
        self.outcomes = {}     # nodeid -> passed | failed | error | skipped
        self.optional = set()  # skipped for a documented optional dependency (allowed, listed)

    def pytest_collection_finish(self, session):
        self.groups = {i.nodeid: ("selftest" if _is_selftest(i) else "product")
                       for i in session.items}

    def pytest_runtest_logreport(self, report):
        if report.failed:
            self.outcomes[report.nodeid] = "failed" if report.when == "call" else "error"
        elif report.skipped:
            self.outcomes[report.nodeid] = "skipped"
            if required_deps.OPTIONAL_PREFIX in str(report.longrepr):
                self.optional.add(report.nodeid)
        elif report.when == "call":
            self.outcomes.setdefault(report.nodeid, "passed")

    def pytest_collectreport(self, report):
        if report.skipped:          # a module-level skip (pytest.skip(allow_module_level=True))
            self.outcomes[report.nodeid] = "skipped"

    def skipped(self):
        return sorted(n for n, o in self.outcomes.items() if o == "skipped"
                      and n not in self.optional)

    def pytest_sessionfinish(self, session, exitstatus):
        """Without ROTOR_DYNAMICS_ALLOW_SKIPS=1 a skipped test fails the run."""
        if self.skipped() and not required_deps.allow_skips() and session.exitstatus == 0:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def pytest_terminal_summary(self, terminalreporter):
        if self.groups is None:
            return

        def part(group, label):
            ids = [n for n, g in self.groups.items() if g == group]
            done = {}
            for n in ids:
                if n in self.outcomes:
                    done[self.outcomes[n]] = done.get(self.outcomes[n], 0) + 1
            tail = ", ".join(f"{v} {k}" for k, v in sorted(done.items()))
            noun = "test" if len(ids) == 1 else "tests"
            return f"{len(ids)} {noun} of {label}" + (f" ({tail})" if tail else "")

        terminalreporter.write_line(
            part("product", "the product") + ", "
            + part("selftest", "the oracles and test helpers") + " [marker selftest]")
        modules = [n for n, o in self.outcomes.items() if o == "skipped" and n not in self.groups]
        if modules:
            terminalreporter.write_line(f"skipped whole: {', '.join(sorted(modules))}")
        if self.optional:
            terminalreporter.write_line(f"{len(self.optional)} skipped for documented optional "
                                        "dependencies (allowed; -rs lists them)")
        if self.skipped() and not required_deps.allow_skips():
            terminalreporter.write_line(
                f"{len(self.skipped())} skipped without {required_deps.ALLOW_ENV}=1: the run "
                "fails (no silent skips; -rs lists the reasons)", red=True)
