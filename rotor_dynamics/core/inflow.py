"""Induced velocity: prescribed, uniform (dynamic momentum/Glauert) and Pitt-Peters.

The induced-velocity field over the disc is λ_i(r, ψ) = λ0 + λs (r/R) sin ψ + λc (r/R) cos ψ
(positive down along the shaft, in units of ΩR), with ψ the blade azimuth (from aft, in the sense
of rotation). The states are integrated with the blade states, in rotor time τ = Ω t:

    M λ' + V L⁻¹ λ = (C_T, C_s, C_c)

C_T = T/(ρπR²(ΩR)²) is the aerodynamic thrust coefficient (the rotor passes C_T/B²: momentum
through the effective disc πB²R² of REFERENCE-DATA §1.5, so hover λ0 = √(C_T/2)/B), C_s and C_c the
first-harmonic moments of the aerodynamic thrust, C_s = Σ dT (r/R) sin ψ /(ρπR²(ΩR)²), C_c likewise
with cos ψ (so a positive C_c is more thrust over the rear of the disc). With this sign choice the
apparent masses and the diagonal gains are positive, and the wake-skew coupling is antisymmetric:

    M = diag(8/(3π), 16/(45π), 16/(45π))
    L = [[1/2, 0, −15π/64 X], [0, 2(1+X²), 0], [15π/64 X, 0, 2(1−X²)]],  X = tan(χ/2)

(Peters & HaQuang's symmetric L goes with their negative moment apparent masses and forcing
(C_T, −C_L, −C_M); multiplying the two moment rows by −1 to make M positive negates the third
column. The antisymmetric pair keeps det L > 0 at every skew angle; a symmetric pair with
positive M is indefinite near χ = 90° and lets the inflow states diverge.)
    V = diag(V_T, V_m, V_m),  V_T = √(μ² + λ²),  V_m = (μ² + λ(λ + λ0))/V_T,  χ = atan(μ/|λ|)

(χ from the disc normal on the wake's side, also in the windmill brake state λ < 0). With tip
loss B the model is written on the effective disc of radius B R in every row, and the
Cheeseman-Bennett ground effect divides the mean state by k_G where the wake sees it (see
`inflow_rates`; docs/equations.md, "Tip loss in the inflow", "Inflow in descent", "Ground
effect").

with λ = λ0 + λ_f the total inflow through the disc and λ_f the free-stream part (μ tan α_D, or
the climb rate). In steady flight the first row gives Glauert's λ0 = C_T/(2√(μ² + λ²)), hover
momentum λ0 = √(C_T/2); the λ0–λc coupling gives the Pitt-Peters longitudinal gradient
λc = (15π/32) tan(χ/2) λ0 > 0 (more downwash over the rear of the disc).

`uniform` integrates the first row alone (a first-order lag with time constant
8/(3π)/(2 V_T Ω), Carpenter-Fridovich dynamic momentum inflow); `prescribed` holds λ0 at
`inflow_ratio` and λs = λc = 0.
"""
from __future__ import annotations

import math

import numpy as np

APPARENT_MASS = np.array([8.0 / (3.0 * math.pi), 16.0 / (45.0 * math.pi), 16.0 / (45.0 * math.pi)])
MIN_FLOW = 1e-4  # keeps V_T away from zero at the instant of a start from rest


def gain_matrix(chi: float) -> np.ndarray:
    X = math.tan(0.5 * chi)
    k = 15.0 * math.pi / 64.0 * X
    return np.array([[0.5, 0.0, -k], [0.0, 2.0 * (1.0 + X * X), 0.0],
                     [k, 0.0, 2.0 * (1.0 - X * X)]])


GROUND_MIN_HEIGHT = 0.5  # z/R below which the Cheeseman-Bennett factor is held (docs/equations.md)


def ground_effect_strength(hub_height: float, radius: float) -> float:
    """Return (R/4z)² of Cheeseman & Bennett (1955, ARC R&M 3021).

    For a hub `hub_height` m above flat ground, with z held at GROUND_MIN_HEIGHT·R and above (their
    image-source estimate has no meaning near z/R = 1/4, where it gives no induced velocity at
    all); 0 for a non-finite height.
    """
    if not math.isfinite(hub_height):
        return 0.0
    z = max(hub_height, GROUND_MIN_HEIGHT * radius)
    return (radius / (4.0 * z)) ** 2


def ground_factor(ge: float, lam0: float, mu: float) -> float:
    """Return Cheeseman-Bennett k_G = 1 − (R/4z)² / (1 + (μ/λ0)²).

    k_G is the induced velocity at the disc over that of the same wake out of ground effect;
    ge = (R/4z)² (exactly 1 for ge = 0).
    """
    if ge == 0.0:
        return 1.0
    l2 = lam0 * lam0
    den = l2 + mu * mu
    return 1.0 - ge * (l2 / den if den > 0.0 else 1.0)


def flow_parameters(lam: np.ndarray, mu: float, lam_free: float) -> tuple[float, float, float]:
    """(V_T, V_m, χ) for inflow states `lam` at advance ratio μ and free-stream inflow λ_f.

    χ is the angle between the wake and the disc normal on the wake's side: atan(μ/|λ|), also for
    λ < 0 (windmill brake state, the wake goes up through the disc; the flow mirrored in the disc
    plane is a normal working state with the same μ, |λ|, V_T and V_m).
    """
    lam_tot = lam[0] + lam_free
    vt = max(math.hypot(mu, lam_tot), MIN_FLOW)
    vm = max((mu * mu + lam_tot * (lam_tot + lam[0])) / vt, MIN_FLOW)
    chi = math.atan2(mu, abs(lam_tot))
    return vt, vm, chi


def inflow_rates(model: str, lam: np.ndarray, coeffs: np.ndarray, mu: float, lam_free: float,
                 Omega: float, tip: float = 1.0, ge: float = 0.0) -> np.ndarray:
    """dλ/dt for the inflow states (per second).

    `coeffs` is the forcing (C_T/B², C_s, C_c); `tip` is B, the effective disc's radius over R:
    Pitt-Peters on that disc (docs/equations.md, "Tip loss in the inflow"). `ge` is (R/4z)²:
    the wake's own induced velocity is λ0/k_G (`ground_factor`), which the momentum balance
    and the flow parameters see (docs/equations.md, "Ground effect").
    """
    if model == "prescribed":
        return np.zeros(3)
    kg = ground_factor(ge, lam[0], mu)
    wake = np.array([lam[0] / kg, tip * lam[1], tip * lam[2]])
    vt, vm, chi = flow_parameters(wake, mu, lam_free)
    if model == "uniform":
        out = np.zeros(3)
        out[0] = kg * (coeffs[0] - 2.0 * vt * wake[0]) / (tip * APPARENT_MASS[0])
        return Omega * out
    L = gain_matrix(chi)
    x = np.linalg.solve(L, wake)
    out = np.array([kg * (coeffs[0] - vt * x[0]) / (tip * APPARENT_MASS[0]),
                    (coeffs[1] / tip ** 3 - vm * x[1]) / (tip * tip * APPARENT_MASS[1]),
                    (coeffs[2] / tip ** 3 - vm * x[2]) / (tip * tip * APPARENT_MASS[2])])
    return Omega * out


def steady_uniform(CT: float, mu: float, lam_free: float, iterations: int = 100) -> float:
    """Glauert's λ0 = C_T / (2√(μ² + (λ_f + λ0)²)) by Newton iteration (for tests and trim)."""
    lam0 = math.sqrt(abs(CT) / 2.0) if CT else 0.0
    for _ in range(iterations):
        vt = math.hypot(mu, lam_free + lam0)
        f = 2.0 * lam0 * vt - CT
        df = 2.0 * vt + 2.0 * lam0 * (lam_free + lam0) / vt
        step = f / df
        lam0 -= step
        if abs(step) < 1e-15:
            break
    return lam0
