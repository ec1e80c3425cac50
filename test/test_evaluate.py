"""rotor-dynamics-eval (DESIGN §6).

Round trips, determinism, the output grid, namespaces, CSV/PNG, every bad-input case (message, exit
status, nothing pre-existing touched) and no rclpy import.

Bags are written here with rosbags; the rotor is coarsened with --set to keep every run short.
"""
from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rotor_dynamics import evaluate as ev
from rotor_dynamics.config import load_parameters
from rotor_dynamics.pipeline import Pipeline, grid_index, grid_time

rosbags = pytest.importorskip("rosbags")
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TS = get_typestore(Stores.ROS2_JAZZY)
NS = 1_000_000_000
T0 = 1_700_000_000 * NS + 7_000_000          # deliberately off the output grid
FAST = ["--params", "uh60", "--set", "azimuth_step=0.35", "--set", "num_elements=4", "--set",
        "publish_rate=20", "--set", "inflow_model=uniform"]
FAST_OVERRIDES = {"azimuth_step": 0.35, "num_elements": 4, "publish_rate": 20.0,
                  "inflow_model": "uniform"}

T = TS.types
Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
V3, Quat, Point = (T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"],
                   T["geometry_msgs/msg/Point"])


def _header(t_ns, frame=""):
    s, n = divmod(int(t_ns), NS)
    return Header(stamp=Time(sec=s, nanosec=n), frame_id=frame)


def _v3(v):
    return V3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def odom_msg(t_ns, q=(0, 0, 0, 1), v=(0, 0, 0), w=(0, 0, 0)):
    P = T["geometry_msgs/msg/Pose"](position=Point(x=0.0, y=0.0, z=0.0),
                                    orientation=Quat(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                                     w=float(q[3])))
    tw = T["geometry_msgs/msg/Twist"](linear=_v3(v), angular=_v3(w))
    return T["nav_msgs/msg/Odometry"](header=_header(t_ns, "odom"), child_frame_id="base_link",
                                      pose=T["geometry_msgs/msg/PoseWithCovariance"](
                                          pose=P, covariance=np.zeros(36)),
                                      twist=T["geometry_msgs/msg/TwistWithCovariance"](
                                          twist=tw, covariance=np.zeros(36)))


def imu_msg(t_ns, f=(0, 0, 9.80665), w=(0, 0, 0)):
    z9 = np.zeros(9)
    return T["sensor_msgs/msg/Imu"](header=_header(t_ns, "base_link"),
                                    orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0),
                                    orientation_covariance=z9, angular_velocity=_v3(w),
                                    angular_velocity_covariance=z9, linear_acceleration=_v3(f),
                                    linear_acceleration_covariance=z9)


def controls_msg(t_ns, th0=0.3, a1s=0.0, b1s=0.02, omega=27.0):
    return T["sensor_msgs/msg/JointState"](header=_header(t_ns),
                                           name=["collective", "lateral_cyclic",
                                                 "longitudinal_cyclic", "rotor"],
                                           position=np.array([th0, a1s, b1s, 0.0]),
                                           velocity=np.array([0.0, 0.0, 0.0, omega]),
                                           effort=np.zeros(0))


def write_bag(path: Path, duration=1.0, storage="sqlite3", topics=("odom", "imu", "controls"),
              nan_imu=(), odom_type=None, extra=None, t0=T0, bag_time_offset=3_000_000):
    """Write a hover-like input: level, still, IMU +g, fixed controls, 50 Hz.

    Bag time lags the stamp.
    """
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    types = {"odom": "nav_msgs/msg/Odometry", "imu": "sensor_msgs/msg/Imu",
             "controls": "sensor_msgs/msg/JointState"}
    if odom_type:
        types["odom"] = odom_type
    n = int(round(duration * 50)) + 1
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {k: w.add_connection(f"/{k}", types[k], typestore=TS) for k in topics}
        if extra:
            sc = w.add_connection("/chatter", "std_msgs/msg/String", typestore=TS)
        recs = []
        for i in range(n):
            t = t0 + i * 20_000_000
            for k in topics:
                if k == "imu":
                    f = (math.nan, 0.0, 9.8) if i in nan_imu else (0.0, 0.0, 9.80665)
                    msg = imu_msg(t, f=f) if types[k].endswith("Imu") else None
                elif k == "odom":
                    msg = odom_msg(t) if types[k].endswith("Odometry") else imu_msg(t)
                else:
                    msg = controls_msg(t)
                recs.append((t + bag_time_offset, conns[k],
                             TS.serialize_cdr(msg, conns[k].msgtype)))
            if extra:
                recs.append((t, sc, TS.serialize_cdr(T["std_msgs/msg/String"](data="hi"),
                                                     "std_msgs/msg/String")))
        recs.sort(key=lambda r: r[0])
        for t, c, raw in recs:
            w.write(c, t, raw)
    return path


def run_cli(args, env=None, cwd=None):
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    e.pop("ROTOR_DYNAMICS_DEBUG", None)
    if env:
        e.update(env)
    return subprocess.run([sys.executable, "-m", "rotor_dynamics.evaluate", *map(str, args)],
                          capture_output=True, text=True, env=e, cwd=cwd or ROOT, timeout=300)


def read_bag(path: Path):
    out = {}
    with AnyReader([path], default_typestore=TS) as r:
        for c in r.connections:
            out.setdefault(c.topic, {"type": c.msgtype, "msgs": []})
        for c, t, raw in r.messages():
            out[c.topic]["msgs"].append((t, bytes(raw), r.deserialize(raw, c.msgtype)))
    return out


def snapshot(d: Path) -> dict[str, str]:
    """Every file under d with its content hash (to prove nothing was touched)."""
    res = {}
    for p in sorted(d.rglob("*")):
        res[str(p.relative_to(d))] = (hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file()
                                      else "dir")
    return res


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("in")
    return {"sqlite3": write_bag(d / "in_sqlite"),
            "mcap": write_bag(d / "in_mcap", storage="mcap")}


def expected_grid(first, last, rate):
    k0 = grid_index(first - 1, rate) + 1
    k1 = grid_index(last, rate)
    return [grid_time(k, rate) for k in range(k0, k1 + 1)]


# -- round trips -----------------------------------------------------------------------
@pytest.mark.parametrize("fmt_in,fmt_out", [("sqlite3", "mcap"), ("mcap", "sqlite3")])
def test_round_trip(bags, tmp_path, fmt_in, fmt_out):
    out = tmp_path / "out"
    res = run_cli([bags[fmt_in], "-o", out, "--storage", fmt_out, *FAST])
    assert res.returncode == 0, res.stderr
    assert "wrote" in res.stderr and "skipped 0" in res.stderr
    assert not [p for p in tmp_path.iterdir()
                if p.name.startswith(".")], "temporary files left behind"
    bag = read_bag(out)
    assert set(bag) == {"/hub_wrench", "/blade_states"}
    assert bag["/hub_wrench"]["type"] == "geometry_msgs/msg/WrenchStamped"
    assert bag["/blade_states"]["type"] == "sensor_msgs/msg/JointState"
    storage_files = [p.suffix for p in out.iterdir()]
    assert (".mcap" if fmt_out == "mcap" else ".db3") in storage_files
    grid = expected_grid(T0, T0 + 50 * 20_000_000, 20.0)
    for topic in bag:
        msgs = bag[topic]["msgs"]
        assert [t for t, _, _ in msgs] == grid
        assert [m.header.stamp.sec * NS + m.header.stamp.nanosec for _, _, m in msgs] == grid
    w = bag["/hub_wrench"]["msgs"][-1][2]
    assert w.header.frame_id == "rotor_hub"
    assert w.wrench.force.z > 10_000.0                      # collective 0.3 rad: the rotor lifts
    js = bag["/blade_states"]["msgs"][-1][2]
    assert list(js.name) == [f"blade_{k}_{q}" for k in range(1, 5)
                             for q in ("flap", "lag", "pitch")] + ["rotor"]
    assert js.velocity[-1] == pytest.approx(27.0)


def test_output_count_is_duration_times_rate(tmp_path):
    bag = write_bag(tmp_path / "b", duration=2.0)
    out = tmp_path / "o"
    assert run_cli([bag, "-o", out, *FAST]).returncode == 0
    n = len(read_bag(out)["/hub_wrench"]["msgs"])
    assert abs(n - 2.0 * 20) <= 1
    assert n == len(expected_grid(T0, T0 + 2 * NS, 20.0)) == 40   # T0 is 7 ms past a grid point
    on_grid = write_bag(tmp_path / "b2", duration=2.0, t0=T0 - 7_000_000)
    out2 = tmp_path / "o2"
    assert run_cli([on_grid, "-o", out2, *FAST]).returncode == 0
    assert len(read_bag(out2)["/hub_wrench"]["msgs"]) == 41        # both ends on the grid


def test_bit_identical_and_same_as_pipeline(bags, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert run_cli([bags["sqlite3"], "-o", a, *FAST]).returncode == 0
    assert run_cli([bags["sqlite3"], "-o", b, *FAST]).returncode == 0
    ra, rb = read_bag(a), read_bag(b)
    for topic in ra:
        assert ([(t, raw) for t, raw, _ in ra[topic]["msgs"]]
                == [(t, raw) for t, raw, _ in rb[topic]["msgs"]])
    # the same numbers as feeding the pipeline by hand in header-stamp order (as the node does)
    pl = Pipeline(load_parameters(["uh60"], FAST_OVERRIDES))
    msgs = []
    for i in range(51):
        t = T0 + i * 20_000_000
        msgs += [(t, "odom"), (t, "imu"), (t, "controls")]
    grid = expected_grid(T0, T0 + 50 * 20_000_000, 20.0)
    i, forces = 0, []
    for tk in grid:
        while i < len(msgs) and msgs[i][0] <= tk:
            t, kind = msgs[i]
            if kind == "odom":
                pl.add_odometry(t, (0, 0, 0, 1), (0, 0, 0), (0, 0, 0))
            elif kind == "imu":
                pl.add_imu(t, (0, 0, 0), (0, 0, 9.80665))
            else:
                pl.add_controls(t, ["collective", "lateral_cyclic", "longitudinal_cyclic",
                                    "rotor"], [0.3, 0.0, 0.02, 0.0], [0, 0, 0, 27.0])
            i += 1
        forces.append(pl.advance(tk).force)
    got = [(m.wrench.force.x, m.wrench.force.y, m.wrench.force.z)
           for _, _, m in ra["/hub_wrench"]["msgs"]]
    assert np.array_equal(np.array(got), np.array(forces))


def test_namespace_multiple_bags_csv_plot(tmp_path):
    first = write_bag(tmp_path / "part1", duration=0.5)
    second = write_bag(tmp_path / "part2", duration=0.5, t0=T0 + 520_000_000, storage="mcap")
    out, csv, png = tmp_path / "o", tmp_path / "t.csv", tmp_path / "p.png"
    res = run_cli([first, second, "-o", out, "--namespace", "/main_rotor", "--csv", csv, "--plot",
                   png, *FAST])
    assert res.returncode == 0, res.stderr
    bag = read_bag(out)
    assert set(bag) == {"/main_rotor/hub_wrench", "/main_rotor/blade_states"}
    n = len(bag["/main_rotor/hub_wrench"]["msgs"])
    assert n == len(expected_grid(T0, T0 + 520_000_000 + 25 * 20_000_000, 20.0))
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:17] == ["stamp_ns", "time", "fx", "fy", "fz", "mx", "my", "mz", "thrust",
                           "torque", "power", "lambda0", "lambda_s", "lambda_c", "coning",
                           "rotor_azimuth", "rotor_speed"]
    assert header[17:] == [f"blade_{k}_{q}" for k in range(1, 5) for q in ("flap", "lag", "pitch")]
    assert len(lines) == n + 1
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    stamps = [m.header.stamp.sec * NS + m.header.stamp.nanosec
              for _, _, m in bag["/main_rotor/hub_wrench"]["msgs"]]
    assert [int(line.split(",")[0]) for line in lines[1:]] == stamps
    fz = [m.wrench.force.z for _, _, m in bag["/main_rotor/hub_wrench"]["msgs"]]
    assert np.array_equal(rows[:, 4], np.array(fz))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_quiet_and_no_progress_when_not_a_tty(bags, tmp_path):
    res = run_cli([bags["mcap"], "-o", tmp_path / "q", "--quiet", *FAST])
    assert res.returncode == 0 and res.stderr == "" and res.stdout == ""
    res = run_cli([bags["mcap"], "-o", tmp_path / "v", *FAST])
    assert "\r" not in res.stderr and len(res.stderr.splitlines()) == 1


def test_progress_bar_on_a_terminal():
    import io

    class Tty(io.StringIO):
        def isatty(self):
            return True

    s = Tty()
    p = ev.Progress(stream=s)
    p.update("reading", 5, 10)
    p.close()
    assert "reading" in s.getvalue() and "50.0%" in s.getvalue()
    s2 = io.StringIO()
    p2 = ev.Progress(stream=s2)
    p2.update("reading", 5, 10)
    assert s2.getvalue() == ""


# -- bad input -----------------------------------------------------------------------------
def _assert_error(res, *fragments, code=1):
    assert res.returncode == code, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("rotor-dynamics-eval: error: ")
    for f in fragments:
        assert f in lines[0], lines[0]


@pytest.mark.parametrize("which", ["bag", "csv", "plot"])
def test_existing_output_is_refused(bags, tmp_path, which):
    targets = {"bag": tmp_path / "out", "csv": tmp_path / "t.csv", "plot": tmp_path / "p.png"}
    if which == "bag":
        targets["bag"].mkdir()
        (targets["bag"] / "keep.txt").write_text("precious")
    else:
        targets[which].write_text("precious")
    before = snapshot(tmp_path)
    res = run_cli([bags["sqlite3"], "-o", targets["bag"], "--csv", targets["csv"], "--plot",
                   targets["plot"], *FAST])
    _assert_error(res, str(targets[which]), "already exists", "refusing to overwrite")
    assert snapshot(tmp_path) == before


def test_missing_bag(tmp_path):
    (tmp_path / "keep").write_text("x")
    before = snapshot(tmp_path)
    res = run_cli([tmp_path / "nope", "-o", tmp_path / "out", *FAST])
    _assert_error(res, "nope", "does not exist")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("kind", ["garbage_dir", "garbage_file", "truncated_mcap"])
def test_unreadable_bag(bags, tmp_path, kind):
    if kind == "garbage_dir":
        bad = tmp_path / "bad"
        bad.mkdir()
        (bad / "metadata.yaml").write_text("rosbag2_bagfile_information: [this is not: a bag\n")
    elif kind == "garbage_file":
        bad = tmp_path / "bad.mcap"
        bad.write_bytes(b"\x00not an mcap file at all" * 10)
    else:
        src = next(p for p in bags["mcap"].iterdir() if p.suffix == ".mcap")
        bad = tmp_path / "cut.mcap"
        bad.write_bytes(src.read_bytes()[:200])
    before = snapshot(tmp_path)
    res = run_cli([bad, "-o", tmp_path / "out", *FAST])
    _assert_error(res, "cannot read bag", str(bad))
    assert snapshot(tmp_path) == before


def test_bag_without_input_topics(tmp_path):
    bag = write_bag(tmp_path / "b", topics=(), extra=True)
    before = snapshot(tmp_path)
    res = run_cli([bag, "-o", tmp_path / "out", *FAST])
    _assert_error(res, "none of the input topics", "/odom", "/imu", "/controls")
    assert snapshot(tmp_path) == before


def test_explicitly_named_topic_missing(bags, tmp_path):
    res = run_cli([bags["sqlite3"], "-o", tmp_path / "out", "--odom-topic", "/state/odom", *FAST])
    _assert_error(res, "/state/odom", "not found")
    assert not (tmp_path / "out").exists()


def test_topic_of_wrong_type(tmp_path):
    bag = write_bag(tmp_path / "b", odom_type="sensor_msgs/msg/Imu")
    before = snapshot(tmp_path)
    res = run_cli([bag, "-o", tmp_path / "out", *FAST])
    _assert_error(res, "/odom", "sensor_msgs/msg/Imu", "nav_msgs/msg/Odometry")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("args,fragments", [
    (["--set", "radius=-1"], ["invalid parameter", "radius"]),
    (["--set", "hinge_sequence=XYZ"], ["invalid parameter", "hinge_sequence"]),
    (["--set", "no_such_parameter=1"], ["invalid parameter", "no_such_parameter"]),
    (["--set", "radius"], ["--set expects NAME=VALUE"]),
    (["--params", "/nonexistent/params.yaml"], ["invalid parameter", "/nonexistent/params.yaml"]),
])
def test_invalid_parameter(bags, tmp_path, args, fragments):
    (tmp_path / "keep").write_text("x")
    before = snapshot(tmp_path)
    res = run_cli([bags["sqlite3"], "-o", tmp_path / "out", *FAST, *args])
    _assert_error(res, *fragments)
    assert snapshot(tmp_path) == before


def test_bad_usage_is_one_line(tmp_path):
    res = run_cli(["--storage", "floppy", "x", "-o", tmp_path / "o"])
    _assert_error(res, "floppy", code=2)


def test_nan_messages_are_skipped_and_counted(tmp_path):
    bag = write_bag(tmp_path / "b", nan_imu=(3, 10, 11))
    out = tmp_path / "out"
    res = run_cli([bag, "-o", out, *FAST])
    assert res.returncode == 0, res.stderr
    assert "skipped 3 non-finite/bad messages (imu 3)" in res.stderr
    wrench = read_bag(out)["/hub_wrench"]["msgs"]
    assert all(np.isfinite([m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]).all()
               for _, _, m in wrench)
    # --quiet still reports the skipped messages
    res = run_cli([bag, "-o", tmp_path / "out2", "--quiet", *FAST])
    assert "skipped 3" in res.stderr


def test_failure_while_writing_leaves_nothing(bags, tmp_path, monkeypatch):
    """Check that an exception after the bag was written leaves no output and no temp files.

    The exception is raised in the plot.
    """
    import rotor_dynamics.plotting as plotting

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(plotting, "plot_table", broken)
    params = load_parameters(["uh60"], FAST_OVERRIDES)
    with pytest.raises(ev.EvalError, match="No space left"):
        ev.evaluate_bags([bags["sqlite3"]], tmp_path / "out", params, csv=tmp_path / "t.csv",
                         plot=tmp_path / "p.png")
    assert list(tmp_path.iterdir()) == []


# -- no rclpy on this path ---------------------------------------------------------------------
def test_evaluator_imports_no_rclpy(bags, tmp_path):
    poison = tmp_path / "poison"
    (poison / "rclpy").mkdir(parents=True)
    (poison / "rclpy"
     / "__init__.py").write_text("raise ImportError('rclpy is poisoned for this test')\n")
    code = ("import sys, runpy\n"
            "sys.argv = ['rotor-dynamics-eval', *sys.argv[1:]]\n"
            "from rotor_dynamics import evaluate\n"
            "rc = evaluate.main(sys.argv[1:])\n"
            "bad = sorted(m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.')"
            " or m.startswith('rosbag2_py'))\n"
            "assert not bad, bad\n"
            "sys.exit(rc)\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(poison), str(ROOT)])
    args = [str(bags["sqlite3"]), "-o", str(tmp_path / "out"), "--csv", str(tmp_path / "t.csv"),
            "--plot", str(tmp_path / "p.png"), *FAST]
    res = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "out").is_dir() and (tmp_path / "p.png").exists()
    # and the poison works
    res = subprocess.run([sys.executable, "-c", "import rclpy"], capture_output=True, text=True,
                         env=env)
    assert res.returncode != 0 and "poisoned" in res.stderr


def test_parse_set_yaml_values():
    assert ev.parse_set(["radius=8", "hub_position=[0, 0, 1.7]", "hinge_sequence=FPL",
                         "imu_includes_gravity=false"]) == {
        "radius": 8, "hub_position": [0, 0, 1.7], "hinge_sequence": "FPL",
        "imu_includes_gravity": False}


# -- the fast paths equal rosbags ----------------------------------------------------------------
@pytest.mark.parametrize("frame_id", ["", "a", "ab", "abc", "rotor_hub"])
@pytest.mark.parametrize("m", [1, 2, 13])
def test_templated_output_equals_rosbags(frame_id, m):
    """Check that the templated output equals rosbags.

    Every templated /hub_wrench and /blade_states message equals rosbags' serialization, for
    frame ids and joint names of every alignment and odd numbers (the fast path is taken).
    """
    from types import SimpleNamespace

    rng = np.random.default_rng(m)
    B = 7
    odd = [0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, 1.7976931348623157e308]
    pos, vel = rng.normal(size=(B, m)), rng.normal(size=(B, m))
    pos.flat[:len(odd)], vel.flat[-len(odd):] = odd[:pos.size], odd[-vel.size:]
    res = SimpleNamespace(stamps=np.array([0, 1, NS - 1, NS, T0, T0 + 1,
                                           (2**31 - 1) * NS + NS - 1], np.int64),
                          force=rng.normal(size=(B, 3)), moment=rng.normal(size=(B, 3)) * 1e5,
                          names=["j" * (k % 5) for k in range(m - 1)] + ["rotor"], positions=pos,
                          velocities=vel)
    fast = ev._serialize_all(res, frame_id, TS)
    assert fast is not None
    for i in range(B):
        w, js = ev._messages(res, i, frame_id, TS)
        assert fast[0][i] == bytes(TS.serialize_cdr(w, ev.WRENCH_TYPE))
        assert fast[1][i] == bytes(TS.serialize_cdr(js, ev.STATES_TYPE))


@pytest.mark.parametrize("shape", [(0, 5), (1, 3), (1, 2), (6, 9)])
def test_csv_rows_are_repr_of_every_float(tmp_path, shape):
    """write_csv's text is ",".join(map(repr, row)) per row, for odd values and shapes too."""
    B, n = shape
    rng = np.random.default_rng(n)
    table = rng.normal(size=(B, n)) * 10.0 ** rng.integers(-300, 300, size=(B, n))
    odd = [math.nan, math.inf, -math.inf, -0.0, 0.0, 5e-324, 1e16, 123456789.0, 0.1]
    table[:, 2:].flat[:len(odd)] = odd[:table[:, 2:].size]
    stamps = np.array([-NS - 1, 0, 5, NS, T0, 2**62, 7][:B], np.int64)
    cols = [f"c{i}" for i in range(n)]
    ev.write_csv(tmp_path / "t.csv", cols, table, stamps)
    want = [",".join(cols)] + [f"{t},{t // NS}.{t % NS:09d}," + ",".join(map(repr, row))
                               for t, row in zip(stamps.tolist(), table[:, 2:].tolist())]
    assert (tmp_path / "t.csv").read_text() == "\n".join(want) + "\n"


def _reference_stream(kind, raws, bag_t):
    """Decode per message with rosbags' deserializer (stamp 0: bag time), sorted by stamp."""
    out = []
    for seq, (raw, bt) in enumerate(zip(raws, bag_t)):
        try:
            t, p = ev._decode(kind, TS.deserialize_cdr(raw, ev.INPUT_TYPES[kind]))
        except Exception:  # noqa: BLE001
            continue
        out.append((t or bt, seq, p))
    out.sort(key=lambda e: (e[0], e[1]))
    return out


def _bits(values):
    return np.asarray(values, np.float64).tobytes()


@pytest.mark.parametrize("kind", ["odom", "imu", "accel", "controls"])
def test_vectorized_decode_equals_rosbags(kind):
    """Check that the vectorized decode equals rosbags.

    `_decode_stream` (numpy over messages of one layout, one by one otherwise) gives what rosbags'
    deserializer gives, message by message, on odd inputs mixed into runs of ordinary ones.
    """
    rng = np.random.default_rng(len(kind))
    typ = ev.INPUT_TYPES[kind]

    def make(t_ns, frame="base_link", nanosec=None, names=None, npos=None, nvel=None):
        vals = rng.normal(size=9)
        vals[rng.integers(9)] = rng.choice([math.nan, -0.0, math.inf, 1e-310])
        if kind == "odom":
            msg = odom_msg(t_ns, q=vals[:4], v=vals[4:7], w=vals[6:9])
            msg.header.frame_id = frame
        elif kind == "imu":
            msg = imu_msg(t_ns, f=vals[:3], w=vals[3:6])
            msg.header.frame_id = frame
        elif kind == "accel":
            msg = T[typ](header=_header(t_ns, frame),
                         accel=T["geometry_msgs/msg/Accel"](linear=_v3(vals[:3]),
                                                            angular=_v3(vals[3:6])))
        else:
            names = names if names is not None else ["collective", "lateral_cyclic",
                                                     "longitudinal_cyclic", "rotor"]
            msg = T[typ](header=_header(t_ns, frame), name=names,
                         position=vals[:len(names) if npos is None else npos].copy(),
                         velocity=np.resize(vals, len(names) if nvel is None else nvel),
                         effort=np.zeros(0))
        if nanosec is not None:
            msg.header.stamp.nanosec = nanosec
        return msg

    raws, bag_t = [], []

    def put(msg, big=False, edit=None):
        raw = bytes(TS.serialize_cdr(msg, typ, little_endian=not big))
        raws.append(edit(raw) if edit else raw)
        bag_t.append(T0 + 10 * len(raws))

    put(make(T0, frame="base_lonk"), big=True)          # an unusual first message of its length
    for i in range(40):
        t = T0 + (i % 17) * 20_000_000  # repeated stamps: recording order decides
        put(make(t))
        if i % 7 == 3:
            put(make(t, frame="base_lonk"))               # same length, other frame id
        if i == 5:
            put(make(t), big=True)                        # big-endian, same length
        if i == 6:
            put(make(0))                                  # unstamped
        if i == 7:
            put(make(t, nanosec=2**31 + 5))               # nanosec read as uint32 by rosbags
        if i == 8:
            put(make(t), edit=lambda r: r[:-8])           # truncated
        if i == 9:
            put(make(t), edit=lambda r: r + b"\x00" * 8)  # trailing bytes
        if i == 10:
            put(make(t), edit=lambda r: r[:16] + b"\xff\xfe" + r[18:])   # invalid UTF-8 frame id
        if i == 11:
            put(make(t, frame=""))
        if kind == "controls" and i % 5 == 2:
            put(make(t, names=["rotor", "collective"], npos=0))          # no positions
        if kind == "controls" and i == 12:
            put(make(t, nvel=1))  # velocity of the wrong length (the pipeline refuses it)
        if kind == "controls" and i % 6 == 1:
            put(make(t, npos=3, nvel=5))  # same length, the numbers split differently
    for i in range(10):
        put(make(T0 + i, frame="x"))                      # a second layout of its own length
    summary = ev.Summary()
    got = ev._decode_stream(kind, raws, bag_t, lambda raw: TS.deserialize_cdr(raw, typ), summary)
    want = _reference_stream(kind, raws, bag_t)
    assert summary.read[kind] == len(want) and summary.undecodable == len(raws) - len(want)
    assert got["t"].tolist() == [e[0] for e in want]
    if kind == "controls":
        assert [(list(n), _bits(p), _bits(v), _bits(e)) for n, p, v, e in got["payload"]] == [
            (list(p[0]), _bits(p[1]), _bits(p[2]), _bits(p[3])) for _, _, p in want]
    else:
        for j, f in enumerate(got["fields"]):
            assert f.tobytes() == _bits([e[2][j] for e in want])


def test_ties_across_bags_follow_the_order_of_the_bags(tmp_path):
    """Check that ties across bags follow the order of the bags.

    Overlapping parts with the same stamps and bag times but other values: the later bag's
    message is the later one (newest wins), as in one bag written in that order, every run.
    """
    def recs(part):
        out = []
        for i in range(26):
            t = T0 + i * 20_000_000
            th0 = 0.3 + 0.05 * part if 10 <= i <= 15 else 0.3
            out += [("odom", t, odom_msg(t)), ("imu", t, imu_msg(t)),
                    ("controls", t, controls_msg(t, th0=th0))]
        return out

    def write(path, parts, storage):
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        types = {"odom": "nav_msgs/msg/Odometry", "imu": "sensor_msgs/msg/Imu",
                 "controls": "sensor_msgs/msg/JointState"}
        with Writer(path, version=9, storage_plugin=plugin) as w:
            conns = {k: w.add_connection(f"/{k}", types[k], typestore=TS) for k in types}
            rows = sorted(((t, j, k, m) for j, p in enumerate(parts) for k, t, m in recs(p)),
                          key=lambda r: (r[0], r[1]))
            for t, _, k, m in rows:
                w.write(conns[k], t, TS.serialize_cdr(m, types[k]))
        return path

    a, b = write(tmp_path / "a", [0], "sqlite3"), write(tmp_path / "b", [1], "mcap")
    params = load_parameters(["uh60"], FAST_OVERRIDES)
    for order, parts in (((a, b), [0, 1]), ((b, a), [1, 0])):
        one = write(tmp_path / f"one{parts}", parts, "sqlite3")
        tabs = [ev.evaluate_bags(bags, tmp_path / f"o{parts}{n}", params).table
                for n, bags in enumerate([order, [one]])]
        assert np.array_equal(tabs[0], tabs[1])
    assert not np.array_equal(tabs[0], ev.evaluate_bags([a, b], tmp_path / "ab", params).table)
