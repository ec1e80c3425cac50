#!/usr/bin/env python3
"""No change in results: the evaluator's CSV against a reference CSV, every number to 1e-12 relative.

    cd /work/main && .venv/bin/python bench/compare_outputs.py [--reference /tmp/lead/demo1/uh60_rotor.csv]
        [--bag /tmp/lead/demo1/uh60_flight] [--csv FILE] [--rtol 1e-12]

Without --csv it first runs the evaluator exactly as the demo does (rotor_dynamics/demo.py calls
`evaluate_bags` with config/uh60.yaml and no overrides):

    rotor-dynamics-eval BAG -o TMP/out --params config/uh60.yaml --csv TMP/out.csv --quiet

and compares TMP/out.csv with the reference: same header, same number of rows, the stamp column
equal as integers, and every other number with |a - b| <= rtol * max(|a|, |b|) (so 0 must equal 0).
Prints the worst relative difference, the number of bit-identical values, and exits 1 on failure.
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", type=Path, default=Path("/tmp/lead/demo1/uh60_rotor.csv"))
    ap.add_argument("--bag", type=Path, default=Path("/tmp/lead/demo1/uh60_flight"))
    ap.add_argument("--csv", type=Path, default=None, help="compare this CSV instead of running the evaluator")
    ap.add_argument("--rtol", type=float, default=1e-12)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="compare-") as tmp:
        new = args.csv
        if new is None:
            new = Path(tmp) / "out.csv"
            cmd = [str(Path(sys.executable).parent / "rotor-dynamics-eval"), str(args.bag), "-o", str(Path(tmp) / "out"),
                   "--params", str(ROOT / "config" / "uh60.yaml"), "--csv", str(new), "--quiet"]
            print("$", " ".join(cmd))
            subprocess.run(cmd, check=True)
        h_ref, ref = read(args.reference)
        h_new, got = read(new)
    problems = []
    if h_ref != h_new:
        problems.append(f"header differs: {h_ref} vs {h_new}")
    if len(ref) != len(got):
        problems.append(f"{len(ref)} reference rows, {len(got)} new rows")
    worst, worst_at, identical, total = 0.0, None, 0, 0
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
            rel = abs(x - y) / max(abs(x), abs(y))
            if rel > worst:
                worst, worst_at = rel, (i, h_ref[j], x, y)
    if worst > args.rtol:
        problems.append(f"worst relative difference {worst:.3g} > {args.rtol:g} at row {worst_at[0]} "
                        f"column {worst_at[1]}: {worst_at[2]!r} vs {worst_at[3]!r}")
    print(f"{len(got)} rows x {len(h_new) - 1} numbers: {identical} of {total} identical as text, "
          f"worst relative difference {worst:.3g} (tolerance {args.rtol:g})")
    for p in problems:
        print("FAIL:", p)
    if not problems:
        print("OK: every number agrees to", args.rtol)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
