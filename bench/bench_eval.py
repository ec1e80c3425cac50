#!/usr/bin/env python3
"""Benchmark the offline evaluator and its kernel against JSBSim.

The cost of the offline evaluator per simulated second, its start-up, the kernel per step, and
JSBSim side by side (run by hand, not a test; docs/performance.md has the figures).

    cd /work/main && .venv/bin/python bench/bench_eval.py [--bag DIR] [--short 10]
        [--repeats 5] [--no-cold] [--no-jsbsim] [--no-table]

* **Evaluator** (`rotor-dynamics-eval --params config/uh60.yaml`, 4 blades x 20 elements,
  Pitt-Peters, RK4 at 5 deg, 50 Hz output, mcap output, with --csv): wall time of the command on
  the long bag (--bag, default the demo flight, 87 s) and on its first --short seconds (written by
  this script); cost per simulated second = (T_long - T_short) / (D_long - D_short), so start-up
  does not count; x real time = 1000 / that. The same difference per phase (read, compute, bag,
  csv) from `Summary.phases` of in-process runs.
* **Start-up**: the intercept T_short - D_short * cost (process start, imports, numba cache load,
  typestore, first-call dispatch), warm (numba cache present) and cold (NUMBA_CACHE_DIR pointing
  at an empty directory: every kernel compiled, as on a fresh install).
* **Kernel**: `kernel.integrate` per RK4 step (4 right-hand sides) for 2-7 blades x 10-80
  elements, and per blade-element evaluation (minimum over at least 15 batches of 309 steps).
* **JSBSim** (PyPI jsbsim) flying its ah1s (FGRotor, quasi-steady) for the long bag's simulated
  time at its default 120 Hz: cost per simulated second and the ratio.

All figures are medians over --repeats runs (time.perf_counter), one thread, nothing else running.
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
NS = 1_000_000_000
DEMO_BAG = ROOT / "demo_output" / "uh60_flight"   # make demo


def bag_span(path: Path) -> float:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        return (r.end_time - r.start_time) / NS


def truncate_bag(src: Path, dst: Path, seconds: float) -> None:
    """Write to dst the messages of src with bag time < start + seconds (same topics, sqlite3)."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    with (AnyReader([src], default_typestore=ts) as r,
          Writer(dst, version=9, storage_plugin=StoragePlugin.SQLITE3) as w):
        conns = {c.id: w.add_connection(c.topic, c.msgtype, typestore=ts) for c in r.connections}
        end = r.start_time + int(seconds * NS)
        for c, t, raw in r.messages():
            if t < end:
                w.write(conns[c.id], t, raw)


def make_demo_bag(tmp: Path) -> Path:
    subprocess.run([str(Path(sys.executable).parent / "rotor-dynamics-demo"),
                    "--output", str(tmp / "demo"), "--quiet"],
                   check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return tmp / "demo" / "uh60_flight"


CPU = {}   # run_cli's last CPU time (user + sys of the child), by bag


def run_cli(bag: Path, out: Path, env=None) -> float:
    """Return the wall time of the evaluator command on bag.

    Its CPU time goes to CPU[bag] (on a loaded machine wall time includes waiting for a core, CPU
    time does not).
    """
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    cmd = [str(Path(sys.executable).parent / "rotor-dynamics-eval"), str(bag),
           "-o", str(out / "out"), "--params", str(ROOT / "config" / "uh60.yaml"),
           "--csv", str(out / "out.csv"), "--quiet"]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, env=env)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU[bag] = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall


def in_process(bag: Path, out: Path) -> dict[str, float]:
    from rotor_dynamics.config import load_parameters
    from rotor_dynamics.evaluate import evaluate_bags

    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    s = evaluate_bags([bag], out / "out",
                      load_parameters([str(ROOT / "config" / "uh60.yaml")], {}),
                      csv=out / "out.csv")
    return dict(s.phases, total=s.wall_time)


def kernel_table(repeats: int) -> None:
    from rotor_dynamics.config import load_parameters
    from rotor_dynamics.core import kernel as K
    from rotor_dynamics.core.rotor import Rotor

    print("\nkernel.integrate per RK4 step (4 right-hand sides), us  "
          "[ns per blade-element evaluation]")
    els = (10, 20, 40, 80)
    print("blades " + "".join(f"{e:>18d} el" for e in els))
    for nb in range(2, 8):
        cells = []
        for ne in els:
            r = Rotor(load_parameters([str(ROOT / "config" / "uh60.yaml")],
                                      {"num_blades": nb, "num_elements": ne}))
            y = r.initial_state(0.3)
            y[:nb] = 0.05
            u = np.zeros(K.NU)
            u[K.U_OM], u[K.U_TH0], u[K.U_V], u[K.U_G + 2], u[K.U_B1S] = (
                27.0, 0.15, 30.0, 9.80665, -0.03)
            n = 309
            U = np.tile(u, (2 * n + 1, 1))
            dt = r.time_step(27.0)
            r.integrate(y, dt, n, U)
            ts = []
            for _ in range(max(repeats, 15)):
                t = time.perf_counter()
                r.integrate(y, dt, n, U)
                ts.append((time.perf_counter() - t) / n)
            step = min(ts)   # a micro-benchmark: the least disturbed batch
            cells.append(f"{step * 1e6:10.1f} [{step / (4 * nb * ne) * 1e9:5.1f}]")
        print(f"{nb:6d} " + "".join(f"{c:>21s}" for c in cells))


def jsbsim_cost(seconds: float, repeats: int) -> float | None:
    try:
        import jsbsim
    except ImportError:
        print("jsbsim not installed: skipped")
        return None
    root = jsbsim.get_default_root_dir()
    ts = []
    for _ in range(repeats):
        fdm = jsbsim.FGFDMExec(root)
        fdm.set_debug_level(0)
        assert fdm.load_model("ah1s")
        fdm["ic/h-agl-ft"] = 1000.0
        fdm["ic/vc-kts"] = 60.0
        fdm.run_ic()
        dt = fdm.get_delta_t()
        n = int(round(seconds / dt))
        t = time.perf_counter()
        for _ in range(n):
            fdm.run()
        ts.append(time.perf_counter() - t)
        frames = n
    cost = statistics.median(ts) / seconds * 1e3
    print(f"\nJSBSim {jsbsim.__version__} ah1s, {seconds:.1f} s simulated at "
          f"dt = {dt * 1e3:.2f} ms ({frames} frames): "
          f"{cost:.3f} ms per simulated second ({1000 / cost:.0f}x real time)")
    return cost


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bag", type=Path, default=None,
                    help="long input bag (default: the demo flight)")
    ap.add_argument("--short", type=float, default=10.0,
                    help="seconds of the long bag in the short one")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-cold", action="store_true")
    ap.add_argument("--no-jsbsim", action="store_true")
    ap.add_argument("--no-table", action="store_true")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} (should be ~0); python {sys.version.split()[0]}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_eval-"))
    try:
        long_bag = args.bag or (DEMO_BAG if DEMO_BAG.exists() else make_demo_bag(tmp))
        short_bag = tmp / "short"
        truncate_bag(long_bag, short_bag, args.short)
        d_long, d_short = bag_span(long_bag), bag_span(short_bag)
        run_cli(short_bag, tmp / "o")   # warm the caches (numba, page cache)
        tl, tsh, cl, csh = [], [], [], []
        for _ in range(args.repeats):
            tl.append(run_cli(long_bag, tmp / "o"))
            cl.append(CPU[long_bag])
            tsh.append(run_cli(short_bag, tmp / "o"))
            csh.append(CPU[short_bag])
        Tl, Ts = statistics.median(tl), statistics.median(tsh)
        cost = (Tl - Ts) / (d_long - d_short)
        cpu_cost = (statistics.median(cl) - statistics.median(csh)) / (d_long - d_short)
        print("\nrotor-dynamics-eval --params config/uh60.yaml --csv "
              "(4 blades x 20 elements, Pitt-Peters, RK4 at 5 deg)")
        print(f"  long  bag {d_long:6.2f} s simulated: {Tl:6.3f} s wall "
              f"(median of {args.repeats})")
        print(f"  short bag {d_short:6.2f} s simulated: {Ts:6.3f} s wall")
        print(f"  => {cost * 1e3:.2f} ms wall per simulated second = {1 / cost:.0f}x real time "
              f"(target >= 100x, <= 10 ms)")
        print(f"     ({cpu_cost * 1e3:.2f} ms CPU, user + sys, per simulated second "
              f"= {1 / cpu_cost:.0f}x)")
        warm = Ts - d_short * cost
        print(f"  start-up (intercept), warm numba cache: {warm:.2f} s")
        if not args.no_cold:
            cold = []
            for _ in range(max(1, min(2, args.repeats))):
                cache = tempfile.mkdtemp(prefix="numba-cold-", dir=tmp)
                cold.append(run_cli(short_bag, tmp / "o",
                                    env=dict(os.environ, NUMBA_CACHE_DIR=cache)))
            print(f"  start-up, cold (empty NUMBA_CACHE_DIR, every kernel compiled): "
                  f"{statistics.median(cold) - d_short * cost:.2f} s")
        # per phase, in process (no process start-up); the difference long - short per
        # simulated second
        in_process(short_bag, tmp / "o")
        pl, ps = [], []
        for _ in range(args.repeats):
            pl.append(in_process(long_bag, tmp / "o"))
            ps.append(in_process(short_bag, tmp / "o"))
        print("  per phase, in process, (long - short) / simulated s:")
        for k in ("read", "compute", "bag", "csv", "total"):
            a = statistics.median(p[k] for p in pl)
            b = statistics.median(p[k] for p in ps)
            print(f"    {k:8s} {(a - b) / (d_long - d_short) * 1e3:7.3f} ms   "
                  f"(short bag alone {b * 1e3:7.1f} ms)")
        kern = kernel_share(long_bag, args.repeats)
        print(f"    of compute, the kernel (integrate_block alone on the same rows): "
              f"{kern:.3f} ms")
        if not args.no_table:
            kernel_table(args.repeats)
        if not args.no_jsbsim:
            j = jsbsim_cost(d_long, args.repeats)
            if j:
                print(f"ratio rotor_dynamics evaluator / JSBSim ah1s: {cost * 1e3 / j:.1f}  "
                      f"(kernel alone: {kern / j:.1f})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


def kernel_share(bag: Path, repeats: int) -> float:
    """Return the cost of kernel.integrate_block in ms per simulated second.

    Measured on the rows the evaluator builds for the bag.
    """
    from rotor_dynamics import pipeline as P
    from rotor_dynamics.core import kernel as K

    calls = []
    orig = K.integrate_block

    def spy(*a):
        t = time.perf_counter()
        r = orig(*a)
        calls.append(time.perf_counter() - t)
        return r

    P.kernel.integrate_block = spy
    try:
        best = []
        for _ in range(repeats):
            calls.clear()
            tmp = Path(tempfile.mkdtemp(prefix="bench_k-"))
            try:
                in_process(bag, tmp)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            best.append(sum(calls))
    finally:
        P.kernel.integrate_block = orig
    return statistics.median(best) / bag_span(bag) * 1e3


if __name__ == "__main__":
    sys.exit(main())
