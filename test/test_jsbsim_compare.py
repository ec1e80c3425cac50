"""External cross-check: rotor_dynamics against JSBSim's FGRotor on the AH-1S main rotor.

JSBSim (PyPI package `jsbsim`) ships the `ah1s` aircraft. The aircraft is copied to a temporary
directory and run in JSBSim's own "RPM-dictated" development mode (`<ExternalRPM> -1`, rotor speed
from `propulsion/engine/x-rpm-dict`, as the FGRotor header recommends and as ah1s'
steady_flight_data was produced); the rotor-control/afcs/trim systems are removed so that the
rotor controls (rad) can be written directly. With integration suspended the airframe is frozen
while FGRotor's inflow filter still converges, and a Newton trim on the six body accelerations
(unknowns θ0, B_IC, A_IC, tail collective, pitch, roll) gives level flight at μ = 0, 0.1, 0.2, 0.3.

Our model is then run as the same rotor (2 blades, R, c, a, twist, I_b -> same Lock number, no
cut-out, B = 1, hinge offset 1e-4 R, no blade weight, no drag) at JSBSim's Ω, hub velocity,
collective and cyclic (A1s = lateral-ctrl-rad, B1s = longitudinal-ctrl-rad) with JSBSim's induced
inflow ν prescribed. The total inflow through the disc is then identical by construction.

FGRotor (src/models/propulsion/FGRotor.cpp, /SH79/ NASA TP-1285 and Bailey NACA Rep. 716) uses,
with λ positive UP through the no-feathering plane (NFP), μ in the NFP, γ = ρ a c R⁴/I_b:
    C_T/σ = a/2 [(B³/3 + Bμ²/2 − 4μ³/(9π)) θ0 + (B⁴/4 + B²μ²/4) θ_tw + (B²/2 + μ²/4) λ]
    a0    = γ [(1/6 + 0.04μ³) λ + (1/8 + μ²/8) θ0 + (1/10 + μ²/12) θ_tw]
    a1    = μ (2λ + 8/3 (θ0 + 0.75 θ_tw)) / (1 − μ²/2)                  (NFP, p = q = 0)
    b1    = 4/3 μ a0 / (1 + μ²/2)                                        (NFP)
    a1s = a1 − B_IC,  b1s = b1 + A_IC  (shaft; exported as a1-rad, b1-rad)
The flapping expressions are the first-harmonic (Galerkin) solution of the linear flap equation
with ν_β = 1 (hinge offset ignored, no reverse flow); −4μ³θ0/(9π) and μ²λ/4 are Bailey's
reverse-flow corrections (lift sign flipped inside the reverse-flow circle); 0.04μ³λ is likewise a
truncated-series term. Tolerances below follow from these differences; docs/validation_jsbsim.md
has the table and the budget.
"""
from __future__ import annotations

import math
import os
import shutil

import numpy as np
import pytest

import required_deps
# a collection error if missing (skip: only under the hatch)
jsbsim = required_deps.module("jsbsim")

from rotor_dynamics.core.dynamics import Motion  # noqa: E402
from rotor_dynamics.core.rotor import Rotor, RotorInputs  # noqa: E402

FT, SLUG = 0.3048, 14.5939029
SLUG_FT3 = SLUG / FT**3           # slug/ft^3 -> kg/m^3
# ah1s_rotor.xml
R_FT, CHORD_FT, IB_SLUGFT2, A_LIFT, TWIST, NB = 22.0, 2.25, 1382.0, 6.0, -0.175, 2
SIGMA = NB * CHORD_FT / (math.pi * R_FT)
MUS = (0.0, 0.1, 0.2, 0.3)
E = "propulsion/engine/"
CTRL = (E + "collective-ctrl-rad", E + "longitudinal-ctrl-rad", E + "lateral-ctrl-rad",
        "propulsion/engine[1]/antitorque-ctrl-rad")
ACC = ("accelerations/udot-ft_sec2", "accelerations/vdot-ft_sec2", "accelerations/wdot-ft_sec2",
       "accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2", "accelerations/rdot-rad_sec2")


# ----------------------------------------------------------------------------------------------
# JSBSim side
# ----------------------------------------------------------------------------------------------
def make_fdm(workdir):
    root = jsbsim.get_default_root_dir()
    dst = os.path.join(str(workdir), "ah1s")
    shutil.copytree(os.path.join(root, "aircraft", "ah1s"), dst)
    rotor_xml = os.path.join(dst, "Engines", "ah1s_rotor.xml")
    with open(rotor_xml) as f:
        text = f.read()
    with open(rotor_xml, "w") as f:
        f.write(text.replace("</rotor>", "  <ExternalRPM> -1 </ExternalRPM>\n</rotor>"))
    ac_xml = os.path.join(dst, "ah1s.xml")
    with open(ac_xml) as f:
        text = f.read()
    for name in ("rotor_control", "afcs", "steady_flight_data", "trim_control"):
        text = text.replace(f'<system file="{name}"/>', "")
    with open(ac_xml, "w") as f:
        f.write(text)
    fdm = jsbsim.FGFDMExec(root)
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(workdir))
    assert fdm.load_model("ah1s")
    return fdm


def jsb_accelerations(fdm, V, x, frames=120):
    th0, B, A, ped, theta, phi = x
    fdm["ic/h-agl-ft"] = 1000.0
    fdm["ic/psi-true-rad"] = 0.0
    fdm["ic/theta-rad"] = theta
    fdm["ic/phi-rad"] = phi
    fdm["ic/vn-fps"], fdm["ic/ve-fps"], fdm["ic/vd-fps"] = V, 0.0, 0.0
    fdm["ic/p-rad_sec"] = fdm["ic/q-rad_sec"] = fdm["ic/r-rad_sec"] = 0.0
    fdm[E + "x-rpm-dict"] = 6600.0          # engine rpm; / gearratio 20.37 = 324 rotor rpm
    fdm.run_ic()
    fdm.suspend_integration()               # airframe frozen; FGRotor's inflow lag still runs
    fdm[E + "groundeffect-scale-norm"] = 0.0
    for k, v in zip(CTRL, (th0, B, A, ped)):
        fdm[k] = v
    for _ in range(frames):                 # 1 s = 11 inflow time constants (inflowlag 0.09 s)
        fdm.run()
    return np.array([fdm[k] for k in ACC])


def jsb_trim(fdm, V, x0):
    x = np.array(x0, float)
    scale = np.array([1 / 32.2] * 3 + [1.0] * 3)
    for _ in range(30):
        r = jsb_accelerations(fdm, V, x)
        if np.max(np.abs(r * scale)) < 1e-7:
            break
        J = np.empty((6, 6))
        for j in range(6):
            xp = x.copy()
            xp[j] += 1e-5
            J[:, j] = (jsb_accelerations(fdm, V, xp) - r) / 1e-5
        x = x + np.clip(np.linalg.solve(J, -r), -0.05, 0.05)
    r = jsb_accelerations(fdm, V, x)

    def g(k):
        return fdm[E + k]

    return dict(x=x, residual=r, theta0=x[0], B=x[1], A=x[2],
                mu=g("advance-ratio"), lam=g("inflow-ratio"), nu=g("induced-inflow-ratio"),
                CT=g("thrust-coefficient"), a0=g("a0-rad"), a1s=g("a1-rad"), b1s=g("b1-rad"),
                rpm=g("rotor-rpm"), rho=fdm["atmosphere/rho-slugs_ft3"],
                uvw=np.array([fdm["velocities/u-aero-fps"], fdm["velocities/v-aero-fps"],
                              fdm["velocities/w-aero-fps"]]),
                pqr=np.array([fdm["velocities/p-aero-rad_sec"], fdm["velocities/q-aero-rad_sec"],
                              fdm["velocities/r-aero-rad_sec"]]))


# ----------------------------------------------------------------------------------------------
# Our side
# ----------------------------------------------------------------------------------------------
def run_ours(j, airfoil_table="", revs=8):
    R, c = R_FT * FT, CHORD_FT * FT
    Ib = IB_SLUGFT2 * SLUG * FT**2
    e = 1e-4 * R
    Om = j["rpm"] * 2 * math.pi / 60
    # lag is undriven without drag and free for e -> 0: hold it stiff and damped
    nu_lag, zeta_lag = 3.0, 0.7
    p = dict(num_blades=NB, radius=R, chord=c, root_cutout=0.0, tip_loss_factor=1.0, twist=TWIST,
             hinge_offset=e, hinge_separation=0.0, blade_mass=3 * Ib / (R - e) ** 2,
             lag_spring=(nu_lag * Om) ** 2 * Ib, lag_damper=2 * zeta_lag * nu_lag * Om * Ib,
             air_density=j["rho"] * SLUG_FT3, lift_curve_slope=A_LIFT,
             drag_coefficients=[0.0, 0.0, 0.0], airfoil_table=airfoil_table, num_elements=20,
             inflow_model="prescribed", inflow_ratio=j["nu"], rotor_speed=Om,
             azimuth_step=math.radians(5.0))
    rot = Rotor(p)
    # FGRotor's shaft axes are the ah1s body axes (orient pitch 90 deg); trim has p = q = r = 0.
    u = RotorInputs(motion=Motion(velocity=j["uvw"] * FT), rotor_speed=Om, collective=j["theta0"],
                    lateral_cyclic=j["A"], longitudinal_cyclic=j["B"])
    y = rot.initial_state()
    dt = rot.time_step(Om)
    n = int(round(2 * math.pi / p["azimuth_step"]))
    psi, beta, thrust = [], [], []
    for k in range(revs * n):
        y = rot.step(y, k * dt, dt, lambda t: u)
        if k >= (revs - 1) * n:   # last revolution
            psi.append(y[4 * rot.N])
            beta.append(y[0])
            thrust.append(rot.hub_loads(y, u).thrust)
    psi, beta = np.array(psi), np.array(beta)
    ev = rot.evaluate(y, u)
    b1c, b1s = 2 * np.mean(beta * np.cos(psi)), 2 * np.mean(beta * np.sin(psi))
    return dict(a0=beta.mean(), a1s=-b1c, b1s=-b1s,
                CT=np.mean(thrust) / (p["air_density"] * math.pi * R**2 * (Om * R) ** 2),
                mu=ev.mu, lam_hp_down=ev.lam_free + y[4 * rot.N + 1])


def reverse_flow_table(path, bailey):
    """Linear lift (c_l = a sin α, no stall, no drag) over the whole circle.

    bailey=False: the reversed section lifts as if the flow were normal (classical closed forms);
    bailey=True: its lift changes sign (Bailey's reverse-flow treatment, used by FGRotor's C_T).
    """
    al = np.arange(-180.0, 180.01, 0.5)
    cl = A_LIFT * np.sin(np.radians(al))
    if bailey:
        cl = cl * np.sign(np.cos(np.radians(al)))
    with open(path, "w") as f:
        f.write("alpha_deg,cl,cd\n")
        for a, c_l in zip(al, cl):
            f.write(f"{a:g},{c_l:.12g},0\n")
    return str(path)


def fgrotor_formulas(j):
    """FGRotor's closed forms (see module docstring) evaluated from JSBSim's own μ, λ, θ0, ρ."""
    mu, lam, th0 = j["mu"], j["lam"], j["theta0"]
    gamma = j["rho"] * A_LIFT * CHORD_FT * R_FT**4 / IB_SLUGFT2
    ct = A_LIFT / 2 * ((1 / 3 + mu**2 / 2 - 4 * mu**3 / (9 * math.pi)) * th0
                       + (1 / 4 + mu**2 / 4) * TWIST + (1 / 2 + mu**2 / 4) * lam) * SIGMA
    a0 = gamma * ((1 / 6 + 0.04 * mu**3) * lam + (1 / 8 + mu**2 / 8) * th0
                  + (1 / 10 + mu**2 / 12) * TWIST)
    a1 = mu * (2 * lam + 8 / 3 * (th0 + 0.75 * TWIST)) / (1 - mu**2 / 2)
    b1 = 4 / 3 * mu * a0 / (1 + mu**2 / 2)
    bo = math.atan2(j["uvw"][1], j["uvw"][0])   # wind-axis rotation (sideslip in shaft axes)
    a1s = a1 * math.cos(bo) + b1 * math.sin(bo) - j["B"]
    b1s = b1 * math.cos(bo) - a1 * math.sin(bo) + j["A"]
    bailey = A_LIFT / 2 * SIGMA * (4 * mu**3 / (9 * math.pi) * th0 + mu**2 / 4 * abs(lam))
    return dict(CT=ct, a0=a0, a1s=a1s, b1s=b1s, bailey_terms=bailey, gamma=gamma)


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    work = tmp_path_factory.mktemp("jsbsim_ah1s")
    fdm = make_fdm(work)
    omr = 6600.0 / 20.37 / 60 * 2 * math.pi * R_FT
    x = [0.25, 0.0, 0.0, 0.14, 0.0, 0.0]
    out = {}
    for mu in MUS:
        j = jsb_trim(fdm, mu * omr, x)
        x = j["x"]
        out[mu] = dict(jsb=j, ours=run_ours(j), fg=fgrotor_formulas(j))
    return out


def nfp(a1s, b1s, j):
    """Convert shaft-relative flapping to flapping relative to the no-feathering plane.

    a1 = a1s + B1s, b1 = b1s − A1s.
    """
    return a1s + j["B"], b1s - j["A"]


# ----------------------------------------------------------------------------------------------
# Tests
# ----------------------------------------------------------------------------------------------
def test_jsbsim_trim_and_identical_operating_point(cases):
    for mu, c in cases.items():
        j, o = c["jsb"], c["ours"]
        assert (np.max(np.abs(j["residual"][:3])) < 1e-4
                and np.max(np.abs(j["residual"][3:])) < 1e-5), mu
        assert abs(j["rpm"] - 324.0) < 0.05 and np.max(np.abs(j["pqr"])) < 1e-12
        assert abs(j["mu"] - mu) < 2e-3
        assert abs(o["mu"] - j["mu"]) < 1e-6
        # Same total inflow: our hub-plane inflow (down) + μ-tilt of the NFP equals −λ_JSBSim (NFP,
        # up).
        omr = j["rpm"] * 2 * math.pi / 60 * R_FT
        lam_nfp_down = o["lam_hp_down"] + j["B"] * j["uvw"][0] / omr + j["A"] * j["uvw"][1] / omr
        assert abs(lam_nfp_down + j["lam"]) < 1e-9, (mu, lam_nfp_down, j["lam"])


def test_jsbsim_outputs_are_fgrotor_closed_forms(cases):
    """Pins the property names and sign conventions we read (a1-rad, b1-rad are shaft-relative)."""
    for mu, c in cases.items():
        j, f = c["jsb"], c["fg"]
        for k in ("CT", "a0"):
            assert j[k] == pytest.approx(f[k], rel=1e-6), (mu, k)
        for k in ("a1s", "b1s"):
            assert j[k] == pytest.approx(f[k], abs=1e-8), (mu, k)


def test_hover_coning_and_thrust(cases):
    # Hover: both models reduce to the same linear blade-element theory; ours keeps φ =
    # atan(u_P/u_T) and U = |u| exactly (0.3 % in a0, 0.6 % in C_T here) -> 1 % and 1.5 %.
    j, o = cases[0.0]["jsb"], cases[0.0]["ours"]
    assert o["a0"] == pytest.approx(j["a0"], rel=0.01)
    assert o["CT"] == pytest.approx(j["CT"], rel=0.015)
    # Shaft-relative flapping is the cyclic itself (a1s = −B1s, b1s = A1s) in both.
    assert abs(o["a1s"] - j["a1s"]) < 2e-4 and abs(o["b1s"] - j["b1s"]) < 2e-4


def test_forward_flight_coning(cases):
    # FGRotor's coning has only the 0.04 μ³ λ series term beyond linear theory (|Δa0| < 0.7 % at μ
    # = 0.3).
    for mu in MUS[1:]:
        j, o = cases[mu]["jsb"], cases[mu]["ours"]
        assert o["a0"] == pytest.approx(j["a0"], rel=0.015), mu


def test_forward_flight_cyclic_flapping(cases):
    """Check the forward flight cyclic flapping.

    a1, b1 relative to the NFP (well conditioned; the shaft-relative a1s, b1s are small differences
    of these and the cyclic, which is identical in both runs, so the same absolute bound applies).

    FGRotor keeps the first harmonic only and linear, reverse-flow-free aerodynamics. Higher
    harmonics of the linear equation alone move b1 by ≈ +7 % and a1 by +0.1 % at μ = 0.3 (docs);
    nonlinear and reverse-flow aerodynamics move them back part of the way. Budget: a1 1 % + μ²/4,
    b1 2 % + μ²/2.
    """
    a1_prev = {"jsb": 0.0, "ours": 0.0}
    b1_prev = dict(a1_prev)
    for mu in MUS[1:]:
        j, o = cases[mu]["jsb"], cases[mu]["ours"]
        a1j, b1j = nfp(j["a1s"], j["b1s"], j)
        a1o, b1o = nfp(o["a1s"], o["b1s"], j)
        tol_a1, tol_b1 = 0.01 + mu**2 / 4, 0.02 + mu**2 / 2
        assert a1o == pytest.approx(a1j, rel=tol_a1), (mu, a1o, a1j)
        assert b1o == pytest.approx(b1j, rel=tol_b1), (mu, b1o, b1j)
        assert abs(o["a1s"] - j["a1s"]) <= tol_a1 * abs(a1j) + 1e-9
        assert abs(o["b1s"] - j["b1s"]) <= tol_b1 * abs(b1j) + 1e-9
        # Trends: the disc blows back (a1 > 0) and tilts to the advancing side (b1 > 0), both
        # growing with μ.
        for name, a1, b1 in (("jsb", a1j, b1j), ("ours", a1o, b1o)):
            assert a1 > a1_prev[name] > -1e-12 and b1 > b1_prev[name] > -1e-12, (name, mu)
            a1_prev[name], b1_prev[name] = a1, b1


def test_forward_flight_thrust(cases):
    """Check the forward flight thrust.

    C_T differs by at most FGRotor's Bailey reverse-flow terms (σa/2 (4μ³θ0/9π + μ²|λ|/4)) plus
    1.5 % for the nonlinear section aerodynamics: our built-in airfoil lifts at a/2 (stalling at
    8°) in reverse flow, between 'no correction' and Bailey's full sign change, so C_T lies between
    the two.
    """
    for mu in MUS[1:]:
        j, o, f = cases[mu]["jsb"], cases[mu]["ours"], cases[mu]["fg"]
        assert abs(o["CT"] - j["CT"]) <= 0.015 * j["CT"] + f["bailey_terms"], mu
    j, o, f = cases[0.3]["jsb"], cases[0.3]["ours"], cases[0.3]["fg"]
    assert j["CT"] < o["CT"] < j["CT"] + f["bailey_terms"]


def test_reverse_flow_attribution(cases, tmp_path):
    """Check the reverse flow attribution.

    At μ = 0.3 replace the section model: with Bailey's reverse-flow lift our C_T comes within 2 %
    of FGRotor's; with reverse-flow-blind lift within 1 % of FGRotor's expression without the
    Bailey terms.
    """
    j, f = cases[0.3]["jsb"], cases[0.3]["fg"]
    bailey = run_ours(j, reverse_flow_table(tmp_path / "bailey.csv", True))
    blind = run_ours(j, reverse_flow_table(tmp_path / "blind.csv", False))
    assert bailey["CT"] == pytest.approx(j["CT"], rel=0.02)
    assert blind["CT"] == pytest.approx(j["CT"] + f["bailey_terms"], rel=0.01)
