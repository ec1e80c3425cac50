"""The printed equations of NASA TM-100023 against an independent Lagrange derivation.

The printed ones are test/oracles/printed.py, the derivation test/oracles/lagrange.py; and the
seed's own limiting cases.

(a) printed equations with the errata of docs/errata.md applied == Lagrange oracle
(b) limiting cases 33-34, 35-36, 37 == full printed-corrected equations under their conditions
(c) the UNcorrected printed equations == Lagrange oracle whenever the inputs that trigger the
    errata are zero (so the errata list is complete), and every erratum is needed.
"""
from __future__ import annotations

import pathlib
import re
import sys

import numpy as np
import pytest

HERE = pathlib.Path(__file__).resolve().parent
ORACLES = HERE / "oracles"
ERRATA_MD = HERE.parent / "docs" / "errata.md"
if str(HERE) not in sys.path:  # conftest.py normally does this
    sys.path.insert(0, str(HERE))

from oracles import printed  # noqa: E402
import required_deps  # noqa: E402

SEQUENCES = ("LFP", "FPL", "FLP")
N_STATES = 20
REL = 1e-9

# the oracle is required (conftest stops the session without it); this skips only under
# ROTOR_DYNAMICS_ALLOW_SKIPS=1
needs_lagrange = required_deps.skip_unless("oracle")


def _lagrange():
    from oracles import lagrange  # noqa: WPS433
    return lagrange


VEC = ("v", "a", "w", "w_d", "l", "g", "Q_extra")


def random_case(rng, zero=()):
    """Return a random case: large angles, all aircraft-motion inputs non-zero, hub offsets.

    Also Omega_dot != 0, theta_dot != 0; physically consistent mass moments (I m >= M^2).
    """
    U = lambda a: float(rng.uniform(-a, a))  # noqa: E731
    m = rng.uniform(20.0, 60.0)
    L = rng.uniform(4.0, 8.0)
    M = m * L / 2 * rng.uniform(0.8, 1.2)
    de = rng.uniform(0.05, 0.4)
    m_de = rng.uniform(1.0, 5.0)
    M_de = m_de * de / 2
    p = dict(e=rng.uniform(0.1, 0.5), de=de, m=m, M=M, I=M * M / m * rng.uniform(1.2, 1.5),
             m_de=m_de, M_de=M_de, I_de=M_de ** 2 / m_de * 1.3,
             K_beta=rng.uniform(0, 1e3), K_zeta=rng.uniform(0, 1e3),
             C_beta=rng.uniform(0, 1e2), C_zeta=rng.uniform(0, 1e2))
    s = dict(beta=U(1.2), zeta=U(1.0), beta_d=U(3), zeta_d=U(3), psi=U(np.pi),
             Omega=rng.uniform(5, 30), Omega_d=U(5),
             theta=U(1.0), theta_d=U(3), theta_dd_c=U(10), K1=U(0.5), K2=U(0.5),
             v=tuple(U(30) for _ in range(3)), a=tuple(U(10) for _ in range(3)),
             w=tuple(U(1.5) for _ in range(3)), w_d=tuple(U(3) for _ in range(3)),
             l=tuple(U(3) for _ in range(3)), g=tuple(U(10) for _ in range(3)),
             Q_extra=(U(500), U(500)),
             theta_driven=True)  # the printed form: F-P-L virtual displacements at fixed theta
    for k in zero:
        if k in VEC:
            s[k] = (0.0,) * len(s[k])
        elif k in p:
            p[k] = 0.0
        else:
            s[k] = 0.0
    return p, s


def _close(x, y, rel=REL):
    x, y = np.asarray(x, float), np.asarray(y, float)
    scale = max(1.0, float(np.max(np.abs(y))))
    return float(np.max(np.abs(x - y))) <= rel * scale, float(np.max(np.abs(x - y))) / scale


def _cases(seed, n=N_STATES, zero=()):
    rng = np.random.default_rng(seed)
    return [random_case(rng, zero) for _ in range(n)]


# ------------------------------------------------------------------------------------------
# (a) printed + errata == Lagrange
# ------------------------------------------------------------------------------------------
@needs_lagrange
@pytest.mark.parametrize("seq", SEQUENCES)
def test_corrected_printed_matches_lagrange(seq):
    lag = _lagrange()
    for i, (p, s) in enumerate(_cases(100 + SEQUENCES.index(seq))):
        ok, err = _close(printed.accelerations(seq, p, s, corrected=True),
                         lag.accelerations(seq, p, s))
        assert ok, f"{seq} state {i}: relative discrepancy {err:.3e}"


# ------------------------------------------------------------------------------------------
# (b) limiting cases printed by the seed
# ------------------------------------------------------------------------------------------
def test_eqs_33_34_colocated_lfp():
    """Eqs. 33-34 == eqs. 26-27 (+A2) with De = 0 (no segment between the hinges)."""
    for i, (p, s) in enumerate(_cases(200, zero=("de", "m_de", "M_de", "I_de"))):
        ok, err = _close(printed.lfp_colocated_33_34("LFP", p, s),
                         printed.accelerations("LFP", p, s, corrected=True))
        assert ok, f"state {i}: {err:.3e}"


def test_eqs_35_36_flp_without_aircraft_motion():
    """Check eqs. 35-36 (FLP) without aircraft motion.

    Eqs. 35-36 == eqs. 31-32 + A4 with no aircraft motion (a = w = w_dot = 0; v and l then
    drop out).
    """
    for i, (p, s) in enumerate(_cases(300, zero=("a", "w", "w_d"))):
        ok, err = _close(printed.flp_no_aircraft_35_36("FLP", p, s),
                         printed.accelerations("FLP", p, s, corrected=True))
        assert ok, f"state {i}: {err:.3e}"


@pytest.mark.parametrize("seq", SEQUENCES)
def test_eq_37_colocated_same_inertia(seq):
    """Check eq. 37 with colocated hinges and the same inertia.

    Lag locked (zeta = zeta_dot = zeta_ddot = 0, lag DOF removed), De = 0 and the same e, M, I
    about the flap hinge: every sequence gives eq. 37.
    """
    for i, (p, s) in enumerate(_cases(400, zero=("de", "m_de", "M_de", "I_de"))):
        b37, z37 = printed.flap_only_37(seq, p, s)
        assert z37 == 0.0
        ok, err = _close(printed.beta_ddot_lag_locked(seq, p, s, corrected=True), b37)
        assert ok, f"{seq} state {i}: {err:.3e}"


@pytest.mark.parametrize("seq", SEQUENCES)
def test_eq_37_separated_hinges_equivalent_inertia(seq):
    """Check eq. 37 with separated hinges and the equivalent inertia.

    Same with De != 0: with the lag hinge locked the blade is one rigid body about the flap
    hinge.  L-F-P: flap hinge at e_zeta + De, moments M_beta, I_beta.  F-P-L / F-L-P: flap hinge at
    e_beta, moments M = M_De + De m + M_zeta, I = I_De + De^2 m + 2 De M_zeta + I_zeta.
    """
    for i, (p, s) in enumerate(_cases(500)):
        if seq == "LFP":
            p37 = dict(p, e=p["e"] + p["de"])
        else:
            p37 = dict(p, M=p["M_de"] + p["de"] * p["m"] + p["M"],
                       I=p["I_de"] + p["de"] ** 2 * p["m"] + 2 * p["de"] * p["M"] + p["I"])
        ok, err = _close(printed.beta_ddot_lag_locked(seq, p, s, corrected=True),
                         printed.flap_only_37(seq, p37, s)[0])
        assert ok, f"{seq} state {i}: {err:.3e}"


@pytest.mark.parametrize("seq", SEQUENCES)
def test_eq_37_all_sequences_identical(seq):
    """The three sequences collapse to the same flapping dynamics (eq. 37)."""
    for i, (p, s) in enumerate(_cases(600, zero=("de", "m_de", "M_de", "I_de"))):
        ref = printed.beta_ddot_lag_locked("FLP", p, s, corrected=True)
        ok, err = _close(printed.beta_ddot_lag_locked(seq, p, s, corrected=True), ref)
        assert ok, f"{seq} state {i}: {err:.3e}"


# ------------------------------------------------------------------------------------------
# (c) completeness and necessity of the errata list
# ------------------------------------------------------------------------------------------
TRIGGER_FREE = {
    # every erratum (E1-E22) multiplies De: with De = 0 the printed text is exact
    "De=0": ("de",),
    # every erratum needs a body rate, a body angular acceleration or a_z as well
    "no a, w, w_dot": ("a", "w", "w_d"),
}


@needs_lagrange
@pytest.mark.parametrize("seq", SEQUENCES)
@pytest.mark.parametrize("cond", sorted(TRIGGER_FREE))
def test_uncorrected_printed_exact_without_triggers(seq, cond):
    lag = _lagrange()
    for i, (p, s) in enumerate(_cases(700 + SEQUENCES.index(seq), zero=TRIGGER_FREE[cond])):
        ok, err = _close(printed.accelerations(seq, p, s), lag.accelerations(seq, p, s))
        assert ok, f"{seq} [{cond}] state {i}: {err:.3e}"


@needs_lagrange
def test_lfp_printed_exact_everywhere():
    """Eqs. 26, 27, A2, C3 have no erratum (after the OCR readings)."""
    lag = _lagrange()
    for i, (p, s) in enumerate(_cases(800)):
        ok, err = _close(printed.accelerations("LFP", p, s), lag.accelerations("LFP", p, s))
        assert ok, f"state {i}: {err:.3e}"


@needs_lagrange
@pytest.mark.parametrize("key", sorted(printed.ERRATA, key=lambda k: int(k[1:])))
def test_each_erratum_is_needed(key):
    """Leaving any single correction out breaks the agreement (the list is minimal)."""
    lag = _lagrange()
    seq = "FLP" if printed.ERRATA[key].startswith("eq. 32") else "FPL"
    others = set(printed.ERRATA) - {key}
    worst = 0.0
    for p, s in _cases(900, n=5):
        worst = max(worst, _close(printed.accelerations(seq, p, s, corrected=others),
                                  lag.accelerations(seq, p, s))[1])
    assert worst > 1e-6, f"{key} makes no difference ({worst:.2e})"


def test_errata_doc_lists_exactly_the_applied_corrections():
    text = ERRATA_MD.read_text(encoding="utf-8")
    rows = set(re.findall(r"^\|\s*(E\d+)\s*\|", text, flags=re.M))
    assert rows == set(printed.ERRATA)
    src = (ORACLES / "printed.py").read_text(encoding="utf-8")
    assert set(re.findall(r"_fix\('(E\d+)'", src)) == set(printed.ERRATA)


def test_uncorrected_differs_from_corrected_only_with_triggers():
    """Sanity: without the oracle, corrected and printed coincide when De = 0."""
    for seq in SEQUENCES:
        for p, s in _cases(1000, n=5, zero=("de",)):
            ok, err = _close(printed.accelerations(seq, p, s),
                             printed.accelerations(seq, p, s, corrected=True))
            assert ok, f"{seq}: {err:.3e}"


# inputs whose zeroing (besides De = 0) removes each erratum's effect; see docs/errata.md
TRIGGERS = {
    "E1": ("a",), "E2": ("w",), "E3": ("w", "w_d"), "E4": ("w", "w_d"), "E5": ("w",), "E6": ("w",),
    "E7": ("zeta_d",), "E8": ("zeta_d",), "E9": ("beta_d",),
    "E10": ("a",), "E11": ("w",), "E12": ("w", "w_d"), "E13": ("w", "w_d"), "E14": ("w",),
    "E15": ("w",), "E16": ("zeta_d",), "E17": ("zeta_d",), "E18": ("beta_d",),
    "E19": ("theta_d",), "E20": ("theta_d",), "E21": ("theta",), "E22": ("zeta_d",),
}


@needs_lagrange
@pytest.mark.parametrize("key", sorted(TRIGGERS, key=lambda k: int(k[1:])))
def test_each_erratum_silent_without_its_trigger(key):
    """Check that each erratum is silent without its trigger.

    With only erratum `key` left as printed, the printed equations are exact as soon as the
    inputs that trigger it are zero.
    """
    assert set(TRIGGERS) == set(printed.ERRATA)
    lag = _lagrange()
    seq = "FLP" if printed.ERRATA[key].startswith("eq. 32") else "FPL"
    others = set(printed.ERRATA) - {key}
    for i, (p, s) in enumerate(_cases(1100, n=5, zero=TRIGGERS[key])):
        ok, err = _close(printed.accelerations(seq, p, s, corrected=others),
                         lag.accelerations(seq, p, s))
        assert ok, f"{key} {seq} state {i}: {err:.3e}"
