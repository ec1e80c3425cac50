"""The built-in demo from a fresh checkout: runs, leaves its four results, refuses to overwrite
them, and its summary is physically sensible.

"Fresh checkout" = the files git would put in a clone of the current working tree (tracked plus
untracked-but-not-ignored), copied to a temporary directory; so no .venv, no demo_output, no
caches. The existing venv's python runs it (`make demo` would build a new venv from PyPI); the
profile is shortened (--duration-scale) and the rotor coarsened (--set) to keep the test short.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["--duration-scale", "0.4", "--speed", "60", "--set", "azimuth_step=0.1745", "--set", "num_elements=10"]


def fresh_checkout(dest: Path) -> Path:
    try:
        files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                               capture_output=True, check=True).stdout.decode().split("\0")
    except (OSError, subprocess.CalledProcessError):
        files = None
    if files is None:
        shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns(".venv", "demo_output", "__pycache__", ".git",
                                                                  ".pytest_cache", "build", "install", "log"))
        return dest
    for f in filter(None, files):
        src = ROOT / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)
    return dest


def run_demo(clone: Path, *extra):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "rotor_dynamics.demo", "--output", "demo_output", *ARGS, *extra],
                          cwd=clone, capture_output=True, text=True, env=env, timeout=900)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    clone = fresh_checkout(tmp_path_factory.mktemp("clone") / "rotor_dynamics")
    assert not (clone / ".venv").exists() and not (clone / "demo_output").exists()
    which = subprocess.run([sys.executable, "-c", "import rotor_dynamics; print(rotor_dynamics.__file__)"], cwd=clone,
                           capture_output=True, text=True, env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert Path(which.stdout.strip()).resolve().is_relative_to(clone.resolve()), which.stdout
    res = run_demo(clone)
    return clone, res


def parse_summary(text: str) -> dict[str, list[dict[str, float]]]:
    rows: dict[str, list[dict[str, float]]] = {}
    lines = text.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("phase"))
    for line in lines[head + 2:]:
        parts = line.split()
        if len(parts) < 12:
            continue
        name = parts[0]
        vals = [float(x) for x in parts[2:]]
        keys = ["V", "coning", "a1", "b1", "flapback", "lag", "thrust", "T/W", "torque", "power"]
        rows.setdefault(name, []).append(dict(zip(keys, vals)))
    return rows


def test_demo_runs_from_a_fresh_checkout(demo):
    clone, res = demo
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    out = clone / "demo_output"
    assert (out / "uh60_flight" / "metadata.yaml").exists()
    assert any(p.suffix == ".db3" for p in (out / "uh60_flight").iterdir())
    assert any(p.suffix == ".mcap" for p in (out / "uh60_rotor").iterdir())
    assert (out / "uh60_rotor.csv").read_text().startswith("stamp_ns,time,fx")
    assert (out / "uh60_rotor.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "summary.txt").read_text().strip() in res.stdout
    assert "NOT CONVERGED" not in res.stdout
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_demo_summary_is_physically_sensible(demo):
    clone, res = demo
    assert res.returncode == 0
    rows = parse_summary((clone / "demo_output" / "summary.txt").read_text())
    assert {"hover", "accelerate", "cruise", "pull-up", "turn", "decelerate"} <= set(rows)
    weight_kn = 16_000 * 4.4482216 / 1e3
    for name, entries in rows.items():
        for r in entries:
            assert r["coning"] > 0.5, (name, r)                       # coning positive, degrees
            assert r["torque"] > 0 and r["power"] > 0
    for r in rows["hover"]:
        assert r["thrust"] == pytest.approx(weight_kn, rel=0.10)      # thrust ≈ weight in hover
        assert r["T/W"] == pytest.approx(1.0, abs=0.03)               # exactly so without the blades' weight
        assert abs(r["flapback"]) < 0.3 and abs(r["a1"]) < 0.3 and abs(r["b1"]) < 0.3
    cruise = rows["cruise"][0]
    hover = rows["hover"][0]
    assert cruise["V"] > 55
    assert cruise["flapback"] > hover["flapback"] + 1.0               # flapback grows with speed
    assert rows["accelerate"][0]["flapback"] > hover["flapback"] + 0.3
    assert cruise["power"] < hover["power"]                           # the power bucket
    assert rows["turn"][0]["thrust"] > cruise["thrust"]               # load factor in the turn
    assert cruise["coning"] < hover["coning"] + 0.5


def test_demo_refuses_to_overwrite(demo):
    clone, res = demo
    assert res.returncode == 0
    out = clone / "demo_output"
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    again = run_demo(clone)
    assert again.returncode == 1
    assert "already holds demo results" in again.stderr and "--force" in again.stderr
    assert "Traceback" not in again.stderr
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before


def test_makefile_demo_target_runs_the_console_script():
    text = (ROOT / "Makefile").read_text()
    block = text[text.index("\ndemo:"):].split("\n\n")[0]
    assert "rotor-dynamics-demo --output demo_output" in block
    setup = (ROOT / "setup.py").read_text()
    assert "rotor-dynamics-demo = rotor_dynamics.demo:main" in setup
