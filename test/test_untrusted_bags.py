"""Untrusted and foreign bags (issue 16).

Bogus header stamps, stale spans, a late controls message, held controls, short schema names, and
30 randomly corrupted bags through the CLI.

Bags are written here with rosbags (record time = stamp + 3 ms unless a test says otherwise); the
rotor is coarsened as in test_evaluate.py. The truth is mostly "the same CSV table as the clean
bag" (a refused or never-used message must leave every number unchanged, bit for bit) and grid
instants counted by hand from the freshness rule of docs/offline.md.
"""

from __future__ import annotations

import json
import math
import os
import random
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from rotor_dynamics import evaluate as ev
from rotor_dynamics.config import load_parameters
from rotor_dynamics.pipeline import grid_index, grid_time

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

ROOT = Path(__file__).resolve().parent.parent
TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
NS = 1_000_000_000
MS = 1_000_000
T0 = 1_700_000_000 * NS + 7 * MS  # off the 20 Hz grid
RATE = 20.0
FAST = [
    "--params",
    "uh60",
    "--set",
    "azimuth_step=0.35",
    "--set",
    "num_elements=4",
    "--set",
    "publish_rate=20",
    "--set",
    "inflow_model=uniform",
]
PARAMS = load_parameters(
    ["uh60"],
    {"azimuth_step": 0.35, "num_elements": 4, "publish_rate": RATE, "inflow_model": "uniform"},
)
TYPES = {
    "odom": "nav_msgs/msg/Odometry",
    "imu": "sensor_msgs/msg/Imu",
    "controls": "sensor_msgs/msg/JointState",
    "accel": "geometry_msgs/msg/AccelStamped",
}
Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]


def _v3(x, y, z):
    return T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def make(kind, t_ns, sec=None, nanosec=None, th0=0.3):
    """Return an input message stamped t_ns (or with sec / nanosec forced).

    Hover, IMU +g, controls.
    """
    s, n = divmod(int(t_ns), NS)
    hdr = Header(
        stamp=Time(sec=s if sec is None else sec, nanosec=n if nanosec is None else nanosec),
        frame_id="b",
    )
    z9 = np.zeros(9)
    if kind == "odom":
        q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0), orientation=q
        )
        tw = T["geometry_msgs/msg/Twist"](linear=_v3(1.0, 0, 0), angular=_v3(0, 0.01, 0))
        return T[TYPES[kind]](
            header=hdr,
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=np.zeros(36)),
        )
    if kind == "imu":
        return T[TYPES[kind]](
            header=hdr,
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=z9,
            angular_velocity=_v3(0, 0.01, 0),
            angular_velocity_covariance=z9,
            linear_acceleration=_v3(0.1, 0, 9.80665),
            linear_acceleration_covariance=z9,
        )
    return T[TYPES[kind]](
        header=hdr,
        name=["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"],
        position=np.array([th0, 0.0, 0.02, 0.0]),
        velocity=np.array([0.0, 0.0, 0.0, 27.0]),
        effort=np.zeros(0),
    )


def stream(kinds=("odom", "imu", "controls"), start=0.0, stop=1.0, hz=100, offset=0):
    """(kind, stamp, record time, msg) for every kind at hz over [start, stop] s after T0."""
    out = []
    for i in range(int(round(start * hz)), int(round(stop * hz)) + 1):
        t = T0 + offset + i * NS // hz
        out += [(k, t, t + 3 * MS - offset, make(k, t)) for k in kinds]
    return out


def write(path: Path, recs, storage="sqlite3", types=None) -> Path:
    """Write a bag of (kind, stamp, record, msg) records, in record-time order.

    `types` overrides the connection type names (the schema name a foreign writer uses).
    """
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    names = dict(TYPES, **(types or {}))
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {}
        for k in sorted({r[0] for r in recs}):
            md, _ = TS.generate_msgdef(TYPES[k], ros_version=2)
            conns[k] = w.add_connection(
                f"/{k}", names[k], msgdef=md, rihs01=TS.hash_rihs01(TYPES[k])
            )
        for k, _, rec, msg in sorted(recs, key=lambda r: r[2]):
            w.write(
                conns[k], rec, msg if isinstance(msg, bytes) else TS.serialize_cdr(msg, TYPES[k])
            )
    return path


def evaluate(bag, out):
    return ev.evaluate_bags([bag] if not isinstance(bag, list) else bag, out, PARAMS)


def grid(lo, hi):
    """Grid instants t_k with lo <= t_k <= hi (ns)."""
    return [
        grid_time(k, RATE) for k in range(grid_index(lo - 1, RATE) + 1, grid_index(hi, RATE) + 1)
    ]


def run_cli(args, timeout=120):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("ROTOR_DYNAMICS_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-m", "rotor_dynamics.evaluate", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=timeout,
    )


def csv_rows(path: Path) -> list[str]:
    return path.read_text().splitlines()


def cli_bad_and_clean(tmp_path: Path, bad, clean):
    """Write both record lists, run the CLI on each; return (bad run, bad CSV, clean CSV)."""
    write(tmp_path / "bad", bad)
    write(tmp_path / "clean", clean)
    res = run_cli(
        [tmp_path / "bad", "-o", tmp_path / "o_bad", "--csv", tmp_path / "bad.csv", *FAST]
    )
    ok = run_cli(
        [tmp_path / "clean", "-o", tmp_path / "o_clean", "--csv", tmp_path / "clean.csv", *FAST]
    )
    assert ok.returncode == 0, ok.stderr
    return res, csv_rows(tmp_path / "bad.csv"), csv_rows(tmp_path / "clean.csv")


# -- bogus stamps --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "sec,nanosec", [(2**31 - 1, 0), (2**31 - 1, 999_999_999), (-(2**31), 0), (1, 0)]
)
def test_one_bogus_stamp_is_refused_and_changes_nothing(tmp_path, sec, nanosec):
    """Check that one bogus stamp is refused and changes nothing.

    The issue's case: a 1 s bag at 100 Hz, one IMU message with sec = 2**31 - 1 (or at the
    other extreme, or near the epoch). Truth: the run ends (subprocess timeout as the guard),
    exit 0, the message is reported as one bad stamp, and the CSV is the clean bag's CSV with
    that message removed, byte for byte (the refused message influences nothing).
    """
    recs = stream()
    j = next(i for i, r in enumerate(recs) if r[0] == "imu" and r[1] == T0 + 50 * 10 * MS)
    bad = list(recs)
    bad[j] = ("imu", recs[j][1], recs[j][2], make("imu", recs[j][1], sec=sec, nanosec=nanosec))
    clean = recs[:j] + recs[j + 1 :]
    res, rows_bad, rows_clean = cli_bad_and_clean(tmp_path, bad, clean)
    assert res.returncode == 0, res.stderr
    assert "skipped 1 non-finite/bad messages (bad stamps 1: imu 1)" in res.stderr, res.stderr
    assert rows_bad == rows_clean
    assert len(rows_bad) == 1 + len(grid(T0, T0 + NS))


def test_bogus_stamp_the_record_time_agrees_with_still_bounds_the_work(tmp_path):
    """Check that a bogus stamp the record time agrees with still bounds the work.

    A writer that used the (bogus) header stamp as record time: the second opinion cannot
    refuse it. The freshness gate still bounds the work by the data: no output instant at
    68 years (odometry is not fresh there), the run ends, and the numbers are the clean bag's
    (the sample stamped 2**31 - 1 s is after every output, so causally never used).
    """
    recs = stream()
    j = next(i for i, r in enumerate(recs) if r[0] == "imu" and r[1] == T0 + 500 * MS)
    far = (2**31 - 1) * NS
    bad = recs[:j] + [("imu", far, far, make("imu", far))] + recs[j + 1 :]
    clean = recs[:j] + recs[j + 1 :]
    res, rows_bad, rows_clean = cli_bad_and_clean(tmp_path, bad, clean)
    assert res.returncode == 0, res.stderr
    assert rows_bad == rows_clean


def test_outlier_run_refused_but_time_base_changes_kept(tmp_path):
    """Check that an outlier run is refused but time-base changes are kept.

    Three consecutive IMU stamps 1000 s away and back are refused (3 bad stamps); a stamp jump
    of +100 s or -10 s that every later message of every topic follows (a restart, a clock
    reset; the record time runs on) refuses nothing. Truth: counts by hand; the outlier bag's
    table equals the clean bag's, the jumping bags give the grid instants of both parts.
    """
    recs = stream()
    idx = [
        i for i, r in enumerate(recs) if r[0] == "imu" and T0 + 400 * MS <= r[1] < T0 + 430 * MS
    ]
    assert len(idx) == 3
    bad = list(recs)
    for i in idx:
        k, t, rec, _ = recs[i]
        bad[i] = (k, t + 1000 * NS, rec, make(k, t + 1000 * NS))
    s = evaluate(write(tmp_path / "bad", bad), tmp_path / "o_bad")
    assert s.bad_stamps == {"imu": 3} and s.skipped_total == 3
    c = evaluate(
        write(tmp_path / "clean", [r for i, r in enumerate(recs) if i not in idx]),
        tmp_path / "o_clean",
    )
    assert np.array_equal(s.table, c.table)
    for jump in (100 * NS, -10 * NS):
        recs2 = stream(stop=0.5) + [
            (k, t + jump, rec, make(k, t + jump)) for k, t, rec, _ in stream(start=0.51, stop=1.0)
        ]
        s2 = evaluate(write(tmp_path / f"jump{jump}", recs2), tmp_path / f"o_jump{jump}")
        assert s2.bad_stamps == {} and s2.skipped_total == 0
        parts = [grid(T0, T0 + 500 * MS), grid(T0 + 510 * MS + jump, T0 + NS + jump)]
        assert s2.stamps.tolist() == sorted(parts[0] + parts[1])
        assert s2.stale_spans == 1


# -- outputs only where there is data -----------------------------------------------------------
def test_late_controls_message_does_not_extend_the_outputs(tmp_path):
    """Check that a late controls message does not extend the outputs.

    One controls message stamped 56 s after the rest: the outputs end with the sensor data
    (the issue saw 56 s of outputs from held inputs). Truth: the grid instants of [T0, T0 + 1 s],
    and the table of the bag without that message (it comes after every output).
    """
    recs = stream()
    late = T0 + 57 * NS
    s = evaluate(
        write(
            tmp_path / "late",
            recs + [("controls", late, late + 3 * MS, make("controls", late, th0=0.5))],
        ),
        tmp_path / "o_late",
    )
    c = evaluate(write(tmp_path / "clean", recs), tmp_path / "o_clean")
    assert s.stamps.tolist() == grid(T0, T0 + NS) == c.stamps.tolist()
    assert np.array_equal(s.table, c.table)
    assert s.stale_spans == 0


def test_controls_sent_once_are_held(tmp_path):
    """Check that controls sent once are held.

    Controls are a setpoint stream, often recorded only on change: one message at the start,
    then odometry and IMU for 5 s (10x input_timeout). Truth: an output at every grid instant
    of [T0, T0 + 5 s], no stale span, and the held collective in effect at the end: the mean
    root pitch of the 4 blades is θ0 = 0.3 rad (their cyclic terms cancel at 90° spacing).
    """
    recs = stream(kinds=("odom", "imu"), stop=5.0) + [
        ("controls", T0, T0 + 3 * MS, make("controls", T0))
    ]
    s = evaluate(write(tmp_path / "held", recs), tmp_path / "o_held")
    assert s.stamps.tolist() == grid(T0, T0 + 5 * NS)
    assert s.stale_spans == 0 and s.skipped_total == 0
    cols = s.columns
    pitch = s.table[-1, [cols.index(f"blade_{k}_pitch") for k in range(1, 5)]]
    assert abs(np.mean(pitch) - 0.3) < 1e-12


@pytest.mark.parametrize("resume", [3.0, 2.2])
def test_stale_span_is_skipped_without_integrating(tmp_path, resume):
    """Check that a stale span is skipped without integrating.

    Odometry and IMU on [0, 1] s and again from `resume` s (controls throughout): a dropout
    longer than input_timeout (0.5 s), itself longer (3.0) or shorter (2.2) than MAX_CATCHUP.
    Truth, from the rule of docs/offline.md: outputs at the grid instants of [0, 1] and
    [resume, resume + 1] s, one stale span of resume − 1 s (last sample to next sample) in the
    summary line, and no integration through it: the first output after the span has exactly
    the blade angles and azimuth of the last one before it (1.2 s at 27 rad/s would have turned
    the rotor 30 rad).
    """
    recs = (
        stream(kinds=("odom", "imu"), stop=1.0)
        + stream(kinds=("odom", "imu"), start=resume, stop=resume + 1)
        + stream(kinds=("controls",), stop=resume + 1)
    )
    s = evaluate(write(tmp_path / "gap", recs), tmp_path / "o_gap")
    before, after = grid(T0, T0 + NS), grid(T0 + int(resume * NS), T0 + int((resume + 1) * NS))
    assert s.stamps.tolist() == before + after
    assert s.stale_spans == 1 and s.stale_ns == int(resume * NS) - NS
    assert s.time_jumps == 0 and s.resets == 0  # the controls stamped in the span are no rewind
    assert f"skipped 1 stale spans ({resume - 1:.3f} s without fresh inputs)" in s.line("o")
    j = len(before)
    angles = [
        s.columns.index(c)
        for c in s.columns
        if c.endswith(("_flap", "_lag")) or c == "rotor_azimuth"
    ]
    assert np.array_equal(s.table[j, angles], s.table[j - 1, angles])
    assert not np.array_equal(
        s.table[j - 1, angles], s.table[j - 2, angles]
    )  # it does move otherwise


def test_every_message_of_a_topic_non_finite_is_no_data(tmp_path):
    """Check that a topic whose every message is non-finite has no data.

    The freshness gate counts only samples the pipeline accepts: IMU messages with NaN on
    (0.3, 0.7) s make a stale span there (NaN is no data), exactly as missing messages would.
    """
    recs = stream()
    nan = [r for r in recs if r[0] == "imu" and T0 + 300 * MS < r[1] < T0 + 1000 * MS - 300 * MS]
    for r in nan:
        r[3].linear_acceleration.x = math.nan
    s = evaluate(write(tmp_path / "nan", recs), tmp_path / "o_nan")
    gone = evaluate(
        write(tmp_path / "gone", [r for r in recs if not any(r is x for x in nan)]),
        tmp_path / "o_gone",
    )
    assert (
        s.skipped["imu"] == len(nan) and s.stale_spans == 0
    )  # 0.4 s < input_timeout: still fresh
    assert np.array_equal(s.table, gone.table)


# -- foreign schema names -------------------------------------------------------------------------
def test_short_schema_names_are_accepted(tmp_path):
    """Check that short schema names are accepted.

    A standalone .mcap whose schemas are named `nav_msgs/Odometry` etc. (mcap's own ROS 2
    writer and examples; no type hash): accepted as `pkg/msg/Type`, the same table as the
    canonical names, and the output bag keeps the canonical names.
    """
    recs = stream(kinds=("odom", "imu", "controls"))
    short = {k: v.replace("/msg/", "/") for k, v in TYPES.items()}
    write(tmp_path / "short", recs, storage="mcap", types=short)
    write(tmp_path / "long", recs, storage="mcap")
    mcap_short = next((tmp_path / "short").glob("*.mcap"))
    mcap_long = next((tmp_path / "long").glob("*.mcap"))
    with AnyReader([mcap_short], default_typestore=TS) as r:
        assert {c.msgtype for c in r.connections} == {
            "nav_msgs/Odometry",
            "sensor_msgs/Imu",
            "sensor_msgs/JointState",
        }
    a = evaluate(mcap_short, tmp_path / "o_short")
    b = evaluate(mcap_long, tmp_path / "o_long")
    assert np.array_equal(a.table, b.table) and len(a.table) == len(grid(T0, T0 + NS))
    with AnyReader([tmp_path / "o_short"], default_typestore=TS) as r:
        assert {c.msgtype for c in r.connections} == {
            "geometry_msgs/msg/WrenchStamped",
            "sensor_msgs/msg/JointState",
        }
    assert ev.canonical_type("nav_msgs/Odometry") == "nav_msgs/msg/Odometry"
    assert ev.canonical_type("nav_msgs/msg/Odometry") == "nav_msgs/msg/Odometry"


def test_short_name_of_the_wrong_type_is_still_refused(tmp_path):
    """Check that a short name of the wrong type is still refused.

    Accepting `pkg/Type` must not accept any type: IMU messages on /odom named
    `sensor_msgs/Imu` are refused with the one-line error naming both types, exit 1.
    """
    recs = [
        (("odom" if k == "imu" else k), t, rec, m)
        for k, t, rec, m in stream(kinds=("imu", "controls"))
    ]
    bag = tmp_path / "wrong"
    plugin = StoragePlugin.MCAP
    with Writer(bag, version=9, storage_plugin=plugin) as w:
        md, _ = TS.generate_msgdef(TYPES["imu"], ros_version=2)
        c_odom = w.add_connection(
            "/odom", "sensor_msgs/Imu", msgdef=md, rihs01=TS.hash_rihs01(TYPES["imu"])
        )
        md, _ = TS.generate_msgdef(TYPES["controls"], ros_version=2)
        c_ctl = w.add_connection(
            "/controls",
            "sensor_msgs/JointState",
            msgdef=md,
            rihs01=TS.hash_rihs01(TYPES["controls"]),
        )
        for k, _, rec, m in sorted(recs, key=lambda r: r[2]):
            w.write(
                c_odom if k == "odom" else c_ctl,
                rec,
                TS.serialize_cdr(m, TYPES["imu" if k == "odom" else k]),
            )
    res = run_cli([next(bag.glob("*.mcap")), "-o", tmp_path / "o", *FAST])
    assert res.returncode == 1
    assert (
        res.stderr
        == "rotor-dynamics-eval: error: topic /odom has type sensor_msgs/Imu, expected "
        "nav_msgs/msg/Odometry\n"
    )


# -- 30 randomly corrupted bags through the CLI -------------------------------------------------
DRIVER = textwrap.dedent("""
    import faulthandler, io, json, sys
    from rotor_dynamics import evaluate
    args, jobs = json.loads(sys.argv[1]), json.loads(sys.argv[2])
    # the numba cache first, untimed
    assert evaluate.main([jobs[0][0], "-o", jobs[0][1] + ".warm", "--quiet", *args]) == 0
    for bag, out in jobs[1:]:
        err = io.StringIO()
        sys.stderr = err
        # the per-bag bound: a watchdog thread, so it fires inside compiled code too
        faulthandler.dump_traceback_later(10.0, exit=True, file=sys.__stderr__)
        try:
            rc = evaluate.main([bag, "-o", out, *args])
        except SystemExit as exc:
            rc = exc.code
        faulthandler.cancel_dump_traceback_later()
        sys.stderr = sys.__stderr__
        print(json.dumps({"bag": bag, "rc": rc, "err": err.getvalue()}), flush=True)
""")


def _corrupt(rng: random.Random, raw: bytes) -> bytes:
    """One random corruption of a message's bytes (the kinds the issue lists)."""
    b = bytearray(raw)
    op = rng.choice(["sec", "nsec", "u32", "truncate", "trailing", "flip", "insert", "nan"])
    if op == "sec":
        b[4:8] = struct.pack(
            "<i", rng.choice([2**31 - 1, -(2**31), 0, 1, rng.randint(-(2**31), 2**31 - 1)])
        )
    elif op == "nsec":
        b[8:12] = struct.pack(
            "<I", rng.choice([2**32 - 1, 2**31, 10**9, rng.randint(0, 2**32 - 1)])
        )
    elif op == "u32":
        pos = rng.randrange(12, len(b) - 4)
        b[pos : pos + 4] = struct.pack(
            "<I", rng.choice([2**32 - 1, 2**31, len(b), 1 << 20, rng.randint(0, 2**32 - 1)])
        )
    elif op == "truncate":
        b = b[: rng.randrange(0, len(b))]
    elif op == "trailing":
        b += bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
    elif op == "flip":
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] ^= rng.randint(1, 255)
    elif op == "insert":
        pos = rng.randrange(len(b))
        b[pos:pos] = bytes(rng.randint(1, 7))
    else:
        pos = 20 + 8 * rng.randrange((len(b) - 28) // 8)
        b[pos : pos + 8] = struct.pack("<d", rng.choice([math.nan, math.inf, -math.inf]))
    return bytes(b)


def test_thirty_corrupted_bags_end_cleanly(tmp_path):
    """Check that thirty corrupted bags end cleanly.

    30 bags (seeded), each a valid 1 s bag of odom, IMU and controls at 50 Hz with 1-20 of its
    messages corrupted (stamps at the extremes, lengths forged, truncation, trailing or inserted
    bytes, flipped bytes, NaN/Inf). Every run ends within 10 s (faulthandler's watchdog in the
    driver kills the process otherwise: a hang is a failure, no timing assertion) with exit 0
    and the summary line, or exit 1 and exactly one line `rotor-dynamics-eval: error: ...` that
    is not an internal ("unexpected") error. Not vacuous: messages were skipped and counted, and
    bad stamps were refused, in some of the runs.
    """
    rng = random.Random(16)
    clean = stream(kinds=("odom", "imu", "controls"), hz=50)
    write(tmp_path / "warm", clean)
    jobs = [[str(tmp_path / "warm"), str(tmp_path / "o_warm")]]
    for n in range(30):
        recs = []
        hits = set(rng.sample(range(len(clean)), rng.randint(1, 20)))
        for i, (k, t, rec, m) in enumerate(clean):
            raw = bytes(TS.serialize_cdr(m, TYPES[k]))
            recs.append((k, t, rec, _corrupt(rng, raw) if i in hits else raw))
        write(tmp_path / f"bag{n}", recs, storage="mcap" if n % 2 else "sqlite3")
        jobs.append([str(tmp_path / f"bag{n}"), str(tmp_path / f"out{n}")])
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("ROTOR_DYNAMICS_DEBUG", None)
    res = subprocess.run(
        [sys.executable, "-c", DRIVER, json.dumps(FAST), json.dumps(jobs)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=30 * 10 + 120,
    )
    runs = [json.loads(line) for line in res.stdout.splitlines()]
    assert res.returncode == 0 and len(runs) == 30, (res.returncode, res.stderr[-3000:])
    skipped = bad_stamps = 0
    for r in runs:
        lines = r["err"].splitlines()
        if r["rc"] == 0:
            assert lines[0].startswith("rotor-dynamics-eval: wrote "), r
            skipped += int(lines[0].split("skipped ")[1].split()[0])
            bad_stamps += "bad stamps" in lines[0]
        else:
            assert r["rc"] == 1 and len(lines) == 1, r
            assert (
                lines[0].startswith("rotor-dynamics-eval: error: ")
                and "unexpected" not in lines[0]
            ), r
    assert skipped > 30 and bad_stamps >= 3
