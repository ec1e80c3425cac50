"""rotor-dynamics-batch (DESIGN §9, issue 14) on Dask distributed.

Truths: (1) every batch run's output bag is byte-identical to `rotor-dynamics-eval` run alone on
the same bag with the same --set (no tolerance: the same code path must give the same bytes), on a
LocalCluster and on a real `dask scheduler` + `dask worker` started here; (2) summary statistics
equal those computed independently from that single run's CSV (numpy over the whole table,
rainflow over the whole series; 1e-9 relative for the running mean/std, exact for the rest);
(3) rainflow counts equal the ASTM E1049-85 worked example (exact) and the damage-equivalent load
equals the hand formula (1e-12 relative: one power and one root); (4) bad inputs give the right
rows, a bad variant refuses the whole spec, a killed worker's run is retried, nothing complete
is lost or redone on a rerun.
"""

from __future__ import annotations

import csv
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rainflow
from rosbags.highlevel import AnyReader

from rotor_dynamics import batch
from test_evaluate import FAST, ROOT, run_cli, write_bag

SET = [
    FAST[i + 1] for i in range(2, len(FAST), 2)
]  # the --set values of FAST (after --params uh60)


def env():
    e = dict(os.environ)
    e["PYTHONPATH"] = (
        str(ROOT) + os.pathsep + str(ROOT / "test") + os.pathsep + e.get("PYTHONPATH", "")
    )
    return e


def run_batch_cli(args, extra_env=None):
    e = env()
    e.update(extra_env or {})
    return subprocess.run(
        [sys.executable, "-m", "rotor_dynamics.batch", *map(str, args), "--quiet"],
        capture_output=True,
        text=True,
        env=e,
        cwd=ROOT,
        timeout=120,
    )


def write_spec(path: Path, bags, grid=None, extra=""):
    lines = [
        "bags: [" + ", ".join(str(b) for b in bags) + "]",
        "params: uh60",
        "set: [" + ", ".join(SET) + "]",
    ]
    if grid:
        lines.append("grid: " + json.dumps(grid))
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def read_summary(path: Path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("bags")
    return [
        write_bag(d / "flight_a", duration=0.8),
        write_bag(d / "flight_b", duration=0.6, t0=1_700_000_123 * 10**9),
    ]


@pytest.fixture(scope="module")
def local_batch(bags, tmp_path_factory):
    d = tmp_path_factory.mktemp("local")
    spec = write_spec(d / "spec.yaml", bags, grid={"lag_damper": [500.0, 900.0]})
    r = run_batch_cli([spec, "-o", d / "out", "--workers", "2", "--spectra"])
    assert r.returncode == 0, r.stderr
    return d, read_summary(d / "out" / "summary.csv")


def single(bag, out: Path, *sets):
    args = [bag, "-o", out, *FAST, "--csv", f"{out}.csv", "--quiet"]
    for s in sets:
        args += ["--set", s]
    r = run_cli(args)
    assert r.returncode == 0, r.stderr
    return out


def same_bag(a: Path, b: Path) -> bool:
    """Check that two bags hold the same messages and the same metadata.

    The same messages: topic, type, bag time, CDR bytes, in order. The mcap file embeds its own
    name (the bag directory's), so its bytes differ by that alone.
    """
    (ma,), (mb,) = list(a.glob("*.mcap")), list(b.glob("*.mcap"))
    meta_a = (a / "metadata.yaml").read_text().replace(ma.name, "BAG")
    meta_b = (b / "metadata.yaml").read_text().replace(mb.name, "BAG")
    return messages(a) == messages(b) and meta_a == meta_b


def messages(bag: Path):
    with AnyReader([bag]) as r:
        return [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in r.messages()]


def test_local_cluster_runs_equal_single_runs(local_batch, bags):
    d, rows = local_batch
    assert [r["run"] for r in rows] == [
        "flight_a__v000",
        "flight_a__v001",
        "flight_b__v000",
        "flight_b__v001",
    ]
    assert list(rows[0])[:6] == ["run", "bag", "variant", "status", "output", "param.lag_damper"]
    for r in rows:
        assert r["status"] == "ok"
        bag = bags[0] if r["run"].startswith("flight_a") else bags[1]
        ref = single(bag, d / f"single_{r['run']}", f"lag_damper={r['param.lag_damper']}")
        assert same_bag(Path(r["output"]), ref), r["run"]
        assert (Path(r["output"]).parent / "spectra.csv").is_file()


def whole_table_statistics(table, columns, stamps, N):
    """docs/batch.md's statistics from the whole table at once (numpy; rainflow on the series)."""
    col = {c: i for i, c in enumerate(columns)}
    T = (int(stamps[-1]) - int(stamps[0])) / 1e9
    out = {"outputs": len(stamps), "duration": T}
    for c in ("fx", "fy", "fz", "mx", "my", "mz"):
        x = table[:, col[c]]
        out.update(
            {f"{c}_min": x.min(), f"{c}_max": x.max(), f"{c}_mean": x.mean(), f"{c}_std": x.std()}
        )
    for q in ("flap", "lag"):
        x = table[:, [col[f"blade_{k}_{q}"] for k in range(1, N + 1)]]
        out.update({f"{q}_min": x.min(), f"{q}_max": x.max()})
    for c in ("mx", "my", "mz"):
        cyc = rainflow.count_cycles(table[:, col[c]])
        out[f"{c}_range_max"] = max(r for r, _ in cyc)
        out[f"{c}_cycles"] = sum(n for _, n in cyc)
        for m in (4, 10):  # 1 Hz equivalent: N_eq = T cycles
            out[f"{c}_del_m{m}"] = (sum(n * r**m for r, n in cyc) / T) ** (1 / m)
    return out


def test_statistics_equal_those_of_the_single_run_table(local_batch):
    d, rows = local_batch
    for r in rows:
        with open(d / f"single_{r['run']}.csv", newline="") as fh:
            data = list(csv.reader(fh))
        cols, tab = data[0], np.array([[float(x) for x in row] for row in data[1:]])
        stamps = np.array([int(row[0]) for row in data[1:]])
        want = whole_table_statistics(tab, cols, stamps, 4)
        for k, v in want.items():
            got = float(r[k])
            tol = (
                1e-9 * max(1.0, abs(v))
                if k.endswith(("_mean", "_std", "_del_m4", "_del_m10"))
                else 0.0
            )
            assert abs(got - v) <= tol, (k, got, v)


def test_reversals_block_by_block_give_the_same_count():
    """Check that reversals fed block by block give the same count.

    `Reversals` fed in blocks (plateaus, repeated values) gives the points whose rainflow count
    equals rainflow's count of the whole series.
    """
    rng = np.random.default_rng(1)
    for _ in range(30):
        x = np.round(rng.normal(size=int(rng.integers(2, 200))), 1)  # many repeated values
        acc = batch.Reversals()
        cuts = np.sort(rng.integers(0, x.size, 5))
        for a, b in zip(np.r_[0, cuts], np.r_[cuts, x.size]):
            acc.add(x[a:b])
        assert rainflow.count_cycles(acc.result()) == rainflow.count_cycles(x)


def test_astm_e1049_example_and_del_by_hand():
    """ASTM E1049-85 §5.4.4 (Fig. 6): ranges 3 (½), 4 (1½), 6 (½), 8 (1), 9 (½)."""
    cyc = batch.rainflow_cycles([-2, 1, -3, 5, -1, 3, -4, 4, -2])
    got = {}
    for s, n in cyc:
        got[s] = got.get(s, 0) + n
    assert got == {3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5}
    # DEL at 1 Hz over 10 s, m = 4 by hand: (Σ n S^4 / 10)^(1/4)
    by_hand = ((0.5 * 81 + 1.5 * 256 + 0.5 * 1296 + 1.0 * 4096 + 0.5 * 6561) / 10.0) ** 0.25
    assert batch.damage_equivalent_load(cyc, 4, 10.0) == pytest.approx(by_hand, rel=1e-12)
    # −A cos(2π f t) over T s, trough to trough: f·T cycles of range 2A, DEL = 2A (f / 1 Hz)^(1/m)
    A, f, T = 3.0, 4.0, 10.0
    t = np.linspace(0.0, T, 4000 * 40 + 1)  # every 1/4000 of a cycle: the peaks are samples
    cyc = batch.rainflow_cycles(-A * np.cos(2 * np.pi * f * t))
    assert cyc[:, 1].sum() == pytest.approx(f * T, rel=1e-12)
    for m in (4, 10):
        assert batch.damage_equivalent_load(cyc, m, T) == pytest.approx(
            2 * A * f ** (1 / m), rel=1e-12
        )


def test_bad_inputs_rows_kill_retry_and_rerun(bags, tmp_path):
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, bag\n")
    missing = tmp_path / "missing_bag"
    spec = write_spec(tmp_path / "spec.yaml", [bags[0], corrupt, missing, bags[1]])
    marker = tmp_path / "killed.marker"
    r = run_batch_cli(
        [spec, "-o", tmp_path / "out", "--workers", "2"],
        {"ROTOR_DYNAMICS_BATCH_KILL": f"flight_b:{marker}"},
    )
    assert r.returncode == 3, r.stderr  # some runs failed
    rows = {x["run"]: x for x in read_summary(tmp_path / "out" / "summary.csv")}
    assert marker.exists()  # the worker running flight_b died once ...
    assert rows["flight_b"]["status"] == "ok"  # ... and the run was retried
    assert rows["flight_a"]["status"] == "ok"
    assert (
        rows["corrupt"]["status"].startswith("cannot read bag") and rows["corrupt"]["output"] == ""
    )
    assert rows["missing_bag"]["status"] == f"input bag {missing} does not exist"
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]  # no leftovers
    done = (tmp_path / "out" / "flight_a" / "stats.json").stat().st_mtime_ns
    r2 = run_batch_cli([spec, "-o", tmp_path / "out", "--workers", "1"])
    assert r2.returncode == 3 and "2 complete before" in r2.stderr, r2.stderr
    assert (tmp_path / "out" / "flight_a" / "stats.json").stat().st_mtime_ns == done
    rows2 = {x["run"]: x for x in read_summary(tmp_path / "out" / "summary.csv")}
    assert rows2 == rows


def test_bad_variant_refuses_the_whole_spec(bags, tmp_path):
    spec = write_spec(tmp_path / "spec.yaml", bags, grid={"blade_mass": [100.0, -5.0]})
    r = run_batch_cli([spec, "-o", tmp_path / "out"])
    assert r.returncode == 1
    line = r.stderr.strip()
    assert "\n" not in line and line.startswith(
        "rotor-dynamics-batch: error: variant v001 (blade_mass=-5.0)"
    )
    assert "blade_mass" in line.split("invalid parameter:")[1]
    assert not (tmp_path / "out").exists()


def test_samples_are_seeded_and_validated():
    spec = {
        "grid": {"lag_damper": [1.0, 2.0]},
        "samples": {
            "count": 3,
            "seed": 7,
            "uniform": {"flap_damper": [0, 10]},
            "normal": {"blade_mass": [116.5, 2.0]},
        },
    }
    names, vs = batch.variants(spec)
    assert names == ["lag_damper", "flap_damper", "blade_mass"] and len(vs) == 6
    rng = np.random.default_rng(7)
    first = [(rng.uniform(0, 10), rng.normal(116.5, 2.0)) for _ in range(3)]
    assert [(v["flap_damper"], v["blade_mass"]) for v in vs[:3]] == first
    assert names, vs == batch.variants(spec)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_real_scheduler_and_worker_processes(bags, tmp_path):
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    sched = subprocess.Popen(
        dask + ["--host", "127.0.0.1", "--port", str(port), "--dashboard-address", ":0"],
        env=env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "distributed.cli.dask_worker",
            addr,
            "--nworkers",
            "1",
            "--nthreads",
            "1",
            "--no-dashboard",
            "--host",
            "127.0.0.1",
        ],
        env=env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        spec = write_spec(tmp_path / "spec.yaml", bags[:1], grid={"lag_damper": [900.0]})
        deadline = time.monotonic() + 60
        r = None
        while time.monotonic() < deadline:
            r = run_batch_cli([spec, "-o", tmp_path / "out", "--scheduler", addr])
            if r.returncode == 0:
                break
            time.sleep(1)
        assert r.returncode == 0, r.stderr
        rows = read_summary(tmp_path / "out" / "summary.csv")
        assert rows[0]["status"] == "ok"
        assert same_bag(
            Path(rows[0]["output"]), single(bags[0], tmp_path / "single", "lag_damper=900.0")
        )
    finally:
        for p in (worker, sched):
            p.terminate()
        for p in (worker, sched):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
