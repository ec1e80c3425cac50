"""Mutation testing of one product module with mutmut, on a copy of the source tree.

    python mutation/run.py MODULE [--jobs N] [--fresh | --survivors]

MODULE is a key of `TARGETS`. The tree git would put in a clone (tracked and untracked-but-not-
ignored files) is copied to build/mutation/MODULE/, a [mutmut] section naming the one file to
mutate and the test files that cover it is appended to the copy's setup.cfg, and `mutmut run`
runs there. A re-run keeps mutmut's cache: only changed functions, and the functions that new
or changed tests call, are re-tested, so a plain re-run after adding tests gives complete counts.
--survivors re-runs only the last run's survivors (quick, but mutmut then marks the other
mutants of functions that changed tests call as "not checked"); --fresh starts from nothing.
The summary (counts, score, every surviving mutant's diff) is printed and written to
build/mutation/MODULE/summary.txt.

mutmut 3 mutates the bodies of functions and methods (not module-level tables such as
schema.SCHEMA) and reroutes every mutated function through a trampoline. That breaks numba:
`core/kernel.py` is therefore not mutated. It is held to the numpy reference path (core/rotor.py,
dynamics.py, airfoil.py, inflow.py, kinematics.py) at 1e-12 by test/test_kernel.py, which is in
the selection of every reference module: a mutant of the reference path that the physics tests
would only see through the kernel is killed there, and a drift of the kernel fails the same test.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent

# module -> (file to mutate, test files that exercise it in-process). Tests that reach the module
# only through a subprocess (the CLIs, the node as a process) are left out: mutmut's per-test
# coverage cannot see into them, and they cost seconds each.
CORE_TESTS = ["test/test_kernel.py", "test/test_core_physics.py",
              "test/test_dynamics_vs_lagrange.py", "test/test_aero_validation.py",
              "test/test_mutation_kills.py"]
TARGETS = {
    "frames": ("rotor_dynamics/frames.py",
               ["test/test_pipeline.py", "test/test_trim.py", "test/test_mutation_kills.py"]),
    "schema": ("rotor_dynamics/core/schema.py",
               ["test/test_configs.py", "test/test_readme.py", "test/test_mutation_kills.py"]),
    "config": ("rotor_dynamics/config.py",
               ["test/test_configs.py", "test/test_trim.py", "test/test_mutation_kills.py"]),
    "inflow": ("rotor_dynamics/core/inflow.py", CORE_TESTS),
    "airfoil": ("rotor_dynamics/core/airfoil.py", CORE_TESTS),
    "blade": ("rotor_dynamics/core/blade.py",
              CORE_TESTS + ["test/test_configs.py", "test/test_blade_layout.py"]),
    "kinematics": ("rotor_dynamics/core/kinematics.py", CORE_TESTS),
    "dynamics": ("rotor_dynamics/core/dynamics.py", CORE_TESTS),
    "rotor": ("rotor_dynamics/core/rotor.py", CORE_TESTS + ["test/test_pipeline.py"]),
    "trim": ("rotor_dynamics/core/trim.py", ["test/test_trim.py", "test/test_mutation_kills.py"]),
    "pipeline": ("rotor_dynamics/pipeline.py",
                 ["test/test_pipeline.py", "test/test_trim.py", "test/test_evaluate.py",
                  "test/test_mutation_kills.py"]),
}
STATUSES = ("killed", "survived", "timeout", "suspicious", "no tests", "skipped", "segfault",
            "not checked", "caught by type check")


def copy_tree(work: Path) -> None:
    """Copy the files a clone would have over `work` (mutmut's own mutants/ dir is kept)."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file() and not name.startswith("mutation/"):
            dst = work / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)


def write_config(work: Path, target: str, tests: list[str]) -> None:
    """Append the [mutmut] section for this module to the copy's setup.cfg."""
    existing = [t for t in tests if (ROOT / t).exists()]
    lines = ["", "[mutmut]", "source_paths=rotor_dynamics", f"only_mutate={target}",
             "also_copy=", "    config", "    resource", "    docs", "    .ci", "    package.xml",
             "    setup.py", "    README.md",
             "pytest_add_cli_args_test_selection="] + [f"    {t}" for t in existing] + [
             # a selftest of the harness is not evidence about the product
             "pytest_add_cli_args=", "    -p", "    no:cacheprovider",
             "    -m", "    not selftest",
             "timeout_multiplier=5.0", "timeout_constant=30.0"]
    with open(work / "setup.cfg", "a", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


def summarize(work: Path, module: str, target: str) -> str:
    """Return counts by status, the score, and the diff of every surviving or timed-out mutant."""
    env = dict(os.environ)
    res = subprocess.run([str(BIN / "mutmut"), "results", "--all", "true"], cwd=work, env=env,
                         capture_output=True, text=True)
    counts = {s: 0 for s in STATUSES}
    survivors = []
    for line in res.stdout.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if not name:
            continue
        counts[status] = counts.get(status, 0) + 1
        if status in ("survived", "timeout", "suspicious", "no tests"):
            survivors.append((name, status))
    total = sum(counts.values())
    out = [f"mutmut {module} ({target}): {total} mutants, "
           + ", ".join(f"{k} {v}" for k, v in counts.items() if v)]
    killed = counts["killed"] + counts["caught by type check"]
    if total:
        out.append(f"killed / total = {killed}/{total} = {killed / total:.1%} "
                   "(before removing equivalent mutants)")
    for name, status in survivors:
        show = subprocess.run([str(BIN / "mutmut"), "show", name], cwd=work, env=env,
                              capture_output=True, text=True)
        out += ["", f"## {name}: {status}", show.stdout.rstrip()]
    (work / "summary.json").write_text(json.dumps({"module": module, "counts": counts,
                                                    "survivors": survivors}, indent=1))
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("module", choices=sorted(TARGETS))
    ap.add_argument("--jobs", type=int, default=1, help="mutmut --max-children (default 1)")
    ap.add_argument("--fresh", action="store_true", help="discard mutmut's cache for this module")
    ap.add_argument("--summary-only", action="store_true", help="print the last run's summary")
    ap.add_argument("--survivors", action="store_true",
                    help="re-run only the last run's surviving mutants (after adding tests)")
    args = ap.parse_args()
    target, tests = TARGETS[args.module]
    work = ROOT / "build" / "mutation" / args.module
    if not args.summary_only:
        if args.fresh and work.exists():
            shutil.rmtree(work)
        work.mkdir(parents=True, exist_ok=True)
        copy_tree(work)
        write_config(work, target, tests)
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1")
        env.pop("PYTHONPATH", None)      # the tests put the copy (mutants/) first on sys.path
        names = []
        if args.survivors:
            names = [n for n, _ in json.loads((work / "summary.json").read_text())["survivors"]]
            if not names:
                print("no survivors to re-run")
        rc = subprocess.run([str(BIN / "mutmut"), "run", "--max-children", str(args.jobs), *names],
                            cwd=work, env=env).returncode
        if rc != 0:
            print(f"mutmut run exited {rc}", file=sys.stderr)
    text = summarize(work, args.module, target)
    (work / "summary.txt").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
