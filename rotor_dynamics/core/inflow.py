"""Induced velocity: prescribed, uniform (dynamic momentum/Glauert) and Pitt-Peters.

The induced-velocity field over the disc is λ_i(r, ψ) = λ0 + λs (r/R) sin ψ + λc (r/R) cos ψ
(positive down along the shaft, in units of ΩR), with ψ the blade azimuth (from aft, in the sense
of rotation). The states are integrated with the blade states, in rotor time τ = Ω t:

    M λ' + V L⁻¹ λ = (C_T, C_s, C_c)

C_T = T/(ρπR²(ΩR)²) is the aerodynamic thrust coefficient (the rotor passes C_T/B²: momentum
through the effective disc πB²R² of REFERENCE-DATA §1.5, so hover λ0 = √(C_T/2)/B), C_s and C_c the first-harmonic moments
of the aerodynamic thrust, C_s = Σ dT (r/R) sin ψ /(ρπR²(ΩR)²), C_c likewise with cos ψ (so a
positive C_c is more thrust over the rear of the disc). With this sign choice the apparent masses
and the diagonal gains are positive, and the wake-skew coupling is antisymmetric:

    M = diag(8/(3π), 16/(45π), 16/(45π))
    L = [[1/2, 0, −15π/64 X], [0, 2(1+X²), 0], [15π/64 X, 0, 2(1−X²)]],  X = tan(χ/2)

(Peters & HaQuang's symmetric L goes with their negative moment apparent masses and forcing
(C_T, −C_L, −C_M); multiplying the two moment rows by −1 to make M positive negates the third
column. The antisymmetric pair keeps det L > 0 at every skew angle; a symmetric pair with
positive M is indefinite near χ = 90° and lets the inflow states diverge.)
    V = diag(V_T, V_m, V_m),  V_T = √(μ² + λ²),  V_m = (μ² + λ(λ + λ0))/V_T,  χ = atan(μ/λ)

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
    return np.array([[0.5, 0.0, -k], [0.0, 2.0 * (1.0 + X * X), 0.0], [k, 0.0, 2.0 * (1.0 - X * X)]])


def flow_parameters(lam: np.ndarray, mu: float, lam_free: float) -> tuple[float, float, float]:
    """(V_T, V_m, χ) for inflow states `lam` at advance ratio μ and free-stream inflow λ_f."""
    lam_tot = lam[0] + lam_free
    vt = max(math.hypot(mu, lam_tot), MIN_FLOW)
    vm = max((mu * mu + lam_tot * (lam_tot + lam[0])) / vt, MIN_FLOW)
    chi = math.atan2(mu, lam_tot) if lam_tot > 0.0 else 0.5 * math.pi
    return vt, vm, min(chi, 0.5 * math.pi)


def inflow_rates(model: str, lam: np.ndarray, coeffs: np.ndarray, mu: float, lam_free: float, Omega: float) -> np.ndarray:
    """dλ/dt for the inflow states (per second)."""
    if model == "prescribed":
        return np.zeros(3)
    vt, vm, chi = flow_parameters(lam, mu, lam_free)
    if model == "uniform":
        out = np.zeros(3)
        out[0] = (coeffs[0] - 2.0 * vt * lam[0]) / APPARENT_MASS[0]
        return Omega * out
    L = gain_matrix(chi)
    forcing = coeffs - np.array([vt, vm, vm]) * np.linalg.solve(L, lam)
    return Omega * forcing / APPARENT_MASS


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
