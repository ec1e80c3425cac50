"""Bag input and output of the offline evaluator: reading, decoding, writing (rosbags only).

Reading: rosbags' AnyReader over sqlite3 and mcap bags, messages in bag (record-time) order with
ties across bags in the order the bags were given (`_bag_order_messages`); the input fields read
straight from little-endian CDR bytes, vectorized per layout with numpy (`_decode_stream`),
rosbags' deserializer for anything unusual; `pkg/Type` schema names read as `pkg/msg/Type`
(`canonical_type`). Writing: `/hub_wrench` and `/blade_states` filled into CDR templates with
numpy (checked against rosbags' own bytes), under a temporary name moved into place when complete
(`_Staging`, `check_outputs`). The node reads its raw subscriptions with the same direct reads
(`live_payload`). Nothing here imports rclpy.
"""
from __future__ import annotations

import heapq
import os
import pickle
import shutil
import struct
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

NS = 1_000_000_000

INPUT_TYPES = {
    "odom": "nav_msgs/msg/Odometry",
    "imu": "sensor_msgs/msg/Imu",
    "controls": "sensor_msgs/msg/JointState",
    "accel": "geometry_msgs/msg/AccelStamped",
}
DEFAULT_TOPICS = {"odom": "/odom", "imu": "/imu", "controls": "/controls", "accel": "/accel"}
KIND_ORDER = {"odom": 0, "imu": 1, "accel": 2, "controls": 3}
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
STATES_TYPE = "sensor_msgs/msg/JointState"


class EvalError(Exception):
    """A bad input or output, reported as one line and a non-zero exit status."""


def topic_name(namespace: str, name: str) -> str:
    ns = namespace.strip().strip("/")
    return f"/{ns}/{name}" if ns else f"/{name}"


def check_namespace(namespace: str) -> None:
    ns = namespace.strip().strip("/")
    if not ns:
        return
    for part in ns.split("/"):
        if (not part or not (part[0].isalpha() or part[0] == "_")
                or not all(c.isalnum() or c == "_" for c in part)):
            raise EvalError(f"--namespace {namespace!r} is not a valid ROS namespace")


def canonical_type(msgtype: str) -> str:
    """Return a `pkg/Type` schema name as `pkg/msg/Type`; anything else unchanged.

    `pkg/Type` is the short form of ROS 2 tools, Foxglove and mcap's examples.
    """
    parts = msgtype.split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    return msgtype


def stamp_ns(stamp) -> int:
    return int(stamp.sec) * NS + int(stamp.nanosec)


class Progress:
    """A one-line progress bar on stderr, only when it is a terminal."""

    prog = "rotor-dynamics-eval"

    def __init__(self, enabled: bool | None = None, stream=None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = (self.stream.isatty() if enabled is None else enabled)
        self._last = 0.0
        self._shown = False

    def update(self, label: str, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        now = time.monotonic()
        if now - self._last < 0.1 and done < total:
            return
        self._last = now
        frac = min(1.0, done / total)
        width = 30
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        self.stream.write(f"\r{self.prog}: {label:<10} [{bar}] {100 * frac:5.1f}%")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            self.stream.write("\r" + " " * 70 + "\r")
            self.stream.flush()
            self._shown = False


# -- reading -----------------------------------------------------------------------------
@dataclass
class Inputs:
    """Decoded input messages per topic kind, each sorted by header stamp (ties: recording order).

    `streams`: {"t": int64 stamps, "fields": float arrays, one row per message} ("payload": a list
    of (names, positions, velocities) for controls), only kinds with messages.
    """

    streams: dict[str, dict]
    first_ns: int
    last_ns: int


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _open_reader(paths: Sequence[Path], ts):
    from rosbags.highlevel import AnyReader

    reader = AnyReader(list(paths), default_typestore=ts)
    reader.open()
    return reader


def _bag_order_messages(reader, conns):
    """Return `reader.messages(connections=conns)` with ties across bags in the bags' order.

    Equal bag times come in the order the bags were given: AnyReader orders its bags there by
    memory address, so a tie across bags (the same topic at the same bag time, e.g. overlapping
    parts) could be fed either way round from run to run.
    """
    owners = []   # as AnyReader.messages: each connection's owner reads its own; here in bag order
    for c in reader.connections:
        if not any(c.owner is o for o in owners):
            owners.append(c.owner)
    gens = []
    for owner in owners:
        mine = [c for c in conns if c.owner is owner]
        if mine:
            gens.append(owner.messages(connections=mine))
    return heapq.merge(*gens, key=lambda rec: rec[1])


def _open_inputs(paths: Sequence[Path], topics: dict[str, str], explicit: set[str], summary):
    """Open the bags and check the input topics: (reader, {kind: connections}, message count)."""
    ts = _typestore()
    for p in paths:
        if not p.exists():
            raise EvalError(f"input bag {p} does not exist")
    reader = None
    for p in paths:
        try:  # open each bag alone first, so the error names the bad one
            reader = _open_reader([p], ts)
        except Exception as exc:  # noqa: BLE001 - any failure of a third-party reader is "unreadable"
            raise EvalError(f"cannot read bag {p}: {_one_line(exc)}") from None
        if len(paths) > 1:
            reader.close()
    if len(paths) > 1:
        try:
            reader = _open_reader(paths, ts)
        except Exception as exc:  # noqa: BLE001
            raise EvalError(f"cannot read bags {', '.join(map(str, paths))}: "
                            f"{_one_line(exc)}") from None
    try:
        by_topic: dict[str, list] = {}
        for c in reader.connections:
            by_topic.setdefault(c.topic, []).append(c)
        wanted = {}
        for kind, topic in topics.items():
            conns = by_topic.get(topic, [])
            if not conns:
                if kind in explicit:
                    raise EvalError(f"topic {topic} ({kind}) not found in {_names(paths)}")
                continue
            for c in conns:
                if canonical_type(c.msgtype) != INPUT_TYPES[kind]:
                    raise EvalError(f"topic {topic} has type {c.msgtype}, "
                                    f"expected {INPUT_TYPES[kind]}")
            wanted[kind] = conns
        if not wanted:
            listed = ", ".join(topics[k] for k in ("odom", "imu", "controls", "accel"))
            raise EvalError(f"none of the input topics ({listed}) is in {_names(paths)}")
    except BaseException:
        reader.close()
        raise
    summary.topics = {k: topics[k] for k in wanted}
    return reader, wanted, sum(c.msgcount for cs in wanted.values() for c in cs)


def _records(reader, wanted: dict, paths: Sequence[Path], progress: Progress):
    """(kind, record) of every input message in bag order (`_bag_order_messages`)."""
    conns = [c for cs in wanted.values() for c in cs]
    total = sum(c.msgcount for c in conns)
    # by topic: ids repeat across bags
    kind_of = {c.topic: k for k, cs in wanted.items() for c in cs}
    seq = 0
    try:
        for rec in _bag_order_messages(reader, conns):
            yield kind_of[rec[0].topic], rec
            seq += 1
            if not seq & 1023:
                progress.update("reading", seq, total)
        progress.update("reading", seq, total)
    except EvalError:
        raise
    except Exception as exc:  # noqa: BLE001 - a truncated or corrupt storage file
        raise EvalError(f"cannot read bag {_names(paths)}: {_one_line(exc)}") from None


def read_inputs(paths: Sequence[str | Path], topics: dict[str, str], explicit: set[str],
                summary, progress: Progress) -> Inputs:
    """Check and decode the input topics of all bags, all in memory (`evaluate.Summary` counts)."""
    paths = [Path(p) for p in paths]
    reader, wanted, _ = _open_inputs(paths, topics, explicit, summary)
    try:
        # only collect here (per kind, in recording order); decoding is per kind, vectorized.
        lists = {k: [] for k in wanted}
        for kind, rec in _records(reader, wanted, paths, progress):
            lists[kind].append(rec)
        streams = {}
        for kind, recs in lists.items():
            # ROS 1 bags (AnyReader reads them too) are not CDR: rosbags alone
            st = _decode_stream(kind, [r[2] for r in recs], [r[1] for r in recs],
                                lambda raw, k=kind: reader.deserialize(raw, INPUT_TYPES[k]),
                                summary, direct=reader.is2, screen=True)
            if st is not None:
                streams[kind] = st
    finally:
        reader.close()
        progress.close()
    if not streams:
        raise EvalError("no messages on the input topics "
                        f"({', '.join(summary.topics.values())}) in {_names(paths)}")
    # kinds in the order of their first message (ties: KIND_ORDER), the order they are fed in
    streams = dict(sorted(streams.items(),
                          key=lambda kv: (int(kv[1]["t"][0]), KIND_ORDER[kv[0]])))
    return Inputs(streams, min(int(s["t"][0]) for s in streams.values()),
                  max(int(s["t"][-1]) for s in streams.values()))


def _decode(kind: str, msg) -> tuple[int, tuple]:
    t = stamp_ns(msg.header.stamp)
    if kind == "odom":
        q, v, w = msg.pose.pose.orientation, msg.twist.twist.linear, msg.twist.twist.angular
        r = msg.pose.pose.position
        return t, ((q.x, q.y, q.z, q.w), (v.x, v.y, v.z), (w.x, w.y, w.z), (r.x, r.y, r.z))
    if kind == "imu":
        w, a = msg.angular_velocity, msg.linear_acceleration
        return t, ((w.x, w.y, w.z), (a.x, a.y, a.z))
    if kind == "accel":
        a, w = msg.accel.linear, msg.accel.angular
        return t, ((a.x, a.y, a.z), (w.x, w.y, w.z))
    return t, (list(msg.name), [float(x) for x in msg.position], [float(x) for x in msg.velocity],
               [float(x) for x in msg.effort])


# Direct little-endian CDR reads of the input messages: the same numbers as rosbags' deserializer
# (which takes over, via an exception, for anything these do not handle exactly: big-endian data,
# a size that rosbags would refuse, odd strings). Offsets count from the end of the 4-byte
# encapsulation header, as CDR alignment does.
_HDR = struct.Struct("<iiI")       # sec, nanosec (as int, checked), frame_id length


class CdrRefused(ValueError):
    """The direct CDR read does not take this message (rosbags decides it)."""


_U32 = struct.Struct("<I")
_WIDTHS = {"odom": (4, 3, 3, 3), "imu": (3, 3), "accel": (3, 3)}   # odom: q, v, ω, position


def _u32(raw, pos: int) -> int:
    """Read the uint32 at pos; refused past the end."""
    if pos + 4 > len(raw):
        raise CdrRefused("truncated")
    return _U32.unpack_from(raw, pos)[0]


def _string_end(raw, pos: int) -> int:
    """Return the position after the CDR string at `pos` (aligned already).

    Checks that the string decodes as rosbags decodes it.
    """
    n = _u32(raw, pos)
    if n == 0 or pos + 4 + n > len(raw) or raw[pos + 3 + n] != 0:   # rosbags' check_string
        raise CdrRefused("string")
    try:
        bytes(raw[pos + 4:pos + 3 + n]).decode()
    except UnicodeDecodeError:
        raise CdrRefused("string") from None
    return pos + 4 + n


def _align(pos: int, a: int) -> int:
    return 4 + (pos - 4 + a - 1) // a * a


def _header(raw) -> tuple[int, int]:
    if len(raw) < 16 or bytes(raw[:2]) != b"\x00\x01":
        raise CdrRefused("not little-endian CDR")
    sec, nsec, _ = _HDR.unpack_from(raw, 4)
    if nsec < 0:
        raise CdrRefused("nanosec")
    return sec * NS + nsec, _string_end(raw, 12)


def _end_ok(raw, end: int) -> None:
    if not end <= len(raw) <= end + 3:
        raise CdrRefused("size")


def _parse(kind: str, raw):
    """Return the layout of one message: its stamp, float64 arrays, fields used and joint names.

    The layout: (stamp ns, float64 arrays [(offset, count)], fields used [(offset, count)] in
    payload order, joint names or None); raises for anything unusual. The layout depends only on
    the bytes outside the stamp and the float64 arrays. Refuses (`CdrRefused`, nothing else)
    anything unusual; every length is checked against the bytes there before it is used.
    """
    t, pos = _header(raw)
    if kind == "odom":
        # pose (7) + covariance (36) + twist (6) + covariance (36) after child_frame_id
        pos = _align(_string_end(raw, _align(pos, 4)), 8)
        _end_ok(raw, pos + 85 * 8)
        return (t, [(pos, 85)],
                [(pos + 3 * 8, 4), (pos + 43 * 8, 3), (pos + 46 * 8, 3), (pos, 3)], None)
    if kind == "imu":    # orientation (4), 9, angular_velocity (3), 9, linear_acceleration (3), 9
        pos = _align(pos, 8)
        _end_ok(raw, pos + 37 * 8)
        return t, [(pos, 37)], [(pos + 13 * 8, 3), (pos + 25 * 8, 3)], None
    if kind == "accel":
        pos = _align(pos, 8)
        _end_ok(raw, pos + 48)
        return t, [(pos, 6)], [(pos, 3), (pos + 24, 3)], None
    pos = _align(pos, 4)
    count = _u32(raw, pos)
    pos += 4
    if count > (len(raw) - pos) // 5:   # each name takes >= 5 bytes (length, one char, NUL)
        raise CdrRefused("name count")
    names = []
    for _ in range(count):
        pos = _align(pos, 4)
        end = _string_end(raw, pos)
        names.append(bytes(raw[pos + 4:end - 1]).decode())
        pos = end
    arrays = []
    for _ in range(3):   # position, velocity, effort
        pos = _align(pos, 4)
        n = _u32(raw, pos)
        pos += 4
        if n:
            pos = _align(pos, 8)
            if pos + 8 * n > len(raw):
                raise CdrRefused("size")
        arrays.append((pos, n))
        pos += 8 * n
    _end_ok(raw, pos)
    return t, arrays, arrays, names


def _fast(kind: str, raw):
    """(stamp ns, payload) by the direct read, as `_decode` gives them from rosbags' message."""
    t, _, fields, names = _parse(kind, raw)
    vals = [struct.unpack_from(f"<{n}d", raw, off) for off, n in fields]
    if names is None:
        return t, tuple(vals)
    return t, (names, list(vals[0]), list(vals[1]), list(vals[2]))


def _wind_fast(raw) -> tuple[int, tuple[float, float, float], str]:
    """Read a geometry_msgs/Vector3Stamped directly: (stamp ns, (x, y, z), frame_id).

    The same as `_wind_decode` of rosbags' message, or `CdrRefused` (rosbags then decides).
    """
    t, pos = _header(raw)
    frame = bytes(raw[16:pos - 1]).decode()   # checked by _string_end
    pos = _align(pos, 8)
    _end_ok(raw, pos + 24)
    return t, struct.unpack_from("<3d", raw, pos), frame


def _string_at(raw, pos: int) -> tuple[str, int]:
    """Return the CDR string at `pos` (aligned already) and the position after it."""
    end = _string_end(raw, pos)
    return bytes(raw[pos + 4:end - 1]).decode(), end


def live_payload(kind: str, raw) -> tuple[int, tuple]:
    """Return (stamp ns, payload) of one serialized input message, as the node's callbacks take it.

    The node subscribes with `raw=True` and reads the fields with the direct reads above instead
    of rclpy's deserialization into Python objects: (stamp ns, the fields of `Pipeline.add` for
    `kind`), odometry with its frame ids and position, wind with its frame id. `CdrRefused` for
    anything these do not read exactly as rclpy would (the node then deserializes the message).
    """
    if kind == "wind":
        t, v, frame = _wind_fast(raw)
        return t, (v, frame)
    t, _, fields, names = _parse(kind, raw)
    vals = [struct.unpack_from(f"<{n}d", raw, off) for off, n in fields]
    if kind == "odom":
        frame, end = _string_at(raw, 12)
        child, _ = _string_at(raw, _align(end, 4))
        q, v, w, position = vals
        return t, (q, v, w, frame, child, position)
    if names is not None:
        return t, (names, list(vals[0]), list(vals[1]), list(vals[2]))
    return t, tuple(vals)


def _wind_decode(msg) -> tuple[int, tuple[float, float, float], str]:
    """Return (stamp ns, (x, y, z), frame_id) of a deserialized Vector3Stamped."""
    v = msg.vector
    return (stamp_ns(msg.header.stamp), (float(v.x), float(v.y), float(v.z)),
            str(msg.header.frame_id))


def message_payload(kind: str, msg) -> tuple[int, tuple]:
    """Return (stamp ns, payload) of a deserialized input message, as `live_payload` does.

    `_decode` and `_wind_decode` (rosbags' and rclpy's messages have the same fields), with the
    odometry's frame ids: the node's reading of a message that `live_payload` refuses.
    """
    if kind == "wind":
        t, v, frame = _wind_decode(msg)
        return t, (v, frame)
    t, payload = _decode(kind, msg)
    if kind == "odom":
        q, v, w, position = payload
        return t, (q, v, w, msg.header.frame_id, msg.child_frame_id, position)
    return t, payload


def _decode_raw(kind: str, raws: list, bag_t: list, deserialize, summary, direct: bool = True):
    """Decode one kind's messages in recording order.

    Returns (t int64, fields or None, payload or None, undecodable mask), or None without
    messages; a zero stamp takes the record time.

    Messages of one length whose bytes outside the stamp and the float64 arrays equal those of a
    message `_parse` accepts have its layout: their numbers are read for all at once with numpy.
    Any other message is read alone (`_fast`, else rosbags; only rosbags unless `direct`); one that
    neither decodes is counted undecodable (and dropped by the caller).
    """
    n = len(raws)
    if not n:
        return None
    ctl = kind == "controls"
    t = np.zeros(n, np.int64)
    done = np.zeros(n, bool)
    fields = None if ctl else [np.empty((n, w)) for w in _WIDTHS[kind]]
    payload = [None] * n if ctl else None
    lens = np.fromiter(map(len, raws), np.int64, n)
    for L in np.unique(lens).tolist() if direct else ():
        todo = np.flatnonzero(lens == L)
        if todo.size < 8:
            continue
        A = np.frombuffer(b"".join([raws[i] for i in todo.tolist()]),
                          np.uint8).reshape(todo.size, L)
        tries = 0
        # a few layouts (or odd messages) per length; the rest one by one
        while todo.size and tries < 6:
            tries += 1
            rep = raws[int(todo[0])]
            try:
                _, arrays, flds, names = _parse(kind, rep)
            except Exception:  # noqa: BLE001 - an unusual message, read alone below
                todo, A = todo[1:], A[1:]
                continue
            skip = sorted([(4, 12)] + [(o, o + 8 * c) for o, c in arrays])
            ref = np.frombuffer(rep, np.uint8)
            ok = np.ones(A.shape[0], bool)
            a = 0
            for s, e in skip + [(L, L)]:   # every byte between the skipped ranges
                if s > a:
                    ok &= np.all(A[:, a:s] == ref[a:s], axis=1)
                a = max(a, e)
            nsec = np.ascontiguousarray(A[:, 8:12]).view("<i4")[:, 0]
            ok &= nsec >= 0      # as `_header`: rosbags decides a nanosec >= 2**31
            every = bool(ok.all())
            rows, B = (todo, A) if every else (todo[ok], A[ok])
            t[rows] = (np.ascontiguousarray(B[:, 4:8]).view("<i4")[:, 0].astype(np.int64) * NS
                       + nsec[ok])
            vals = [np.ascontiguousarray(B[:, o:o + 8 * c]).view("<f8") if c
                    else np.empty((rows.size, 0))
                    for o, c in flds]
            if ctl:
                for i, p, v, e in zip(rows.tolist(), vals[0].tolist(), vals[1].tolist(),
                                      vals[2].tolist()):
                    payload[i] = (names, p, v, e)
            else:
                for f, v in zip(fields, vals):
                    f[rows] = v
            done[rows] = True
            if every:
                break
            todo, A = todo[~ok], A[~ok]
    bad = np.zeros(n, bool)
    for i in np.flatnonzero(~done).tolist():
        try:
            try:   # a direct CDR read of the few fields used; rosbags decides anything unusual
                if not direct:
                    raise ValueError("not CDR")
                ti, p = _fast(kind, raws[i])
            except Exception:  # noqa: BLE001
                ti, p = _decode(kind, deserialize(raws[i]))
        except Exception:  # noqa: BLE001 - a corrupt message is skipped and counted
            bad[i] = True
            continue
        t[i] = ti
        if ctl:
            payload[i] = p
        else:
            for f, v in zip(fields, p):
                f[i] = v
    zero = (t == 0) & ~bad
    if zero.any():   # unstamped: the receive (bag) time, as the node does
        t[zero] = np.asarray(bag_t, np.int64)[zero]
        summary.unstamped[kind] = summary.unstamped.get(kind, 0) + int(zero.sum())
    summary.undecodable += int(bad.sum())
    return t, fields, payload, bad


def _decode_stream(kind: str, raws: list, bag_t: list, deserialize, summary, direct: bool = True,
                   screen: bool = False) -> dict | None:
    """Decode one kind's messages (`_decode_raw`) and sort them by stamp (ties: recording order).

    See `Inputs`. With `screen`, a header stamp far outside its neighbours'
    (`pipeline.outlying_stamps`, the record times as second opinion) is refused and counted in
    `summary.bad_stamps`.
    """
    got = _decode_raw(kind, raws, bag_t, deserialize, summary, direct)
    if got is None:
        return None
    t, fields, payload, bad = got
    ctl = kind == "controls"
    keep = np.flatnonzero(~bad)
    if screen and keep.size:
        from .pipeline import outlying_stamps

        far = outlying_stamps(t[keep], np.asarray(bag_t, np.int64)[keep])
        if far.any():
            summary.bad_stamps[kind] = summary.bad_stamps.get(kind, 0) + int(far.sum())
            keep = keep[~far]
    if not keep.size:
        return None
    summary.read[kind] += int(keep.size)
    order = keep[np.argsort(t[keep], kind="stable")]
    if ctl:
        return {"t": t[order], "payload": [payload[i] for i in order.tolist()]}
    return {"t": t[order], "fields": [f[order] for f in fields]}


# -- outputs -----------------------------------------------------------------------------
class _Staging:
    """Temporary siblings of the outputs, moved into place together at the end."""

    def __init__(self, finals: Sequence[Path]) -> None:
        self.dirs: list[Path] = []
        self.pairs: list[tuple[Path, Path]] = []
        for final in finals:
            tmpdir = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-", dir=final.parent))
            self.dirs.append(tmpdir)
            self.pairs.append((tmpdir / final.name, final))

    def temp(self, i: int) -> Path:
        return self.pairs[i][0]

    def commit(self) -> None:
        for tmp, final in self.pairs:
            if os.path.lexists(final):
                raise EvalError(f"{final} appeared while evaluating; refusing to overwrite it "
                                f"(result left in {tmp})")
            if tmp.is_dir():
                os.rename(tmp, final)
            else:
                os.link(tmp, final)  # fails instead of replacing a file that appeared meanwhile
                os.unlink(tmp)
        self.cleanup()

    def cleanup(self) -> None:
        for d in self.dirs:
            shutil.rmtree(d, ignore_errors=True)
        self.dirs = []


def check_outputs(output: Path, extra: Sequence[Path | None],
                  inputs: Sequence[Path]) -> list[Path]:
    finals = [output] + [p for p in extra if p is not None]
    resolved = [p.resolve() for p in finals]
    if len(set(resolved)) != len(resolved):
        raise EvalError("the output bag, --csv and --plot must be different paths")
    ins = {Path(p).resolve() for p in inputs}
    for p, r in zip(finals, resolved):
        if os.path.lexists(p):
            raise EvalError(f"output {p} already exists; refusing to overwrite it")
        if r in ins:
            raise EvalError(f"output {p} is an input bag")
        if not p.parent.is_dir():
            raise EvalError(f"output directory {p.parent} does not exist")
        if not os.access(p.parent, os.W_OK):
            raise EvalError(f"output directory {p.parent} is not writable")
    return finals


def _cdr_string(text: str, pos: int) -> tuple[bytes, int]:
    b = text.encode() + b"\x00"
    pad = b"\x00" * (_align(pos, 4) - pos)
    return pad + _U32.pack(len(b)) + b, _align(pos, 4) + 4 + len(b)


def output_templates(frame_id: str, names: list[str], m: int):
    """Return the CDR templates of /hub_wrench and /blade_states with the offsets of their numbers.

    They come as (bytes, structured dtype) per type; numbers go in through the dtype's fields.
    """
    out = []
    # WrenchStamped: header (stamp, frame_id), 6 doubles
    head, pos = _cdr_string(frame_id, 12)
    d0 = _align(pos, 8)
    buf = b"\x00\x01\x00\x00" + b"\x00" * 8 + head + b"\x00" * (d0 - pos) + b"\x00" * 48
    out.append((buf, np.dtype({"names": ["sec", "nsec", "w"],
                               "formats": ["<i4", "<u4", ("<f8", 6)],
                               "offsets": [4, 8, d0], "itemsize": len(buf)})))
    # JointState: header (stamp, ""), names, position[m], velocity[m], effort[0]
    parts, pos = [b"\x00\x01\x00\x00", b"\x00" * 8], 12
    b_, pos = _cdr_string("", pos)
    parts.append(b_)
    q = _align(pos, 4)   # the empty frame_id ends at 17: the name count is 4-aligned after it
    parts.append(b"\x00" * (q - pos) + _U32.pack(len(names)))
    pos = q + 4
    for nm in names:
        b_, pos = _cdr_string(nm, pos)
        parts.append(b_)
    offs = []
    for n in (m, m):
        q = _align(pos, 4)
        parts.append(b"\x00" * (q - pos) + _U32.pack(n))
        pos = q + 4
        q = _align(pos, 8)
        parts.append(b"\x00" * (q - pos) + b"\x00" * (8 * n))
        offs.append(q)
        pos = q + 8 * n
    q = _align(pos, 4)
    parts.append(b"\x00" * (q - pos) + _U32.pack(0))
    buf = b"".join(parts)
    out.append((buf, np.dtype({"names": ["sec", "nsec", "p", "v"],
                               "formats": ["<i4", "<u4", ("<f8", m), ("<f8", m)],
                               "offsets": [4, 8, offs[0], offs[1]], "itemsize": len(buf)})))
    return out


def _serialize_all(res, frame_id: str, ts) -> tuple[list[bytes], list[bytes]] | None:
    """Return the CDR bytes of every /hub_wrench and /blade_states message (numpy templates).

    The bytes are filled into templates with numpy; None (use rosbags one by one) unless the first
    and last messages equal rosbags' own bytes.
    """
    B = len(res.stamps)
    sec, nsec = np.divmod(res.stamps, NS)
    if B == 0 or sec.min() < 0 or sec.max() > 2**31 - 1:
        return None
    m = res.positions.shape[1]
    (wb, wdt), (jb, jdt) = output_templates(frame_id, list(res.names), m)
    W = np.frombuffer(bytearray(wb * B), dtype=wdt)
    W["sec"], W["nsec"] = sec, nsec
    W["w"][:, :3], W["w"][:, 3:] = res.force, res.moment
    J = np.frombuffer(bytearray(jb * B), dtype=jdt)
    J["sec"], J["nsec"] = sec, nsec
    J["p"], J["v"] = res.positions, res.velocities
    wraw, jraw = W.tobytes(), J.tobytes()
    lw, lj = wdt.itemsize, jdt.itemsize
    wmsgs = [wraw[i * lw:(i + 1) * lw] for i in range(B)]
    jmsgs = [jraw[i * lj:(i + 1) * lj] for i in range(B)]
    for i in {0, B - 1}:
        w, js = _messages(res, i, frame_id, ts)
        if (bytes(ts.serialize_cdr(w, WRENCH_TYPE)) != wmsgs[i]
                or bytes(ts.serialize_cdr(js, STATES_TYPE)) != jmsgs[i]):
            return None
    return wmsgs, jmsgs


def _messages(res, i: int, frame_id: str, ts):
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Vector3, Wrench = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Wrench"]
    WrenchStamped, JointState = T[WRENCH_TYPE], T[STATES_TYPE]
    sec, nsec = divmod(int(res.stamps[i]), NS)
    f, m = res.force[i], res.moment[i]
    w = WrenchStamped(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame_id),
                      wrench=Wrench(force=Vector3(x=float(f[0]), y=float(f[1]), z=float(f[2])),
                                    torque=Vector3(x=float(m[0]), y=float(m[1]), z=float(m[2]))))
    js = JointState(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=""),
                    name=list(res.names), position=np.asarray(res.positions[i], dtype=np.float64),
                    velocity=np.asarray(res.velocities[i], dtype=np.float64),
                    effort=np.zeros(0, dtype=np.float64))
    return w, js


def _write_messages(writer, cw, cs, res, frame_id: str, ts) -> None:
    """/hub_wrench and /blade_states of an output block, bag time = stamp (templates if exact)."""
    fast = _serialize_all(res, frame_id, ts)
    write = writer.write
    for i, t in enumerate(res.stamps.tolist()):
        if fast is not None:
            wraw, jraw = fast[0][i], fast[1][i]
        else:
            w, js = _messages(res, i, frame_id, ts)
            wraw, jraw = ts.serialize_cdr(w, WRENCH_TYPE), ts.serialize_cdr(js, STATES_TYPE)
        write(cw, t, wraw)
        write(cs, t, jraw)


def _write_bag(path: Path, storage: str, namespace: str, frame_id: str, res, ts) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer(path, version=9, storage_plugin=plugin)
    with writer:
        cw = writer.add_connection(topic_name(namespace, "hub_wrench"), WRENCH_TYPE, typestore=ts)
        cs = writer.add_connection(topic_name(namespace, "blade_states"), STATES_TYPE,
                                   typestore=ts)
        _write_messages(writer, cw, cs, res, frame_id, ts)


def _names(paths: Sequence[Path]) -> str:
    return ", ".join(str(p) for p in paths)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]


# -- streaming: bounded chunks, an external merge by header stamp -----------------------------
CHUNK_MESSAGES = 20_000   # input messages decoded at a time (all topics): ~15 MB of odometry CDR
PAGE = 8192               # messages per page of the spill files


class _Spill:
    """Pages appended to one temporary file, read back one page at a time.

    Each page is two pickles: a head (t int64, admissible bool) and a body (a list of arrays, one
    row per message).
    """

    def __init__(self, path: Path) -> None:
        self.fh = open(path, "w+b")

    def append(self, t: np.ndarray, adm: np.ndarray, body: list) -> tuple:
        """Write one page.

        Returns its record (head offset, body offset, count, first t, last t).
        """
        fh = self.fh
        fh.seek(0, os.SEEK_END)
        head = fh.tell()
        pickle.dump((t, adm), fh, protocol=pickle.HIGHEST_PROTOCOL)
        at = fh.tell()
        pickle.dump(body, fh, protocol=pickle.HIGHEST_PROTOCOL)
        return head, at, int(t.size), int(t[0]), int(t[-1])

    def head(self, page: tuple) -> tuple[np.ndarray, np.ndarray]:
        self.fh.seek(page[0])
        return pickle.load(self.fh)

    def body(self, page: tuple) -> list:
        self.fh.seek(page[1])
        return pickle.load(self.fh)

    def close(self) -> None:
        self.fh.close()


def _take(body: list, idx) -> list:
    return [b[idx] for b in body]


def _cat(bodies: list[list]) -> list:
    return [np.concatenate(cols) for cols in zip(*bodies)]


def _pages(spill: _Spill, t: np.ndarray, adm: np.ndarray, body: list) -> list[tuple]:
    return [spill.append(t[a:a + PAGE], adm[a:a + PAGE], _take(body, slice(a, a + PAGE)))
            for a in range(0, t.size, PAGE)]


def admissible_rows(kind: str, body: list) -> np.ndarray:
    """Return the rows the pipeline accepts (`pipeline.admissible`).

    Every controls message counts.
    """
    if kind == "controls":
        return np.ones(len(body[0]), bool)
    from .pipeline import admissible

    # a NaN position is only not kept
    return admissible(kind, *(body[:3] if kind == "odom" else body))


class SortedStream:
    """One kind's messages in header-stamp order (ties: recording order), on disk in pages.

    `heads()` iterates (stamps, admissible) page by page, `take_until(limit)` gives the messages
    stamped <= limit not taken yet, as (t, body): body the fields (or [payloads] for controls).
    """

    def __init__(self, kind: str, spill: _Spill, pages: list[tuple]) -> None:
        self.kind, self.spill, self.pages = kind, spill, pages
        self.first_ns = pages[0][3]
        self.last_ns = max(p[4] for p in pages)
        self._next = 0
        self._buf: tuple | None = None

    def heads(self):
        for page in self.pages:
            yield self.spill.head(page)

    def take_until(self, limit: int) -> tuple[np.ndarray, list]:
        parts_t, parts_b = [], []
        while True:
            if self._buf is None:
                if self._next == len(self.pages) or self.pages[self._next][3] > limit:
                    break
                page = self.pages[self._next]
                self._next += 1
                self._buf = (self.spill.head(page)[0], self.spill.body(page))
            t, body = self._buf
            n = int(np.searchsorted(t, limit, side="right"))
            if n == t.size:
                parts_t.append(t)
                parts_b.append(body)
                self._buf = None
                continue
            if n:
                parts_t.append(t[:n])
                parts_b.append(_take(body, slice(0, n)))
                self._buf = (t[n:], _take(body, slice(n, None)))
            break
        if not parts_t:
            return np.zeros(0, np.int64), []
        if len(parts_t) == 1:
            return parts_t[0], parts_b[0]
        return np.concatenate(parts_t), _cat(parts_b)


class ArrayStream(SortedStream):
    """A `SortedStream` of an in-memory stream of `read_inputs` (the in-memory path)."""

    def __init__(self, kind: str, st: dict) -> None:
        self.kind = kind
        self.t = st["t"]
        if kind == "controls":
            pay = np.empty(len(st["payload"]), object)
            pay[:] = st["payload"]
            self.body = [pay]
        else:
            self.body = list(st["fields"])
        self.first_ns, self.last_ns = int(self.t[0]), int(self.t[-1])
        self._ptr = 0

    def heads(self):
        yield self.t, admissible_rows(self.kind, self.body)

    def take_until(self, limit: int) -> tuple[np.ndarray, list]:
        a = self._ptr
        b = int(np.searchsorted(self.t, limit, side="right"))
        if b <= a:
            return np.zeros(0, np.int64), []
        self._ptr = b
        return self.t[a:b], _take(self.body, slice(a, b))


class _Screen:
    """`pipeline.outlying_stamps` over one topic in recording order, decided chunk by chunk.

    A message is decided once the `half` messages after it are known (the window of 2·half + 1
    centred on it, exactly as over the whole topic); the rest wait for the next chunk.
    """

    def __init__(self, half: int = 4) -> None:
        self.half = half
        # up to `half` decided messages before the waiting ones
        self.ctx_t = np.zeros(0, np.int64)
        self.ctx_r = np.zeros(0, np.int64)
        self.started = False                 # something decided already (ctx is real context)
        self.wait_t = np.zeros(0, np.int64)  # undecided: stamps, record times, body rows
        self.wait_r = np.zeros(0, np.int64)
        self.wait_b: list | None = None
        self.count = 0                       # messages seen (the n < 3 rule)

    def _calm(self, d: np.ndarray) -> bool:
        """Tell whether the offsets stamp − record time all lie within 2 s of one another.

        No offset stamp − record time in the windows is 2 s from another (those of the context
        and of the messages read): then no median is that far from any of them and nothing is
        refused, as `outlying_stamps` concludes from the whole topic's offsets.
        """
        from .pipeline import MAX_STAMP_JUMP_NS

        d = np.concatenate([self.ctx_t - self.ctx_r, d])
        return not d.size or int(d.max()) - int(d.min()) <= MAX_STAMP_JUMP_NS

    def push(self, t: np.ndarray, r: np.ndarray, body: list, final: bool):
        """Add decoded messages; return the messages decided now.

        Returns (stamps, record times, body, refused mask) of the messages decided now, in
        recording order.
        """
        from .pipeline import MAX_STAMP_JUMP_NS

        h = self.half
        self.count += t.size
        T = np.concatenate([self.wait_t, t])
        R = np.concatenate([self.wait_r, r])
        B = body if self.wait_b is None else (_cat([self.wait_b, body]) if t.size else self.wait_b)
        n_dec = T.size if final else max(0, T.size - h)
        if (final and self.count < 3) or not n_dec:
            far = np.zeros(n_dec, bool)   # windows of fewer than 3 messages refuse nothing
        elif self._calm(T - R):
            far = np.zeros(n_dec, bool)
        else:
            ct = np.concatenate([self.ctx_t, T])
            d = ct - np.concatenate([self.ctx_r, R])
            pad_l = h - self.ctx_t.size       # the topic's own start only
            pad_r = h if final else 0
            m = ct.size

            def centred(x):
                pad = np.full(m + pad_l + pad_r, np.nan)
                pad[pad_l:pad_l + m] = x
                win = np.lib.stride_tricks.sliding_window_view(pad, 2 * h + 1)
                return np.nanmedian(win, axis=1)

            c = self.ctx_t.size
            tf, df = ct.astype(float), d.astype(float)
            # window j of `centred` is centred on position j + h - pad_l of ct
            mt, md = centred(tf), centred(df)
            pos = np.arange(c, c + n_dec)
            w = pos - (h - pad_l)
            far = ((np.abs(tf[pos] - mt[w]) > MAX_STAMP_JUMP_NS)
                   & (np.abs(df[pos] - md[w]) > MAX_STAMP_JUMP_NS))
        out = (T[:n_dec], R[:n_dec], _take(B, slice(0, n_dec)), far)
        if n_dec:
            keep_ctx = min(h, n_dec + self.ctx_t.size)
            self.ctx_t = np.concatenate([self.ctx_t, T[:n_dec]])[-keep_ctx:]
            self.ctx_r = np.concatenate([self.ctx_r, R[:n_dec]])[-keep_ctx:]
        self.wait_t, self.wait_r = T[n_dec:], R[n_dec:]
        self.wait_b = _take(B, slice(n_dec, None))
        return out


def _merge(kind: str, spill: _Spill, runs: list[list[tuple]], out: _Spill) -> list[tuple]:
    """Merge the runs (each sorted by stamp, in recording order) into one sorted run of `out`.

    Equal stamps stay in run order: the stable sort of their concatenation, page by page.
    """
    pages: list[tuple] = []
    nxt = [0] * len(runs)
    bufs: list[tuple | None] = [None] * len(runs)   # (t, adm, body) of each run, not yet emitted

    def load(i: int) -> None:
        page = runs[i][nxt[i]]
        nxt[i] += 1
        t, adm = spill.head(page)
        body = spill.body(page)
        if bufs[i] is None or not bufs[i][0].size:
            bufs[i] = (t, adm, body)
        else:
            b = bufs[i]
            bufs[i] = (np.concatenate([b[0], t]), np.concatenate([b[1], adm]), _cat([b[2], body]))

    pend_t, pend_a, pend_b = [], [], []
    pend = 0
    while True:
        for i in range(len(runs)):
            if (bufs[i] is None or not bufs[i][0].size) and nxt[i] < len(runs[i]):
                load(i)
        live = [i for i in range(len(runs)) if bufs[i] is not None and bufs[i][0].size]
        if not live:
            break
        more = [i for i in live if nxt[i] < len(runs[i])]
        # every stamp below thr is in a buffer: a run's unread pages hold stamps >= its
        # buffer's last
        thr = min(int(bufs[i][0][-1]) for i in more) if more else None
        got = False
        for i in live:
            t, adm, body = bufs[i]
            n = t.size if thr is None else int(np.searchsorted(t, thr, side="left"))
            if n:
                got = True
                pend_t.append(t[:n])
                pend_a.append(adm[:n])
                pend_b.append(_take(body, slice(0, n)))
                pend += n
                bufs[i] = (t[n:], adm[n:], _take(body, slice(n, None)))
        if not got:   # the lowest buffers hold only stamps equal to thr: read further in them
            for i in more:
                if int(bufs[i][0][-1]) == thr:
                    load(i)
            continue
        t = np.concatenate(pend_t)
        order = np.argsort(t, kind="stable")   # parts in run order: ties keep it
        pages += _pages(out, t[order], np.concatenate(pend_a)[order], _take(_cat(pend_b), order))
        pend_t, pend_a, pend_b, pend = [], [], [], 0
    return pages


def read_streams(paths: Sequence[str | Path], topics: dict[str, str], explicit: set[str], summary,
                 progress: Progress, workdir: Path,
                 chunk: int | None = None) -> dict[str, SortedStream]:
    """Read the input topics as `read_inputs` does, in bounded memory.

    The same streams (the same messages, stamps, order and counts) as `SortedStream`s on disk in
    `workdir`, decoded `chunk` messages at a time.

    Each chunk is decoded per kind, screened for bogus stamps (`_Screen`: the same decisions as
    over the whole topic), sorted by stamp and spilled as one run; the runs of a kind are then
    merged by stamp, ties in recording order (`_merge`; nothing to merge when the bag's stamps
    follow its recording order). Memory: one chunk plus one page per run.
    """
    from .pipeline import outlying_stamps  # noqa: F401 - the rule `_Screen` reproduces

    chunk = chunk or CHUNK_MESSAGES
    paths = [Path(p) for p in paths]
    reader, wanted, _ = _open_inputs(paths, topics, explicit, summary)
    spills = {k: _Spill(workdir / f"{k}.runs") for k in wanted}
    screens = {k: _Screen() for k in wanted}
    runs: dict[str, list] = {k: [] for k in wanted}
    lists = {k: [] for k in wanted}

    def flush(final: bool) -> None:
        for kind, recs in lists.items():
            got = _decode_raw(kind, [r[2] for r in recs], [r[1] for r in recs],
                              lambda raw, k=kind: reader.deserialize(raw, INPUT_TYPES[k]), summary,
                              direct=reader.is2) if recs else None
            if got is not None:
                t, fields, payload, bad = got
                keep = np.flatnonzero(~bad)
                if kind == "controls":
                    pay = np.empty(t.size, object)
                    pay[:] = payload
                    body = [pay[keep]]
                else:
                    body = [f[keep] for f in fields]
                rec_t = np.asarray([r[1] for r in recs], np.int64)[keep]
                t = t[keep]
            elif final and screens[kind].wait_t.size:
                t, rec_t = np.zeros(0, np.int64), np.zeros(0, np.int64)
                body = _take(screens[kind].wait_b, slice(0, 0))
            else:
                continue
            recs.clear()
            T, _, B, far = screens[kind].push(t, rec_t, body, final)
            if far.any():
                summary.bad_stamps[kind] = summary.bad_stamps.get(kind, 0) + int(far.sum())
            ok = np.flatnonzero(~far)
            if not ok.size:
                continue
            summary.read[kind] += int(ok.size)
            T, B = T[ok], _take(B, ok)
            order = np.argsort(T, kind="stable")
            T, B = T[order], _take(B, order)
            runs[kind].append(_pages(spills[kind], T, admissible_rows(kind, B), B))

    try:
        n = 0
        for kind, rec in _records(reader, wanted, paths, progress):
            lists[kind].append(rec)
            n += 1
            if n >= chunk:
                flush(False)
                n = 0
        flush(True)
    finally:
        reader.close()
        progress.close()
    streams = {}
    for kind in wanted:
        if not runs[kind]:
            continue
        if len(runs[kind]) == 1:
            streams[kind] = SortedStream(kind, spills[kind], runs[kind][0])
        elif all(a[-1][4] <= b[0][3] for a, b in zip(runs[kind], runs[kind][1:])):
            # already in order (the usual bag): the runs one after the other
            streams[kind] = SortedStream(kind, spills[kind],
                                         [p for run in runs[kind] for p in run])
        else:
            merged = _Spill(workdir / f"{kind}.sorted")
            streams[kind] = SortedStream(kind, merged,
                                         _merge(kind, spills[kind], runs[kind], merged))
    if not streams:
        raise EvalError("no messages on the input topics "
                        f"({', '.join(summary.topics.values())}) in {_names(paths)}")
    return dict(sorted(streams.items(), key=lambda kv: (kv[1].first_ns, KIND_ORDER[kv[0]])))


# -- robot description and TF (--tf, DESIGN §10) ----------------------------------------------
TF_TYPE = "tf2_msgs/msg/TFMessage"
STRING_TYPE = "std_msgs/msg/String"


def latched_qos():
    """Return the offered QoS of /tf_static and /robot_description (latched).

    Reliable, transient local, keep last 1, as robot_state_publisher offers them (so
    `ros2 bag play` republishes them latched).
    """
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    forever = QosTime(sec=9223372036, nsec=854775807)   # rmw's infinite duration
    return [Qos(history=QosHistory.KEEP_LAST, depth=1, reliability=QosReliability.RELIABLE,
                durability=QosDurability.TRANSIENT_LOCAL, deadline=forever, lifespan=forever,
                liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=forever,
                avoid_ros_namespace_conventions=False)]


def tf_message(ts, transforms, i: int | None, sec: int, nsec: int):
    """Build a TFMessage of (parent, child, xyz, quat) transforms.

    The transforms are row i of batched ones, or unbatched (i None).
    """
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    out = []
    for parent, child, xyz, q in transforms:
        x, r = (xyz, q) if i is None else (xyz[i], q[i])
        out.append(T["geometry_msgs/msg/TransformStamped"](
            header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=V3(x=float(x[0]), y=float(x[1]), z=float(x[2])),
                rotation=Q(x=float(r[0]), y=float(r[1]), z=float(r[2]), w=float(r[3])))))
    return T[TF_TYPE](transforms=out)


def serialize_tf(ts, transforms, stamps: np.ndarray) -> list[bytes]:
    """CDR bytes of one TFMessage per stamp (row j of the batched transforms at stamps[j]).

    The layout is fixed by the frame names, so one message serialized by rosbags with distinct
    marker numbers gives the offset of every number; all messages are filled in with numpy, and
    the first and last are checked against rosbags' own bytes (else rosbags serializes each).
    """
    K, M = len(stamps), len(transforms)
    sec, nsec = np.divmod(np.asarray(stamps, np.int64), NS)
    marks = 0.5 + np.arange(M * 7, dtype=float).reshape(M, 7) * 2.0**-20   # distinct doubles
    mark_tf = [(p, c, m[:3], m[3:]) for (p, c, _, _), m in zip(transforms, marks)]
    ref = bytes(ts.serialize_cdr(tf_message(ts, mark_tf, None, 0x5EC0_0000, 0x0ABC_0000), TF_TYPE))
    offs, pos = [], 0
    for m in marks:
        for v in m:
            pos = ref.find(struct.pack("<d", v), pos)
            offs.append(pos)
    stamp_offs, pos = [], 0
    for _ in range(M):
        pos = ref.find(struct.pack("<iI", 0x5EC0_0000, 0x0ABC_0000), pos)
        stamp_offs.append(pos)
        pos += 8
    if min(offs + stamp_offs) < 0 or sec.min(initial=0) < 0 or sec.max(initial=0) > 2**31 - 1:
        return [bytes(ts.serialize_cdr(tf_message(ts, transforms, j, int(sec[j]), int(nsec[j])),
                                       TF_TYPE))
                for j in range(K)]
    buf = np.frombuffer(bytearray(ref * K), np.uint8).reshape(K, len(ref))
    vals = np.stack([np.concatenate([xyz, q], 1) for _, _, xyz, q in transforms],
                    1).reshape(K, M * 7)
    for c, o in enumerate(offs):
        buf[:, o:o + 8] = np.ascontiguousarray(vals[:, c]).view(np.uint8).reshape(K, 8)
    st = np.empty((K, 2), np.uint32)
    st[:, 0], st[:, 1] = sec.astype(np.int32).view(np.uint32), nsec
    sb = st.astype("<u4").view(np.uint8).reshape(K, 8)
    for o in stamp_offs:
        buf[:, o:o + 8] = sb
    raws = [buf[j].tobytes() for j in range(K)]
    for j in {0, K - 1}:
        if raws[j] != bytes(ts.serialize_cdr(
                tf_message(ts, transforms, j, int(sec[j]), int(nsec[j])), TF_TYPE)):
            return [bytes(ts.serialize_cdr(
                        tf_message(ts, transforms, i, int(sec[i]), int(nsec[i])), TF_TYPE))
                    for i in range(K)]
    return raws


# -- side inputs read whole: the wind (a low-rate estimate) and the odometry's frame ids ----
WIND_TYPE = "geometry_msgs/msg/Vector3Stamped"
ODOM_TYPE = "nav_msgs/msg/Odometry"


@dataclass
class SideInputs:
    """What the evaluator reads besides the streamed topics (DESIGN §8).

    `wind`: (stamps int64 (K,), velocities (K, 3), frame ids) in stamp order, or None without a
    wind topic; `odom_frames`: (header.frame_id, child_frame_id) of the first odometry message,
    which resolve a wind message's frame, or None.
    """

    wind: tuple[np.ndarray, np.ndarray, list[str]] | None = None
    odom_frames: tuple[str, str] | None = None
    wind_read: int = 0
    wind_undecodable: int = 0


def read_side_inputs(paths: Sequence[str | Path], wind_topic: str | None, odom_topic: str,
                     wind_explicit: bool = False) -> SideInputs:
    """Read the wind topic and the odometry frame ids.

    The wind topic is read whole (1 Hz over two hours is 7200 messages: no streaming needed). A
    wind topic of another type, or a missing one given explicitly, is an `EvalError`; undecodable
    wind messages are counted and skipped.
    """
    paths = [Path(p) for p in paths]
    ts = _typestore()
    out = SideInputs()
    try:
        reader = _open_reader(paths, ts)
    except Exception as exc:  # noqa: BLE001 - reported as unreadable by the main read already
        raise EvalError(f"cannot read bags {_names(paths)}: {_one_line(exc)}") from None
    try:
        wind_conns = [c for c in reader.connections if wind_topic and c.topic == wind_topic]
        odom_conns = [c for c in reader.connections if c.topic == odom_topic
                      and canonical_type(c.msgtype) == ODOM_TYPE]
        if wind_topic and not wind_conns and wind_explicit:
            raise EvalError(f"topic {wind_topic} (wind) not found in {_names(paths)}")
        for c in wind_conns:
            if canonical_type(c.msgtype) != WIND_TYPE:
                raise EvalError(f"topic {wind_topic} has type {c.msgtype}, expected {WIND_TYPE}")
        for _, _, raw in reader.messages(connections=odom_conns):
            try:
                msg = reader.deserialize(raw, ODOM_TYPE)
            except Exception:  # noqa: BLE001 - a corrupt message: try the next one
                continue
            out.odom_frames = (str(msg.header.frame_id), str(msg.child_frame_id))
            break
        if wind_conns:
            rows = []
            for _, _, raw in _bag_order_messages(reader, wind_conns):
                out.wind_read += 1
                try:
                    try:   # the direct read (a 50 Hz wind is 18 µs a message through rosbags)
                        if not reader.is2:
                            raise CdrRefused("not CDR")
                        rows.append(_wind_fast(raw))
                    except CdrRefused:
                        rows.append(_wind_decode(reader.deserialize(raw, WIND_TYPE)))
                except Exception:  # noqa: BLE001 - undecodable: skipped and counted
                    out.wind_undecodable += 1
            rows.sort(key=lambda r: r[0])   # stable: equal stamps keep the bag order
            if rows:
                out.wind = (np.array([r[0] for r in rows], np.int64),
                            np.array([r[1] for r in rows], float).reshape(-1, 3),
                            [r[2] for r in rows])
    finally:
        reader.close()
    return out
