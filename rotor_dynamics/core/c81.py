"""Reader of C81 airfoil tables: c_l, c_d and c_m over angle of attack and Mach number.

The C81 format (the rotorcraft industry's fixed-column table, after the AGAJ/C81 programs) is

    line 1        airfoil name (columns 1-30), then six I2 fields NML NAL NMD NAD NMM NAM:
                  the Mach and alpha counts of the CL, CD and CM tables
    then, for each of CL, CD, CM:
      Mach line   7 blank columns, then up to 9 F7 fields of Mach number; a continuation line
                  (7 blank columns + 9 F7 fields) for each further 9 Mach numbers
      NA rows     alpha (deg) in columns 1-7, then up to 9 coefficients in F7 fields (one per
                  Mach number), with continuation lines (7 blank columns + 9 F7 fields) when
                  there are more than 9 Mach numbers

Fields are read by column, never split on white space: values may run together, as in
"-0.0120-0.0130". Each table has its own alpha and Mach grids. A malformed file raises a
one-line ValueError naming the file and the line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

FIELD = 7  # width of an F7 field
PER_LINE = 9  # F7 fields after the first 7 columns of a line
COEFFICIENTS = ("CL", "CD", "CM")


@dataclass(frozen=True)
class CoefficientTable:
    """One coefficient over its own grid: values[i, k] at alpha_deg[i], mach[k]."""

    mach: np.ndarray
    alpha_deg: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class C81Table:
    """The three tables of a C81 file and the airfoil name of its first line."""

    name: str
    cl: CoefficientTable
    cd: CoefficientTable
    cm: CoefficientTable


def looks_like_c81(first_line: str) -> bool:
    """Content test: a C81 header is a 30-column name then six two-column integers.

    A CSV header or comment line has a comma or starts with '#'; anything else is read as C81, so
    that a damaged C81 header is reported as such, with its line number.
    """
    stripped = first_line.strip()
    return bool(stripped) and "," not in first_line and not stripped.startswith("#")


class _Lines:
    """The file's lines with their 1-based numbers, and errors that name them."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = text.splitlines()
        self.next = 0  # index of the next unread line

    def error(self, number: int, reason: str) -> ValueError:
        return ValueError(f'airfoil_table: {self.path} line {number}: {reason}')

    def read(self, what: str) -> tuple[int, str]:
        if self.next >= len(self.lines):
            raise self.error(len(self.lines) + 1, f'file ends where {what} was expected')
        self.next += 1
        return self.next, self.lines[self.next - 1].rstrip('\r\n')

    def fields(self, number: int, line: str, start: int, count: int, what: str) -> list[float]:
        """`count` F7 fields of `line` from column `start` (0-based)."""
        out = []
        for k in range(count):
            a = start + k * FIELD
            text = line[a : a + FIELD]
            if not text.strip():
                raise self.error(
                    number,
                    f'{what}: columns {a + 1}-{a + FIELD} are blank '
                    f'(expected {count} values from column {start + 1})',
                )
            try:
                value = float(text)
            except ValueError:
                raise self.error(
                    number,
                    f'{what}: {text.strip()!r} in columns {a + 1}-{a + FIELD} is not a number',
                ) from None
            if not np.isfinite(value):
                raise self.error(number, f'{what}: {text.strip()!r} is not finite')
            out.append(value)
        return out

    def values(self, count: int, first_start: int, first_max: int, what: str) -> list[float]:
        """Read `count` F7 values.

        Up to `first_max` from column `first_start` of the next line, then continuation lines of up
        to 9 from column 8.
        """
        number, line = self.read(what)
        out = self.fields(number, line, first_start, min(count, first_max), what)
        while len(out) < count:
            number, line = self.read(f'{what} (continuation line)')
            out += self.fields(
                number, line, FIELD, min(count - len(out), PER_LINE), f'{what} (continuation line)'
            )
        return out


def _strictly_increasing(values: np.ndarray) -> bool:
    return bool(np.all(np.diff(values) > 0.0))


def _table(src: _Lines, coefficient: str, n_mach: int, n_alpha: int) -> CoefficientTable:
    first = src.next + 1
    mach = np.array(src.values(n_mach, FIELD, PER_LINE, f'{coefficient} Mach numbers'))
    if not _strictly_increasing(mach):
        raise src.error(
            first, f'{coefficient} Mach numbers must increase strictly, got {mach.tolist()}'
        )
    alpha = np.empty(n_alpha)
    values = np.empty((n_alpha, n_mach))
    for i in range(n_alpha):
        number = src.next + 1
        row = src.values(n_mach + 1, 0, PER_LINE + 1, f'{coefficient} row {i + 1} of {n_alpha}')
        alpha[i] = row[0]
        values[i] = row[1:]
        if i > 0 and not alpha[i] > alpha[i - 1]:
            raise src.error(
                number,
                f'{coefficient} alpha {alpha[i]:g} does not increase '
                f'(previous row {alpha[i - 1]:g}; check the alpha count on line 1)',
            )
    return CoefficientTable(mach, alpha, values)


def parse(text: str, path: str | Path = '<string>') -> C81Table:
    """Parse the C81 table in `text`; ValueError naming `path` and the line if malformed."""
    src = _Lines(Path(path), text)
    number, head = src.read('the header (name and six counts)')
    counts = []
    for k in range(6):
        a = 30 + 2 * k
        field = head[a : a + 2]
        try:
            counts.append(int(field))
        except ValueError:
            raise src.error(
                number,
                f'header: columns {a + 1}-{a + 2} must hold an integer count '
                f'(NML NAL NMD NAD NMM NAM in columns 31-42), got {field!r}',
            ) from None
        if counts[-1] < 1:
            raise src.error(
                number, f'header: count {counts[-1]} in columns {a + 1}-{a + 2} must be >= 1'
            )
    if head[42:].strip():
        raise src.error(number, f'header: unexpected text after column 42: {head[42:].strip()!r}')
    tables = [_table(src, c, counts[2 * k], counts[2 * k + 1]) for k, c in enumerate(COEFFICIENTS)]
    for k in range(src.next, len(src.lines)):
        if src.lines[k].strip():
            raise src.error(
                k + 1, 'unexpected content after the CM table (check the counts on line 1)'
            )
    return C81Table(head[:30].strip(), *tables)


def read(path: str | Path) -> C81Table:
    """Read the C81 file at `path` (see `parse`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding='ascii', errors='strict')
    except UnicodeDecodeError as exc:
        raise ValueError(
            f'airfoil_table: {path}: not an ASCII C81 file ({exc.reason} at byte {exc.start})'
        ) from None
    except OSError as exc:
        raise ValueError(f'airfoil_table: cannot read {path}: {exc.strerror}') from None
    return parse(text, path)


def bilinear(table: CoefficientTable, alpha_deg: np.ndarray, mach: np.ndarray) -> np.ndarray:
    """Return the table's own bilinear interpolant in (alpha, Mach), clamped at the grids' ends."""
    a, m, v = table.alpha_deg, table.mach, table.values
    al = np.clip(np.asarray(alpha_deg, float), a[0], a[-1])
    ia = np.clip(np.searchsorted(a, al) - 1, 0, max(a.size - 2, 0))
    ta = (al - a[ia]) / (a[ia + 1] - a[ia]) if a.size > 1 else np.zeros_like(al)
    ia1 = np.minimum(ia + 1, a.size - 1)
    if m.size == 1:
        return v[ia, 0] * (1 - ta) + v[ia1, 0] * ta
    mm = np.clip(np.asarray(mach, float), m[0], m[-1])
    k = np.clip(np.searchsorted(m, mm) - 1, 0, m.size - 2)
    tm = (mm - m[k]) / (m[k + 1] - m[k])
    lo = v[ia, k] * (1 - ta) + v[ia1, k] * ta
    hi = v[ia, k + 1] * (1 - ta) + v[ia1, k + 1] * ta
    return lo * (1 - tm) + hi * tm


def common_grid(c81: C81Table) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(alpha_deg, mach, cl[mach, alpha], cd[mach, alpha]) on the unions of the CL and CD grids.

    Exact: on every cell of the union grid each coefficient's own interpolant is bilinear (a
    bilinear function restricted to a sub-rectangle, or constant in Mach where it is clamped),
    so bilinear interpolation of its values at the union nodes reproduces it everywhere.
    """
    alpha = np.union1d(c81.cl.alpha_deg, c81.cd.alpha_deg)
    mach = np.union1d(c81.cl.mach, c81.cd.mach)
    A, M = np.meshgrid(alpha, mach)  # shape (mach, alpha)
    return alpha, mach, bilinear(c81.cl, A, M), bilinear(c81.cd, A, M)
