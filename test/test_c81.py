"""The C81 reader (core/c81.py) and C81 tables through `airfoil_table`.

Truth: hand-written tables whose every value is known, a direct bilinear lookup on each
coefficient's own grid, and the source data (GenHel's SC1095 tables, NASA CR-166309) the
shipped table is built from.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from rotor_dynamics.core import c81
from rotor_dynamics.core.airfoil import TableAirfoil, resolve_data_path
from rotor_dynamics.core.rotor import Rotor
from rotor_dynamics.core.schema import ParameterError
from rotor_dynamics.pipeline import Pipeline


def f7(x, d=4):
    s = f'{x:7.{d}f}'
    assert len(s) == 7
    return s


def c81_text(name, tables):
    """Return C81 text from [(mach, alpha, values[alpha, mach])] for CL, CD, CM (9 per line)."""
    head = f'{name:<30}' + ''.join(f'{c:2d}' for m, a, v in tables for c in (len(m), len(a)))
    lines = [head]
    for mach, alpha, values in tables:
        for k in range(0, len(mach), 9):
            lines.append(' ' * 7 + ''.join(f7(x, 3) for x in mach[k : k + 9]))
        for i, a in enumerate(alpha):
            row = [f7(v) for v in values[i]]
            lines.append(f7(a, 1) + ''.join(row[:9]))
            for k in range(9, len(row), 9):
                lines.append(' ' * 7 + ''.join(row[k : k + 9]))
    return '\n'.join(lines) + '\n'


# Hand-written: CL over 11 Mach numbers (a continuation line for the Mach list and for every row),
# negative values that run together, CD on its own grids, CM a single column.
HAND = '''\
TEST AIRFOIL 12               11 3 2 4 1 2
         0.000  0.100  0.200  0.300  0.400  0.500  0.600  0.700  0.800
         0.900  1.000
 -180.0 0.0000 0.0100 0.0200 0.0300 0.0400 0.0500 0.0600 0.0700 0.0800
        0.0900 0.1000
    0.0-0.0120-0.0130-0.0140-0.0150-0.0160-0.0170-0.0180-0.0190-0.0200
       -0.0210-0.0220
  180.0 1.0000 1.1000 1.2000 1.3000 1.4000 1.5000 1.6000 1.7000 1.8000
        1.9000 2.0000
           0.3    0.6
 -180.0 0.0200 0.0400
  -10.0 0.0100 0.0300
   10.0 0.0110 0.0350
  180.0 0.0200 0.0400
           0.0
 -180.0-0.2500
  180.0 0.2500
'''


def test_hand_written_table_exact():
    """Check a hand-written table exactly.

    Every number of HAND, read back exactly: the Mach continuation line, row continuation
    lines, run-together negative fields ('-0.0120-0.0130'), the name of columns 1-30. Exact
    equality: the reader must return float() of each 7-column field, nothing computed.
    """
    t = c81.parse(HAND, 'hand.c81')
    assert t.name == 'TEST AIRFOIL 12'
    assert t.cl.mach.tolist() == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert t.cl.alpha_deg.tolist() == [-180.0, 0.0, 180.0]
    assert t.cl.values[0].tolist() == [
        0.0,
        0.01,
        0.02,
        0.03,
        0.04,
        0.05,
        0.06,
        0.07,
        0.08,
        0.09,
        0.1,
    ]
    assert t.cl.values[1].tolist() == [
        -0.012,
        -0.013,
        -0.014,
        -0.015,
        -0.016,
        -0.017,
        -0.018,
        -0.019,
        -0.02,
        -0.021,
        -0.022,
    ]
    assert t.cl.values[2].tolist() == [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0]
    assert t.cd.mach.tolist() == [0.3, 0.6]
    assert t.cd.alpha_deg.tolist() == [-180.0, -10.0, 10.0, 180.0]
    assert t.cd.values.tolist() == [[0.02, 0.04], [0.01, 0.03], [0.011, 0.035], [0.02, 0.04]]
    assert t.cm.mach.tolist() == [0.0] and t.cm.values.tolist() == [[-0.25], [0.25]]


def test_hand_written_table_through_airfoil_table(tmp_path):
    """Check the hand-written table read through airfoil_table.

    The core's lookup of HAND at points computed by hand. At alpha 5 deg, M 0.45: CL between
    alpha 0 and 180 at weight 5/180 and between M 0.4 and 0.5 at weight 1/2:
    (1 - w)(-0.0165) + w (1.45), w = 1/36. CD between -10 and 10 at weight 3/4, M within
    [0.3, 0.6] at weight 1/2: 0.25 (0.02) + 0.75 (0.023) = 0.02225. At alpha -90, M 0.95: CD
    clamps to its M 0.6 column, between -180 and -10 at weight 90/170; CL between -180 and 0 at
    weight 1/2 and M 0.9/1.0 at 1/2. Tolerance 1e-15: a few roundings of numbers of order 1.
    """
    path = tmp_path / 'hand.txt'  # no .c81 extension: detected by content
    path.write_text(HAND)
    af = TableAirfoil(path)
    assert af.c81 is not None
    cl, cd = af.coefficients(np.radians([5.0, -90.0]), np.array([0.45, 0.95]))
    w = 5.0 / 180.0
    assert abs(cl[0] - ((1 - w) * -0.0165 + w * 1.45)) < 1e-15
    assert abs(cd[0] - 0.02225) < 1e-15
    assert abs(cd[1] - (0.04 - 0.01 * 90.0 / 170.0)) < 1e-15
    w = 90.0 / 180.0  # CL at -90: between -180 (0.09) and 0 (-0.0215) at M 0.95
    assert abs(cl[1] - ((1 - w) * 0.095 + w * -0.0215)) < 1e-15


def _random_table(rng, n_mach, n_alpha):
    mach = np.sort(rng.choice(np.arange(0.0, 1.2, 0.05), n_mach, replace=False))
    inner = np.sort(rng.choice(np.arange(-175.0, 176.0, 2.5), n_alpha - 2, replace=False))
    alpha = np.concatenate([[-180.0], inner, [180.0]])
    values = np.round(rng.uniform(-1.5, 1.5, (n_alpha, n_mach)), 4)
    return mach, alpha, values


def test_union_grid_resampling_is_exact(tmp_path):
    """Check that union grid resampling is exact.

    Resampling CL and CD from their own grids onto the union grid changes nothing: at 20,000
    random (alpha, M), M also outside every table's range, the core's bilinear lookup equals a
    direct bilinear lookup on each coefficient's own grid (clamped in Mach) to 1e-12. The two
    tables share no grid line except alpha = +-180, CL has 12 Mach numbers (continuation lines)
    and CD 3. Truth: a bilinear function restricted to a sub-rectangle is bilinear. A resampling
    that interpolated only on one grid, or clamped at the wrong end, fails by O(0.1).
    """
    rng = np.random.default_rng(12)
    cl = _random_table(rng, 12, 15)
    cd = _random_table(rng, 3, 9)
    cm = _random_table(rng, 2, 4)
    path = tmp_path / 'random.dat'
    path.write_text(c81_text('RANDOM', [cl, cd, cm]))
    af = TableAirfoil(path)
    assert af.mach.size == np.union1d(cl[0], cd[0]).size
    alpha = rng.uniform(-180.0, 180.0, 20_000)
    mach = rng.uniform(-0.2, 1.4, 20_000)
    got_cl, got_cd = af.coefficients(np.radians(alpha), mach)
    own = c81.parse(path.read_text(), path)
    for got, table in ((got_cl, own.cl), (got_cd, own.cd)):
        want = _direct_bilinear(table, alpha, mach)
        assert np.max(np.abs(got - want)) < 1e-12


def _direct_bilinear(table, alpha, mach):
    """Written out per point, independently of c81.bilinear: cell search by a loop."""
    a, m, v = table.alpha_deg, table.mach, table.values
    out = np.empty(alpha.size)
    for n, (x, y) in enumerate(zip(alpha, mach)):
        i = max(j for j in range(a.size - 1) if a[j] <= x)
        tx = (x - a[i]) / (a[i + 1] - a[i])
        y = min(max(y, m[0]), m[-1])
        if m.size == 1:
            out[n] = v[i, 0] + tx * (v[i + 1, 0] - v[i, 0])
            continue
        k = max(j for j in range(m.size - 1) if m[j] <= y)
        ty = (y - m[k]) / (m[k + 1] - m[k])
        out[n] = (
            (1 - tx) * (1 - ty) * v[i, k]
            + tx * (1 - ty) * v[i + 1, k]
            + (1 - tx) * ty * v[i, k + 1]
            + tx * ty * v[i + 1, k + 1]
        )
    return out


def _break(text, line, new):
    lines = text.split('\n')
    lines[line - 1] = new
    return '\n'.join(lines)


BROKEN = [
    # (what, text, line named, words in the message)
    (
        'bad count',
        _break(HAND, 1, 'TEST AIRFOIL 12               11 X 2 4 1 2'),
        1,
        'integer count',
    ),
    (
        'bad number',
        _break(HAND, 6, '    0.0-0.0120-0.01A0-0.0140-0.0150-0.0160-0.0170-0.0180-0.0190-0.0200'),
        6,
        'not a number',
    ),
    ('short row', _break(HAND, 9, '        1.9000'), 9, 'blank'),
    ('truncated', '\n'.join(HAND.split('\n')[:14]) + '\n', 15, 'file ends'),
    (
        'alpha count too small',
        _break(HAND, 1, 'TEST AIRFOIL 12               11 2 2 4 1 2'),
        9,
        'blank',
    ),
    (
        'alpha count too large',
        _break(HAND, 1, 'TEST AIRFOIL 12               11 3 2 4 1 3'),
        18,
        'file ends',
    ),
    ('alpha not increasing', _break(HAND, 13, '  -20.0 0.0110 0.0350'), 13, 'does not increase'),
    ('trailing content', HAND + '   junk\n', 18, 'after the CM table'),
    ('Mach not increasing', _break(HAND, 10, '           0.6    0.3'), 10, 'increase strictly'),
]


@pytest.mark.parametrize('what,text,line,words', BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_table_one_line_error_names_file_and_line(tmp_path, what, text, line, words):
    """Check that a broken table gives a one-line error naming the file and line.

    Each damaged table gives one ValueError of one line naming the file and the line where the
    damage shows (counted by hand). Too few CL alpha rows on line 1 shifts everything after: the
    CL row of line 8 passes as the CD Mach line (1.0, 1.1), and its continuation line 9, read as
    the first CD row, has no alpha.
    """
    path = tmp_path / f'{what.replace(" ", "_")}.tab'
    path.write_text(text)
    with pytest.raises(ValueError) as exc:
        TableAirfoil(path)
    msg = str(exc.value)
    assert '\n' not in msg
    assert str(path) in msg and f'line {line}:' in msg, msg
    assert words in msg, msg


def test_alpha_must_cover_the_circle(tmp_path):
    """The CSV path's rule: alpha from -180 to 180 deg (the lookup is periodic)."""
    path = tmp_path / 'short.c81'
    path.write_text(HAND.replace('  180.0 1.0000', '  170.0 1.0000'))
    with pytest.raises(ValueError, match=r'CL alpha must cover -180\.\.180'):
        TableAirfoil(path)


def test_csv_tables_still_read_as_csv():
    """The CSV format stays: the shipped TN-3361 CSV is not taken for C81."""
    af = TableAirfoil(resolve_data_path('naca0012_tn3361.csv'))
    assert af.c81 is None and af.mach.size == 1


def test_broken_table_refused_through_the_pipeline(tmp_path, capsys):
    """Check that a broken table is refused through the pipeline.

    A malformed file given as the airfoil_table parameter reaches the user as one line naming
    the file and line: the schema refuses it (so the node refuses the parameter change with that
    reason), the evaluator prints it as an invalid parameter and exits 1, the pipeline refuses it
    at start-up and as a change (keeping the old rotor).
    """
    from rotor_dynamics import evaluate
    from rotor_dynamics.core.schema import validate

    bad = tmp_path / 'bad.c81'
    bad.write_text(_break(HAND, 6, '    0.0-0.0120-0.01A0'))
    with pytest.raises(ParameterError, match=re.escape(f'{bad} line 6: ')):
        validate({'airfoil_table': str(bad)})
    rc = evaluate.main(
        [
            str(tmp_path / 'no_bag'),
            '-o',
            str(tmp_path / 'out.mcap'),
            '--quiet',
            '--set',
            f'airfoil_table={bad}',
        ]
    )
    err = capsys.readouterr().err.strip()
    assert (
        rc == 1
        and '\n' not in err
        and err.endswith(
            f'invalid parameter: airfoil_table: {bad} line 6: '
            "CL row 2 of 3: '-0.01A0' in columns 15-21 is not a number"
        )
    ), err
    with pytest.raises(ValueError, match=re.escape(f'{bad} line 6: ')):
        Pipeline({'airfoil_table': str(bad)})
    pl = Pipeline({})
    with pytest.raises(ValueError, match=re.escape(f'{bad} line 6: ')):
        pl.set_parameters({'airfoil_table': str(bad)})
    assert pl.params['airfoil_table'] == ''


# --- the shipped SC1095 table ----------------------------------------------------------------

SC1095 = 'sc1095_genhel.c81'

# GenHel's SC1095 values (J-GenHel GHRotorData.mat, CLR0BT/CDR0BT; NASA CR-166309), read from
# the source file, (Mach, alpha deg) -> (c_l, c_d)
GENHEL_POINTS = {
    (0.0, 0.0): (0.0293, 0.0075),
    (0.3, 4.0): (0.4587, 0.0085),
    (0.4, 4.0): (0.5154, 0.0085),
    (0.5, 4.0): (0.5360, 0.0080),
    (0.6, 4.0): (0.6144, 0.0110),
    (0.7, 4.0): (0.7200, 0.0360),
    (0.3, 12.0): (1.2500, 0.0260),
    (0.8, 0.0): (0.0700, 0.0170),
    (0.9, 0.0): (-0.1500, 0.0500),
    (0.5, -8.0): (-0.3300, 0.0206),
    (1.0, 32.0): (1.0150, 0.6597),
}


def test_shipped_table_reproduces_its_source_points():
    """Check that the shipped table reproduces its source points.

    The shipped C81 reproduces GenHel's SC1095 data points, typed in from the source file,
    to 1e-12 (the C81 keeps all 4 decimals of the source).
    """
    af = TableAirfoil(resolve_data_path(SC1095))
    for (m, a), (cl, cd) in GENHEL_POINTS.items():
        got = af.coefficients(np.radians([a]), np.array([m]))
        assert abs(got[0][0] - cl) < 1e-12 and abs(got[1][0] - cd) < 1e-12, (m, a, got)


def _slope(af, m):
    """c_l_alpha per rad from the table's 0 and 4 deg rows (linear there in the source)."""
    cl, _ = af.coefficients(np.radians([0.0, 4.0]), np.array([m, m]))
    return (cl[1] - cl[0]) / math.radians(4.0)


def test_shipped_table_lift_slope_and_drag_divergence():
    """Check the shipped table's lift slope and drag divergence.

    Published SC1095 figures (shared REFERENCE-DATA 2.4, from the GenHel tables): c_l_alpha =
    6.15/rad for M <= 0.3 and 6.99/rad at M 0.5, to 0.01/rad (the quoted 3 digits). Independent
    physics: at M 0.4-0.6 the slope follows Prandtl-Glauert 6.15/sqrt(1 - M^2) within 2 % (the
    table: +0.1, -1.6, +1.0 %), at M 0.7 within 10 % (+8 %: near the critical Mach number the
    measured slope rises above the linear theory). Drag divergence
    at zero lift (dc_d/dM = 0.1, the Douglas definition): the slope of c_d(M) at alpha 0 is
    below 0.1 up to M 0.8 and above it after, so M_dd = 0.80 +- 0.05 (the Mach grid step).
    """
    af = TableAirfoil(resolve_data_path(SC1095))
    for m in (0.0, 0.1, 0.2, 0.3):
        assert abs(_slope(af, m) - 6.15) < 0.01
    assert abs(_slope(af, 0.5) - 6.99) < 0.01
    for m, tol in ((0.4, 0.02), (0.5, 0.02), (0.6, 0.02), (0.7, 0.10)):
        pg = 6.15 / math.sqrt(1 - m**2)
        assert abs(_slope(af, m) / pg - 1.0) < tol, (m, _slope(af, m), pg)
    mach = np.linspace(0.6, 0.95, 36)
    _, cd = af.coefficients(np.zeros(mach.size), mach)
    dcd = np.diff(cd) / np.diff(mach)
    mid = 0.5 * (mach[1:] + mach[:-1])
    assert np.all(dcd[mid < 0.8] < 0.1) and np.all(dcd[mid > 0.8] > 0.1)


def test_uh60_config_uses_the_shipped_table():
    from rotor_dynamics.config import load_parameters

    p = load_parameters(['uh60'])
    assert p['airfoil_table'] == SC1095
    rotor = Rotor(p)
    assert rotor.airfoil.c81 is not None and rotor.airfoil.mach[-1] == 1.0


def test_shipped_table_kernel_matches_numpy_reference():
    """Check that the shipped table's kernel path matches the numpy reference.

    Kernel == numpy reference to 1e-12 with the shipped C81 (Mach-dependent table, 103 alphas
    by 11 Mach numbers), at 146 kt, so that elements reach past M 0.8.
    """
    rotor = Rotor({'airfoil_table': SC1095, 'inflow_model': 'pitt_peters'})
    for y, u in _kernel_equals_reference(rotor, np.random.default_rng(5), 75.0, 0.25):
        ev = rotor.evaluate(y, u)
        assert ev.mach.max() > 0.8 and ev.mach.min() < 0.3


def _kernel_equals_reference(rotor, rng, speed, collective):
    """Assert kernel == numpy reference at 5 random states of a forward flight.

    Tolerance 1e-12 of max(|ref|, 1); flight at `speed` m/s. Return the (state, inputs) pairs.
    """
    from rotor_dynamics.core.dynamics import Motion
    from rotor_dynamics.core.rotor import RotorInputs

    rotor.hub_offset = np.array([0.4, 0.0, -1.7])
    N = rotor.N
    checked = []
    for _ in range(5):
        y = rotor.initial_state(azimuth=rng.uniform(0, 6.28))
        y[:N] = rng.uniform(-0.1, 0.1, N)
        y[2 * N : 3 * N] = rng.uniform(-1, 1, N)
        u = RotorInputs(
            motion=Motion(velocity=np.array([speed, 1.0, 2.0]), gravity=np.array([0.3, 0.0, 9.8])),
            rotor_speed=27.0,
            collective=collective,
            longitudinal_cyclic=-0.08,
        )
        ref = rotor.derivatives(y, u)
        dy, out, _ = rotor.fast_evaluate(y, rotor.input_vector(u))
        scale = np.maximum(np.abs(ref), 1.0)
        assert np.all(np.abs(dy - ref) <= 1e-12 * scale), np.max(np.abs(dy - ref) / scale)
        checked.append((y, u))
    return checked


def test_schema_rejects_nothing_new_for_tables():
    """Check that the schema rejects nothing new for tables.

    airfoil_table stays a plain string in the schema (the file is read when the rotor is
    built); an unknown choice of the new correction is refused by the schema.
    """
    from rotor_dynamics.core.schema import validate

    with pytest.raises(ParameterError):
        validate({'compressibility_correction': 'karman'})
    assert Path(resolve_data_path(SC1095)).exists()


@pytest.mark.parametrize('uniform', [True, False], ids=['uniform grids', 'irregular grids'])
def test_table_kernel_matches_numpy_on_both_grid_searches(tmp_path, uniform):
    """Check that the table kernel matches numpy on both grid searches.

    The kernel finds a table cell by division on uniform grids (TableAirfoil refines an
    alpha grid that lies on a uniform one) and by bisection otherwise; both equal the numpy
    reference's searchsorted to 1e-12 at 120 kt with stall and reverse flow. The irregular
    table's alphas (-180, -97.3, -13.7, 0.4, 9.1, 41.3, 180) and Mach numbers (0.05, 0.33,
    0.71) lie on no common step, so neither grid is refined.
    """
    rng = np.random.default_rng(3)
    if uniform:
        mach, alpha = (
            np.array([0.0, 0.2, 0.4, 0.6, 0.8]),
            np.array([-180.0, -90.0, -10.0, 0.0, 10.0, 90.0, 180.0]),
        )
    else:
        mach, alpha = (
            np.array([0.05, 0.33, 0.71]),
            np.array([-180.0, -97.3, -13.7, 0.4, 9.1, 41.3, 180.0]),
        )
    cl = np.round(rng.uniform(-1.2, 1.2, (alpha.size, mach.size)), 4)
    cd = np.round(rng.uniform(0.01, 1.5, (alpha.size, mach.size)), 4)
    path = tmp_path / 'grid.c81'
    path.write_text(
        c81_text(
            'GRID',
            [(mach, alpha, cl), (mach, alpha, cd), (mach[:1], alpha[[0, -1]], np.zeros((2, 1)))],
        )
    )
    rotor = Rotor({'airfoil_table': str(path), 'inflow_model': 'pitt_peters', 'num_elements': 30})
    af = rotor.airfoil
    assert (af.alpha_step > 0.0) == uniform and (af.mach_step > 0.0) == uniform
    y, u = _kernel_equals_reference(rotor, rng, 61.7, 0.3)[-1]
    a = np.abs(np.angle(np.exp(1j * rotor.evaluate(y, u).alpha)))
    assert np.any(a > np.pi / 2)  # reverse flow: the alpha + pi branch of the table pass
