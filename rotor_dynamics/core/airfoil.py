"""Section aerodynamics: c_l(α, M) and c_d(α, M) over the whole circle α ∈ [−π, π].

Two models behind one call signature `coefficients(alpha, mach) -> (cl, cd)`:

* `BuiltinAirfoil`: exactly c_l = a α and c_d = d0 + d1 α + d2 α² in attached flow, |α| ≤ 12°
  (so c_l,max = 12° · a, 1.2 for a = 5.73); the same with half the slope around α = ±π within 8°
  (reverse flow, the trailing edge leading); flat-plate coefficients c_l = sin 2α,
  c_d = d0 + 2 sin²α beyond. Across the 4° after each limit the weights go from one to the other
  with the quintic smoothstep S(t) = t³(10 − 15t + 6t²): coefficients with two continuous
  derivatives (a blade element crossing stall costs RK4 a local error of order h⁴ once per
  crossing, so the integrator keeps its 4th order) and nothing of the blend below the stall
  angle (the closed-form checks see the pure linear model). A C∞ bump was tried: its large
  higher derivatives keep RK4 pre-asymptotic at practical steps. Mach-independent by default:
  `lift_curve_slope` is the effective slope, as in the classical closed forms. With
  `compressibility_correction: prandtl_glauert` the slope (attached and reverse-flow lines) is
  scaled by a Prandtl-Glauert factor and Lock's drag rise is added (`mach_factors`); both are
  exactly the Mach-free model below M = 0.05, so `speed_of_sound` 1e6 switches them off. Bounded
  for every input, never NaN for finite input.
* `TableAirfoil`: a CSV of alpha_deg, [mach,] cl, cd (further columns ignored), or a C81 file
  (`c81`, recognised by content), bilinear in (α, M), clamped in Mach at the table ends,
  periodic in α.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from . import c81

STALL_ANGLE = math.radians(12.0)   # attached flow, |α| ≤ this: exactly linear
REVERSE_STALL_ANGLE = math.radians(8.0)
BLEND_WIDTH = math.radians(4.0)    # stall transition to flat plate over this much α


def wrap(alpha: np.ndarray) -> np.ndarray:
    """Angle wrapped to [−π, π)."""
    return (alpha + math.pi) % (2.0 * math.pi) - math.pi


def _attached_weight(x: np.ndarray, limit: float) -> np.ndarray:
    """1 up to `limit`, 0 beyond limit + BLEND_WIDTH, 1 − S(t) between (C²)."""
    t = np.clip((np.abs(x) - limit) / BLEND_WIDTH, 0.0, 1.0)
    return 1.0 - t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


class BuiltinAirfoil:
    def __init__(self, lift_curve_slope: float, drag_coefficients, compressibility=None) -> None:
        self.a = float(lift_curve_slope)
        self.d0, self.d1, self.d2 = (float(c) for c in drag_coefficients)
        # None: Mach-free; else (lift-slope Mach limit, critical Mach) of `mach_factors`
        self.compressibility = (None if compressibility is None
                                else tuple(float(c) for c in compressibility))

    def coefficients(self, alpha: np.ndarray,
                     mach: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        al = wrap(alpha)
        ar = wrap(al - math.pi)  # angle measured from the reversed chord
        w0 = _attached_weight(al, STALL_ANGLE)
        wr = _attached_weight(ar, REVERSE_STALL_ANGLE)
        wf = 1.0 - w0 - wr
        s2 = np.sin(al) ** 2
        a = self.a
        if self.compressibility is not None and mach is not None:
            factor, drag_rise = mach_factors(np.asarray(mach, float), *self.compressibility)
            a = a * factor
        cl = w0 * a * al + wr * (0.5 * a) * ar + wf * np.sin(2.0 * al)
        cd_att = self.d0 + self.d1 * al + self.d2 * al * al
        cd_rev = self.d0 - self.d1 * ar + self.d2 * ar * ar
        cd = w0 * cd_att + wr * cd_rev + wf * (self.d0 + 2.0 * s2)
        if self.compressibility is not None and mach is not None:
            cd = cd + drag_rise
        return cl, cd


# Compressibility of the built-in airfoil (docs/equations.md, "Compressibility").
MACH_ONSET = 0.05         # at and below this Mach number: exactly the Mach-free model
MACH_ONSET_WIDTH = 0.25   # Prandtl-Glauert is faded in over [0.05, 0.30] (quintic smoothstep)
LOCK_DRAG_RISE = 20.0     # Δc_d = 20 (M − M_crit)⁴ (Lock; Gur, Mason and Schetz 2010)
LOCK_OFFSET = (0.1 / 80.0) ** (1.0 / 3.0)   # M_dd − M_crit: there dΔc_d/dM = 0.1


def critical_mach(drag_divergence_mach: float) -> float:
    """M_crit of Lock's drag rise for a drag-divergence Mach number M_dd (dc_d/dM = 0.1 there)."""
    return drag_divergence_mach - LOCK_OFFSET


def mach_factors(mach: np.ndarray, mach_limit: float,
                 mach_crit: float) -> tuple[np.ndarray, np.ndarray]:
    """(lift-slope factor, drag rise Δc_d) at Mach number `mach` (the kernel's `_mach_factors`).

    factor = 1/√(1 − m²), m = min(M, mach_limit) · S((M − MACH_ONSET)/MACH_ONSET_WIDTH): Prandtl-
    Glauert, held at its value at `mach_limit` above it, and exactly 1 for M ≤ MACH_ONSET (S is
    the stall blend's C² smoothstep). Δc_d = 20 max(min(M, 1) − M_crit, 0)⁴ (C³ at M_crit).
    """
    t = np.clip((mach - MACH_ONSET) / MACH_ONSET_WIDTH, 0.0, 1.0)
    m = np.minimum(mach, mach_limit) * (t * t * t * (10.0 + t * (-15.0 + 6.0 * t)))
    factor = 1.0 / np.sqrt(1.0 - m * m)
    x = np.maximum(np.minimum(mach, 1.0) - mach_crit, 0.0)
    x2 = x * x
    return factor, LOCK_DRAG_RISE * (x2 * x2)


def compressibility(p) -> tuple[float, float] | None:
    """(lift-slope Mach limit, critical Mach) of the built-in airfoil, None when it is off."""
    if p["compressibility_correction"] == "none":
        return None
    return p["lift_slope_mach_limit"], critical_mach(p["drag_divergence_mach"])


class TableAirfoil:
    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        self.c81 = None
        if _is_c81(path):
            self._from_c81(path)
            self._uniform_grids()
            return
        try:
            with path.open(newline="") as f:
                rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
        except OSError as exc:
            raise ValueError(f"airfoil_table: cannot read {path}: {exc.strerror}") from None
        if len(rows) < 3:
            raise ValueError(f"airfoil_table: {path} has no data rows")
        head = [h.strip().lower() for h in rows[0]]
        try:
            ia = next(i for i, h in enumerate(head) if h.startswith("alpha"))
            il, idr = head.index("cl"), head.index("cd")
        except (StopIteration, ValueError):
            raise ValueError(f"airfoil_table: {path} needs columns alpha_deg, cl, cd "
                             f"(optional mach); got {rows[0]}") from None
        im = next((i for i, h in enumerate(head) if h in ("mach", "m")), None)
        try:
            data = np.array([[float(r[i])
                              for i in (ia, il, idr) + ((im,) if im is not None else ())]
                             for r in rows[1:]])
        except (ValueError, IndexError):
            raise ValueError(f"airfoil_table: {path} has a non-numeric or short row") from None
        if not np.all(np.isfinite(data)):
            raise ValueError(f"airfoil_table: {path} contains non-finite values")
        machs = np.unique(data[:, 3]) if im is not None else np.array([0.0])
        alphas = np.unique(data[:, 0])
        cl = np.empty((machs.size, alphas.size))
        cd = np.empty_like(cl)
        for k, m in enumerate(machs):
            sel = data if im is None else data[data[:, 3] == m]
            if sel.shape[0] != alphas.size or not np.array_equal(np.sort(sel[:, 0]), alphas):
                raise ValueError(f"airfoil_table: {path}: every Mach number needs the same alpha "
                                 "grid")
            order = np.argsort(sel[:, 0])
            cl[k], cd[k] = sel[order, 1], sel[order, 2]
        # Periodic in α: make sure the grid spans the full circle.
        a = np.radians(alphas)
        if a[0] > -math.pi + 1e-9 or a[-1] < math.pi - 1e-9:
            raise ValueError(f"airfoil_table: {path}: alpha must cover -180..180 deg "
                             f"(got {alphas[0]:g}..{alphas[-1]:g})")
        self.alpha, self.mach, self.cl, self.cd = a, machs, cl, cd
        self._uniform_grids()

    def _uniform_grids(self) -> None:
        """Set the steps of uniform grids, so that the kernel finds a cell by division.

        An alpha grid whose nodes all lie on a uniform grid of its smallest step (TN-3361: 1 deg,
        SC1095: 2 deg) is refined onto it: linear interpolation in alpha between the old nodes
        is linear on every new cell, so the refined table is the same function. `alpha_step`
        and `mach_step` are 0 for grids that are not uniform (the kernel then bisects).
        """
        self.alpha_step = self.mach_step = 0.0
        deg = np.degrees(self.alpha)
        step = float(np.min(np.diff(deg)))
        k = (deg - deg[0]) / step
        count = int(round(k[-1]))
        if np.max(np.abs(k - np.round(k))) < 1e-6 and count <= 3600:
            fine = deg[0] + step * np.arange(count + 1)
            fine[np.round(k).astype(int)] = deg          # the original nodes, bit for bit
            self.cl = np.array([np.interp(fine, deg, row) for row in self.cl])
            self.cd = np.array([np.interp(fine, deg, row) for row in self.cd])
            self.alpha = np.radians(fine)
            self.alpha_step = math.radians(step)
        if self.mach.size > 1:
            dm = np.diff(self.mach)
            if np.max(np.abs(dm - dm.mean())) < 1e-9 * dm.mean():
                self.mach_step = float(dm.mean())

    def _from_c81(self, path: Path) -> None:
        """C81 file (`c81`): cl and cd resampled, exactly, onto the unions of their grids."""
        table = c81.read(path)
        for name, t in (("CL", table.cl), ("CD", table.cd)):
            if t.alpha_deg[0] > -180.0 + 1e-7 or t.alpha_deg[-1] < 180.0 - 1e-7:
                raise ValueError(f"airfoil_table: {path}: {name} alpha must cover -180..180 deg "
                                 f"(got {t.alpha_deg[0]:g}..{t.alpha_deg[-1]:g})")
        alpha_deg, mach, cl, cd = c81.common_grid(table)
        self.c81 = table    # c_m is kept here; the dynamics do not use it
        self.alpha, self.mach, self.cl, self.cd = np.radians(alpha_deg), mach, cl, cd

    def coefficients(self, alpha: np.ndarray,
                     mach: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        al = wrap(np.asarray(alpha, float))
        ia = np.clip(np.searchsorted(self.alpha, al) - 1, 0, self.alpha.size - 2)
        ta = (al - self.alpha[ia]) / (self.alpha[ia + 1] - self.alpha[ia])
        if self.mach.size == 1 or mach is None:
            k0 = np.zeros_like(ia)
            k1, tm = k0, np.zeros_like(al)
        else:
            m = np.clip(mach, self.mach[0], self.mach[-1])
            k0 = np.clip(np.searchsorted(self.mach, m) - 1, 0, self.mach.size - 2)
            k1 = k0 + 1
            tm = (m - self.mach[k0]) / (self.mach[k1] - self.mach[k0])

        def bilinear(t):
            lo = t[k0, ia] * (1 - ta) + t[k0, ia + 1] * ta
            hi = t[k1, ia] * (1 - ta) + t[k1, ia + 1] * ta
            return lo * (1 - tm) + hi * tm

        return bilinear(self.cl), bilinear(self.cd)


def _is_c81(path: Path) -> bool:
    """By content: the first non-blank line of a C81 file has no comma and is not a comment."""
    try:
        with path.open(encoding="ascii", errors="replace") as f:
            for line in f:
                if line.strip():
                    return c81.looks_like_c81(line)
    except OSError:
        return False   # the CSV path reports the unreadable file
    return False


def check_table(name: str) -> None:
    """Read the table `airfoil_table` names; ParameterError with the reader's one-line reason.

    Called by `schema.check_consistency`, so that the node refuses a broken table when it is
    set and the evaluator reports it as an invalid parameter, naming the file and the line.
    """
    from .schema import ParameterError
    try:
        TableAirfoil(resolve_data_path(name))
    except ValueError as exc:
        raise ParameterError(str(exc)) from None


def make_airfoil(p) -> BuiltinAirfoil | TableAirfoil:
    if p["airfoil_table"]:
        return TableAirfoil(resolve_data_path(p["airfoil_table"]))
    return BuiltinAirfoil(p["lift_curve_slope"], p["drag_coefficients"], compressibility(p))


def resolve_data_path(name: str) -> Path:
    """Return a table path as given, else relative to the package's shipped data directory."""
    path = Path(name).expanduser()
    if path.exists():
        return path
    shipped = Path(__file__).resolve().parent.parent / "data" / name
    return shipped if shipped.exists() else path
