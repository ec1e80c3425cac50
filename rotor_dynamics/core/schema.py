"""The one parameter schema of rotor_dynamics.

Every parameter (name, type, unit, default, range, description) is declared here once.
The node turns it into ParameterDescriptors, the offline evaluator and the YAML loader
validate against it, and the README table is generated from it. No ROS imports.

Ranges refuse only what is physically meaningless (DESIGN §5): a non-positive radius, a
negative mass, B outside (0, 1], an unknown hinge sequence. Zero air density, zero hinge
offset, a very stiff spring or a huge speed of sound are legal: they isolate effects.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

DEG = math.pi / 180.0


class ParameterError(ValueError):
    """A parameter value refused by the schema; the message names the parameter and the rule."""


@dataclass(frozen=True)
class Param:
    name: str
    type: str  # 'double', 'integer', 'string', 'bool', 'double_array'
    default: Any
    unit: str
    description: str
    min: float | None = None
    max: float | None = None
    min_open: bool = False  # True: the minimum itself is refused (x > min)
    max_open: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None  # fixed array length
    restart: bool = False  # changing it restarts the blade states

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.min is None and self.max is None:
            return "any" if self.length is None else f"{self.length} values"
        lo = "" if self.min is None else ("(" if self.min_open else "[") + f"{self.min:g}"
        hi = "" if self.max is None else f"{self.max:g}" + (")" if self.max_open else "]")
        if self.min is not None and self.max is not None:
            return f"{lo}, {hi}"
        if self.min is not None:
            return ("> " if self.min_open else ">= ") + f"{self.min:g}"
        return ("< " if self.max_open else "<= ") + f"{self.max:g}"

    def check(self, value: Any) -> Any:
        """Return the value coerced to the schema type, or raise ParameterError with a reason."""
        v = _coerce(self, value)
        values = (v if self.type == "double_array"
                  else [v] if self.type in ("double", "integer") else [])
        if self.length is not None and len(values) != self.length:
            raise ParameterError(f"{self.name}: expected {self.length} values, got {len(values)}")
        for x in values:
            if not math.isfinite(x):
                raise ParameterError(f"{self.name}: {x!r} is not finite")
            if self.min is not None and (x < self.min or (self.min_open and x == self.min)):
                raise ParameterError(f"{self.name}: {x!r} is outside the allowed range "
                                     f"{self.range_text()} {self.unit}".rstrip())
            if self.max is not None and (x > self.max or (self.max_open and x == self.max)):
                raise ParameterError(f"{self.name}: {x!r} is outside the allowed range "
                                     f"{self.range_text()} {self.unit}".rstrip())
        if self.choices and v not in self.choices:
            raise ParameterError(f"{self.name}: {v!r} is not {self.range_text()}")
        return v


def _coerce(p: Param, value: Any) -> Any:
    t = p.type
    if t == "double":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{p.name}: expected a number, got {value!r}")
        return float(value)
    if t == "integer":
        if isinstance(value, bool) or not (isinstance(value, int)
                                           or (isinstance(value, float) and value.is_integer())):
            raise ParameterError(f"{p.name}: expected an integer, got {value!r}")
        return int(value)
    if t == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{p.name}: expected true or false, got {value!r}")
        return value
    if t == "string":
        if not isinstance(value, str):
            raise ParameterError(f"{p.name}: expected a string, got {value!r}")
        return value
    if t == "double_array":
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            raise ParameterError(f"{p.name}: expected a list of numbers, got {value!r}")
        out = []
        for x in value:
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise ParameterError(f"{p.name}: expected a list of numbers, got element {x!r}")
            out.append(float(x))
        return out
    raise AssertionError(t)


SCHEMA: tuple[Param, ...] = (
    Param("hinge_sequence", "string", "LFP", "",
          "hinge order from the hub outwards: LFP, FPL or FLP (seed eqs. 1-7, 8-18, 19-20)",
          choices=("LFP", "FPL", "FLP"), restart=True),
    Param("num_blades", "integer", 4, "", "number of blades N", min=1, max=12, restart=True),
    Param("radius", "double", 8.178, "m",
          "rotor radius R, hub centre to tip", min=0.0, min_open=True),
    Param("chord", "double", 0.527, "m", "blade chord c", min=0.0, min_open=True),
    Param("root_cutout", "double", 1.067, "m",
          "r_c, radius (from the hub centre) where the lifting surface begins", min=0.0),
    Param("tip_loss_factor", "double", 0.97, "",
          "B: lift only inboard of B*R", min=0.0, max=1.0, min_open=True),
    Param("twist", "double", -18.0 * DEG, "rad",
          "linear twist, theta_tw at the tip: theta_t,r = twist * r/R"),
    Param("twist_radii", "double_array", [], "m",
          "optional twist table radii (increasing); overrides twist when given"),
    Param("twist_angles", "double_array", [], "rad", "twist at twist_radii (piecewise linear)"),
    Param("hinge_offset", "double", 0.381, "m",
          "hub centre to the inner hinge (e_zeta for LFP, e_beta for FPL and FLP)", min=0.0),
    Param("hinge_separation", "double", 0.0, "m", "Delta e, inner to outer hinge", min=0.0),
    Param("blade_mass", "double", 116.5, "kg",
          "mass outboard of the inner hinge, uniform along the span unless "
          "mass_radii/mass_per_length are given", min=0.0, min_open=True),
    Param("mass_radii", "double_array", [], "m",
          "optional spanwise mass table radii (from the hub centre, increasing)"),
    Param("mass_per_length", "double_array", [], "kg/m",
          "mass per unit length at mass_radii (piecewise linear, zero outside); overrides "
          "blade_mass"),
    Param("flap_spring", "double", 0.0, "N*m/rad", "K_beta, flap hinge spring (eq. 56b)", min=0.0),
    Param("lag_spring", "double", 0.0, "N*m/rad", "K_zeta, lag hinge spring (eq. 56a)", min=0.0),
    Param("flap_damper", "double", 0.0, "N*m*s/rad",
          "C_beta, flap hinge viscous damper (eq. 56d)", min=0.0),
    Param("lag_damper", "double", 0.0, "N*m*s/rad",
          "C_zeta, lag hinge viscous damper (eq. 56c)", min=0.0),
    Param("flap_spring_reference", "double", 0.0, "rad",
          "beta at which the flap spring is relaxed: its moment is -K_beta (beta - reference) "
          "(eq. 56b, DESIGN 8)"),
    Param("lag_spring_reference", "double", 0.0, "rad",
          "zeta at which the lag spring is relaxed: its moment is -K_zeta (zeta - reference) "
          "(eq. 56a, DESIGN 8)"),
    Param("droop_stop", "double_array", [], "rad",
          "optional flap stop below: [beta_min] (empty: no stop); below it the stop adds "
          "-stop_stiffness (beta - beta_min)"),
    Param("flap_stop", "double_array", [], "rad",
          "optional flap stop above: [beta_max] (empty: no stop)"),
    Param("lag_stop_lead", "double_array", [], "rad",
          "optional lag stop on the lead side: [zeta_min], zeta positive lagging "
          "(empty: no stop)"),
    Param("lag_stop_lag", "double_array", [], "rad",
          "optional lag stop on the lag side: [zeta_max] (empty: no stop)"),
    Param("stop_stiffness", "double", 1.0e6, "N*m/rad",
          "contact stiffness of every hinge stop (an undamped spring, so a bounce conserves "
          "energy)", min=0.0),
    Param("lag_damper_rates", "double_array", [], "rad/s",
          "optional nonlinear lag damper: lag rates (>= 0, increasing); with lag_damper_moments "
          "it overrides lag_damper"),
    Param("lag_damper_moments", "double_array", [], "N*m",
          "damper moment (>= 0) at lag_damper_rates: odd and piecewise linear through (0, 0), "
          "extended beyond the last rate with the last slope, against the lag rate"),
    Param("pitch_flap_coupling", "double", 0.0, "", "K1 in theta = ... - K1*beta (tan delta3)"),
    Param("pitch_lag_coupling", "double", 0.0, "", "K2 in theta = ... - K2*zeta"),
    Param("lag_hinge_pitch_offset", "double", 0.0, "rad",
          "theta_vpo: root collective at which the lag hinge is parallel to the shaft (FPL, "
          "eq. C16)"),
    Param("air_density", "double", 1.225, "kg/m^3",
          "rho; 0 switches the aerodynamics off", min=0.0),
    Param("speed_of_sound", "double", 340.29, "m/s",
          "a, for the element Mach number U/a", min=0.0, min_open=True),
    Param("wind_velocity", "double_array", [0.0, 0.0, 0.0], "m/s",
          "velocity of the air over the ground in the world frame (ENU), used until a wind "
          "message arrives (DESIGN 8); aerodynamics and inflow use the air-relative velocity",
          length=3),
    Param("lift_curve_slope", "double", 5.73, "1/rad",
          "built-in airfoil: lift-curve slope up to stall", min=0.0),
    Param("drag_coefficients", "double_array", [0.008, 0.0, 0.4], "",
          "[d0, d1, d2]: c_d = d0 + d1*alpha + d2*alpha^2 near zero lift (built-in airfoil)",
          length=3),
    Param("compressibility_correction", "string", "none", "",
          "built-in airfoil: none (Mach-free) or prandtl_glauert: lift slope times "
          "1/sqrt(1 - M^2) (faded in from M = 0.05 to 0.3, held above lift_slope_mach_limit) and "
          "Lock's drag rise 20 (M - M_crit)^4, M_crit = drag_divergence_mach - (0.1/80)^(1/3); "
          "docs/equations.md", choices=("none", "prandtl_glauert")),
    Param("lift_slope_mach_limit", "double", 0.75, "",
          "built-in airfoil with prandtl_glauert: the slope factor is held at its value at this "
          "Mach number above it", min=0.3, max=0.95),
    Param("drag_divergence_mach", "double", 0.8, "",
          "built-in airfoil with prandtl_glauert: M_dd at zero lift, where dc_d/dM = 0.1 (0.8: "
          "SC1095, GenHel table)", min=0.3, max=1.0),
    Param("airfoil_table", "string", "", "path",
          "optional table of c_l, c_d over alpha (deg) and optionally Mach: CSV or C81 "
          "(recognised by content); empty: built-in model"),
    Param("num_elements", "integer", 20, "",
          "blade elements (Gauss-Legendre stations) per blade", min=1, max=400),
    Param("inflow_model", "string", "uniform", "",
          "induced velocity: prescribed, uniform (momentum/Glauert) or pitt_peters",
          choices=("prescribed", "uniform", "pitt_peters")),
    Param("inflow_ratio", "double", 0.05, "",
          "induced inflow ratio lambda_i = v_i/(Omega R) for prescribed (positive down through "
          "the disc); initial value otherwise"),
    Param("ground_effect_model", "string", "none", "",
          "none, or cheeseman_bennett: uniform and Pitt-Peters mean induced velocity times "
          "1 - (R/4z)^2/(1 + (mu/lambda0)^2), z the hub height over ground_height from the "
          "odometry position, attitude and hub_position, held at z >= 0.5 R (Cheeseman & Bennett "
          "1955, ARC R&M 3021; DESIGN 8, docs/equations.md)",
          choices=("none", "cheeseman_bennett")),
    Param("ground_height", "double", 0.0, "m",
          "world z (ENU, odometry frame) of flat ground, for the ground effect"),
    Param("rotor_speed", "double", 27.0, "rad/s",
          "nominal Omega (overridden by the rotor joint of controls)", min=0.0),
    Param("rotor_speed_mode", "string", "prescribed", "",
          "prescribed: Omega from the rotor joint velocity of controls; free: Omega is a state, "
          "from the drive torque (rotor joint effort of controls, N*m, positive in the sense "
          "of rotation), the blades' shaft torque and drivetrain_inertia, starting at rotor_speed "
          "(DESIGN 8)", choices=("prescribed", "free")),
    Param("drivetrain_inertia", "double", 0.0, "kg*m^2",
          "free rotor speed: inertia about the shaft of everything turning with the rotor except "
          "the blades", min=0.0),
    Param("rotation_direction", "string", "ccw", "",
          "sense of rotation seen from above: ccw or cw (cw is the mirror image)",
          choices=("ccw", "cw")),
    Param("hub_position", "double_array", [0.425, 0.0, 1.697], "m",
          "hub centre in the base frame (x fwd, y left, z up), relative to the c.g.", length=3),
    Param("shaft_tilt_forward", "double", 3.0 * DEG, "rad",
          "i, forward tilt of the shaft (eq. 4a)", min=-math.pi / 2, max=math.pi / 2),
    Param("shaft_tilt_lateral", "double", 0.0, "rad",
          "j, lateral tilt of the shaft, positive top to the right (T_ji = T_j T_i)",
          min=-math.pi / 2, max=math.pi / 2),
    Param("gravity", "double", 9.80665, "m/s^2", "g", min=0.0),
    Param("imu_includes_gravity", "bool", True, "",
          "IMU linear_acceleration is specific force per REP-145 (reads +g up at rest)"),
    Param("imu_position", "double_array", [0.0, 0.0, 0.0], "m",
          "IMU location in the base frame, relative to the c.g.", length=3),
    Param("azimuth_step", "double", 5.0 * DEG, "rad",
          "integration step as rotor azimuth (dt = step/Omega)",
          min=0.0, max=math.pi / 2, min_open=True),
    Param("publish_rate", "double", 50.0, "Hz", "output rate", min=0.0, max=1000.0, min_open=True),
    Param("input_timeout", "double", 0.5, "s",
          "age after which an input counts as stale", min=0.0, min_open=True),
    Param("hub_frame_id", "string", "rotor_hub", "",
          "frame_id of hub_wrench (x fwd, y left, z up along the shaft)"),
    Param("publish_robot_description", "bool", False, "",
          "node: publish the rotor's URDF on robot_description (std_msgs/String, transient local; "
          "DESIGN 10), again after every parameter change"),
)

BY_NAME: dict[str, Param] = {p.name: p for p in SCHEMA}


def defaults() -> dict[str, Any]:
    return {p.name: (list(p.default) if isinstance(p.default, list) else p.default)
            for p in SCHEMA}


def check_consistency(v: Mapping[str, Any]) -> None:
    """Rules that involve more than one parameter; raise ParameterError naming them."""
    R = v["radius"]
    if v["hinge_offset"] + v["hinge_separation"] >= R:
        raise ParameterError(
            f"hinge_offset + hinge_separation ({v['hinge_offset'] + v['hinge_separation']:g} m) "
            f"must be less than radius ({R:g} m)")
    if v["root_cutout"] >= R * v["tip_loss_factor"]:
        raise ParameterError(f"root_cutout ({v['root_cutout']:g} m) must be less than "
                             f"tip_loss_factor*radius ({R * v['tip_loss_factor']:g} m)")
    _check_table(v, "twist_radii", "twist_angles")
    _check_table(v, "mass_radii", "mass_per_length")
    if v["mass_per_length"]:
        if any(x < 0 for x in v["mass_per_length"]):
            raise ParameterError("mass_per_length: values must be >= 0 kg/m")
        e = v["hinge_offset"]
        if v["mass_radii"][-1] <= e or v["mass_radii"][0] >= R:
            raise ParameterError(f"mass_radii: the table must overlap the blade span "
                                 f"[{e:g}, {R:g}] m")
    stops = ("droop_stop", "flap_stop", "lag_stop_lead", "lag_stop_lag")
    for name in stops:
        if len(v[name]) > 1:
            raise ParameterError(f"{name}: give one angle, or none for no stop "
                                 f"(got {len(v[name])} values)")
    for lo, hi in (stops[:2], stops[2:]):
        if v[lo] and v[hi] and v[lo][0] >= v[hi][0]:
            raise ParameterError(f"{lo} ({v[lo][0]:g} rad) must be less than "
                                 f"{hi} ({v[hi][0]:g} rad)")
    rates, moments = v["lag_damper_rates"], v["lag_damper_moments"]
    if len(rates) != len(moments):
        raise ParameterError(f"lag_damper_rates and lag_damper_moments must have the same "
                             f"length ({len(rates)} != {len(moments)})")
    if rates:
        if rates[0] < 0.0 or any(b <= a for a, b in zip(rates, rates[1:])):
            raise ParameterError("lag_damper_rates: rates must be >= 0 and strictly increasing")
        if any(m < 0.0 for m in moments):
            raise ParameterError("lag_damper_moments: moments must be >= 0 N*m "
                                 "(a damper takes energy out)")
        if rates == [0.0]:
            raise ParameterError("lag_damper_rates: a table needs a point at a rate > 0")
        if rates[0] == 0.0 and moments[0] != 0.0:
            raise ParameterError("lag_damper_moments: the moment at zero rate must be 0 "
                                 "(the table is odd)")
    if v["airfoil_table"]:
        from .airfoil import check_table   # reads the file: a broken table is a refused parameter
        check_table(v["airfoil_table"])


def _check_table(v: Mapping[str, Any], xs: str, ys: str) -> None:
    x, y = v[xs], v[ys]
    if len(x) != len(y):
        raise ParameterError(f"{xs} and {ys} must have the same length ({len(x)} != {len(y)})")
    if len(x) == 1:
        raise ParameterError(f"{xs}: a table needs at least two points")
    if any(b <= a for a, b in zip(x, x[1:])):
        raise ParameterError(f"{xs}: radii must be strictly increasing")


def validate(values: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Return a complete, checked parameter dict: `base` (defaults if None) updated by `values`.

    Unknown names and bad values raise ParameterError; nothing is changed on error.
    """
    out = dict(defaults() if base is None else base)
    for name, value in values.items():
        if name not in BY_NAME:
            raise ParameterError(f"unknown parameter {name!r}")
        out[name] = BY_NAME[name].check(value)
    check_consistency(out)
    return out


def _fmt_default(p: Param) -> str:
    v = p.default
    if p.type == "double":
        return f"{v:.6g}"
    if p.type == "double_array":
        return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"
    if p.type == "string":
        return f"`{v}`" if v else '""'
    return str(v).lower() if isinstance(v, bool) else str(v)


def markdown_table() -> str:
    """Return the README parameter table, generated from SCHEMA so that the two cannot drift."""
    rows = ["| name | type | unit | default | allowed | meaning |", "|---|---|---|---|---|---|"]
    for p in SCHEMA:
        extra = " Restarts the blade states." if p.restart else ""
        rows.append(f"| `{p.name}` | {p.type} | {p.unit or '–'} | {_fmt_default(p)} "
                    f"| {p.range_text()} | {p.description}.{extra} |")
    return "\n".join(rows)


if __name__ == "__main__":  # python -m rotor_dynamics.core.schema > table.md
    print(markdown_table())
