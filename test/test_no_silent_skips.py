"""`make test` cannot pass with a required test dependency missing (conftest.py, required_deps.py).

Each check runs pytest in a subprocess in which one module cannot be imported (as if it were not
installed), collect-only on a small file so it stays fast. The truth is pytest's documented exit
status: 0 all good, 1 tests failed, 4 usage error (what `pytest.UsageError` in
`pytest_configure` gives), and the one-line reason.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import required_deps

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

# pytest with the named modules hidden: argv[1] is a comma-separated list, the rest is pytest's.
# A None in sys.modules makes every import of that name (and find_spec) fail, whichever finder
# would have found it: pytest's assertion-rewriting hook imports plugins past sys.meta_path.
RUNNER = r"""
import sys
for name in filter(None, sys.argv[1].split(",")):
    sys.modules[name] = None
import pytest
sys.exit(pytest.main(sys.argv[2:]))
"""

# required_deps.REQUIRED name -> the module whose absence makes it missing
HIDE = {"numba kernel": "numba", "jsbsim": "jsbsim", "sympy": "sympy",
        "oracle": "oracles.lagrange",
        "scipy": "scipy", "hypothesis": "hypothesis", "rosbags": "rosbags", "rclpy": "rclpy",
        "matplotlib": "matplotlib", "colcon": "colcon_core"}

# the pytest11 entry points of the required packages that have one
PLUGINS = {"colcon": "colcon_core_warnings_stderr", "hypothesis": "hypothesispytest"}


def run_pytest(hidden, *args, allow=False, cwd=ROOT):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(HERE)]))
    env.pop(required_deps.ALLOW_ENV, None)
    if allow:
        env[required_deps.ALLOW_ENV] = "1"
    return subprocess.run([sys.executable, "-c", RUNNER, ",".join(hidden), "-q", "-rs",
                           "-p", "no:cacheprovider", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=240)


def test_every_required_dependency_has_a_check_below():
    """Check that every required dependency has a check below.

    The parametrization below covers required_deps.REQUIRED exactly (a new entry needs a
    way to hide it here, or its check is unproven).
    """
    assert set(HIDE) == set(required_deps.REQUIRED)


def test_nothing_hidden_collects():
    """Check that nothing hidden collects.

    Positive control: the same command with nothing hidden exits 0, so the failures below
    come from the hidden module and not from the command.
    """
    res = run_pytest([], "--collect-only", "test/test_readme.py")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "2 tests of the product, 0 tests of the oracles and test helpers" in res.stdout


@pytest.mark.parametrize("name", sorted(HIDE))
def test_missing_required_dependency_stops_the_session(name):
    """Check that a missing required dependency stops the session.

    Hiding one required module: exit status 4 (usage error, nothing collected) and a message
    naming the dependency, the required list and the escape hatch.
    """
    # colcon-core and hypothesis also register a pytest plugin: uninstalled, that entry point is
    # gone too (and plain asserts keep pytest from marking the hidden package for rewriting)
    plugin = ["--assert=plain", "-p", f"no:{PLUGINS[name]}"] if name in PLUGINS else []
    res = run_pytest([HIDE[name]], *plugin, "--collect-only", "test/test_readme.py")
    assert res.returncode == pytest.ExitCode.USAGE_ERROR, res.stdout + res.stderr
    line = next(x for x in res.stderr.splitlines() if "required test dependencies missing" in x)
    assert f"missing: {name} (" in line and required_deps.ALLOW_ENV in line, line
    assert "collected" not in res.stdout


def test_hatch_turns_missing_kernel_and_jsbsim_into_listed_skips():
    """Check that the hatch turns a missing kernel and JSBSim into listed skips.

    Under ROTOR_DYNAMICS_ALLOW_SKIPS=1 with numba and jsbsim hidden, the kernel tests and the
    JSBSim module are skipped, not run on the plain-Python fallback, and -rs lists each skip
    with its reason; the run then passes (status 0), which is what the hatch is for.
    """
    res = run_pytest(["numba", "jsbsim"], "test/test_kernel.py", "test/test_jsbsim_compare.py",
                     allow=True)
    assert res.returncode == 0, res.stdout + res.stderr
    reasons = [x for x in res.stdout.splitlines() if x.startswith("SKIPPED")]
    assert any("numba kernel missing" in x for x in reasons), res.stdout
    assert any("jsbsim missing" in x for x in reasons), res.stdout
    assert "passed" not in res.stdout.splitlines()[-1], res.stdout


@pytest.mark.parametrize("allow", [False, True])
def test_any_skip_fails_the_run_without_the_hatch(tmp_path, allow):
    """Check that any skip fails the run without the hatch.

    A test that skips for any reason (here an explicit pytest.skip, as an unguarded
    importorskip would) makes the run fail with status 1 unless the hatch is set, and the
    summary says why.
    """
    (tmp_path / "test_one_skip.py").write_text(
        "import pytest\n\n\ndef test_skips():\n    pytest.skip('some reason')\n\n\n"
        "def test_passes():\n    assert True\n")
    res = run_pytest([], "-p", "conftest", str(tmp_path / "test_one_skip.py"), allow=allow,
                     cwd=tmp_path)
    want = 0 if allow else pytest.ExitCode.TESTS_FAILED
    assert res.returncode == want, res.stdout + res.stderr
    assert "SKIPPED" in res.stdout and "some reason" in res.stdout
    assert ("skipped without ROTOR_DYNAMICS_ALLOW_SKIPS=1" in res.stdout) is not allow, res.stdout
