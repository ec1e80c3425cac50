"""The evaluator's overview plot (matplotlib, Agg backend).

matplotlib is imported only when a plot is asked for.

One PNG, 3 × 3 panels: left column flap, lag and pitch against time (blade 1, thin, and the
multiblade coordinates: coning and first-harmonic tilt a1, b1, collective and cyclic lag,
collective and cyclic pitch A1s, B1s); middle column every blade's angle against its own azimuth
ψ_k (all samples, coloured by time, so trim changes show as separate loops); right column hub
force, hub moment (published hub frame, x forward, y left, z up along the shaft) and the inflow
states. With `flight` (the demo), a fourth row shows the flight: airspeed, ground speed and wind;
the hub height over the ground and the climb rate; the rotor speed Ω and, with the free rotor
speed, the drive torque.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np


def plot_table(path: str | Path, columns: Sequence[str], table: np.ndarray, num_blades: int,
               title: str | None = None, phases: Sequence[tuple[float, float, str]] = (),
               decimation: int = 1, total: int | None = None, flight: dict | None = None) -> None:
    """Write the overview PNG of an evaluator table (`evaluate.table_columns`).

    `decimation` > 1: the table holds every decimation-th of `total` outputs (a long bag); the
    figure says so under the title. `flight`: series at the table's rows for the fourth row,
    `airspeed`, `ground_speed`, `wind` (m/s), `climb` (m/s), `z_over_r` (hub height / R),
    `rotor_speed_nominal` (rad/s) and optionally `drive_torque` (N m).
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    col = {c: i for i, c in enumerate(columns)}
    t = table[:, col["time"]] - table[0, col["time"]]
    deg = 180.0 / math.pi
    N = num_blades
    psi1 = table[:, col["rotor_azimuth"]]
    rows = 4 if flight is not None else 3
    fig, axes = plt.subplots(rows, 3, figsize=(17, 11 + 3.5 * (rows - 3)),
                             constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    names = {"flap": ("β0 coning", "a1 (aft tilt)", "b1 (tilt to ψ=90°)"),
             "lag": ("ζ0 collective", "ζ1c", "ζ1s"),
             "pitch": ("θ collective", "A1s", "B1s")}
    for row, (what, label) in enumerate((("flap", "flap β"), ("lag", "lag ζ (+ lagging)"),
                                         ("pitch", "pitch θ"))):
        ax_t, ax_p = axes[row, 0], axes[row, 1]
        q = np.stack([table[:, col[f"blade_{k}_{what}"]] for k in range(1, N + 1)], axis=1)
        psik = psi1[:, None] + 2.0 * math.pi * np.arange(N)[None, :] / N
        # multiblade coordinates (flap and pitch sign convention):
        # q_k = q0 − qc cos ψ_k − qs sin ψ_k
        q0 = q.mean(axis=1)
        qc = -2.0 / N * (q * np.cos(psik)).sum(axis=1) if N >= 3 else None
        qs = -2.0 / N * (q * np.sin(psik)).sum(axis=1) if N >= 3 else None
        if what == "lag" and N >= 3:
            qc, qs = -qc, -qs          # lag: ζ_k = ζ0 + ζ1c cos ψ_k + ζ1s sin ψ_k
        ax_t.plot(t, q[:, 0] * deg, lw=0.3, color="0.75", label="blade 1")
        ax_t.plot(t, q0 * deg, lw=1.2, color=colors[0], label=names[what][0])
        if qc is not None:
            ax_t.plot(t, qc * deg, lw=1.2, color=colors[1], label=names[what][1])
            ax_t.plot(t, qs * deg, lw=1.2, color=colors[2], label=names[what][2])
        sc = ax_p.scatter(np.mod(psik, 2.0 * math.pi).ravel() * deg, (q * deg).ravel(),
                          c=np.repeat(t, N), s=1.5, cmap="viridis", linewidths=0)
        ax_t.set_ylabel(f"{label} [deg]")
        ax_p.set_ylabel(f"{label} [deg]")
        ax_p.set_xlim(0, 360)
        ax_p.set_xticks(range(0, 361, 90))
        ax_t.grid(alpha=0.3)
        ax_p.grid(alpha=0.3)
        ax_t.legend(loc="best", fontsize=7, ncol=2)
        if row == 0:
            ax_t.set_title("blade 1 and multiblade coordinates vs time")
            ax_p.set_title("every blade vs its own azimuth ψ_k (0 = aft), colour = time")
        fig.colorbar(sc, ax=ax_p, label="time [s]")
        if row == 2:
            ax_t.set_xlabel("time [s]")
            ax_p.set_xlabel("azimuth ψ_k [deg]")
    if flight is not None:
        _flight_row(axes[3], t, table[:, col["rotor_speed"]], flight)
    ax = axes[0, 2]
    for c, name in zip(("fx", "fy", "fz"), ("F_x (fwd)", "F_y (left)", "F_z (up, shaft)")):
        ax.plot(t, table[:, col[c]] / 1e3, lw=0.8, label=name)
    ax.set_ylabel("hub force [kN]")
    ax.set_title("loads of the blades on the hub (hub frame)")
    ax = axes[1, 2]
    for c, name in zip(("mx", "my", "mz"), ("M_x (roll)", "M_y (pitch)", "M_z (shaft)")):
        ax.plot(t, table[:, col[c]] / 1e3, lw=0.8, label=name)
    ax.set_ylabel("hub moment [kN·m]")
    ax = axes[2, 2]
    for c, name in zip(("lambda0", "lambda_s", "lambda_c"), ("λ0", "λs", "λc")):
        ax.plot(t, table[:, col[c]], lw=0.8, label=name)
    ax.set_ylabel("inflow ratio (÷ ΩR, + down)")
    ax.set_xlabel("time [s]")
    for ax in axes[:3, 2]:
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    shaded = list(axes[:, 0]) + list(axes[:, 2])
    if flight is not None:
        shaded.append(axes[3, 1])
    for i, (start, end, name) in enumerate(phases):
        for ax in shaded:
            if i % 2 == 0:
                ax.axvspan(start, end, color="0.5", alpha=0.08, lw=0)
        axes[rows - 1, 0].text(0.5 * (start + end), 0.01 + 0.05 * (i % 2), name,
                               transform=axes[rows - 1, 0].get_xaxis_transform(),
                               ha="center", va="bottom", fontsize=7, color="0.3")
    if decimation > 1:
        note = (f"decimated: every {decimation}th of {total} outputs plotted "
                f"(the bag and the CSV hold all of them)")
        title = f"{title}\n{note}" if title else note
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def _flight_row(axes, t: np.ndarray, rotor_speed: np.ndarray, flight: dict) -> None:
    """Draw the demo's flight row: speeds and wind, height and climb rate, Ω (and drive)."""
    knot = 0.514444
    ax = axes[0]
    ax.plot(t, flight["airspeed"] / knot, lw=1.2, label="airspeed")
    ax.plot(t, flight["ground_speed"] / knot, lw=1.0, ls="--", label="ground speed")
    ax.plot(t, flight["wind"] / knot, lw=1.0, label="wind (world, from the right)")
    ax.set_ylabel("speed [kt]")
    ax.set_xlabel("time [s]")
    ax.set_title("flight")
    ax = axes[1]
    zr = np.asarray(flight["z_over_r"], float)
    ax.plot(t, zr, lw=1.2, color="C0", label="hub height z/R")
    fin = zr[np.isfinite(zr) & (zr > 0)]
    if fin.size and fin.max() > 3.0 * fin.min():   # a take-off or landing: log, to see z ~ R
        ax.set_yscale("log")
        from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

        ax.yaxis.set_major_locator(FixedLocator([0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500]))
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_ylabel("hub height over the ground z/R")
    ax.set_xlabel("time [s]")
    twin = ax.twinx()
    twin.plot(t, flight["climb"], lw=0.8, color="C3", label="climb rate")
    twin.set_ylabel("climb rate [m/s]", color="C3")
    ax.legend(handles=ax.get_lines() + twin.get_lines(), loc="best", fontsize=7)
    ax = axes[2]
    nominal = flight["rotor_speed_nominal"]
    ax.plot(t, 100.0 * rotor_speed / nominal, lw=1.2, color="C0", label="Ω")
    ax.set_ylabel("rotor speed Ω [% of rotor_speed]")
    ax.set_xlabel("time [s]")
    handles = ax.get_lines()
    if "drive_torque" in flight:
        twin = ax.twinx()
        twin.plot(t, flight["drive_torque"] / 1e3, lw=0.8, color="C3", label="drive torque")
        twin.set_ylabel("drive torque [kN·m]", color="C3")
        handles = handles + twin.get_lines()
    ax.legend(handles=handles, loc="best", fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
