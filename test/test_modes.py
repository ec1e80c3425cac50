"""rotor_dynamics.modes: rotor modes against closed forms, and the CLI contract.

Floquet against eigenanalysis and the nonlinear time domain, the linear model against the nonlinear
model.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rotor_dynamics.config import load_parameters
from rotor_dynamics.core import kernel as K
from rotor_dynamics.core.rotor import Rotor
from rotor_dynamics.core.trim import POUND, FlightCondition, hover_trim, trim
from rotor_dynamics.modes import analyze, coleman_transform, main, operating_point, state_space

DEG = math.pi / 180.0
OM = 27.0
W = 16_000 * POUND


def vacuum(sequence, N, **extra):
    """Return a uniform blade in vacuum, no gravity, Δe ≠ 0, springs on both hinges."""
    p = {
        'hinge_sequence': sequence,
        'num_blades': N,
        'air_density': 0.0,
        'gravity': 0.0,
        'hinge_offset': 0.4,
        'hinge_separation': 0.3,
        'flap_spring': 30_000.0,
        'lag_spring': 50_000.0,
        'flap_damper': 0.0,
        'lag_damper': 0.0,
        'rotor_speed': OM,
        'mass_radii': [],
        'mass_per_length': [],
        'twist_radii': [],
        'twist_angles': [],
    }
    p.update(extra)
    return load_parameters([], p)


def closed_form(p):
    """ν_β, ν_ζ and I_ζ from the blade's mass moments (derivation in docs/modes.md §2).

    The inner hinge is at e, the outer at e + Δe. The inner hinge's degree of freedom turns both
    segments (moments about e: M = M_in + m_out Δe + M_out, I = I_in + I_out + 2Δe M_out +
    Δe² m_out); the outer one turns the outer segment only (about e + Δe):
        ν_β² = 1 + e_β M/I + K_β/(I Ω²),   ν_ζ² = e_ζ M/I + K_ζ/(I Ω²).
    """
    b = Rotor(p).props
    e, de, o, i = b.e, b.de, b.outer, b.inner
    M_all = i.M + o.m * de + o.M
    I_all = i.I + o.I + 2 * de * o.M + de**2 * o.m
    Kb, Kz = p['flap_spring'], p['lag_spring']
    if p['hinge_sequence'] == 'LFP':  # lag inner, flap outer
        nb2 = 1 + (e + de) * o.M / o.I + Kb / (o.I * OM**2)
        nz2 = e * M_all / I_all + Kz / (I_all * OM**2)
        Iz = I_all
    else:  # flap inner, lag outer (FPL, FLP)
        nb2 = 1 + e * M_all / I_all + Kb / (I_all * OM**2)
        nz2 = (e + de) * o.M / o.I + Kz / (o.I * OM**2)
        Iz = o.I
    return math.sqrt(nb2), math.sqrt(nz2), Iz


@pytest.mark.parametrize('sequence,N', [('LFP', 4), ('FPL', 3), ('FLP', 2)])
def test_vacuum_frequencies_all_sequences(sequence, N):
    """Check the vacuum frequencies of all sequences.

    Truth: ν_β, ν_ζ of `closed_form` (Δe ≠ 0 generalization of REFERENCE-DATA §1.1-1.2), and
    the fixed-frame cyclic modes at (ν ± 1)Ω (§1.6). Every flap mode must sit at ν_β, every lag
    mode at ν_ζ in the rotating frame, to 1e-6 (the A matrix is exact to ~1e-9 and the
    constant-coefficient eigenvalues carry no integration error). Catches a wrong moment about
    the wrong hinge (e vs e + Δe, M_in omitted), a Coleman transform missing −T⁻¹Ṫ, or a
    progressive/regressive swap. N = 2 and 3 check the forms without differential or cyclic.
    """
    p = vacuum(sequence, N)
    nb, nz, _ = closed_form(p)
    res = analyze(operating_point(p), 'eigen' if N >= 3 else 'floquet')
    assert len(res.modes) == 2 * N
    for m in res.modes:
        nu = nb if m.dof == 'flap' else nz
        fr = m.frequency_rotating_hz * 2 * math.pi / OM
        ff = m.frequency_fixed_hz * 2 * math.pi / OM
        assert fr == pytest.approx(nu, rel=1e-6), (m.dof, m.form)
        want = {
            'collective': nu,
            'differential': nu,
            'progressive': nu + 1,
            'regressive': abs(nu - 1),
        }
        assert ff == pytest.approx(want[m.form], rel=1e-6, abs=1e-6), (m.dof, m.form)
        assert abs(m.damping_ratio) < 1e-6
    forms = sorted(m.form for m in res.modes if m.dof == 'flap')
    expect = {
        4: ['collective', 'differential', 'progressive', 'regressive'],
        3: ['collective', 'progressive', 'regressive'],
        2: ['collective', 'differential'],
    }
    assert forms == expect[N]


@pytest.mark.parametrize('sequence', ['LFP', 'FPL'])
def test_lag_damper_damping_ratio(sequence):
    """Check the lag damper damping ratio.

    Truth: ζ = C_ζ/(2 I_ζ ν_ζ Ω) (REFERENCE-DATA §1.2), I_ζ the moment about the lag hinge of
    everything it carries. A damper of 3 % critical: the damped frequency is ν√(1 − ζ²). 1e-5:
    the linear system is exact, the only error is the finite-difference one (~1e-9). Catches a
    damper applied with the wrong inertia or sign, and a damping ratio taken in the fixed frame.
    """
    p0 = vacuum(sequence, 4)
    _, nz, Iz = closed_form(p0)
    C = 0.03 * 2 * Iz * nz * OM
    p = vacuum(sequence, 4, lag_damper=C)
    res = analyze(operating_point(p))
    lag = [m for m in res.modes if m.dof == 'lag']
    assert len(lag) == 4
    for m in lag:
        assert m.damping_ratio == pytest.approx(0.03, rel=1e-5)
        assert m.frequency_rotating_hz * 2 * math.pi / OM == pytest.approx(
            nz * math.sqrt(1 - 0.03**2), rel=1e-6
        )


def clean_rotor(**extra):
    """Hinge-to-tip lift, no tip loss, no Mach, no drag, no gravity, prescribed zero inflow."""
    p = {
        'hinge_sequence': 'LFP',
        'num_blades': 4,
        'hinge_offset': 0.4,
        'hinge_separation': 0.0,
        'root_cutout': 0.4,
        'tip_loss_factor': 1.0,
        'speed_of_sound': 1e6,
        'drag_coefficients': [0.0, 0.0, 0.0],
        'gravity': 0.0,
        'inflow_model': 'prescribed',
        'inflow_ratio': 0.0,
        'twist': 0.0,
        'twist_radii': [],
        'twist_angles': [],
        'mass_radii': [],
        'mass_per_length': [],
        'flap_spring': 0.0,
        'lag_spring': 40_000.0,
        'lag_damper': 0.0,
        'rotor_speed': OM,
    }
    p.update(extra)
    return load_parameters([], p)


def test_hover_collective_flap_damping_offset_corrected():
    """Check the hover collective flap damping, offset-corrected.

    Truth: REFERENCE-DATA §1.3: ζ_β = C/(2ν_β), C = (γ/8)(1 − ē)³(1 + ē/3), γ = ρacR⁴/I_β (γ/16
    for ē = 0, ν = 1); exact for linear lift with lift from the hinge to the tip, no drag and zero
    inflow and coning (the truncation of §1.3 is then nil). 1e-4: the 20-point Gauss quadrature is
    exact for the cubic integrand; the built-in airfoil's lift is linear near α = 0. Catches a
    lost factor in the aerodynamic damping, a wrong moment arm (r instead of r − e), or the
    damping ratio computed from the wrong frequency.
    """
    p = clean_rotor()
    rot = Rotor(p)
    R, e = p['radius'], p['hinge_offset']
    eb = e / R
    gamma = p['air_density'] * p['lift_curve_slope'] * p['chord'] * R**4 / rot.props.outer.I
    nu = math.sqrt(1 + e * rot.props.outer.M / rot.props.outer.I)
    C = gamma / 8 * (1 - eb) ** 3 * (1 + eb / 3)
    res = analyze(operating_point(p, controls=(0.0, 0.0, 0.0)))
    flap = {m.form: m for m in res.modes if m.dof == 'flap'}
    assert flap['collective'].damping_ratio == pytest.approx(C / (2 * nu), rel=1e-4)
    assert flap['collective'].damping_ratio < gamma / 16  # the offset lowers it from γ/16
    # rotating-frame eigenvalue s/Ω = −C/2 ± i√(ν² − C²/4)
    s = flap['collective'].exponent_rotating / OM
    assert s.real == pytest.approx(-C / 2, rel=1e-4)
    assert s.imag == pytest.approx(math.sqrt(nu**2 - C**2 / 4), rel=1e-4)


def test_regressive_flap_in_forward_flight_keeps_gamma_over_16():
    """Check that the regressive flap mode in forward flight keeps γ/16.

    Truth: for uncoupled blades with u_T = x + μ sin ψ the flap damping coefficient is
    C(ψ) = (γ/8)(1 + (4/3)μ sin ψ) (ē = 0), whose mean does not depend on μ; by Liouville's formula
    the two Floquet exponents of a blade then sum to −mean C, so while they stay complex their
    real part is −γ/16 at every μ, and the frequency drops as μ² from its hover value (the
    classical result of Peters & Hohenemser, JAHS 1971, and Johnson, Helicopter Theory). Here ē
    is tiny, lag stiff, inflow zero: the regressive flap exponent must keep Re/Ω = −C/2 to 2e-3
    at μ = 0.1, 0.2 and its rotating frequency fall by a ratio ≈ 4 from μ = 0.1 to 0.2 (±25 %,
    the μ⁴ terms).
    Catches a Floquet exponent taken from the wrong root of the monodromy, or the wrong branch.
    """
    p = clean_rotor(hinge_offset=0.01, root_cutout=0.01, lag_spring=400_000.0, num_elements=30)
    rot = Rotor(p)
    R = p['radius']
    gamma = p['air_density'] * p['lift_curve_slope'] * p['chord'] * R**4 / rot.props.outer.I
    eb = p['hinge_offset'] / R
    C = gamma / 8 * (1 - eb) ** 3 * (1 + eb / 3)
    drops = []
    hover = analyze(operating_point(p, 0.0, controls=(0.0, 0.0, 0.0)), 'floquet')
    f0 = [m for m in hover.modes if m.dof == 'flap' and m.form == 'regressive'][
        0
    ].frequency_rotating_hz
    for mu in (0.1, 0.2):
        res = analyze(operating_point(p, mu * OM * R, controls=(0.0, 0.0, 0.0)))
        reg = [m for m in res.modes if m.dof == 'flap' and m.form == 'regressive']
        assert len(reg) == 1
        m = reg[0]
        assert m.eigenvalue.real / OM == pytest.approx(-C / 2, rel=2e-3)
        assert m.frequency_fixed_hz == pytest.approx(
            abs(m.frequency_rotating_hz - OM / (2 * math.pi)), rel=1e-9
        )
        drops.append(f0 - m.frequency_rotating_hz)
    assert drops[0] > 0
    assert drops[1] / drops[0] == pytest.approx(4.0, rel=0.25)


@pytest.fixture(scope='module')
def uh60_hover():
    # the built-in airfoil (a = 5.73, no Mach effects): the γ/16 bounds below are derived for
    # the linear-lift model; uh60.yaml's default SC1095 C81 table raises the effective slope
    p = load_parameters(['uh60'], {'num_elements': 12, 'airfoil_table': ''})
    return p, operating_point(p, 0.0, weight=W)


def test_hover_trim_matches_trim(uh60_hover):
    """Check that hover_trim matches trim.

    Truth: core.trim.trim (a time-domain periodic solution) for the same hover; hover_trim
    solves the equilibrium directly. Collective to 0.01°, coning to 0.005°, C_T to 0.1 %: trim's
    own tolerances. Catches a wrong thrust target (blades' weight) or a wrong attitude.
    """
    p, pt = uh60_hover
    ref = trim(p, FlightCondition(weight=W))
    h = pt.trim
    assert h.collective == pytest.approx(ref.collective, abs=0.01 * DEG)
    assert h.coning == pytest.approx(ref.coning, abs=0.005 * DEG)
    assert h.thrust_coefficient == pytest.approx(ref.thrust_coefficient, rel=1e-3)
    assert h.pitch == pytest.approx(ref.pitch, abs=0.05 * DEG)
    again = hover_trim(p, W, guess=h)
    assert again.collective == pytest.approx(h.collective, abs=1e-9)


def test_floquet_in_hover_equals_eigenanalysis(uh60_hover):
    """Check that Floquet in hover equals eigenanalysis.

    Truth: in hover the multiblade system is constant, so the Floquet exponents (monodromy of
    the RK4 tangent map, branch chosen by harmonic content) must equal the eigenvalues of the
    constant matrix. 2e-5 Ω: RK4 at 5° has a phase error ~(ωh)⁴/120 per step. Catches a wrong
    relabelling in the 1/N-revolution map, a wrong branch (off by whole revs), a dropped −T⁻¹Ṫ.
    """
    _, pt = uh60_hover
    eig = analyze(pt, 'eigen')
    flo = analyze(pt, 'floquet')
    assert eig.periodicity < 1e-7
    assert len(eig.modes) == len(flo.modes) == 2 * 4 + 3   # DESIGN §11: 2N blade + inflow states
    for a, b in zip(eig.modes, flo.modes):
        assert (a.dof, a.form) == (b.dof, b.form)
        assert abs(a.eigenvalue - b.eigenvalue) < 2e-5 * OM
        assert a.damping_ratio == pytest.approx(b.damping_ratio, abs=1e-4)
    # the hover collective flap damping of the real rotor against γ/16 with its corrections:
    # root cut-out x_c and tip loss B as limits (REFERENCE-DATA §1.3); inflow coupling lowers it
    flap = [m for m in eig.modes if m.dof == 'flap' and m.form == 'collective'][0]
    assert 0.34 < flap.damping_ratio < 0.39


def matrix_pencil(z, dt, order):
    """Poles s (1/s) of a sampled sum of damped exponentials (Hua & Sarkar 1990)."""
    L = len(z) // 2
    Y = np.array([z[i : i + L + 1] for i in range(len(z) - L)])
    U, S, Vh = np.linalg.svd(Y, full_matrices=False)
    V = Vh[:order].conj().T
    V1, V2 = V[:-1], V[1:]
    lam = np.linalg.eigvals(np.linalg.pinv(V1) @ V2)
    return np.log(lam) / dt


def test_impulse_response_reproduces_floquet_lag_mode():
    """Check that the impulse response reproduces the Floquet lag mode.

    Truth: the full nonlinear model integrated by the kernel (the simulation the node runs),
    released from the periodic orbit with a small cyclic lag rate at μ ≈ 0.15. The whirl
    ζ1c + iζ1s of the deviation from the orbit is a sum of damped exponentials; a matrix pencil
    extracts them. The lag progressive and regressive fixed-frame exponents of the Floquet
    analysis must be among them: frequency to 0.2 %, decay rate to 3 % (the pencil on 20
    revolutions with N/rev sidebands). Catches a Floquet frequency on the wrong branch, a
    damping from the wrong root, or a progressive/regressive mislabel.
    """
    p = load_parameters(['uh60'], {'num_elements': 10, 'inflow_model': 'uniform'})
    pt = operating_point(p, 0.15 * OM * p['radius'], weight=W, drag_area=2.3)
    res = analyze(pt)
    assert res.method == 'floquet'
    # DESIGN §11 count: 2N blade modes (the regressive flap, overdamped in the fixed frame at this
    # speed, counts once) plus the one uniform-inflow state
    assert len(res.modes) == 2 * 4 + 1
    assert sum(m.dof == 'flap' and m.form == 'regressive' for m in res.modes) == 1
    rot = Rotor(p)
    rot.hub_offset = pt.frame.polar(p['hub_position'])
    N = rot.N
    steps = res.periodic.steps_per_rev
    dt = res.periodic.dt
    revs = 20
    U = np.tile(pt.u_row, (3, 1))
    y_ref = res.periodic.y0.copy()
    y = y_ref.copy()
    y[3 * N : 4 * N] += 0.02 * np.cos(np.arange(N) * 2 * math.pi / N)  # cyclic lag rate, rad/s
    z = []
    for j in range(revs * steps):
        psi = y_ref[4 * N]
        d = y[N : 2 * N] - y_ref[N : 2 * N]
        psik = psi + 2 * math.pi * np.arange(N) / N
        z.append(2 / N * (d @ np.cos(psik)) + 2j / N * (d @ np.sin(psik)))
        y = K.integrate(rot._icfg, rot._cfg, rot._elem, *rot._table, y, dt, 1, U)
        y_ref = K.integrate(rot._icfg, rot._cfg, rot._elem, *rot._table, y_ref, dt, 1, U)
    poles = matrix_pencil(np.array(z[::2]), 2 * dt, 10)
    lag = {m.form: m.eigenvalue for m in res.modes if m.dof == 'lag'}
    for form in ('progressive', 'regressive'):
        s = lag[form]
        cand = min(poles, key=lambda q: min(abs(q - s), abs(q - s.conjugate())))
        cand = cand if abs(cand - s) < abs(cand - s.conjugate()) else cand.conjugate()
        assert cand.imag == pytest.approx(s.imag, rel=2e-3), form
        assert cand.real == pytest.approx(s.real, rel=0.03), form


def test_uh60_fan_plot_values_against_published(uh60_hover):
    """Check the UH-60 fan plot values against the published ones.

    Truth: the UH-60A articulated rotor's published first flap and lag frequencies at 100 % Ω,
    about 1.04/rev and 0.27/rev (GenHel-class data; REFERENCE-DATA §2.1 derives 1.035/rev from the
    GenHel M_β, I_β and ē, and 0.268/rev without and 0.292/rev with the elastomer spring K_ζ).
    In vacuum the model's natural frequencies must be these to 0.5 % (they are the same mass
    moments), flap within 1 % of 1.04 and lag within 10 % of 0.27 (the spring explains the
    difference, docs/modes.md). Catches a config or mass-table regression.
    """
    p = load_parameters(['uh60'], {'air_density': 0.0, 'gravity': 0.0})
    res = analyze(operating_point(p))
    fl = [m for m in res.modes if m.dof == 'flap' and m.form == 'collective'][0]
    lg = [m for m in res.modes if m.dof == 'lag' and m.form == 'collective'][0]
    nb = fl.frequency_rotating_hz * 2 * math.pi / OM
    nz = lg.frequency_rotating_hz * 2 * math.pi / OM
    assert nb == pytest.approx(1.035, rel=5e-3)
    assert nb == pytest.approx(1.04, rel=1e-2)
    assert nz == pytest.approx(0.292, rel=5e-3)
    assert nz == pytest.approx(0.27, rel=0.10)
    nz0 = analyze(
        operating_point(
            load_parameters(['uh60'], {'air_density': 0.0, 'gravity': 0.0, 'lag_spring': 0.0})
        )
    )
    lg0 = [m for m in nz0.modes if m.dof == 'lag' and m.form == 'collective'][0]
    assert lg0.frequency_rotating_hz * 2 * math.pi / OM == pytest.approx(0.268, rel=5e-3)


def test_state_space_step_matches_nonlinear_model(uh60_hover):
    """Check that a state-space step matches the nonlinear model.

    Truth: the nonlinear model (kernel RK4) from the trimmed hover with a 0.2° collective step
    and, separately, a 0.2° lateral cyclic step: the change of hub thrust and of the hub roll
    moment over 1.5 s. The exported (A, B, C, D), simulated by python-control, must follow it to
    3 % of the steady change (the nonlinearity of a 0.2° step is ~1 %). Catches a wrong sign or
    column of B, a C/D in the wrong frame, a Coleman transform of B or C missing.
    """
    import control   # requirements-dev.txt; a missing package must fail, not skip
    p, pt = uh60_hover
    ss = state_space(pt)
    sys_ = control.ss(ss['A'], ss['B'], ss['C'], ss['D'])
    rot = Rotor(p)
    rot.hub_offset = pt.frame.polar(p['hub_position'])
    y0 = operating_point(p, 0.0, weight=W).state
    N = rot.N
    dt = 2 * math.pi / (OM * 72)
    n = int(1.5 / dt)
    t = np.arange(n + 1) * dt
    for j, out in ((0, 2), (1, 3)):
        du = 0.2 * DEG
        u = pt.u_row.copy()
        u[(K.U_TH0, K.U_A1S)[j]] += du
        U = np.tile(u, (3, 1))
        y = y0.copy()
        ys = []
        for _ in range(n + 1):
            _, o, _ = rot.fast_evaluate(y, u)
            ys.append(
                np.concatenate(
                    [
                        pt.frame.force_out(o[K.O_F : K.O_F + 3]),
                        pt.frame.moment_out(o[K.O_M : K.O_M + 3]),
                    ]
                )
            )
            y = K.integrate(rot._icfg, rot._cfg, rot._elem, *rot._table, y, dt, 1, U)
        nl = np.array(ys)[:, out] - ss['y0'][out]
        _, lin = control.forced_response(
            sys_, t, np.outer([0, 0, 0], t * 0) + np.eye(3)[:, [j]] * du
        )
        lin = np.asarray(lin)[out]
        scale = np.max(np.abs(nl[len(nl) // 2 :]))
        assert scale > 0
        assert np.max(np.abs(lin - nl)) < 0.03 * scale, ('thrust', 'roll moment')[j]
    assert N == 4 and ss['A'].shape == (19, 19)
    assert list(ss['states'][:4]) == [
        'flap_collective',
        'flap_cos1',
        'flap_sin1',
        'flap_differential',
    ]


def test_coleman_transform_round_trip():
    """Check the Coleman transform round trip.

    Truth: q_k = L(ψ) q_mb and q̇_k = L q̇_mb + Ω L' q_mb for a multiblade motion written by hand
    (coning + a whirling tilt + differential), against the blade angles evaluated directly.
    """
    N, Om, psi = 4, 20.0, 0.7
    T, _ = coleman_transform(N, 0, psi, Om)
    q0, qc, qs, qd = 0.05, 0.02, -0.01, 0.003
    dq = np.array([0.1, -0.2, 0.3, 0.05])
    x_mb = np.concatenate([[q0, qc, qs, qd], np.zeros(4), dq, np.zeros(4)])
    x = T @ x_mb
    psik = psi + np.arange(N) * math.pi / 2
    beta = q0 + qc * np.cos(psik) + qs * np.sin(psik) + qd * (-1.0) ** np.arange(N)
    beta_d = (
        dq[0]
        + (dq[1] + Om * qs) * np.cos(psik)
        + (dq[2] - Om * qc) * np.sin(psik)
        + dq[3] * (-1.0) ** np.arange(N)
    )
    assert np.allclose(x[:N], beta, atol=1e-15)
    assert np.allclose(x[2 * N : 3 * N], beta_d, atol=1e-14)


def test_cli_json_contract_and_errors(tmp_path, capsys):
    """Check the CLI JSON contract and errors.

    The DESIGN §11 JSON: conditions with airspeed, rotor_speed, controls, modes with exactly the
    contract's fields; 2N blade modes; a fan-plot PNG; bad input gives one line and exit 1.
    """
    out = tmp_path / 'modes.json'
    png = tmp_path / 'fan.png'
    rc = main(
        [
            '--params',
            'uh60',
            '--set',
            'num_elements=8',
            '--set',
            'inflow_model=prescribed',
            '--rotor-speeds',
            '90%:100%:2',
            '-o',
            str(out),
            '--plot',
            str(png),
            '--quiet',
        ]
    )
    assert rc == 0
    doc = json.loads(out.read_text())
    conds = doc['conditions']
    assert [c['rotor_speed'] for c in conds] == pytest.approx([0.9 * OM, OM])
    for c in conds:
        assert set(c) == {'airspeed', 'rotor_speed', 'controls', 'modes'}
        assert set(c['controls']) == {'collective', 'lateral_cyclic', 'longitudinal_cyclic'}
        assert len(c['modes']) == 8
        for m in c['modes']:
            assert set(m) == {
                'dof',
                'form',
                'frequency_rotating_hz',
                'frequency_fixed_hz',
                'damping_ratio',
                'eigenvalue',
            }
            assert m['dof'] in ('flap', 'lag') and len(m['eigenvalue']) == 2
    assert png.stat().st_size > 10_000
    capsys.readouterr()
    for bad in (
        ['--rotor-speeds', '1:2'],
        ['--set', 'radius=-1'],
        ['--airspeed', '-3'],
        ['--params', str(tmp_path / 'missing.yaml')],
    ):
        assert main(bad + ['-o', str(tmp_path / 'x.json'), '--quiet']) == 1
        err = capsys.readouterr().err.strip()
        assert err.startswith('rotor-dynamics-modes: error:') and '\n' not in err


def test_trim_window_kernel_loads_equal_numpy_loads():
    """Check that the trim window's kernel loads equal the numpy loads.

    Truth: the numpy reference path of core.trim's averaging window (Rotor.step and
    Rotor.hub_loads, the equations the Lagrange oracle checks). The window's kernel path (used
    since the modes work made trim 20x faster) must give the same mean loads and flapping to
    1e-9 relative over one revolution in forward flight. Catches a sign or component slip in
    taking thrust, torque and aerodynamic force from the kernel outputs.
    """
    from rotor_dynamics.core import trim as T

    p = load_parameters(['uh60'], {'num_elements': 8, 'azimuth_step': 10 * DEG})
    fc = FlightCondition(speed=40.0, weight=W)
    model = T._Model(p)
    fs = T.flight_state(fc, 0.0, 0.0)
    u = model.inputs((0.3, 0.01, 0.04), fs)
    y0 = model.rotor.equilibrium_state(u)
    _, fast = model.window(y0.copy(), u, 1)
    model.rotor.use_kernel = False
    _, ref = model.window(y0.copy(), u, 1)
    for key in ('force', 'moment', 'aero_force', 'thrust', 'torque', 'coning', 'a1', 'b1'):
        a, b = np.asarray(fast[key]), np.asarray(ref[key])
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.max(np.abs(b))), key


def test_clockwise_rotor_mirrors_modes_and_control_gains():
    """Check that a clockwise rotor mirrors the modes and control gains.

    Truth: DESIGN §3: a cw rotor is the mirror image of the ccw one, with the controls keeping
    their aircraft meaning and the hub loads in the aircraft-fixed frame. So its modes are the
    same, and the steady-state gain of the hub roll moment to lateral cyclic, −C A⁻¹ B + D, is the
    same, while the yaw moment (the rotor torque) reverses with the sense of rotation (1e-6).
    Catches a lateral-cyclic column of B/D without the mirror sign, or loads left in the mirrored
    computational frame.
    """
    base = {'num_elements': 8, 'inflow_model': 'uniform'}
    res, gains = {}, {}
    for sense in ('ccw', 'cw'):
        p = load_parameters(['uh60'], {**base, 'rotation_direction': sense})
        pt = operating_point(p, 0.0, weight=W)
        res[sense] = analyze(pt)
        ss = state_space(pt)
        gains[sense] = -ss['C'] @ np.linalg.solve(ss['A'], ss['B']) + ss['D']
        assert ss['y0'][5] * (1 if sense == 'ccw' else -1) < 0    # drag torque on the hub
    for a, b in zip(res['ccw'].modes, res['cw'].modes):
        assert (a.dof, a.form) == (b.dof, b.form)
        assert abs(a.eigenvalue - b.eigenvalue) < 1e-6 * OM
    g, h = gains['ccw'], gains['cw']
    assert abs(g[3, 1]) > 1e4                                    # roll moment per rad of A1s
    assert h[3, 1] == pytest.approx(g[3, 1], rel=1e-6)
    assert h[2, 0] == pytest.approx(g[2, 0], rel=1e-6)           # thrust per rad of collective
    assert h[5, 0] == pytest.approx(-g[5, 0], rel=1e-6)          # torque per rad of collective
