"""Tests of the built-in demo, flown from a fresh checkout.

The demo runs, leaves its results (two flights), refuses to overwrite them, its summary is
physically sensible, and its crosswind leg, hover in ground effect and engine failure agree with
hand-computed physics.

"Fresh checkout" = the files git would put in a clone of the current working tree (tracked plus
untracked-but-not-ignored), copied to a temporary directory; so no .venv, no demo_output, no
caches. The existing venv's python runs it (`make demo` would build a new venv from PyPI); the
profile is flown at 60 kt (gentler accelerations, so the full phase lengths settle) and the rotor
coarsened (--set) to keep the test short.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["--duration-scale", "1.0", "--speed", "60",
        "--set", "azimuth_step=0.1745", "--set", "num_elements=10"]


def fresh_checkout(dest: Path) -> Path:
    try:
        files = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=ROOT, capture_output=True, check=True).stdout.decode().split("\0")
    except (OSError, subprocess.CalledProcessError):
        files = None
    if files is None:
        shutil.copytree(ROOT, dest,
                        ignore=shutil.ignore_patterns(".venv", "demo_output", "__pycache__",
                                                      ".git", ".pytest_cache", "build",
                                                      "install", "log"))
        return dest
    for f in filter(None, files):
        src = ROOT / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)
    return dest


def run_demo(clone: Path, *extra):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "rotor_dynamics.demo", "--output", "demo_output",
                           *ARGS, *extra],
                          cwd=clone, capture_output=True, text=True, env=env, timeout=900)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    clone = fresh_checkout(tmp_path_factory.mktemp("clone") / "rotor_dynamics")
    assert not (clone / ".venv").exists() and not (clone / "demo_output").exists()
    which = subprocess.run([sys.executable, "-c",
                            "import rotor_dynamics; print(rotor_dynamics.__file__)"],
                           cwd=clone, capture_output=True, text=True,
                           env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert Path(which.stdout.strip()).resolve().is_relative_to(clone.resolve()), which.stdout
    res = run_demo(clone)
    return clone, res


KEYS = ["V", "Vg", "wind", "vz", "z/R", "Omega%", "coning", "a1", "b1", "flapback", "lag",
        "thrust", "T/W", "torque", "power"]
KEYS_FREE = KEYS[:5] + ["Omega"] + KEYS[5:] + ["drive"]   # the engine failure's table


def parse_summary(text: str, table: int = 0) -> dict[str, list[dict[str, float]]]:
    """Rows of the `table`-th table of summary.txt (0: the main flight, 1: the engine failure)."""
    rows: dict[str, list[dict[str, float]]] = {}
    lines = text.splitlines()
    head = [i for i, line in enumerate(lines) if line.startswith("phase")][table]
    for line in lines[head + 2:]:
        parts = line.split()
        if len(parts) < 17:
            break
        vals = [float(x) for x in parts[2:]]
        row = dict(zip(KEYS if table == 0 else KEYS_FREE, vals))
        row["start"], row["end"] = (float(x) for x in parts[1].split("-"))
        rows.setdefault(parts[0], []).append(row)
    return rows


def read_csv(path: Path) -> tuple[dict[str, int], np.ndarray]:
    with open(path) as fh:
        head = fh.readline().strip().split(",")
    return {c: i for i, c in enumerate(head)}, np.loadtxt(path, delimiter=",", skiprows=1)


def test_demo_runs_from_a_fresh_checkout(demo):
    clone, res = demo
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    out = clone / "demo_output"
    for bag in ("uh60_flight", "uh60_autorotation"):
        assert (out / bag / "metadata.yaml").exists()
        assert any(p.suffix == ".db3" for p in (out / bag).iterdir())
    for name in ("uh60_rotor", "uh60_autorotation_rotor"):
        assert any(p.suffix == ".mcap" for p in (out / name).iterdir())
        assert (out / f"{name}.csv").read_text().startswith("stamp_ns,time,fx")
        assert (out / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert "/wind " in res.stdout                                      # the crosswind leg's topic
    assert (out / "summary.txt").read_text().strip() in res.stdout
    assert "NOT CONVERGED" not in res.stdout
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_demo_summary_is_physically_sensible(demo):
    clone, res = demo
    assert res.returncode == 0
    rows = parse_summary((clone / "demo_output" / "summary.txt").read_text())
    assert {"hover", "accelerate", "cruise", "crosswind", "pull-up", "turn", "approach",
            "hover-IGE"} <= set(rows)
    weight_kn = 16_000 * 4.4482216 / 1e3
    for name, entries in rows.items():
        for r in entries:
            assert r["coning"] > 0.5, (name, r)                       # coning positive, degrees
            assert r["torque"] > 0 and r["power"] > 0
            assert r["Omega%"] == 100.0                               # prescribed rotor speed
    for name in ("hover", "hover-IGE"):
        r = rows[name][0]
        assert r["thrust"] == pytest.approx(weight_kn, rel=0.10)      # thrust ≈ weight in hover
        # T/W: exactly so without the blades' weight
        assert r["T/W"] == pytest.approx(1.0, abs=0.03)
        assert abs(r["flapback"]) < 0.3 and abs(r["a1"]) < 0.3 and abs(r["b1"]) < 0.3
    cruise = rows["cruise"][0]
    hover = rows["hover"][0]
    assert cruise["V"] > 55
    assert cruise["flapback"] > hover["flapback"] + 1.0               # flapback grows with speed
    assert rows["accelerate"][0]["flapback"] > hover["flapback"] + 0.3
    assert cruise["power"] < hover["power"]                           # the power bucket
    assert rows["turn"][0]["thrust"] > cruise["thrust"]               # load factor in the turn
    assert cruise["coning"] < hover["coning"] + 0.5
    # the height profile: out of ground effect at altitude, the approach descends to z/R 0.7
    assert hover["z/R"] > 7.0 and rows["approach"][0]["vz"] < -0.5
    assert rows["hover-IGE"][0]["z/R"] == pytest.approx(0.70, abs=0.01)


def test_crosswind_leg_rotor_sees_the_airspeed(demo):
    """Check that the rotor sees the airspeed in the crosswind leg, as in still air.

    The crosswind leg: a steady 20 kt wind from the right (world frame, /wind), the aircraft
    crabbing into it on the cruise track at the cruise airspeed.

    Truth: the rotor sees the air-relative velocity, the same as in still air at that airspeed:
    the crosswind phase's shaft-relative flapping equals the cruise phase's (the still-air trim
    at the same airspeed, the same controls and attitude), to 0.03 deg (two summary decimals and
    the phases' windows; measured 0.00-0.01). The ground speed is the hand-computed
    sqrt(V^2 - W^2) (the crab cancels the cross-track wind), to 0.15 kt. The guard has teeth: the
    same bag evaluated without its wind (odometry ground speed only) puts the rotor in a sideslip
    of the crab angle asin(W/V) (19.5 deg at 60 kt), which turns the flapback vector a1+B1s by
    that angle: b1 moves by flapback sin(crab), hand-computed from the summary, within 25 % (the
    disc's response to a sideslip is not a pure rotation of the flapback: measured 0.68 against
    0.66 deg here, 0.79 against 0.71 in the 120 kt demo). A wind with the wrong sign doubles the
    sideslip.
    """
    clone, res = demo
    assert res.returncode == 0
    rows = parse_summary((clone / "demo_output" / "summary.txt").read_text())
    cruise, cross = rows["cruise"][0], rows["crosswind"][0]
    assert cross["wind"] == pytest.approx(20.0, abs=0.05) and cruise["wind"] == 0.0
    assert cross["V"] == cruise["V"] == pytest.approx(60.0, abs=0.05)
    assert cross["Vg"] == pytest.approx(math.sqrt(60.0**2 - 20.0**2), abs=0.15)
    for k in ("a1", "b1", "coning", "flapback"):
        assert cross[k] == pytest.approx(cruise[k], abs=0.03), k
    # the same bag without the wind: the rotor would fly in a sideslip
    from rotor_dynamics.config import load_parameters
    from rotor_dynamics.evaluate import evaluate_bags

    p = load_parameters(["uh60"], {"azimuth_step": 0.1745, "num_elements": 10,
                                   "ground_effect_model": "cheeseman_bennett"})
    out = clone / "no_wind"
    out.mkdir()
    s = evaluate_bags([clone / "demo_output" / "uh60_flight"], out / "rotor", p,
                      topics={"wind": "/no_such_topic"})
    col = {c: i for i, c in enumerate(s.columns)}
    t = s.table[:, col["time"]] - s.table[0, col["time"]]
    m = (t >= cross["start"]) & (t <= cross["end"])
    psi = s.table[m, col["rotor_azimuth"]][:, None] + 0.5 * math.pi * np.arange(4)[None, :]
    beta = np.stack([s.table[m, col[f"blade_{k}_flap"]] for k in range(1, 5)], axis=1)
    b1_no_wind = math.degrees(-2.0 * np.mean(beta * np.sin(psi)))
    crab = math.asin(20.0 / 60.0)
    assert abs(b1_no_wind - cross["b1"]) == pytest.approx(cross["flapback"] * math.sin(crab),
                                                          rel=0.25)


def test_approach_hover_in_ground_effect_needs_less_power(demo):
    """Check that the hover in ground effect at the end of the approach needs less power.

    The final hover at hub height z/R = 0.70 against the first hover (z/R 7.5), both trimmed
    to carry the weight (T/W 1.00), ground effect on in the evaluation (ground_height 0).

    Truth (Cheeseman-Bennett at equal thrust): the induced velocity falls by (R/4z)^2, so the
    power by about the induced power times that, P_i ~ T v_h with v_h = sqrt(T/(2 rho A))/B the
    momentum value on the tip-loss disc. That is rough: the real induced power is a few per cent
    above T v_h (non-uniform inflow) and the profile power moves a little with the lower blade
    angles, so the measured drop must be 0.85-1.25 of the estimate (measured 1.05). The mean
    inflow ratio from the CSV falls by the factor 1 - (R/4z)^2 itself, to 1 % (the two trims'
    thrusts agree to 0.5 %; measured 0.06 %). A ground effect applied at the c.g. height instead
    of the hub's (z/R 0.49) would double the drop; none at all leaves the power equal.
    """
    clone, res = demo
    assert res.returncode == 0
    rows = parse_summary((clone / "demo_output" / "summary.txt").read_text())
    oge, ige = rows["hover"][0], rows["hover-IGE"][0]
    assert ige["T/W"] == pytest.approx(oge["T/W"], abs=0.01)
    col, tab = read_csv(clone / "demo_output" / "uh60_rotor.csv")
    t = tab[:, col["time"]] - tab[0, col["time"]]

    def mean(name, ph):
        m = (t >= ph["start"]) & (t <= ph["end"])
        return float(np.mean(tab[m, col[name]]))

    R, rho, B = 8.178, 1.225, 0.97
    ge_oge, ge_ige = (1.0 / (4.0 * oge["z/R"])) ** 2, (1.0 / (4.0 * ige["z/R"])) ** 2
    lam_ratio = mean("lambda0", ige) / mean("lambda0", oge)
    assert lam_ratio == pytest.approx((1.0 - ge_ige) / (1.0 - ge_oge), rel=0.01)
    T = 16_000 * 4.4482216   # the aerodynamic thrust carries the whole weight
    v_h = math.sqrt(T / (2.0 * rho * math.pi * R**2)) / B
    drop = mean("power", oge) - mean("power", ige)
    expected = T * v_h * (ge_ige - ge_oge)
    assert drop > 0.05 * mean("power", oge)                           # visibly lower
    assert 0.85 < drop / expected < 1.25, (drop, expected)


def test_engine_failure_and_autorotation(demo):
    """Check the rotor's spin-down after the engine failure and the steady autorotation.

    The second flight: free rotor speed, drive torque = the cruise trim's torque until the
    failure, 0 after; collective held for 1 s, then the quasi-steady trims into the steady
    autorotative descent (the descent at which the trimmed torque is zero).

    Truths: (1) right after the cut the rotor spins down at Q0 / I_total: its angular momentum
    about the shaft, H = I_total Ω - Σ_k (I_ζ + e M_ζ cos ζ_k) dζ_k/dt (hand-derived for the
    UH-60's coincident hinges, ζ positive lagging; I_ζ = I_β = 2050.8 kg m², M_ζ = 385.7 kg m
    from GenHel; I_total = the drivetrain's 1400 kg m² plus N ∫ r² dm, integrated here exactly
    from the mass table), falls at dH/dt = -Q0, the air's torque, which equalled the drive torque
    before the cut. Ω alone rings with the ~21 rad/s drivetrain-lag mode the cut excites; H does
    not. Fitted over the first 0.3 s, -dH/dt / Q0 must lie in 0.85-1.02: the air's torque
    itself falls once the blades slow down (measured: 0.92 here at 60 kt and 0.90 in the 120 kt
    demo, while before the cut |dH/dt| < 0.2 % of Q0), and the cut takes one 20 ms controls
    sample. Leaving out the drivetrain inertia (13 % faster: 1.04-1.06), the blades' (8x),
    or a wrong torque sign fails it. (2) In the steady descent Ω returns to within 1.5 % of
    rotor_speed (the trim's zero-torque point at nominal Ω attracts it; the recovery time
    constant is 5-10 s) and the hub's torque and shaft power are ~0 (below 2 % of cruise) while
    the drive torque is 0.
    """
    clone, res = demo
    assert res.returncode == 0
    rows = parse_summary((clone / "demo_output" / "summary.txt").read_text(), table=1)
    assert list(rows) == ["start-up", "cruise", "failure", "entry", "recovery", "autorotation"]
    cruise, fail, auto = rows["cruise"][0], rows["failure"][0], rows["autorotation"][0]
    assert cruise["drive"] > 0 and fail["drive"] == 0.0 and auto["drive"] == 0.0
    assert cruise["Omega%"] == pytest.approx(100.0, abs=0.3)
    assert cruise["Omega"] == pytest.approx(27.0 * cruise["Omega%"] / 100.0, abs=0.01)
    assert auto["vz"] < -3.0
    col, tab = read_csv(clone / "demo_output" / "uh60_autorotation_rotor.csv")
    t = tab[:, col["time"]] - tab[0, col["time"]]
    om = tab[:, col["rotor_speed"]]
    # start-up, not cruise: the cruise row's mean holds the cut's first sample
    Q0 = rows["start-up"][0]["drive"] * 1e3
    r = np.array([0.381, 1.2, 1.4, 7.6, 7.8, 8.178])
    mu = np.array([39.11, 39.11, 10.891, 10.891, 22.714, 22.714])
    I_blade = 0.0
    for k in range(len(r) - 1):   # ∫ r² (a + b r) dr on each linear piece, exactly
        b = (mu[k + 1] - mu[k]) / (r[k + 1] - r[k])
        a = mu[k] - b * r[k]
        I_blade += a * (r[k + 1]**3 - r[k]**3) / 3.0 + b * (r[k + 1]**4 - r[k]**4) / 4.0
    I_total = 1400.0 + 4.0 * I_blade
    zeta = np.stack([tab[:, col[f"blade_{k}_lag"]] for k in range(1, 5)], axis=1)
    zeta_dot = np.gradient(zeta, t, axis=0)
    H = I_total * om - np.sum((2050.8 + 0.381 * 385.7 * np.cos(zeta)) * zeta_dot, axis=1)
    tc = fail["start"]
    w = (t >= tc + 0.02) & (t <= tc + 0.3)
    dH = np.polyfit(t[w], H[w], 1)[0]
    assert 0.85 < -dH / Q0 < 1.02, (dH, Q0)
    # Ω alone does ring: its straight-line fit leaves a residual many times H's
    res_om = om[w] - np.polyval(np.polyfit(t[w], om[w], 1), t[w])
    res_H = H[w] - np.polyval(np.polyfit(t[w], H[w], 1), t[w])
    assert np.std(res_om) * I_total > 5.0 * np.std(res_H)
    # the steady descent: Ω back to nominal, no torque through the hub
    end = t >= t[-1] - 5.0
    assert float(np.mean(om[end])) == pytest.approx(27.0, rel=0.015)
    assert float(np.min(om[t > tc])) < 0.97 * 27.0                   # it did droop
    assert abs(float(np.mean(tab[end, col["power"]]))) < 0.02 * cruise["power"] * 1e3
    assert abs(float(np.mean(tab[end, col["torque"]]))) < 0.02 * Q0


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
