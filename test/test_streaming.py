"""Streaming evaluation (issue 14): the chunked path equals the in-memory path bit for bit.

Truth: `evaluate_bags(..., in_memory=True)`, which reads every message first, screens bogus stamps
with `pipeline.outlying_stamps` over each whole topic, sorts each topic by header stamp (stable)
and computes the output spans from the whole arrays (the code as it was before streaming). The
streaming path decodes a few messages at a time, screens with a window carried across chunks,
spills sorted runs to disk and merges them, and computes the spans page by page. Tolerance: none;
the output bag's bytes, the CSV's bytes and every count of the summary must be equal, since both
paths must feed the pipeline exactly the same samples in the same calls. Chunks of 4 messages
and pages of 5 give hundreds of chunk boundaries and real merges (stamps out of recording order,
a restart 10 s back in time) on the inputs the issue lists: sparse and slow topics, a topic that
starts late, time jumps and a restart, NaN messages, several bags, the accel topic, stale spans,
bogus and zero stamps.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from rotor_dynamics import bagio
from rotor_dynamics import evaluate as ev
from rotor_dynamics.config import load_parameters
from rotor_dynamics.pipeline import outlying_stamps

from test_evaluate import FAST_OVERRIDES, TS, controls_msg, imu_msg, odom_msg

NS = 1_000_000_000
MS = 1_000_000
T0 = 1_700_000_000 * NS + 3 * MS
ACCEL = "geometry_msgs/msg/AccelStamped"
TYPES = {
    "odom": "nav_msgs/msg/Odometry",
    "imu": "sensor_msgs/msg/Imu",
    "controls": "sensor_msgs/msg/JointState",
    "accel": ACCEL,
}


def accel_msg(t_ns, a=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0)):
    T = TS.types
    s, n = divmod(int(t_ns), NS)
    hdr = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=s, nanosec=n), frame_id=""
    )
    v3 = T["geometry_msgs/msg/Vector3"]
    return T[ACCEL](
        header=hdr,
        accel=T["geometry_msgs/msg/Accel"](
            linear=v3(x=float(a[0]), y=float(a[1]), z=float(a[2])),
            angular=v3(x=float(w[0]), y=float(w[1]), z=float(w[2])),
        ),
    )


def messy_records(seed=3):
    """(kind, stamp, record time, message) of a messy flight: see the module docstring."""
    rng = np.random.default_rng(seed)
    recs = []

    def add(kind, t, msg, latency=None):
        lat = int(rng.integers(1, 40)) * MS if latency is None else latency
        recs.append((kind, t, t + lat, msg))

    def part(start, stop, shift):
        for i in range(int((stop - start) * 50)):
            t = T0 + int((start + i / 50) * NS) + shift
            s = t - T0 - shift
            if not 1.0 * NS <= s < 2.2 * NS:  # odometry and IMU drop out: a stale span
                q = (math.nan, 0, 0, 1) if i % 37 == 5 else (0.01 * math.sin(s / NS), 0, 0, 1)
                add("odom", t, odom_msg(t, q=q, w=(0.05 * math.sin(3 * s / NS), 0.02, 0.0)))
                if s >= 0.5 * NS:  # the IMU starts late
                    f = (0.3 * math.sin(5 * s / NS), 0.0, 9.80665 + 0.5 * math.cos(2 * s / NS))
                    add("imu", t, imu_msg(t, f=f))
            if i % 2 == 0:
                add("accel", t + 3 * MS, accel_msg(t + 3 * MS, w=(0.1 * math.cos(s / NS), 0, 0)))
            if i % 25 == 0:  # slow controls, 2 Hz, collective ramping
                add(
                    "controls",
                    t + 7 * MS,
                    controls_msg(t + 7 * MS, th0=0.28 + 0.02 * s / NS, omega=27.0 + 0.5 * s / NS),
                )

    part(0.0, 4.0, 0)
    part(4.0, 5.0, -10 * NS)  # the bag restarts 10 s back in time
    part(5.0, 6.0, 100 * NS - 10 * NS)  # and jumps 100 s ahead
    # bogus stamps: isolated, an overflowed header, a run of three 1000 s away; one unstamped
    imu = [r for r in recs if r[0] == "imu"]
    for j, bogus in ((40, 1000 * NS), (41, 1000 * NS), (42, 1000 * NS)):
        k, t, rec, _ = imu[j]
        recs[recs.index(imu[j])] = (k, t + bogus, rec, imu_msg(t + bogus))
    odo = [r for r in recs if r[0] == "odom"]
    k, t, rec, _ = odo[70]
    recs[recs.index(odo[70])] = (k, (2**31 - 1) * NS, rec, odom_msg((2**31 - 1) * NS))
    k, t, rec, _ = odo[90]
    recs[recs.index(odo[90])] = (k, 0, rec, odom_msg(0))
    return recs


def write(path: Path, recs, storage="sqlite3"):
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        kinds = sorted({r[0] for r in recs})
        conns = {k: w.add_connection(f"/{k}", TYPES[k], typestore=TS) for k in kinds}
        for kind, _, rec, msg in sorted(recs, key=lambda r: r[2]):
            w.write(conns[kind], rec, TS.serialize_cdr(msg, TYPES[kind]))
    return path


@pytest.fixture(scope="module")
def params():
    return load_parameters(["uh60"], FAST_OVERRIDES)


def both(inputs, tmp_path: Path, params, name: str, monkeypatch):
    """(in-memory summary, streamed summary, their output dirs); streamed with chunks of 4."""
    ref = tmp_path / f"{name}_mem"
    got = tmp_path / f"{name}_stream"
    s_ref = ev.evaluate_bags(
        inputs, ref / "out", params, csv=ref / "out.csv", in_memory=True, **_dirs(ref)
    )
    monkeypatch.setattr(bagio, "PAGE", 5)
    merges = []
    merge = bagio._merge
    monkeypatch.setattr(bagio, "_merge", lambda *a: merges.append(a[0]) or merge(*a))
    s_got = ev.evaluate_bags(
        inputs, got / "out", params, csv=got / "out.csv", chunk_messages=4, **_dirs(got)
    )
    assert {"odom", "imu"} <= set(merges)  # runs out of stamp order: really merged
    return s_ref, s_got, ref, got


def _dirs(d: Path) -> dict:
    d.mkdir()
    return {}


def assert_same(s_ref, s_got, ref: Path, got: Path):
    for f in (
        "outputs",
        "first_ns",
        "last_ns",
        "read",
        "skipped",
        "undecodable",
        "bad_stamps",
        "unstamped",
        "stale_spans",
        "stale_ns",
        "resets",
        "time_jumps",
    ):
        assert getattr(s_got, f) == getattr(s_ref, f), f
    assert (got / "out.csv").read_bytes() == (ref / "out.csv").read_bytes()
    for p in sorted((ref / "out").iterdir()):
        assert (got / "out" / p.name).read_bytes() == p.read_bytes(), p.name
    assert np.array_equal(s_got.table, s_ref.table)


def test_messy_bag_streamed_equals_in_memory(tmp_path, params, monkeypatch):
    recs = messy_records()
    bag = write(tmp_path / "messy", recs)
    s_ref, s_got, ref, got = both([bag], tmp_path, params, "messy", monkeypatch)
    # the case is what it claims: every feature present in the reference run
    assert s_ref.bad_stamps.get("imu") == 3 and s_ref.bad_stamps.get("odom") == 1
    assert s_ref.unstamped.get("odom") == 1 and s_ref.skipped["odom"] > 0
    assert s_ref.stale_spans >= 3 and s_ref.read["accel"] > 0
    # outputs of the restarted part (10 s back) and of the jumped part (90 s ahead)
    assert s_ref.first_ns < T0 - 5 * NS and s_ref.last_ns > T0 + 90 * NS
    assert s_ref.outputs > 80
    assert_same(s_ref, s_got, ref, got)


def test_multi_bag_input_streamed_equals_in_memory(tmp_path, params, monkeypatch):
    """Check that multi-bag input streamed equals it in memory.

    The messy flight split over two bags (alternate messages), one sqlite3, one mcap:
    ties and the order across bags as `_bag_order_messages` gives them, in both paths.
    """
    recs = sorted(messy_records(seed=5), key=lambda r: r[2])
    a = write(tmp_path / "part_a", recs[0::2])
    b = write(tmp_path / "part_b.mcap", recs[1::2], storage="mcap")
    b = next(b.glob("*.mcap")) if b.is_dir() else b
    s_ref, s_got, ref, got = both([a, b], tmp_path, params, "multi", monkeypatch)
    assert s_ref.outputs > 80
    assert_same(s_ref, s_got, ref, got)


@pytest.mark.parametrize("seed", range(40))
def test_screen_in_chunks_equals_outlying_stamps(seed):
    """Check that the screen in chunks equals outlying_stamps.

    `_Screen` fed in random chunks decides exactly as `outlying_stamps` over the whole topic
    (random stamps with outliers, runs, steps; short topics: the n < 3 rule and the ends).
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60))
    rec = np.cumsum(rng.integers(1, 30 * MS, n)).astype(np.int64) + T0
    t = rec + rng.integers(-5 * MS, 5 * MS, n)
    for _ in range(int(rng.integers(0, 6))):
        i, L = int(rng.integers(0, n)), int(rng.integers(1, 7))
        t[i : i + L] += int(rng.choice([-1, 1])) * int(rng.integers(3, 2000)) * NS
    truth = outlying_stamps(t, rec)
    sc = bagio._Screen()
    got_t, got_far = [], []
    cuts = np.sort(rng.integers(0, n + 1, int(rng.integers(0, 12))))
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, n]):
        T, R, B, far = sc.push(t[a:b], rec[a:b], [np.arange(a, b)], final=False)
        got_t.append(B[0])
        got_far.append(far)
    T, R, B, far = sc.push(t[:0], rec[:0], [np.arange(0)], final=True)
    got_t.append(B[0])
    got_far.append(far)
    assert np.array_equal(np.concatenate(got_t), np.arange(n))  # each decided once, in order
    assert np.array_equal(np.concatenate(got_far), truth)


@pytest.mark.parametrize("seed", range(20))
def test_merge_equals_a_stable_sort(seed, tmp_path, monkeypatch):
    """Check that the merge equals a stable sort.

    `_merge` of sorted runs (pages of 3) equals the stable sort of their concatenation: the
    in-memory order, ties (many equal stamps) in recording order.
    """
    monkeypatch.setattr(bagio, "PAGE", 3)
    rng = np.random.default_rng(seed)
    spill = bagio._Spill(tmp_path / "runs")
    out = bagio._Spill(tmp_path / "sorted")
    stamps, runs, pos = [], [], 0
    for _ in range(int(rng.integers(2, 7))):
        m = int(rng.integers(1, 20))
        t = rng.integers(0, 15, m).astype(np.int64)
        idx = np.arange(pos, pos + m)
        pos += m
        stamps.append(t)
        o = np.argsort(t, kind="stable")
        runs.append(bagio._pages(spill, t[o], np.ones(m, bool), [idx[o]]))
    allt = np.concatenate(stamps)
    truth = np.argsort(allt, kind="stable")
    pages = bagio._merge("imu", spill, runs, out)
    st = bagio.SortedStream("imu", out, pages)
    t, body = st.take_until(10**9)
    assert np.array_equal(body[0], truth) and np.array_equal(t, allt[truth])


@pytest.mark.parametrize("seed", range(20))
def test_fresh_intervals_page_by_page(seed):
    """`fresh_interval_stream` over pages equals `fresh_intervals` of the whole array."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.integers(0, 40 * NS, int(rng.integers(1, 80)))).astype(np.int64)
    adm = rng.random(t.size) > 0.2
    cuts = np.sort(rng.integers(0, t.size + 1, 6))
    heads = [(t[a:b], adm[a:b]) for a, b in zip(np.r_[0, cuts], np.r_[cuts, t.size])]
    want = ev.fresh_intervals(t[adm], NS // 2)
    got = ev.fresh_interval_stream(heads, NS // 2)
    assert all(np.array_equal(x, y) for x, y in zip(want, got))


def test_plot_decimated_and_says_so(tmp_path, params, monkeypatch):
    """Check that the plot is decimated and says so.

    A run longer than PLOT_ROWS is plotted from every k-th output, k = ceil(n / PLOT_ROWS),
    and the figure's title says so (a plausible bug: silently plotting a subsample).
    """
    import matplotlib.figure

    from rotor_dynamics import plotting

    monkeypatch.setattr(ev, "PLOT_ROWS", 7)
    seen, titles = {}, []
    real = plotting.plot_table

    def spy(path, columns, table, N, **kw):
        seen.update(rows=table.shape[0], **kw)
        real(path, columns, table, N, **kw)

    monkeypatch.setattr(plotting, "plot_table", spy)
    orig = matplotlib.figure.Figure.suptitle
    monkeypatch.setattr(matplotlib.figure.Figure, "suptitle",
                        lambda self, t, **k: titles.append(t) or orig(self, t, **k))
    bag = write(tmp_path / "bag", [r for r in messy_records() if r[1] < T0 + 4 * NS])
    s = ev.evaluate_bags([bag], tmp_path / "out", params, plot=tmp_path / "out.png")
    # every grid instant is published here (no non-finite output): k = ceil(outputs / 7)
    assert seen["decimation"] == -(-s.outputs // 7) > 1 and seen["total"] == s.outputs
    assert seen["rows"] == len(range(0, s.outputs, seen["decimation"]))
    assert np.array_equal(s.table[:: seen["decimation"]].shape, (seen["rows"], s.table.shape[1]))
    assert any(f"every {seen['decimation']}th of {s.outputs} outputs" in t for t in titles)
    assert (tmp_path / "out.png").stat().st_size > 10_000
