"""What the test suite requires (README "Dependencies"), checked once per session by conftest.py.

Every entry is required: a missing one stops the session before collection with one line that
names it (so CI cannot pass with the kernel, jsbsim, colcon or the oracle missing). The one
escape hatch is ROTOR_DYNAMICS_ALLOW_SKIPS=1, for a developer without, say, jsbsim: the tests that
need a missing entry are then skipped, and `make test` (pytest -rs) lists every skip with its
reason. Without the hatch a skipped test fails the session (conftest.py `pytest_sessionfinish`).
"""
from __future__ import annotations

import functools
import importlib
import importlib.util
import os
import sys
from pathlib import Path

import pytest

ALLOW_ENV = "ROTOR_DYNAMICS_ALLOW_SKIPS"


def allow_skips() -> bool:
    """Tell whether the developer asked for skips instead of a stopped session."""
    return os.environ.get(ALLOW_ENV) == "1"


def _module(name: str):
    def check() -> None:
        importlib.import_module(name)
    return check


def _kernel() -> None:
    # kernel.py falls back to plain Python (AVAILABLE = False) when numba does not import
    from rotor_dynamics.core import kernel
    if not kernel.AVAILABLE:
        raise ImportError("rotor_dynamics.core.kernel.AVAILABLE is False (numba did not import)")


def _colcon() -> None:
    importlib.import_module("colcon_core")
    exe = Path(sys.executable).parent / "colcon"     # where test_colcon.py runs it from
    if not exe.exists():
        raise ImportError(f"{exe} does not exist")


def _oracle() -> None:
    if importlib.util.find_spec("oracles.lagrange") is None:
        raise ImportError("test/oracles/lagrange.py (the independent Lagrange oracle) is absent")


# name -> check (raises ImportError, with the reason, when the dependency is missing)
REQUIRED = {
    "numba kernel": _kernel,
    "jsbsim": _module("jsbsim"),
    "sympy": _module("sympy"),
    "oracle": _oracle,
    "scipy": _module("scipy"),
    "hypothesis": _module("hypothesis"),
    "rosbags": _module("rosbags"),
    "rclpy": _module("rclpy"),
    "matplotlib": _module("matplotlib"),
    "colcon": _colcon,
}


# Optional: documented in the README ("Dependencies") as absent from PyPI; the tests that need
# one skip with a reason starting OPTIONAL_PREFIX, which the session allows and lists (-rs).
OPTIONAL = {
    "launch_ros": "not installable from PyPI; a ROS 2 install (rosdep) provides it",
}
OPTIONAL_PREFIX = "optional dependency"


def skip_unless_optional(name: str):
    """Return a skipif marker for a test that needs the optional dependency `name` (OPTIONAL)."""
    absent = importlib.util.find_spec(name) is None
    return pytest.mark.skipif(absent, reason=f"{OPTIONAL_PREFIX} {name}: {OPTIONAL[name]}")


@functools.lru_cache(maxsize=None)
def missing() -> dict[str, str]:
    """Name -> one-line reason for every required dependency that is not usable."""
    out = {}
    for name, check in REQUIRED.items():
        try:
            check()
        except ImportError as exc:
            out[name] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return out


def message(absent: dict[str, str]) -> str:
    """Return the one line that stops the session."""
    what = "; ".join(f"{k} ({v})" for k, v in absent.items())
    return (f"required test dependencies missing: {what}. Required: {', '.join(REQUIRED)} "
            f"(README 'Dependencies'; pip install -r requirements-dev.txt). "
            f"{ALLOW_ENV}=1 skips the tests that need them instead, and -rs lists those skips.")


def _reason(names) -> str:
    absent = missing()
    return "; ".join(f"{n} missing ({absent[n]}), skipped under {ALLOW_ENV}=1"
                     for n in names if n in absent)


def skip_unless(*names: str) -> pytest.MarkDecorator:
    """Return a skipif mark for tests that need `names`.

    Without the hatch a missing dependency has already stopped the session, so the mark only ever
    skips under ROTOR_DYNAMICS_ALLOW_SKIPS=1.
    """
    return pytest.mark.skipif(bool(_reason(names)), reason=_reason(names) or "not skipped")


def require(name: str) -> None:
    """Inside a test or fixture: skip under the hatch, fail otherwise, when `name` is missing."""
    if name in missing():
        if allow_skips():
            pytest.skip(_reason([name]))
        pytest.fail(message({name: missing()[name]}), pytrace=False)


def module(name: str):
    """Import a required module at module level.

    The result is the module, or a module-level skip under the hatch, or (without it) the
    ImportError itself, which pytest reports as a collection error.
    """
    if name in missing() and allow_skips():
        pytest.skip(_reason([name]), allow_module_level=True)
    return importlib.import_module(name)
