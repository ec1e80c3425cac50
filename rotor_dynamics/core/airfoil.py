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
  higher derivatives keep RK4 pre-asymptotic at practical steps. Mach-independent: `lift_curve_slope` is the effective slope, as in
  the classical closed forms. Bounded for every input, never NaN for finite input.
* `TableAirfoil`: a CSV of alpha_deg, [mach,] cl, cd (further columns ignored), bilinear in
  (α, M), clamped in Mach at the table ends, periodic in α.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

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
    def __init__(self, lift_curve_slope: float, drag_coefficients) -> None:
        self.a = float(lift_curve_slope)
        self.d0, self.d1, self.d2 = (float(c) for c in drag_coefficients)

    def coefficients(self, alpha: np.ndarray, mach: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        al = wrap(alpha)
        ar = wrap(al - math.pi)  # angle measured from the reversed chord
        w0 = _attached_weight(al, STALL_ANGLE)
        wr = _attached_weight(ar, REVERSE_STALL_ANGLE)
        wf = 1.0 - w0 - wr
        s2 = np.sin(al) ** 2
        cl = w0 * self.a * al + wr * (0.5 * self.a) * ar + wf * np.sin(2.0 * al)
        cd_att = self.d0 + self.d1 * al + self.d2 * al * al
        cd_rev = self.d0 - self.d1 * ar + self.d2 * ar * ar
        cd = w0 * cd_att + wr * cd_rev + wf * (self.d0 + 2.0 * s2)
        return cl, cd


class TableAirfoil:
    def __init__(self, path: str | Path) -> None:
        path = Path(path)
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
            raise ValueError(f"airfoil_table: {path} needs columns alpha_deg, cl, cd (optional mach); got {rows[0]}") from None
        im = next((i for i, h in enumerate(head) if h in ("mach", "m")), None)
        try:
            data = np.array([[float(r[i]) for i in (ia, il, idr) + ((im,) if im is not None else ())] for r in rows[1:]])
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
                raise ValueError(f"airfoil_table: {path}: every Mach number needs the same alpha grid")
            order = np.argsort(sel[:, 0])
            cl[k], cd[k] = sel[order, 1], sel[order, 2]
        # Periodic in α: make sure the grid spans the full circle.
        a = np.radians(alphas)
        if a[0] > -math.pi + 1e-9 or a[-1] < math.pi - 1e-9:
            raise ValueError(f"airfoil_table: {path}: alpha must cover -180..180 deg (got {alphas[0]:g}..{alphas[-1]:g})")
        self.alpha, self.mach, self.cl, self.cd = a, machs, cl, cd

    def coefficients(self, alpha: np.ndarray, mach: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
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


def make_airfoil(p) -> BuiltinAirfoil | TableAirfoil:
    if p["airfoil_table"]:
        return TableAirfoil(resolve_data_path(p["airfoil_table"]))
    return BuiltinAirfoil(p["lift_curve_slope"], p["drag_coefficients"])


def resolve_data_path(name: str) -> Path:
    """A table path as given, else relative to the package's shipped data directory."""
    path = Path(name).expanduser()
    if path.exists():
        return path
    shipped = Path(__file__).resolve().parent.parent / "data" / name
    return shipped if shipped.exists() else path
