"""The shipped parameter files load through the one schema and carry the sourced numbers."""
import math

import pytest

from rotor_dynamics.config import config_dir, load_parameters
from rotor_dynamics.core.blade import blade_properties
from rotor_dynamics.core.rotor import Rotor

CONFIGS = ["uh60", "ch47_forward", "ch47_aft", "generic_flp"]


@pytest.mark.parametrize("name", CONFIGS)
def test_config_loads_and_builds(name):
    p = load_parameters([config_dir() / f"{name}.yaml"])
    Rotor(p)


def test_uh60_mass_table_reproduces_genhel_moments():
    # GenHel H60_constants: 116.5 kg, M_beta 385.7 kg m, I_beta 2050.8 kg m^2 (REFERENCE-DATA
    # §2.1); 0.5 % asked.
    b = blade_properties(load_parameters(["uh60"]))
    assert b.de == 0.0
    for got, want in ((b.outer.m, 116.5), (b.outer.M, 385.7), (b.outer.I, 2050.8)):
        assert abs(got / want - 1) < 0.005
    # Derived in REFERENCE-DATA: e M_beta / I_beta = 0.0716, nu_beta = 1.035/rev
    assert abs(b.e * b.outer.M / b.outer.I - 0.0716) < 5e-4
    assert abs(math.sqrt(1 + b.e * b.outer.M / b.outer.I) - 1.035) < 1e-3


def test_ch47_pair_is_a_mirror_pair():
    f, a = load_parameters(["ch47_forward"]), load_parameters(["ch47_aft"])
    assert f["hinge_sequence"] == a["hinge_sequence"] == "FPL"
    assert {f["rotation_direction"], a["rotation_direction"]} == {"ccw", "cw"}
    # Lock number about 8 (REFERENCE-DATA §2.2): gamma = rho a c R^4 / I_beta about the flap hinge
    b = blade_properties(f)
    I_flap = b.outer.I + 2 * b.de * b.outer.M + b.de**2 * b.outer.m + b.inner.I
    gamma = f["air_density"] * f["lift_curve_slope"] * f["chord"] * f["radius"] ** 4 / I_flap
    assert 7.5 < gamma < 8.5
