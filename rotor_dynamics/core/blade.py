"""Blade geometry and mass properties.

Radial stations r are measured from the hub centre along the undeflected blade, as are
`root_cutout`, `mass_radii` and `twist_radii`. The blade runs from the inner hinge e to the
tip R; the segment between the hinges [e, e+Δe] is the seed's "Δe segment" (appendix A).

| seed        | code                      | meaning                                              |
|-------------|---------------------------|------------------------------------------------------|
| m_β, M_β, I_β (LFP) | `m_out, M_out, I_out` | mass moments beyond the outer hinge, about it |
| m_ζ, M_ζ, I_ζ (FPL, FLP) | `m_out, M_out, I_out` | the same for FPL and FLP              |
| M_Δe, I_Δe  | `M_in, I_in` (`m_in` too) | segment between the hinges, about the inner hinge    |
| e_ζ (LFP), e_β (FPL, FLP) | `e`         | hub centre to inner hinge                            |
| Δe          | `de`                      | inner to outer hinge                                 |
| r_β (LFP), r_ζ (FPL, FLP) | `rho`       | element distance outboard of the outer hinge         |
| θ_t,r       | `twist_at(r)`             | built-in twist                                       |
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

# 3-point Gauss-Legendre is exact for the cubic integrands (linear mass x quadratic moment arm).
_GL3_X, _GL3_W = np.polynomial.legendre.leggauss(3)


@dataclass(frozen=True)
class SegmentMass:
    m: float  # ∫ dm
    M: float  # ∫ ρ dm, about the segment's own inboard hinge
    I: float  # ∫ ρ² dm  # noqa: E741 (the seed's I_β, I_ζ)


def _mass_moments(radii: np.ndarray, mpl: np.ndarray, a: float, b: float,
                  origin: float) -> SegmentMass:
    """Exact moments of a piecewise-linear mass per length over [a, b] about `origin`."""
    if b <= a:
        return SegmentMass(0.0, 0.0, 0.0)
    knots = np.unique(np.clip(np.concatenate([radii, [a, b]]), a, b))
    lo, hi = knots[:-1], knots[1:]
    half = 0.5 * (hi - lo)
    x = (0.5 * (hi + lo))[:, None] + half[:, None] * _GL3_X[None, :]
    w = half[:, None] * _GL3_W[None, :]
    mx = np.interp(x, radii, mpl, left=0.0, right=0.0) * w
    arm = x - origin
    return SegmentMass(float(mx.sum()), float((mx * arm).sum()), float((mx * arm**2).sum()))


@dataclass(frozen=True)
class BladeProperties:
    e: float
    de: float
    outer: SegmentMass  # outboard of the outer hinge, about the outer hinge
    inner: SegmentMass  # between the hinges, about the inner hinge

    @property
    def e_outer(self) -> float:
        return self.e + self.de

    @property
    def total_mass(self) -> float:
        return self.outer.m + self.inner.m


def blade_properties(p: Mapping[str, Any]) -> BladeProperties:
    e, de, R = p["hinge_offset"], p["hinge_separation"], p["radius"]
    if p["mass_per_length"]:
        radii = np.asarray(p["mass_radii"], float)
        mpl = np.asarray(p["mass_per_length"], float)
    else:  # uniform from the inner hinge to the tip
        radii = np.array([e, R])
        mpl = np.full(2, p["blade_mass"] / (R - e))
    return BladeProperties(
        e=e, de=de,
        outer=_mass_moments(radii, mpl, e + de, R, e + de),
        inner=_mass_moments(radii, mpl, e, e + de, e),
    )


def twist_at(p: Mapping[str, Any], r: np.ndarray) -> np.ndarray:
    """θ_t,r at radius r: the twist table if given (held constant beyond its ends), else linear."""
    if p["twist_radii"]:
        return np.interp(r, p["twist_radii"], p["twist_angles"])
    return p["twist"] * np.asarray(r) / p["radius"]


@dataclass(frozen=True)
class Elements:
    """Aerodynamic stations: Gauss-Legendre points and weights (m) along the span.

    Lift acts on [r0, B R] and drag on [r0, R] (seed eqs. 52-53); the two intervals get their
    own Gauss points so the tip-loss discontinuity is integrated exactly.
    """

    r: np.ndarray       # radius from hub centre (undeflected), shape (n,)
    rho: np.ndarray     # distance outboard of the outer hinge
    width: np.ndarray   # quadrature weight, m
    lifting: np.ndarray  # 1.0 inboard of B R, 0.0 in the tip-loss region
    twist: np.ndarray   # θ_t,r


def elements(p: Mapping[str, Any], props: BladeProperties) -> Elements:
    n = p["num_elements"]
    R, B = p["radius"], p["tip_loss_factor"]
    # Aerodynamics starts at the cut-out, or at the outer hinge if the cut-out lies inboard of it
    # (the seed assumes the cut-out is outboard of the outer hinge, eqs. 52-53).
    r0 = max(p["root_cutout"], props.e_outer)
    n_tip = 0 if B >= 1.0 else max(1, int(round(n * (R - B * R) / (R - r0))))
    n_tip = min(n_tip, n - 1) if n > 1 else 0
    pieces = [(r0, B * R if n_tip else R, n - n_tip, 1.0)]
    if n_tip:
        pieces.append((B * R, R, n_tip, 0.0))
    rs, ws, ls = [], [], []
    for a, b, k, lift in pieces:
        x, w = np.polynomial.legendre.leggauss(k)
        rs.append(0.5 * (a + b) + 0.5 * (b - a) * x)
        ws.append(0.5 * (b - a) * w)
        ls.append(np.full(k, lift))
    r = np.concatenate(rs)
    return Elements(r=r, rho=r - props.e_outer, width=np.concatenate(ws),
                    lifting=np.concatenate(ls),
                    twist=twist_at(p, r))
