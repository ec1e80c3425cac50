"""Evaluate the core's flap-lag accelerations with the oracle interface.

The interface is test/oracles/INTERFACE.md.
"""
import numpy as np

from rotor_dynamics.core.blade import BladeProperties, SegmentMass
from rotor_dynamics.core.dynamics import HingeRestraints, Motion, assemble, solve2


def core_accelerations(seq, p, s):
    props = BladeProperties(p["e"], p["de"], SegmentMass(p["m"], p["M"], p["I"]),
                            SegmentMass(p["m_de"], p["M_de"], p["I_de"]))
    motion = Motion(velocity=np.array(s["v"], float), acceleration=np.array(s["a"], float),
                    omega=np.array(s["w"], float), omega_dot=np.array(s["w_d"], float),
                    gravity=np.array(s["g"], float), hub_offset=np.array(s["l"], float))

    def one(x):
        return np.array([float(x)])

    fpl = seq == "FPL"
    sysm = assemble(seq, props,
                    HingeRestraints(p["K_beta"], p["K_zeta"], p["C_beta"], p["C_zeta"]), motion,
                    one(s["psi"]), s["Omega"],
                    s["Omega_d"], one(s["beta"]), one(s["zeta"]), one(s["beta_d"]),
                    one(s["zeta_d"]), one(s["theta"]) if fpl else None,
                    one(s["theta_d"]) if fpl else None, one(s["theta_dd_c"]) if fpl else None,
                    s["K1"], s["K2"])
    rhs = sysm.rhs + np.array([s["Q_extra"]], float)
    acc = solve2(sysm.mass_matrix, rhs)[0]
    return float(acc[0]), float(acc[1])


def random_case(rng, seq, big=True):
    """Return a random state with every input non-zero and large angles."""

    def u(a, b):
        return float(rng.uniform(a, b))

    def vec(s):
        return [u(-s, s) for _ in range(3)]

    p = dict(e=u(0.1, 0.6), de=u(0.05, 0.4), m=u(50, 120), K_beta=u(0, 5e4), K_zeta=u(0, 5e4),
             C_beta=u(0, 3e3), C_zeta=u(0, 3e3))
    L = u(5, 9)
    p["M"] = p["m"] * L / 2 * u(0.8, 1.2)
    p["I"] = p["m"] * L**2 / 3 * u(0.8, 1.2)
    p["m_de"] = u(2, 10)
    p["M_de"] = p["m_de"] * p["de"] / 2
    p["I_de"] = p["m_de"] * p["de"] ** 2 / 3
    ang = 0.8 if big else 0.1
    s = dict(beta=u(-ang, ang), zeta=u(-ang, ang), beta_d=u(-5, 5), zeta_d=u(-5, 5),
             psi=u(0, 6.28), Omega=u(15, 40), Omega_d=u(-5, 5), theta=u(-0.5, 0.5),
             theta_d=u(-5, 5), theta_dd_c=u(-50, 50), K1=u(-0.5, 0.5), K2=u(-0.5, 0.5), v=vec(60),
             a=vec(10), w=vec(1.5), w_d=vec(3), l=vec(2), g=vec(9.8),
             Q_extra=[u(-3e4, 3e4), u(-3e4, 3e4)])
    return p, s
