#!/usr/bin/env python3
"""No change in results: the evaluator's CSV vs a reference CSV, every number to 1e-12 relative.

    .venv/bin/python bench/compare_outputs.py --reference REF.csv [--bag demo_output/uh60_flight]
        [--set K=V ...] [--csv FILE] [--rtol 1e-12]

Without --csv it first runs the evaluator on BAG with config/uh60.yaml and the --set overrides:

    rotor-dynamics-eval BAG -o TMP/out --params config/uh60.yaml [--set K=V ...] --csv TMP/out.csv

The demo evaluates its main flight with `--set ground_effect_model=cheeseman_bennett --set
ground_height=0` (and its engine-failure flight with `--set rotor_speed_mode=free`): pass the
same overrides to compare with a demo CSV.

and compares TMP/out.csv with the reference: same header, same number of rows, the stamp column
equal as integers, and every other number with |a - b| <= rtol * s, where s is the scale of the
quantity over the whole run: the largest |component| of the hub force for fx, fy, fz, of the hub
moment for mx, my, mz, and the largest |value| of the column for every other column. A pointwise
max(|a|, |b|) is no scale for a signal that crosses zero: the in-plane hub force of a 4-bladed
rotor is a residual of ~1e5 N blade forces, 5e-11 N in hover, whose sign round-off decides.
Prints the worst difference on that scale, the worst pointwise relative difference (for
information), the number of bit-identical values, and exits 1 on failure.

The reference is the CSV of the same command run before the change: `make demo` writes the bag
and demo_output/uh60_rotor.csv; copy that CSV aside before editing and pass it as --reference.
"""
from __future__ import annotations

import argparse
import csv
import math
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def read(path: Path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


GROUPS = (("fx", "fy", "fz"), ("mx", "my", "mz"))


def scales(header: list[str], rows: list[list[str]]) -> list[float]:
    """Per column, the scale of its quantity over the run (see the module docstring)."""
    peak = [max((abs(float(r[j])) for r in rows if not math.isnan(float(r[j]))), default=0.0)
            for j in range(len(header))]
    index = {name: j for j, name in enumerate(header)}
    for group in GROUPS:
        if all(g in index for g in group):
            s = max(peak[index[g]] for g in group)
            for g in group:
                peak[index[g]] = s
    return peak


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", type=Path, required=True,
                    help="CSV of the same run before the change")
    ap.add_argument("--bag", type=Path, default=ROOT / "demo_output" / "uh60_flight",
                    help="input bag (make demo)")
    ap.add_argument("--csv", type=Path, default=None,
                    help="compare this CSV instead of running the evaluator")
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--set", action="append", default=[], metavar="K=V",
                    help="parameter override passed to rotor-dynamics-eval (repeatable)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="compare-") as tmp:
        new = args.csv
        if new is None:
            new = Path(tmp) / "out.csv"
            cmd = [str(Path(sys.executable).parent / "rotor-dynamics-eval"), str(args.bag),
                   "-o", str(Path(tmp) / "out"),
                   "--params", str(ROOT / "config" / "uh60.yaml"), "--csv", str(new), "--quiet"]
            for kv in args.set:
                cmd += ["--set", kv]
            print("$", " ".join(cmd))
            subprocess.run(cmd, check=True)
        h_ref, ref = read(args.reference)
        h_new, got = read(new)
    problems = []
    if h_ref != h_new:
        problems.append(f"header differs: {h_ref} vs {h_new}")
    if len(ref) != len(got):
        problems.append(f"{len(ref)} reference rows, {len(got)} new rows")
    scale = scales(h_ref, ref)
    worst, worst_at, pointwise, identical, total = 0.0, None, 0.0, 0, 0
    for i, (a, b) in enumerate(zip(ref, got)):
        if int(a[0]) != int(b[0]):
            problems.append(f"row {i}: stamp {a[0]} vs {b[0]}")
            break
        for j in range(1, len(h_ref)):
            x, y = float(a[j]), float(b[j])
            total += 1
            if x == y or (math.isnan(x) and math.isnan(y)):
                identical += a[j] == b[j]
                continue
            pointwise = max(pointwise, abs(x - y) / max(abs(x), abs(y)))
            rel = abs(x - y) / scale[j] if scale[j] > 0 else math.inf
            if rel > worst:
                worst, worst_at = rel, (i, h_ref[j], x, y)
    if worst > args.rtol:
        problems.append(f"worst relative difference {worst:.3g} > {args.rtol:g} "
                        f"at row {worst_at[0]} column {worst_at[1]}: "
                        f"{worst_at[2]!r} vs {worst_at[3]!r}")
    print(f"{len(got)} rows x {len(h_new) - 1} numbers: {identical} of {total} identical as text, "
          f"worst difference / scale {worst:.3g} (tolerance {args.rtol:g}); "
          f"worst pointwise relative difference {pointwise:.3g}")
    for p in problems:
        print("FAIL:", p)
    if not problems:
        print("OK: every number agrees to", args.rtol)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
