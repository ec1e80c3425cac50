"""The core's inertia dynamics against the independent sympy Lagrange derivation.

The derivation is test/oracles/lagrange.py.

Both evaluate Lagrange's equations (25a-b) for the same rigid blade; they differ only in
round-off, so 1e-9 relative (of the largest term scale) is a tight but safe bound.
"""
import numpy as np
import pytest

from core_adapter import core_accelerations, random_case
from oracles import lagrange


@pytest.mark.parametrize("seq", ["LFP", "FPL", "FLP"])
def test_core_matches_lagrange_at_random_states(seq):
    rng = np.random.default_rng({"LFP": 1, "FPL": 2, "FLP": 3}[seq])
    for _ in range(25):
        p, s = random_case(rng, seq)
        ref = np.array(lagrange.accelerations(seq, p, s))
        got = np.array(core_accelerations(seq, p, s))
        scale = np.max(np.abs(ref)) + 1.0
        assert np.allclose(got, ref, rtol=1e-9, atol=1e-9 * scale), (seq, got, ref)
