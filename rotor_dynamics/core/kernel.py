"""Compiled right-hand side: the same equations as `dynamics`/`rotor.evaluate`, fused per blade.

The numpy implementation (`Rotor.evaluate`, `assemble`, `chain`) is the reference: it is what the
sympy Lagrange oracle and the printed equations test, and it keeps the structure of the seed
visible. Its cost is Python and numpy call overhead (~1 ms per call whatever the size), so the
hot loop runs this numba translation instead: one pass per blade over the joint chain of
`kinematics.CHAINS`, the segment integrals of `dynamics`, and the element aerodynamics, with
3-vectors as tuples, written as named stages that mirror the numpy functions (see the comment
before `free_stream`, and docs/equations.md, "Kernel stages"). `test_kernel.py` holds the two to
1e-12 relative.

Input vector layout (`U_*`), one row per instant, all in hub-body axes of a ccw rotor:
v(3) a(3) ω(3) ω̇(3) g(3) Ω Ω̇ θ0 A1s B1s (θ̇0, Ȧ1s, Ḃ1s) (θ̈0, Ä1s, B̈1s) wind(3) (R/4z)².
"""
from __future__ import annotations

import math

import numpy as np

try:  # numba is an install requirement, but the package still works (slowly) without it
    import numba

    # The right-hand side may reassociate sums, fuse multiply-adds and multiply by reciprocals
    # (round-off only: 1e-12 of the numpy reference, test_kernel); NaN and infinity keep their
    # IEEE meaning (no "nnan"/"ninf": the state checks and the oddity pass rely on them). 11-14 %
    # of the kernel (docs/performance.md, "Kernel flags").
    _FAST = {"contract", "reassoc", "arcp"}
    _njit = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=_FAST)
    # the stages of `evaluate`, inlined into it by numba (docs/performance.md, "Kernel stages")
    _stage = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always",
                        fastmath=_FAST)
    # IEEE-exact, for code held bit for bit to a numpy rule (interp_rows, test_pipeline)
    _exact = numba.njit(cache=True, nogil=True, error_model="numpy")
    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False

    def _njit(f):
        return f

    _stage = _exact = _njit

(U_V, U_A, U_W, U_WD, U_G, U_OM, U_OMD, U_TH0, U_A1S, U_B1S, U_RATES, U_ACCS, U_WIND) = (
    0, 3, 6, 9, 12, 15, 16, 17, 18, 19, 20, 23, 26)
U_QDRIVE = 29   # drive torque, N·m (free rotor speed only)
U_GE = 30   # (R/4z)² of the Cheeseman-Bennett ground effect (inflow.ground_effect_strength)
NU = 31
# scalar configuration
(C_E, C_DE, C_MO, C_SO, C_IO, C_MI, C_SI, C_II, C_KB, C_KZ, C_CB, C_CZ, C_K1, C_K2, C_VPO, C_R,
 C_CHORD, C_RHO, C_SOUND, C_LIFT, C_D0, C_D1, C_D2, C_LX, C_LY, C_LZ, C_STALL, C_RSTALL, C_BLEND,
 C_TIPB2, C_MACH_ON, C_MACH_INV_WIDTH, C_MACH_LIMIT, C_MACH_CRIT, C_TAB_A0, C_TAB_INV_DA, C_TAB_M0,
 C_TAB_INV_DM) = range(38)
# hinge restraints (dynamics.HingeRestraints): spring references, stop angles (±inf: none), stop
# stiffness, points of the lag damper table (0: linear C_ζ), whose rates then moments follow at
# cfg[NC:NC + 2 n]
(C_BREF, C_ZREF, C_BMIN, C_BMAX, C_ZMIN, C_ZMAX, C_KSTOP, C_NDAMP) = range(38, 46)
C_IDRIVE = 46   # drivetrain inertia (free rotor speed)
NC = 47
# icfg: sequence, N, airfoil kind, inflow model, elements, free rotor speed (1) or prescribed (0)
SEQ_CODES = {"LFP": 0, "FPL": 1, "FLP": 2}
INFLOW_CODES = {"prescribed": 0, "uniform": 1, "pitt_peters": 2}
# outputs of one evaluation
(O_F, O_M, O_FA, O_MA) = (0, 3, 6, 9)
O_CT, O_CS, O_CC, O_MU, O_LF = 12, 13, 14, 15, 16
NO = 17
# rows of the element table (Rotor._kernel_arrays): r, ρ (from the inner hinge), Δr, lifting
# fraction, twist, its sine and cosine, r/R, ½ ρ_air c Δr
E_R, E_RHO, E_WIDTH, E_LIFTING, E_TWIST, E_SIN_TWIST, E_COS_TWIST, E_XR, E_QW = range(9)
NE = 9
PAD = 8   # element columns padded to a multiple of this (8 doubles: one AVX-512 register)
W_UT, W_UP, W_ALPHA, W_D1, W_L1 = range(5)  # rows of evaluate's scratch, per element
NW = 5


@_njit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_njit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_njit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@_njit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@_njit
def _scale(k, a):
    return (k * a[0], k * a[1], k * a[2])


@_njit
def _axpy(a, k, b):  # a + k b
    return (a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2])


@_njit
def _seg(m, S, I, X0, X1, Y0, Y1):  # noqa: E741 - the seed's I, the segment's second moment
    return m * _dot(X0, Y0) + S * (_dot(X0, Y1) + _dot(X1, Y0)) + I * _dot(X1, Y1)


@_njit
def _rotate(X, Y, Z, k, ang):
    c, s = math.cos(ang), math.sin(ang)
    if k == 0:
        return X, _axpy(_scale(c, Y), s, Z), _axpy(_scale(-s, Y), c, Z)
    if k == 1:
        return _axpy(_scale(-s, Z), c, X), Y, _axpy(_scale(c, Z), s, X)
    return _axpy(_scale(c, X), s, Y), _axpy(_scale(-s, X), c, Y), Z


@_njit
def _revolute(X, Y, Z, wb, wdb, a, k, qd, ang):
    """Advance the chain over one hinge (kinematics.chain, 'R' step) with no imposed acceleration.

    The axis a turns with its parent, so ω̇ gains ω × (q̇ a); then the frame turns by ang about its
    axis k.
    """
    rate = _scale(qd, a)
    wdb = _add(wdb, _cross(wb, rate))
    wb = _add(wb, rate)
    X, Y, Z = _rotate(X, Y, Z, k, ang)
    return X, Y, Z, wb, wdb


# arctan: the rational approximation of Cephes atan.c (S. L. Moshier, Cephes Math Library 2.8),
# x + x³ P(x²)/Q(x²) on [0, 0.66] (peak relative error 2.6e-18), after reduction by
# atan x = π/4 + atan((x − 1)/(x + 1)) and atan x = π/2 − atan(1/x).
_ATAN_P = (-8.750608600031904122785e-01, -1.615753718733365076637e+01,
           -7.500855792314704667340e+01, -1.228866684490136173410e+02,
           -6.485021904942025371773e+01)
_ATAN_Q = (2.485846490142306297962e+01, 1.650270098316988542046e+02,
           4.328810604912902668951e+02, 4.853903996359136964868e+02,
           1.945506571482613964425e+02)
_TAN_3PI_8 = 2.41421356237309504880
_PI_2_LOW = 6.123233995736765886130e-17   # π/2 − fl(π/2)


@_njit
def _atan(x):
    """Return arctan x to about an ulp of math.atan (test_kernel), without libm or branches.

    No libm call and no branches (selects only), so that a loop calling it vectorizes. NaN in, NaN
    out.
    """
    t = abs(x)
    big = t > _TAN_3PI_8
    mid = t > 0.66
    num = -1.0 if big else (t - 1.0 if mid else t)
    den = t if big else (t + 1.0 if mid else 1.0)
    z = num / den
    base = 0.5 * math.pi if big else (0.25 * math.pi if mid else 0.0)
    low = _PI_2_LOW if big else (0.5 * _PI_2_LOW if mid else 0.0)
    P, Q = _ATAN_P, _ATAN_Q
    zz = z * z
    p = (((P[0] * zz + P[1]) * zz + P[2]) * zz + P[3]) * zz + P[4]
    q = ((((zz + Q[0]) * zz + Q[1]) * zz + Q[2]) * zz + Q[3]) * zz + Q[4]
    r = base + ((z * (zz * p / q) + z) + low)
    return r if x >= 0.0 else -r


@_exact
def _bisect(a, x, right):
    """Return np.searchsorted(a, x, "right" if right else "left") for a sorted a.

    x is not NaN (for NaN the callers' results are NaN either way). Hand-written: numba's
    searchsorted costs seconds of compile time at every cold start.
    """
    lo, hi = 0, a.size
    while lo < hi:
        mid = (lo + hi) // 2
        if (a[mid] <= x) if right else (a[mid] < x):
            lo = mid + 1
        else:
            hi = mid
    return lo


@_njit
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@_njit
def _weight(x, limit, width):
    """airfoil._attached_weight: 1 up to limit, quintic smoothstep down to 0 over `width`."""
    # clamped, no branch: 1 − 0 = 1 and 1 − 1 = 0 exactly
    t = min(max((abs(x) - limit) / width, 0.0), 1.0)
    return 1.0 - t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


@_njit
def _mach_factors(cfg, mach):
    """airfoil.mach_factors: (lift-slope factor, drag rise Δc_d) at this Mach number; no branch.

    Off (Rotor._kernel_arrays sets C_MACH_ON = C_MACH_CRIT = inf) it is exactly (1, 0).
    """
    t = min(max((mach - cfg[C_MACH_ON]) * cfg[C_MACH_INV_WIDTH], 0.0), 1.0)
    m = min(mach, cfg[C_MACH_LIMIT]) * (t * t * t * (10.0 + t * (-15.0 + 6.0 * t)))
    x = max(min(mach, 1.0) - cfg[C_MACH_CRIT], 0.0)
    x2 = x * x
    return 1.0 / math.sqrt(1.0 - m * m), 20.0 * (x2 * x2)


@_njit
def _builtin(cfg, al, sa, ca, factor, drag_rise):
    """airfoil.BuiltinAirfoil (c_l, c_d) at α = al in [−π, π), with the Mach factors.

    sa, ca = sin α, cos α; the Mach factors are those of `_mach_factors`; no branch, so that the
    element pass calling it vectorizes.
    """
    ar = al + math.pi if al < 0.0 else al - math.pi
    w0 = _weight(al, cfg[C_STALL], cfg[C_BLEND])
    wr = _weight(ar, cfg[C_RSTALL], cfg[C_BLEND])
    wf = 1.0 - w0 - wr
    a = cfg[C_LIFT] * factor
    d0, d1, d2 = cfg[C_D0], cfg[C_D1], cfg[C_D2]
    cl = w0 * a * al + wr * (0.5 * a) * ar + wf * (2.0 * sa * ca)
    cd = (w0 * (d0 + d1 * al + d2 * al * al) + wr * (d0 - d1 * ar + d2 * ar * ar)
          + wf * (d0 + 2.0 * sa * sa))
    return cl, cd + drag_rise


@_njit
def _cell(t, x, x0, inv_step):
    """Return the table cell of x, min(max(searchsorted(t, x, 'left') − 1, 0), t.size − 2).

    On a uniform grid (inv_step > 0, TableAirfoil.alpha_step/mach_step) by division and one
    correction for rounding, else by bisection.
    """
    last = t.size - 2
    if inv_step > 0.0:
        i = min(max(int((x - x0) * inv_step), 0), last)
        if i > 0 and t[i] >= x:
            i -= 1
        elif i < last and t[i + 1] < x:
            i += 1
        return i
    return min(max(_bisect(t, x, False) - 1, 0), last)


@_njit
def _table(cfg, t_alpha, t_mach, t_cl, t_cd, al, mach):
    """airfoil.TableAirfoil: bilinear at α = al in [−π, π) and Mach, clamped in Mach."""
    ia = _cell(t_alpha, al, cfg[C_TAB_A0], cfg[C_TAB_INV_DA])
    ta = (al - t_alpha[ia]) / (t_alpha[ia + 1] - t_alpha[ia])
    nm = t_mach.size
    if nm == 1:
        k0, k1, tm = 0, 0, 0.0
    else:
        m = min(max(mach, t_mach[0]), t_mach[nm - 1])
        k0 = _cell(t_mach, m, cfg[C_TAB_M0], cfg[C_TAB_INV_DM])
        k1 = k0 + 1
        tm = (m - t_mach[k0]) / (t_mach[k1] - t_mach[k0])
    lo = t_cl[k0, ia] * (1 - ta) + t_cl[k0, ia + 1] * ta
    hi = t_cl[k1, ia] * (1 - ta) + t_cl[k1, ia + 1] * ta
    cl = lo * (1 - tm) + hi * tm
    lo = t_cd[k0, ia] * (1 - ta) + t_cd[k0, ia + 1] * ta
    hi = t_cd[k1, ia] * (1 - ta) + t_cd[k1, ia + 1] * ta
    return cl, lo * (1 - tm) + hi * tm


@_njit
def _airfoil(cfg, kind, t_alpha, t_mach, t_cl, t_cd, alpha, mach, sf, cf, st, ct):
    """Return (c_l, c_d) at α = φ + θ.

    Given sin/cos of φ (sf, cf) and of θ (st, ct) for the flat plate.
    """
    if kind == 0:
        al = alpha if -math.pi <= alpha < math.pi else _wrap(alpha)
        factor, drag_rise = _mach_factors(cfg, mach)
        return _builtin(cfg, al, sf * ct + cf * st, cf * ct - sf * st, factor, drag_rise)
    return _table(cfg, t_alpha, t_mach, t_cl, t_cd, _wrap(alpha), mach)


# ---- stages of the right-hand side ------------------------------------------------------------
# `evaluate` is a sequence of named stages, each the compiled twin of a function of the numpy
# reference path (docs/equations.md, "Kernel stages"). New physics goes in as a stage (or into the
# one stage it belongs to), not as branches in `evaluate`. Stages take and return scalars and
# tuples of scalars only, and numba inlines them (`_stage`, inline="always"): then they cost
# nothing. An array argument costs an atomic NRT incref/decref pair per call that LLVM's refcount
# pruning does not remove (inlined or not), so the element passes, which need the element,
# scratch and table arrays, stay written out in `evaluate` (docs/performance.md, "Kernel stages").


@_stage
def free_stream(vcg, w, lhub, wind, OmR):
    """Return (μ, λ_f): the hub centre's velocity relative to the air, in units of ΩR.

    The velocity is v_o + ω × r_H − wind (Rotor.evaluate's v_hub; eqs. 5-7 at the hub centre).
    """
    vh = _sub(_add(vcg, _cross(w, lhub)), wind)
    return math.hypot(vh[0], vh[1]) / OmR, -vh[2] / OmR


@_stage
def pitch_schedule(th0, A, B, rates, accs, Om, Omd, c, s, beta, zeta, bd, zd, K1, K2):
    """Return (θ, θ̇, θ̈_c) of one blade at cos ψ_k = c, sin ψ_k = s.

    Root pitch (C16 / eq. 55), its rate (C17) and the control part of θ̈ (Rotor.pitch).
    rates = (θ̇0, Ȧ1s, Ḃ1s), accs = (θ̈0, Ä1s, B̈1s).
    """
    dt0, dA, dB = rates
    ddt0, ddA, ddB = accs
    th = th0 - A * c - B * s - K1 * beta - K2 * zeta
    thd = dt0 - (dA + B * Om) * c - (dB - A * Om) * s - K1 * bd - K2 * zd
    thddc = (ddt0 - (ddA + 2 * dB * Om + B * Omd - A * Om * Om) * c
             - (ddB - 2 * dA * Om - A * Omd - B * Om * Om) * s)
    return th, thd, thddc


@_stage
def joint_chain(seq, e, de, c, s, Om, Omd, beta, zeta, bd, zd, th, thd, thddc, vpo, K1, K2):
    """Run one blade's joint chain (kinematics.chain over kinematics.CHAINS).

    Positions eqs. 1-2, 8-14, 19, velocities eqs. 5-7, 15-18, 20, frames B1-B9. Returns the
    outboard body's axes X, Y, Z (u_T and u_P directions, eqs. 54, C11), its ω and bias ω̇
    (relative to the hub-body frame), origin o, its velocity and bias acceleration, span u; the Δe
    segment's origin, velocity, acceleration, span, ω, ω̇ and Jacobian J1 (its J0 is 0); and the
    outboard body's total Jacobians Ĉ = (Cb0, Cb1, Cz0, Cz1), ∂r/∂q = C0 + ρ C1, with the F-P-L
    pitch link's −K ∂r/∂θ (dynamics.assemble, `coupled`).
    """
    zero = (0.0, 0.0, 0.0)
    X = (s, c, 0.0)
    Y = (-c, s, 0.0)
    Z = (0.0, 0.0, 1.0)
    wb = (0.0, 0.0, -Om)
    wdb = (0.0, 0.0, -Omd)
    arm = _scale(e, Y)
    o = arm
    v = _cross(wb, arm)
    acc = _add(_cross(wdb, arm), _cross(wb, v))
    # first rotation (ζ for LFP, β otherwise), its axis a1 at o1 = o
    if seq == 0:
        a1 = Z
        r1 = zd
        ang1 = zeta
        k1 = 2
    else:
        a1 = _scale(-1.0, X)
        r1 = bd
        ang1 = -beta
        k1 = 0
    X, Y, Z, wb, wdb = _revolute(X, Y, Z, wb, wdb, a1, k1, r1, ang1)
    o1 = o
    # Δe segment body
    in_o, in_v, in_acc, in_u, in_w, in_wd = o, v, acc, Y, wb, wdb
    in_J1 = _cross(a1, Y)  # J0 = a1 × (o − o1) = 0
    arm = _scale(de, Y)
    wa = _cross(wb, arm)
    o = _add(o, arm)
    v = _add(v, wa)
    acc = _add(acc, _add(_cross(wdb, arm), _cross(wb, wa)))
    at = zero
    ot = zero
    if seq == 1:  # F-P-L: pitch bearing θ − θ_vpo about y, at the lag hinge (C16)
        at = Y
        ot = o
        rate = _scale(thd, at)
        wdb = _add(wdb, _add(_scale(thddc, at), _cross(wb, rate)))
        wb = _add(wb, rate)
        X, Y, Z = _rotate(X, Y, Z, 1, th - vpo)
    if seq == 0:
        a2 = _scale(-1.0, X)
        r2 = bd
        ang2 = -beta
        k2 = 0
    else:
        a2 = Z
        r2 = zd
        ang2 = zeta
        k2 = 2
    X, Y, Z, wb, wdb = _revolute(X, Y, Z, wb, wdb, a2, k2, r2, ang2)
    u_ = Y
    # Jacobians of the outboard body, ∂r/∂q = J0 + ρ J1
    J0_1 = _cross(a1, _sub(o, o1))
    J1_1 = _cross(a1, u_)
    J1_2 = _cross(a2, u_)          # J0_2 = 0: the outer joint sits at o
    if seq == 0:
        Jb0, Jb1, Jz0, Jz1 = zero, J1_2, J0_1, J1_1
    else:
        Jb0, Jb1, Jz0, Jz1 = J0_1, J1_1, zero, J1_2
    Cb0, Cb1, Cz0, Cz1 = Jb0, Jb1, Jz0, Jz1
    if seq == 1:
        Jt0 = _cross(at, _sub(o, ot))
        Jt1 = _cross(at, u_)
        Cb0, Cb1 = _axpy(Jb0, -K1, Jt0), _axpy(Jb1, -K1, Jt1)
        Cz0, Cz1 = _axpy(Jz0, -K2, Jt0), _axpy(Jz1, -K2, Jt1)
    return (X, Y, Z, wb, wdb, o, v, acc, u_, in_o, in_v, in_acc, in_u, in_w, in_wd, in_J1,
            Cb0, Cb1, Cz0, Cz1)


@_stage
def inertial_acceleration(amg, w, wd, arm, vel, acc, span, wb, wdb):
    """Return (B0, B1): a body's bias (q̈ = 0) inertial acceleration minus gravity.

    a − g = B0 + ρ B1, of a body whose origin is at `arm` from the c.g.
    (dynamics.inertial_acceleration; eq. 5 differentiated, a_o of eq. 28; gravity, eqs. 41-47, is
    the −g in amg = a_o − g):
    a_P = a_o + ω̇ × (r_H + r) + ω × (ω × (r_H + r)) + 2 ω × ∂r/∂t + ∂²r/∂t².
    """
    wu = _cross(wb, span)
    B0 = _add(_add(_add(amg, _cross(wd, arm)),
                   _add(_cross(w, _cross(w, arm)), _scale(2.0, _cross(w, vel)))), acc)
    B1 = _add(_add(_add(_cross(wd, span), _cross(w, _cross(w, span))), _scale(2.0, _cross(w, wu))),
              _add(_cross(wdb, span), _cross(wb, wu)))
    return B0, B1


@_stage
def assemble(seq, mo, So, Io, Si, Ii, Cb0, Cb1, Cz0, Cz1, B0, B1, in_J1, I0, I1):
    """Return (m00, m01, m11, r_β, r_ζ): one blade's mass matrix and right-hand side.

    The symmetric mass matrix and right-hand side of the d'Alembert form of Lagrange's equations
    (25a-b), without restraints and aerodynamics: the inertia of eqs. 26-27 + A2 (L-F-P), 29-30 +
    A4 (F-P-L, rows and columns on the total Jacobians Ĉ of the pitch link) and 31-32 + A4 (F-L-P),
    and the gravity forces 43-47, C3, C12-C13 through a − g (dynamics.assemble). The Δe segment
    moves with the inner hinge only (appendix A).
    """
    # rows and columns both use the total Jacobians Ĉ (F-P-L pitch link, dynamics.assemble)
    m00 = _seg(mo, So, Io, Cb0, Cb1, Cb0, Cb1)
    m01 = _seg(mo, So, Io, Cb0, Cb1, Cz0, Cz1)
    m11 = _seg(mo, So, Io, Cz0, Cz1, Cz0, Cz1)
    rb = -_seg(mo, So, Io, Cb0, Cb1, B0, B1)
    rz = -_seg(mo, So, Io, Cz0, Cz1, B0, B1)
    inner = Ii * _dot(in_J1, in_J1)  # the Δe segment's J0 is zero
    if seq == 0:
        rz -= Si * _dot(in_J1, I0) + Ii * _dot(in_J1, I1)
        m11 += inner
    else:
        rb -= Si * _dot(in_J1, I0) + Ii * _dot(in_J1, I1)
        m00 += inner
    return m00, m01, m11, rb, rz


@_stage
def hinge_restraints(restraints, stops, stop_angles, ks, beta, zeta, bd, zd, lag_damping):
    """Return (Q_β, Q_ζ) of the hinge springs, dampers and stops (eq. 56a-d).

    With spring references: −K (q − q_ref) − C q̇ and the one-sided stop springs
    (HingeRestraints.moments); restraints = (K_β, K_ζ, C_β, β_ref, ζ_ref); lag_damping is the lag
    damper's moment, C_ζ ζ̇ or the table's (lag_damper_moment); `stops` is True when any of
    stop_angles = (β_min, β_max, ζ_min, ζ_max) is finite.
    """
    Kb, Kz, Cb, bref, zref = restraints
    qb = -(Kb * (beta - bref) + Cb * bd)
    qz = -(Kz * (zeta - zref) + lag_damping)
    if stops:
        bmin, bmax, zmin, zmax = stop_angles
        qb = qb - ks * (min(beta - bmin, 0.0) + max(beta - bmax, 0.0))
        qz = qz - ks * (min(zeta - zmin, 0.0) + max(zeta - zmax, 0.0))
    return qb, qz


@_njit
def lag_damper_moment(cfg, nd, zd):
    """Return the lag damper's moment sign(ζ̇) M(|ζ̇|) from its table (dynamics.lag_damper_moment).

    The table is at cfg[NC:NC + 2 nd]: piecewise linear from (0, 0), the last segment extended.
    """
    a = abs(zd)
    k = 0
    while k < nd - 2 and cfg[NC + k + 1] <= a:
        k += 1
    x0, x1 = cfg[NC + k], cfg[NC + k + 1]
    m0, m1 = cfg[NC + nd + k], cfg[NC + nd + k + 1]
    mom = m0 + (m1 - m0) / (x1 - x0) * (a - x0)
    return mom if zd > 0.0 else (-mom if zd < 0.0 else 0.0)


@_stage
def blade_air_velocity(v, vcg, w, lhub, o, wind, wb, u_, X, Z):
    """Return (T0, T1, P0, P1), the blade's velocity relative to the air, affine in ρ.

    u_T = T0 + ρ T1 and u_P = P0 + ρ P1 of the blade relative to the air, before the induced
    velocity (eqs. 5-7, 15-18, 20 projected as eqs. 54, C11: Rotor.evaluate's `vel − wind` on the
    last body's x and z axes). Everything along the blade is affine in ρ.
    """
    base = _sub(_add(_add(v, vcg), _cross(w, _add(lhub, o))), wind)
    slope = _add(_cross(wb, u_), _cross(w, u_))
    return _dot(base, X), _dot(slope, X), _dot(base, Z), _dot(slope, Z)


@_stage
def generalized_force(X, Z, Cb0, Cb1, Cz0, Cz1, sD1, sL1, sD1r, sL1r):
    """Return (Q_β, Q_ζ) of the blade's element forces F = −D1 X − L1 Z at r = o + ρu.

    The forces are projected on the total Jacobians Ĉ (dynamics.generalized_force with
    coupled_out; eqs. 39b-c → 52-53, C9-C10, C14-C15).
    """
    xb0, xb1, zb0, zb1 = _dot(X, Cb0), _dot(X, Cb1), _dot(Z, Cb0), _dot(Z, Cb1)
    xz0, xz1, zz0, zz1 = _dot(X, Cz0), _dot(X, Cz1), _dot(Z, Cz0), _dot(Z, Cz1)
    return (0.0 - (xb0 * sD1 + xb1 * sD1r + zb0 * sL1 + zb1 * sL1r),
            0.0 - (xz0 * sD1 + xz1 * sD1r + zz0 * sL1 + zz1 * sL1r))


@_stage
def blade_aero_load(X, Z, o, u_, sD1, sL1, sD1r, sL1r):
    """Return the blade's aerodynamic force Σ F and moment Σ (o + ρu) × F about the hub centre.

    (f, m) as Rotor.hub_loads' aero_force, aero_moment (eqs. 48, 50-51).
    """
    fk = (-sD1 * X[0] - sL1 * Z[0], -sD1 * X[1] - sL1 * Z[1], -sD1 * X[2] - sL1 * Z[2])
    fr = (-sD1r * X[0] - sL1r * Z[0], -sD1r * X[1] - sL1r * Z[1], -sD1r * X[2] - sL1r * Z[2])
    return fk, _add(_cross(o, fk), _cross(u_, fr))   # Σ (o + ρu) × f


@_stage
def solve2(m00, m01, m10, m11, rb, rz):
    """(β̈, ζ̈) of one blade's 2×2 system by Cramer's rule (dynamics.solve2)."""
    det = m00 * m11 - m01 * m10
    return (m11 * rb - m01 * rz) / det, (m00 * rz - m10 * rb) / det


@_stage
def blade_hub_loads(seq, mo, So, Io, mi, Si, Ii, B0, B1, I0, I1, Cb0, Cb1, Cz0, Cz1, in_J1,
                    bdd, zdd, o, u_, in_o, in_u, fk, mk):
    """Return (F, M): one blade's load on the hub about its centre (Rotor.hub_loads).

    Newton-Euler: F = f_aero − ∫(a − g) dm, M = m_aero − ∫ r × (a − g) dm over both segments, with
    a − g = bias + Σ Ĉ q̈ at the solved β̈, ζ̈.
    """
    X0 = _axpy(_axpy(B0, bdd, Cb0), zdd, Cz0)
    X1 = _axpy(_axpy(B1, bdd, Cb1), zdd, Cz1)
    qin = zdd if seq == 0 else bdd
    Y0 = I0
    Y1 = _axpy(I1, qin, in_J1)
    fk = _sub(fk, _add(_add(_scale(mo, X0), _scale(So, X1)), _add(_scale(mi, Y0), _scale(Si, Y1))))
    mo_ = _add(_add(_scale(mo, _cross(o, X0)),
                    _scale(So, _add(_cross(o, X1), _cross(u_, X0)))),
               _scale(Io, _cross(u_, X1)))
    mi_ = _add(_add(_scale(mi, _cross(in_o, Y0)),
                    _scale(Si, _add(_cross(in_o, Y1), _cross(in_u, Y0)))),
               _scale(Ii, _cross(in_u, Y1)))
    return fk, _sub(mk, _add(mo_, mi_))


@_stage
def ground_factor(ge, lam0, mu):
    """Cheeseman-Bennett k_G = 1 − (R/4z)² / (1 + (μ/λ0)²), ge = (R/4z)² (inflow.ground_factor)."""
    if ge == 0.0:
        return 1.0
    l2 = lam0 * lam0
    den = l2 + mu * mu
    return 1.0 - ge * (l2 / den if den > 0.0 else 1.0)


@_stage
def inflow_rates(model, lam0, lam1, lam2, CT, Cs, Cc, mu, lam_free, Om, tip=1.0, ge=0.0):
    """Return (λ̇0, λ̇s, λ̇c) of the inflow model; zeros for prescribed inflow.

    As inflow.inflow_rates: uniform dynamic momentum and Pitt-Peters, M λ' + V L⁻¹ λ = forcing, in
    rotor time, on the effective disc of radius tip·R, with the Cheeseman-Bennett ground factor
    for ge = (R/4z)² > 0.
    """
    if model == 0:
        return 0.0, 0.0, 0.0
    kg = ground_factor(ge, lam0, mu)
    w0, w1, w2 = lam0 / kg, tip * lam1, tip * lam2   # the wake's own states (inflow.inflow_rates)
    min_flow = 1e-4
    lt = w0 + lam_free
    vt = max(math.hypot(mu, lt), min_flow)
    vm = max((mu * mu + lt * (lt + w0)) / vt, min_flow)
    m0 = 8.0 / (3.0 * math.pi)
    if model == 1:
        return Om * (kg * (CT - 2.0 * vt * w0) / (tip * m0)), 0.0, 0.0
    chi = math.atan2(mu, abs(lt))   # wake skew from the normal on the wake's side, also for λ < 0
    X = math.tan(0.5 * chi)
    k = 15.0 * math.pi / 64.0 * X
    a, b, d = 0.5, 2.0 * (1.0 + X * X), 2.0 * (1.0 - X * X)
    det = a * d + k * k           # L = [[a, 0, −k], [0, b, 0], [k, 0, d]] (inflow.gain_matrix)
    x0 = (d * w0 + k * w2) / det
    x2 = (a * w2 - k * w0) / det
    x1 = w1 / b
    m1 = 16.0 / (45.0 * math.pi)
    t3 = tip * tip * tip
    return (Om * (kg * (CT - vt * x0) / (tip * m0)), Om * ((Cs / t3 - vm * x1) / (tip * tip * m1)),
            Om * ((Cc / t3 - vm * x2) / (tip * tip * m1)))


_inflow_rates = inflow_rates   # the name test_inflow_dynamics.py uses


@_njit
def evaluate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u, dy, out, pitch, want_loads, work):
    """Evaluate the right-hand side, at prescribed or free rotor speed.

    dy/dt into `dy`; hub loads and coefficients into `out`; (θ, θ̇) per blade into pitch (2, N):
    `evaluate_blades` with Ω, Ω̇ from the controls, or with the free rotor speed `rotor_speed`.
    """
    if icfg[5] == 0:
        evaluate_blades(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u, dy, out, pitch,
                        want_loads, work, False, dy, out)
    else:
        rotor_speed(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u, dy, out, pitch, work)


@_njit
def rotor_speed(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u, dy, out, pitch, work):
    """Evaluate the right-hand side at free rotor speed (Rotor.resolve).

    Ω = y[4N + 4]; the shaft balance I_d Ω̇ = Q_drive − Q_blades(Ω̇) with the blade equations,
    whose accelerations, like the hub loads, are affine in Ω̇ (docs/equations.md, "Rotor speed"):
    the blade pass at Ω̇ = 0 with its inertial part repeated at Ω̇ = 1 (`sens`; the air loads once)
    gives Q_blades = Q0 + Q1 Ω̇, hence Ω̇ = (Q_drive − Q0)/(I_d + Q1), and everything else by the
    same superposition.
    """
    N = icfg[1]
    uf = u.copy()
    uf[U_OM] = y[4 * N + 4]
    uf[U_OMD] = 0.0
    dy1 = np.empty(dy.size)
    out1 = np.empty(NO)
    evaluate_blades(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, uf, dy, out, pitch, True,
                    work, True, dy1, out1)
    # +M_z, the torque the blades absorb (Rotor.hub_loads), plus the F-P-L pitch links' work on
    # the swashplate that evaluate_blades leaves in the Ω slot (Rotor._shaft_load)
    q0 = out[O_M + 2] + dy[4 * N + 4]
    omd = (u[U_QDRIVE] - q0) / (cfg[C_IDRIVE] + (out1[O_M + 2] + dy1[4 * N + 4] - q0))
    for i in range(2 * N, 4 * N):
        dy[i] += omd * (dy1[i] - dy[i])
    for i in range(O_F, O_M + 3):   # force and moment; the air loads' outputs are Ω̇-free
        out[i] += omd * (out1[i] - out[i])
    dy[4 * N + 4] = omd


@_njit
def evaluate_blades(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u, dy, out, pitch,
                    want_loads, work, sens, dyS, outS):
    """Evaluate the blades, the rotor coefficients and the inflow rates at the Ω, Ω̇ of `u`.

    With `sens` (free rotor speed, with want_loads), also the blade accelerations into dyS
    and the hub force and moment into outS at Ω̇ + 1, from the same air loads.
    dy/dt into `dy`; hub loads and coefficients into `out`; (θ, θ̇) per blade into pitch (2, N);
    `work` is scratch of shape (NW, num_elements). The stages above, in the order of
    Rotor.evaluate: per blade pitch schedule, joint chain, inertia, restraints, aerodynamics,
    solve, hub loads; then the rotor coefficients and the inflow rates.
    """
    seq, N, afkind, model = icfg[0], icfg[1], icfg[2], icfg[3]
    e, de = cfg[C_E], cfg[C_DE]
    K1, K2, vpo = cfg[C_K1], cfg[C_K2], cfg[C_VPO]
    Om, Omd = u[U_OM], u[U_OMD]
    th0, A, B = u[U_TH0], u[U_A1S], u[U_B1S]
    rates = (u[U_RATES], u[U_RATES + 1], u[U_RATES + 2])
    accs = (u[U_ACCS], u[U_ACCS + 1], u[U_ACCS + 2])
    restraints = (cfg[C_KB], cfg[C_KZ], cfg[C_CB], cfg[C_BREF], cfg[C_ZREF])
    Cz, ndamp, kstop = cfg[C_CZ], int(cfg[C_NDAMP]), cfg[C_KSTOP]
    stop_angles = (cfg[C_BMIN], cfg[C_BMAX], cfg[C_ZMIN], cfg[C_ZMAX])
    stops = (cfg[C_BMIN] > -math.inf or cfg[C_BMAX] < math.inf or cfg[C_ZMIN] > -math.inf
             or cfg[C_ZMAX] < math.inf)
    vcg = (u[U_V], u[U_V + 1], u[U_V + 2])
    w = (u[U_W], u[U_W + 1], u[U_W + 2])
    wd = (u[U_WD], u[U_WD + 1], u[U_WD + 2])
    amg = (u[U_A] - u[U_G], u[U_A + 1] - u[U_G + 1], u[U_A + 2] - u[U_G + 2])
    wind = (u[U_WIND], u[U_WIND + 1], u[U_WIND + 2])
    lhub = (cfg[C_LX], cfg[C_LY], cfg[C_LZ])
    R = cfg[C_R]
    OmR = max(abs(Om) * R, 1e-6)
    mu, lam_free = free_stream(vcg, w, lhub, wind, OmR)
    psi = y[4 * N]
    lam0, lam1, lam2 = y[4 * N + 1], y[4 * N + 2], y[4 * N + 3]
    rho_air = cfg[C_RHO]
    aero = rho_air > 0.0 and Om != 0.0
    ne = icfg[4]             # elements; elem has ne_pad >= ne columns (Rotor._kernel_arrays)
    ne_pad = elem.shape[1]
    mo, So, Io = cfg[C_MO], cfg[C_SO], cfg[C_IO]
    mi, Si, Ii = cfg[C_MI], cfg[C_SI], cfg[C_II]
    F = (0.0, 0.0, 0.0)
    Mom = (0.0, 0.0, 0.0)
    FS = (0.0, 0.0, 0.0)   # hub force and moment at Ω̇ + 1 (sens)
    MS = (0.0, 0.0, 0.0)
    LW = 0.0               # F-P-L pitch links' work on the swashplate per δψ, at Ω̇ and Ω̇ + 1
    LWS = 0.0
    FA = (0.0, 0.0, 0.0)
    MA = (0.0, 0.0, 0.0)
    CT = 0.0
    Cs = 0.0
    Cc = 0.0
    zero = (0.0, 0.0, 0.0)
    lift_slope, d0, d1, d2 = cfg[C_LIFT], cfg[C_D0], cfg[C_D1], cfg[C_D2]
    # |α| up to this has w0 = 1 and wr = 0 in _builtin (α within [−π, π), |α ± π| = π − |α|)
    attached = min(cfg[C_STALL], math.pi - cfg[C_RSTALL] - cfg[C_BLEND])
    # built-in airfoil's Mach factors on (off: C_MACH_ON = inf, and _mach_factors gives (1, 0))
    compressible = afkind == 0 and cfg[C_MACH_ON] < math.inf
    # table grids (TableAirfoil._uniform_grids): last cell index, start, inverse step (0: bisect)
    tab_na, tab_nm = t_alpha.size - 2, t_mach.size - 2
    tab_a0, tab_ida, tab_m0, tab_idm = (cfg[C_TAB_A0], cfg[C_TAB_INV_DA], cfg[C_TAB_M0],
                                        cfg[C_TAB_INV_DM])
    for k in range(N):
        pk = psi + 2.0 * math.pi * k / N
        beta, zeta, bd, zd = y[k], y[N + k], y[2 * N + k], y[3 * N + k]
        c, s = math.cos(pk), math.sin(pk)
        th, thd, thddc = pitch_schedule(th0, A, B, rates, accs, Om, Omd, c, s, beta, zeta, bd, zd,
                                        K1, K2)
        pitch[0, k] = th
        pitch[1, k] = thd
        (X, Y, Z, wb, wdb, o, v, acc, u_, in_o, in_v, in_acc, in_u, in_w, in_wd, in_J1,
         Cb0, Cb1, Cz0, Cz1) = joint_chain(seq, e, de, c, s, Om, Omd, beta, zeta, bd, zd,
                                           th, thd, thddc, vpo, K1, K2)
        B0, B1 = inertial_acceleration(amg, w, wd, _add(lhub, o), v, acc, u_, wb, wdb)
        I0, I1 = inertial_acceleration(amg, w, wd, _add(lhub, in_o), in_v, in_acc, in_u, in_w,
                                       in_wd)
        m00, m01, m11, rb, rz = assemble(seq, mo, So, Io, Si, Ii, Cb0, Cb1, Cz0, Cz1, B0, B1,
                                         in_J1, I0, I1)
        m10 = m01
        lag_damping = lag_damper_moment(cfg, ndamp, zd) if ndamp > 0 else Cz * zd
        qsb, qsz = hinge_restraints(restraints, stops, stop_angles, kstop, beta, zeta, bd, zd,
                                    lag_damping)
        rb += qsb
        rz += qsz
        qb = 0.0
        qz = 0.0
        qt = 0.0   # Q_θ,A of the F-P-L pitch link (sens only)
        Jt1 = zero
        if sens and seq == 1:
            Jt1 = _cross(in_u, u_)   # ∂r/∂θ = ρ Jt1: the pitch bearing sits at the lag hinge
        fk = zero
        mk = zero
        if aero:
            pout = vpo if seq == 1 else th
            T0, T1, P0, P1 = blade_air_velocity(v, vcg, w, lhub, o, wind, wb, u_, X, Z)
            # ---- element aerodynamics: u_T, u_P (eqs. 54, C11) with the induced velocity, α (eqs.
            # 49d, 55, C18), c_l, c_d (airfoil.py), dL, dD (eq. 49, C5) and D1, L1 (eqs. 48, 50-51,
            # C6-C8), as Rotor.evaluate. Written out here rather than as a stage: a stage taking
            # the element, scratch and table arrays costs an NRT incref/decref pair per array per
            # blade (inlined or not), 20-25 % of the kernel (docs/performance.md, "Kernel stages").
            inv_a = 1.0 / cfg[C_SOUND]
            sp, cp = math.sin(pout), math.cos(pout)
            sD1 = 0.0
            sL1 = 0.0
            sD1r = 0.0
            sL1r = 0.0
            # Three passes over the elements, so that the common case vectorizes: (1) attached flow
            # on the built-in airfoil, with no call (arctan is _atan); (2) the other elements
            # again: stall and reverse flow of the built-in airfoil inline (_builtin), table
            # airfoils and oddities (u_T = 0, non-finite, far out of range) through atan2 and
            # _airfoil; (3) the sums, in element order. (One fused loop with libm calls spilled
            # its ~20 live values at every call.)
            lc = lam1 * s + lam2 * c
            if compressible:   # the same pass with the Mach factors (_builtin's, w0 = 1, wr = 0)
                for j in range(ne_pad):
                    li = OmR * (lam0 + elem[E_XR, j] * lc)
                    uT = T0 + elem[E_RHO, j] * T1 - li * X[2]
                    uP = P0 + elem[E_RHO, j] * P1 - li * Z[2]
                    alpha = _atan(uP / uT) + pout + elem[E_TWIST, j]
                    U = math.sqrt(uT * uT + uP * uP)
                    qd = elem[E_QW, j] * U
                    factor, drag_rise = _mach_factors(cfg, U * inv_a)
                    dL = qd * ((lift_slope * factor) * alpha) * elem[E_LIFTING, j]
                    dD = qd * (d0 + d1 * alpha + d2 * alpha * alpha + drag_rise)
                    work[W_UT, j] = uT
                    work[W_UP, j] = uP
                    work[W_ALPHA, j] = alpha
                    work[W_D1, j] = dD * uT - dL * uP
                    work[W_L1, j] = dL * uT + dD * uP
            else:
                for j in range(ne_pad):
                    li = OmR * (lam0 + elem[E_XR, j] * lc)
                    uT = T0 + elem[E_RHO, j] * T1 - li * X[2]
                    uP = P0 + elem[E_RHO, j] * P1 - li * Z[2]
                    # φ = atan2(u_P, u_T) for u_T > 0
                    alpha = _atan(uP / uT) + pout + elem[E_TWIST, j]
                    qd = elem[E_QW, j] * math.sqrt(uT * uT + uP * uP)   # ½ ρ c Δr · U
                    # _builtin with w0 = 1, wr = 0
                    dL = qd * (lift_slope * alpha) * elem[E_LIFTING, j]
                    dD = qd * (d0 + d1 * alpha + d2 * alpha * alpha)
                    work[W_UT, j] = uT
                    work[W_UP, j] = uP
                    work[W_ALPHA, j] = alpha
                    work[W_D1, j] = dD * uT - dL * uP
                    work[W_L1, j] = dL * uT + dD * uP
            for j in range(ne):
                uT, alpha = work[W_UT, j], work[W_ALPHA, j]
                if afkind == 0 and uT > 0.0 and abs(alpha) <= attached:
                    continue     # (1) was exact: _builtin's blend is the attached line there
                uP = work[W_UP, j]
                U = math.sqrt(uT * uT + uP * uP)
                if afkind == 1 and uT != 0.0 and abs(alpha) < 2.0 * math.pi and math.isfinite(uP):
                    # table: α of pass (1), as below; no flat-plate sines needed
                    if not uT > 0.0:
                        alpha += math.pi if uP >= 0.0 else -math.pi
                    al = (alpha - 2.0 * math.pi if alpha >= math.pi
                          else (alpha + 2.0 * math.pi if alpha < -math.pi else alpha))
                    # _table written out: as a call (not inlined) it cost 4x the lookup itself
                    if tab_ida > 0.0:   # uniform alpha grid: the cell by division (_cell)
                        ia = min(max(int((al - tab_a0) * tab_ida), 0), tab_na)
                        if ia > 0 and t_alpha[ia] >= al:
                            ia -= 1
                        elif ia < tab_na and t_alpha[ia + 1] < al:
                            ia += 1
                    else:
                        ia = min(max(_bisect(t_alpha, al, False) - 1, 0), tab_na)
                    ta = (al - t_alpha[ia]) / (t_alpha[ia + 1] - t_alpha[ia])
                    if tab_nm < 0:
                        k0, k1, tm = 0, 0, 0.0
                    else:
                        mm = min(max(U * inv_a, t_mach[0]), t_mach[tab_nm + 1])
                        if tab_idm > 0.0:
                            k0 = min(max(int((mm - tab_m0) * tab_idm), 0), tab_nm)
                            if k0 > 0 and t_mach[k0] >= mm:
                                k0 -= 1
                            elif k0 < tab_nm and t_mach[k0 + 1] < mm:
                                k0 += 1
                        else:
                            k0 = min(max(_bisect(t_mach, mm, False) - 1, 0), tab_nm)
                        k1 = k0 + 1
                        tm = (mm - t_mach[k0]) / (t_mach[k1] - t_mach[k0])
                    lo = t_cl[k0, ia] * (1 - ta) + t_cl[k0, ia + 1] * ta
                    hi = t_cl[k1, ia] * (1 - ta) + t_cl[k1, ia + 1] * ta
                    cl = lo * (1 - tm) + hi * tm
                    lo = t_cd[k0, ia] * (1 - ta) + t_cd[k0, ia + 1] * ta
                    hi = t_cd[k1, ia] * (1 - ta) + t_cd[k1, ia + 1] * ta
                    cd = lo * (1 - tm) + hi * tm
                    qd = elem[E_QW, j] * U
                    dL = qd * cl * elem[E_LIFTING, j]
                    dD = qd * cd
                    work[W_D1, j] = dD * uT - dL * uP
                    work[W_L1, j] = dL * uT + dD * uP
                    continue
                # sin, cos of θ + twist
                st = sp * elem[E_COS_TWIST, j] + cp * elem[E_SIN_TWIST, j]
                ct = cp * elem[E_COS_TWIST, j] - sp * elem[E_SIN_TWIST, j]
                if afkind == 0 and uT != 0.0 and abs(alpha) < 2.0 * math.pi and math.isfinite(uP):
                    if not uT > 0.0:  # reverse flow: atan2 = atan of the ratio ± π
                        alpha += math.pi if uP >= 0.0 else -math.pi
                    al = (alpha - 2.0 * math.pi if alpha >= math.pi
                          else (alpha + 2.0 * math.pi if alpha < -math.pi else alpha))
                    sf, cf = uP / U, uT / U
                    factor, drag_rise = (_mach_factors(cfg, U * inv_a) if compressible
                                         else (1.0, 0.0))
                    cl, cd = _builtin(cfg, al, sf * ct + cf * st, cf * ct - sf * st, factor,
                                      drag_rise)
                else:
                    alpha = math.atan2(uP, uT) + pout + elem[E_TWIST, j]
                    if U > 0.0:
                        sf, cf = uP / U, uT / U
                    else:
                        sf, cf = 0.0, 1.0
                    cl, cd = _airfoil(cfg, afkind, t_alpha, t_mach, t_cl, t_cd, alpha, U * inv_a,
                                      sf, cf, st, ct)
                qd = elem[E_QW, j] * U
                dL = qd * cl * elem[E_LIFTING, j]
                dD = qd * cd
                work[W_D1, j] = dD * uT - dL * uP
                work[W_L1, j] = dL * uT + dD * uP
            # Σ over elements of D1, L1 and their moments in ρ and r/R: every blade sum below is a
            # combination of these six (Q_β = −Σ D1 (X·J_β) + L1 (Z·J_β), J affine in ρ)
            sD1x = 0.0
            sL1x = 0.0
            for j in range(ne):
                rho_e, xr = elem[E_RHO, j], elem[E_XR, j]
                D1, L1 = work[W_D1, j], work[W_L1, j]
                sD1 += D1
                sL1 += L1
                sD1r += rho_e * D1
                sL1r += rho_e * L1
                sD1x += xr * D1
                sL1x += xr * L1
            qb, qz = generalized_force(X, Z, Cb0, Cb1, Cz0, Cz1, sD1, sL1, sD1r, sL1r)
            if sens and seq == 1:
                qt = 0.0 - (sD1r * _dot(X, Jt1) + sL1r * _dot(Z, Jt1))
            # aerodynamic thrust (−F_z) and its first harmonics, the inflow forcing
            CT += X[2] * sD1 + Z[2] * sL1
            dTx = X[2] * sD1x + Z[2] * sL1x
            Cs += dTx * s
            Cc += dTx * c
            fk, mk = blade_aero_load(X, Z, o, u_, sD1, sL1, sD1r, sL1r)
        rb += qb
        rz += qz
        bdd, zdd = solve2(m00, m01, m10, m11, rb, rz)
        dy[k] = bd
        dy[N + k] = zd
        dy[2 * N + k] = bdd
        dy[3 * N + k] = zdd
        if sens:
            # the same blade at Ω̇ + 1 (free rotor speed): only the accelerations change (θ̈_c,
            # the chain's ω̇ and a); frames, velocities, Jacobians and air loads do not
            thddc1 = pitch_schedule(th0, A, B, rates, accs, Om, Omd + 1.0, c, s, beta, zeta, bd,
                                    zd, K1, K2)[2]
            ch = joint_chain(seq, e, de, c, s, Om, Omd + 1.0, beta, zeta, bd, zd, th, thd, thddc1,
                             vpo, K1, K2)
            S0, S1 = inertial_acceleration(amg, w, wd, _add(lhub, o), v, ch[7], u_, wb, ch[4])
            J0, J1 = inertial_acceleration(amg, w, wd, _add(lhub, in_o), in_v, ch[11], in_u, in_w,
                                           ch[14])
            rbs, rzs = assemble(seq, mo, So, Io, Si, Ii, Cb0, Cb1, Cz0, Cz1, S0, S1, in_J1, J0,
                                J1)[3:]
            bdds, zdds = solve2(m00, m01, m10, m11, rbs + qsb + qb, rzs + qsz + qz)
            dyS[2 * N + k] = bdds
            dyS[3 * N + k] = zdds
            fks, mks = blade_hub_loads(seq, mo, So, Io, mi, Si, Ii, S0, S1, J0, J1, Cb0, Cb1, Cz0,
                                       Cz1, in_J1, bdds, zdds, o, u_, in_o, in_u, fk, mk)
            FS = _add(FS, fks)
            MS = _add(MS, mks)
            if seq == 1:   # the link's load E_θ − Q_θ times ∂θ/∂ψ (Rotor._shaft_load)
                dth = A * s - B * c
                X0 = _axpy(_axpy(B0, bdd, Cb0), zdd, Cz0)
                X1 = _axpy(_axpy(B1, bdd, Cb1), zdd, Cz1)
                LW += dth * (So * _dot(Jt1, X0) + Io * _dot(Jt1, X1) - qt)
                X0 = _axpy(_axpy(S0, bdds, Cb0), zdds, Cz0)
                X1 = _axpy(_axpy(S1, bdds, Cb1), zdds, Cz1)
                LWS += dth * (So * _dot(Jt1, X0) + Io * _dot(Jt1, X1) - qt)
        if want_loads:
            FA = _add(FA, fk)
            MA = _add(MA, mk)
            fk, mk = blade_hub_loads(seq, mo, So, Io, mi, Si, Ii, B0, B1, I0, I1, Cb0, Cb1, Cz0,
                                     Cz1, in_J1, bdd, zdd, o, u_, in_o, in_u, fk, mk)
            F = _add(F, fk)
            Mom = _add(Mom, mk)
    if sens:
        for i in range(3):
            outS[O_F + i] = FS[i]
            outS[O_M + i] = MS[i]
        dy[4 * N + 4] = LW    # read and overwritten with Ω̇ by rotor_speed
        dyS[4 * N + 4] = LWS
    norm = rho_air * math.pi * R * R * OmR * OmR if rho_air > 0.0 else 1.0
    CT /= norm
    Cs /= norm
    Cc /= norm
    dy[4 * N] = Om
    dy[4 * N + 1], dy[4 * N + 2], dy[4 * N + 3] = inflow_rates(
        model if rho_air > 0.0 else 0, lam0, lam1, lam2, CT / cfg[C_TIPB2], Cs, Cc, mu, lam_free,
        abs(Om), math.sqrt(cfg[C_TIPB2]), u[U_GE])
    for i in range(3):
        out[O_F + i] = F[i]
        out[O_M + i] = Mom[i]
        out[O_FA + i] = FA[i]
        out[O_MA + i] = MA[i]
    out[O_CT] = CT
    out[O_CS] = Cs
    out[O_CC] = Cc
    out[O_MU] = mu
    out[O_LF] = lam_free


@_njit
def integrate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, dt, n, U):
    """Return y after n classical RK4 steps of dt.

    U holds the inputs at t0, t0 + dt/2, t0 + dt, ... (2n + 1 rows).
    """
    m = y.size
    N = icfg[1]
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    tmp = np.empty(m)
    out = np.empty(NO)
    pitch = np.empty((2, N))
    work = np.empty((NW, elem.shape[1]))
    # A bool known only at run time: a literal True/False would make numba compile `evaluate`
    # once per value (and once more for the Python caller), each time ~6 s of cold start.
    no_loads = n < 0
    y = y.copy()
    for step in range(n):
        u0, um, u1 = U[2 * step], U[2 * step + 1], U[2 * step + 2]
        evaluate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u0, k1, out, pitch,
                 no_loads, work)
        for i in range(m):
            tmp[i] = y[i] + 0.5 * dt * k1[i]
        evaluate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, tmp, um, k2, out, pitch,
                 no_loads, work)
        for i in range(m):
            tmp[i] = y[i] + 0.5 * dt * k2[i]
        evaluate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, tmp, um, k3, out, pitch,
                 no_loads, work)
        for i in range(m):
            tmp[i] = y[i] + dt * k3[i]
        evaluate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, tmp, u1, k4, out, pitch,
                 no_loads, work)
        for i in range(m):
            y[i] = y[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        y[4 * N] = y[4 * N] % (2.0 * math.pi)
    return y


@_njit
def state_code(y, N, max_angle, max_rate):
    """Return the state check of `Pipeline._checked` as a code.

    0 sound, 1 non-finite, 2 an angle beyond max_angle, 3 a rate beyond max_rate (the first
    that applies).
    """
    for i in range(y.size):
        if not math.isfinite(y[i]):
            return 1
    for i in range(2 * N):
        if abs(y[i]) > max_angle:
            return 2
    for i in range(2 * N, 4 * N):
        if abs(y[i]) > max_rate:
            return 3
    return 0


@_njit
def integrate_block(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, dts, ns, offs, U,
                    inflow_ratio, max_angle, max_rate):
    """Integrate many output intervals in one call (`Pipeline.advance_many`).

    Interval j takes ns[j] RK4 steps of dts[j] over the input rows U[offs[j]:offs[j + 1]] (as
    `integrate`), then the state check and reset of `Pipeline._checked` (code 1 non-finite, 2
    angle, 3 rate), then `evaluate` with loads at the interval's last row. Returns the states
    (B, m), outputs (B, NO), pitch (B, 2, N), codes (B,).
    """
    B = dts.size
    m = y.size
    N = icfg[1]
    Y = np.empty((B, m))
    OUT = np.zeros((B, NO))
    PITCH = np.empty((B, 2, N))
    codes = np.zeros(B, np.int64)
    dy = np.empty(m)
    work = np.empty((NW, elem.shape[1]))
    with_loads = B > 0   # run-time True (see `integrate`)
    for b in range(B):
        y = integrate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, dts[b], ns[b],
                      U[offs[b]:offs[b + 1]])
        code = state_code(y, N, max_angle, max_rate)
        if code != 0:
            az = y[4 * N] if math.isfinite(y[4 * N]) else 0.0
            om = y[m - 1]   # the free rotor speed's Ω survives a blade reset
            y = np.zeros(m)
            y[4 * N] = az
            y[4 * N + 1] = inflow_ratio
            if icfg[5] != 0 and math.isfinite(om):
                y[m - 1] = om
        codes[b] = code
        Y[b] = y
        evaluate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, U[offs[b + 1] - 1], dy, OUT[b],
                 PITCH[b], with_loads, work)
    return Y, OUT, PITCH, codes


@_exact
def interp_rows(stamps, values, times, limits, maxlen, ns, hold):
    """Sample signal rows as `pipeline.Signal.sample_rows` and `Signal.sample` do, compiled.

    The same operations: row r interpolates linearly among the samples stamped <= limits[r], of
    which the last `maxlen`, at times[r] (ns as float), holding the last value and slope after
    them and the first value before them; a single sample gives its value and slope 0. The held
    slope is the rate estimate while new samples are due: more than `hold` ns after the last
    sample it is 0 (a held value is constant). The slope's interval width comes from the integer
    stamps (float64 ns lose 256 ns at today's epoch: 2.6e-5 of a 10 ms slope). Rows with no
    sample <= the limit are garbage (the callers split on the count), and need two samples held.
    Returns (values, slopes per second, count of samples <= the limit).
    """
    K, d, S = times.size, values.shape[1], stamps.size
    val = np.empty((K, d))
    sl = np.empty((K, d))
    cnt = np.empty(K, np.int64)
    t = stamps.astype(np.float64)
    for r in range(K):
        c = cnt[r] = _bisect(stamps, limits[r], True)
        if c == 1:
            for q in range(d):
                val[r, q] = values[0, q]
                sl[r, q] = 0.0
            continue
        i = min(max(_bisect(t, times[r], True) - 1, max(c - maxlen, 0)), max(c - 2, 0))
        if i > S - 2:
            i = S - 2
        w = t[i + 1] - t[i]                       # float, so that a row at a sample is exact
        frac = min(max(times[r] - t[i], 0.0), w) / ns
        span = float(stamps[i + 1] - stamps[i]) / ns   # exact, for the slope
        stale = times[r] - t[c - 1] > hold
        for q in range(d):
            dv = values[i + 1, q] - values[i, q]
            val[r, q] = values[i, q] + dv / (w / ns) * frac
            sl[r, q] = 0.0 if stale else dv / span
    return val, sl, cnt
