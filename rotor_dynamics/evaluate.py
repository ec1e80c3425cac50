"""rotor-dynamics-eval: run the rotor over recorded ROS 2 bags offline, without ROS (DESIGN §6).

    rotor-dynamics-eval INPUT_BAG [INPUT_BAG ...] -o OUTPUT_BAG [--params FILE ...]
        [--set NAME=VALUE ...] [--odom-topic /odom] [--imu-topic /imu]
        [--controls-topic /controls] [--accel-topic /accel] [--namespace NS]
        [--storage sqlite3|mcap] [--csv FILE] [--plot FILE] [--quiet]

Bags are read with rosbags' AnyReader (sqlite3 and mcap); nothing on this path imports rclpy.
Every input message goes, in header-stamp order, into the same `Pipeline` the node uses; the
outputs are computed on the node's absolute grid t_k = `grid_time(k, publish_rate)` at the instants
where every motion/sensor topic present (odom, imu, accel) is fresh, i.e. has a sample stamped
within `input_timeout` before t_k (controls are held without limit), from the first input stamp
to the last sample of each stretch of such data (`output_spans`), feeding every message stamped
<= t_k before `advance(t_k)`; stale spans between them are skipped without integrating and
reported. A header stamp far outside its topic's neighbours is refused and counted
(`pipeline.outlying_stamps`); `pkg/Type` schema names are read as `pkg/msg/Type`. `/hub_wrench`
and `/blade_states` (under `--namespace`) are written with bag time = header stamp = t_k. See
docs/offline.md.

Safety: existing outputs are never touched (refused before anything is read), everything is written
under a temporary name in the output's directory and moved into place only when complete, and every
foreseeable bad input ends with one line `rotor-dynamics-eval: error: ...` and exit status 1 (2 for
bad command-line usage, 130 on Ctrl-C).
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .bagio import (  # noqa: F401 - names of rotor_dynamics.evaluate that callers use
    ArrayStream, _write_messages, read_side_inputs, read_streams, WIND_TYPE, DEFAULT_TOPICS,
    INPUT_TYPES, KIND_ORDER, NS, STATES_TYPE, WRENCH_TYPE, CdrRefused, EvalError, Inputs, Progress,
    _Staging, _bag_order_messages, _decode, _decode_stream, _fast, _messages, _names, _one_line,
    _open_reader, _parse, _serialize_all, output_templates, _typestore, _write_bag, canonical_type,
    check_namespace, check_outputs, read_inputs, stamp_ns, topic_name)

PROG = "rotor-dynamics-eval"

GATING = ("odom", "imu", "accel")   # motion/sensor topics: an output needs each present one fresh


@dataclass
class Summary:
    """What an evaluation read, skipped and wrote."""

    outputs: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    read: dict[str, int] = field(
        default_factory=lambda: {**{k: 0 for k in INPUT_TYPES}, "wind": 0})
    skipped: dict[str, int] = field(
        default_factory=lambda: {**{k: 0 for k in INPUT_TYPES}, "wind": 0})
    undecodable: int = 0
    bad_stamps: dict[str, int] = field(default_factory=dict)   # header stamps refused (outlying)
    unstamped: dict[str, int] = field(default_factory=dict)
    stale_spans: int = 0            # spans between outputs without fresh inputs, skipped
    stale_ns: int = 0               # their total duration
    wind_refused: int = 0           # wind messages in a frame that is neither odometry frame
    resets: int = 0
    time_jumps: int = 0
    unknown_joints: set[str] = field(default_factory=set)
    wall_time: float = 0.0
    topics: dict[str, str] = field(default_factory=dict)
    columns: list[str] = field(default_factory=list)
    # one row per output, `columns` (stamp_ns as float: use `stamps`)
    table: np.ndarray | None = None
    stamps: np.ndarray | None = None      # exact output stamps, int64 ns
    phases: dict[str, float] = field(default_factory=dict)  # wall s: read, compute, bag, csv, plot

    @property
    def skipped_total(self) -> int:
        return sum(self.skipped.values()) + self.undecodable + sum(self.bad_stamps.values())

    def line(self, output: str) -> str:
        span = 0.0 if self.first_ns is None else (self.last_ns - self.first_ns) / NS
        parts = [f"{PROG}: wrote {self.outputs} outputs ({span:.3f} s) to {output}",
                 "read " + ", ".join(f"{k} {v}" for k, v in self.read.items()
                                     if v or k in ("odom", "imu", "controls"))]
        skipped = [f"{k} {v}" for k, v in self.skipped.items() if v]
        if self.undecodable:
            skipped.append(f"undecodable {self.undecodable}")
        if any(self.bad_stamps.values()):
            skipped.append(f"bad stamps {sum(self.bad_stamps.values())}: "
                           + ", ".join(f"{k} {v}" for k, v in self.bad_stamps.items() if v))
        parts.append(f"skipped {self.skipped_total} non-finite/bad messages"
                     + (f" ({', '.join(skipped)})" if skipped else ""))
        if self.resets:
            parts.append(f"{self.resets} integration resets")
        if self.time_jumps:
            parts.append(f"{self.time_jumps} time jumps")
        if self.wind_refused:
            parts.append(f"of those, wind {self.wind_refused} in a frame that is not the "
                         "odometry's")
        if self.stale_spans:
            parts.append(f"skipped {self.stale_spans} stale spans "
                         f"({self.stale_ns / NS:.3f} s without fresh inputs)")
        return "; ".join(parts)


# -- small helpers -------------------------------------------------------------------------
def parse_set(items: Iterable[str]) -> dict[str, Any]:
    """Parse `NAME=VALUE` pairs, VALUE as a YAML scalar or list (validated later by the schema)."""
    import yaml

    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise EvalError(f"--set expects NAME=VALUE, got {item!r}")
        try:
            value = yaml.safe_load(text) if text.strip() else ""
        except yaml.YAMLError:
            raise EvalError(f"--set {name}: cannot parse {text!r} as a YAML value") from None
        if isinstance(value, str):   # YAML 1.1 reads 1.0e6 and 1e6 (no exponent sign) as strings
            try:
                value = (float(value)
                         if value.strip().lower() not in ("nan", "inf", "-inf", "infinity")
                         else value)
            except ValueError:
                pass
        out[name] = value
    return out


# -- the table (CSV and plot) ---------------------------------------------------------------
def table_columns(num_blades: int) -> list[str]:
    cols = ["stamp_ns", "time", "fx", "fy", "fz", "mx", "my", "mz", "thrust", "torque", "power",
            "lambda0", "lambda_s", "lambda_c", "coning", "rotor_azimuth", "rotor_speed"]
    for k in range(1, num_blades + 1):
        cols += [f"blade_{k}_flap", f"blade_{k}_lag", f"blade_{k}_pitch"]
    return cols


BLOCK = 50   # output instants per Pipeline.advance_many call


def _concat(blocks):
    from .pipeline import OutputBlock

    cat = lambda name: np.concatenate([getattr(b, name) for b in blocks])  # noqa: E731
    return OutputBlock(cat("stamps"), cat("force"), cat("moment"), blocks[0].names,
                       cat("positions"), cat("velocities"), cat("thrust"), cat("torque"),
                       cat("power"), cat("inflow"), cat("coning"))


def _select(res, ok):
    from .pipeline import OutputBlock

    if np.all(ok):
        return res
    return OutputBlock(res.stamps[ok], res.force[ok], res.moment[ok], res.names,
                       res.positions[ok], res.velocities[ok], res.thrust[ok], res.torque[ok],
                       res.power[ok], res.inflow[ok], res.coning[ok])


def _table(res, N: int) -> np.ndarray:
    """One row per output, `table_columns(N)`."""
    B = len(res.stamps)
    tab = np.empty((B, 17 + 3 * N))
    tab[:, 0] = res.stamps.astype(float)
    tab[:, 1] = [s / NS for s in res.stamps.tolist()]    # exact int / int, as the stamp in seconds
    tab[:, 2:5], tab[:, 5:8] = res.force, res.moment
    tab[:, 8], tab[:, 9], tab[:, 10] = res.thrust, res.torque, res.power
    tab[:, 11:14], tab[:, 14] = res.inflow, res.coning
    tab[:, 15], tab[:, 16] = res.positions[:, 3 * N], res.velocities[:, 3 * N]
    tab[:, 17:] = res.positions[:, :3 * N]
    return tab


def _csv_rows(table: np.ndarray, stamps: np.ndarray) -> str:
    """CSV lines of these rows (`write_csv`'s format), each ending in a newline."""
    lines = [f"{t},{t // NS}.{t % NS:09d}," + ",".join(map(repr, row))
             for t, row in zip(stamps.tolist(), table[:, 2:].tolist())]
    return "\n".join(lines) + "\n" if lines else ""


def write_csv(path: Path, columns: list[str], table: np.ndarray, stamps: np.ndarray) -> None:
    with open(path, "w", newline="") as fh:
        fh.write(",".join(columns) + "\n" + _csv_rows(table, stamps))


MAX_STAMP_NS = (2**31 - 1) * NS + NS - 1   # the latest stamp a builtin_interfaces/Time holds


def fresh_intervals(stamps: np.ndarray, timeout_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the instants t (ns) at which a topic with these (sorted) stamps is fresh.

    Fresh at t: the topic has a sample stamped in [t − timeout, t]. The instants come as disjoint
    half-open intervals [a, b): (a, b) arrays.
    """
    s = np.asarray(stamps, np.int64)
    if not s.size:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    new = np.r_[True, np.diff(s) > timeout_ns]
    return s[new], s[np.r_[new[1:], True]] + timeout_ns + 1


def intersect_intervals(pairs: Sequence[tuple[np.ndarray, np.ndarray]]
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Intersect several sets of disjoint half-open intervals.

    One sweep over their ends (O(n log n) in the number of intervals).
    """
    n = len(pairs)
    t = np.concatenate([x for a, b in pairs for x in (a, b)])
    d = np.concatenate([x for a, b in pairs
                        for x in (np.ones(a.size, np.int64), -np.ones(b.size, np.int64))])
    order = np.lexsort((d, t))          # by time; at equal times an end before a start (half-open)
    t, d = t[order], d[order]
    full = np.flatnonzero(np.cumsum(d) == n)
    return t[full], t[full + 1]   # the event after a full count is an end (counts never exceed n)


def output_spans(streams: dict, rate: float,
                 input_timeout: float) -> tuple[list[tuple[int, int]], int, int]:
    """Return the output instants where every gating topic is fresh (docs/offline.md).

    Returns the runs of grid indices [(k0, k1)] and the stale spans between them (count, total ns).

    The gating topics are the motion/sensor topics present (`GATING`); controls, a setpoint stream
    often recorded only on change, are held without limit and gate nothing (they gate only a bag
    that has nothing else). Only messages the pipeline will accept count as data. An instant t
    is produced iff every gating topic has a sample stamped in [t − input_timeout, t] (the node's
    stale rule), and t lies between the first input stamp and the last gating sample of its
    stretch of fresh data (so a dropout shorter than input_timeout is held through, a longer
    one is skipped from its last sample to the next first one), within what a ROS Time holds,
    [0, 2**31 s). The work is bounded by the number of messages, never by the stamps' span.
    """
    from .bagio import admissible_rows

    gating = [k for k in GATING if k in streams] or list(streams)
    timeout = int(round(input_timeout * NS))
    pairs, data = [], []
    for k in gating:
        st = streams[k]
        t = st["t"] if k == "controls" else st["t"][admissible_rows(k, st["fields"])]
        pairs.append(fresh_intervals(t, timeout))
        data.append(t)
    a, b = intersect_intervals(pairs)
    every = np.sort(np.concatenate(data))
    if a.size:   # each stretch ends at its last gating sample (one exists: a is a sample's stamp)
        b = np.minimum(b, every[np.searchsorted(every, b, side="left") - 1] + 1)
    lo = max(0, min(int(s["t"][0]) for s in streams.values()))
    return _spans_on_grid(a, b, lo, rate)


def fresh_interval_stream(heads: Iterable[tuple[np.ndarray, np.ndarray]], timeout_ns: int,
                          controls: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Return `fresh_intervals` of the admissible stamps of a sorted stream given page by page.

    The pages are (stamps, admissible) pairs (for controls every stamp counts); the intervals are
    the same as those of the whole stream.
    """
    starts, ends = [], []
    prev = None
    for t, adm in heads:
        s = t if controls else t[adm]
        if not s.size:
            continue
        gap = np.diff(s) > timeout_ns
        first = prev is None or int(s[0]) - prev > timeout_ns
        new = np.r_[first, gap]
        starts.append(s[new])
        # the sample before each start
        before = np.r_[prev if prev is not None else 0, s[:-1]][new]
        ends.append(before[1:] if prev is None else before)
        prev = int(s[-1])
    if prev is None:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ends.append(np.array([prev], np.int64))
    return np.concatenate(starts), np.concatenate(ends) + timeout_ns + 1


def output_spans_stream(streams: dict, rate: float,
                        input_timeout: float) -> tuple[list[tuple[int, int]], int, int]:
    """`output_spans` of `bagio.SortedStream`s, read page by page (bounded memory): the same spans.

    The freshness intervals need one pass over each gating stream; the end of each stretch (its
    last gating sample) a second pass that looks up, per stretch end b, the last admissible
    gating stamp before b (the largest over the topics).
    """
    gating = [k for k in GATING if k in streams] or list(streams)
    timeout = int(round(input_timeout * NS))
    pairs = [fresh_interval_stream(streams[k].heads(), timeout, k == "controls") for k in gating]
    a, b = intersect_intervals(pairs)
    if a.size:   # each stretch ends at its last gating sample (one exists: a is a sample's stamp)
        last = np.full(b.size, np.iinfo(np.int64).min)
        for k in gating:
            for t, adm in streams[k].heads():
                s = t if k == "controls" else t[adm]
                if not s.size:
                    continue
                i = np.searchsorted(s, b, side="left")
                has = i > 0
                last[has] = np.maximum(last[has], s[i[has] - 1])
        b = np.minimum(b, last + 1)
    lo = max(0, min(int(s.first_ns) for s in streams.values()))
    return _spans_on_grid(a, b, lo, rate)


def _spans_on_grid(a, b, lo: int, rate: float) -> tuple[list[tuple[int, int]], int, int]:
    """Return the runs of grid indices inside the stretches [a, b) (output_spans' last step)."""
    from .pipeline import grid_index

    hi = MAX_STAMP_NS
    spans, ends = [], []
    for x, y in zip(a.tolist(), b.tolist()):
        x, y = max(x, lo), min(y, hi + 1)
        if y <= x:
            continue
        k0, k1 = grid_index(x - 1, rate) + 1, grid_index(y - 1, rate)
        if k1 < k0:
            continue
        if spans and k0 == spans[-1][1] + 1:   # no grid instant between them: nothing skipped
            spans[-1], ends[-1] = (spans[-1][0], k1), (ends[-1][0], y)
        else:
            spans.append((k0, k1))
            ends.append((x, y))
    # a stale span lasts from the last sample before it to the first sample after it
    stale = sum(ends[j + 1][0] - (ends[j][1] - 1) for j in range(len(ends) - 1))
    return spans, max(0, len(spans) - 1), int(stale)


PLOT_ROWS = 20_000   # the plot holds at most about this many outputs (decimated beyond)


class _Outputs:
    """The evaluator's output sinks, fed block by block.

    Where each block of outputs goes: the bag (opened at once), the CSV, the plot's rows
    (decimated to about PLOT_ROWS of `expected`) and, if asked, the whole table in memory.
    """

    def __init__(self, bag: Path, storage: str, namespace: str, frame_id: str, N: int,
                 expected: int, csv: Path | None, plot: bool, keep: bool,
                 tf_params: dict | None = None, on_block=None) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.ts = _typestore()
        self.frame_id = frame_id
        self.columns = table_columns(N)
        self.N = N
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.writer = Writer(bag, version=9, storage_plugin=plugin)
        self.writer.open()
        self.cw = self.writer.add_connection(topic_name(namespace, "hub_wrench"), WRENCH_TYPE,
                                             typestore=self.ts)
        self.cs = self.writer.add_connection(topic_name(namespace, "blade_states"), STATES_TYPE,
                                             typestore=self.ts)
        self.tf = None
        if tf_params is not None:   # DESIGN §10: /robot_description, /tf_static, /tf of the blades
            from . import urdf
            from .bagio import STRING_TYPE, TF_TYPE, latched_qos

            self.namespace = namespace
            self.tf_params = tf_params
            try:
                self.model = urdf.robot_model(tf_params, namespace=namespace)
            except ValueError as exc:
                raise EvalError(f"--tf: {exc}") from None
            self.crd = self.writer.add_connection(topic_name(namespace, "robot_description"),
                                                  STRING_TYPE, typestore=self.ts,
                                                  offered_qos_profiles=latched_qos())
            self.cst = self.writer.add_connection(topic_name(namespace, "tf_static"), TF_TYPE,
                                                  typestore=self.ts,
                                                  offered_qos_profiles=latched_qos())
            self.tf = self.writer.add_connection(topic_name(namespace, "tf"), TF_TYPE,
                                                 typestore=self.ts)
        self.csv = open(csv, "w", newline="") if csv is not None else None
        if self.csv is not None:
            self.csv.write(",".join(self.columns) + "\n")
        self.stride = max(1, -(-expected // PLOT_ROWS)) if plot else 0
        self.plot_rows: list[np.ndarray] = []
        self.keep = keep
        self.on_block = on_block
        self.tables: list[np.ndarray] = []
        self.stamps: list[np.ndarray] = []
        self.count = 0
        self.first_ns = self.last_ns = None
        self.phases = {"bag": 0.0, "csv": 0.0}

    def add(self, res) -> None:
        if not len(res.stamps):
            return
        mark = time.perf_counter()
        if self.tf is not None and self.first_ns is None:
            self._write_static(int(res.stamps[0]))
        _write_messages(self.writer, self.cw, self.cs, res, self.frame_id, self.ts)
        if self.tf is not None:
            self._write_tf(res)
        self.phases["bag"] += time.perf_counter() - mark
        tab = _table(res, self.N)
        if self.csv is not None:
            mark = time.perf_counter()
            self.csv.write(_csv_rows(tab, res.stamps))
            self.phases["csv"] += time.perf_counter() - mark
        if self.stride:
            j = np.arange(self.count, self.count + len(res.stamps))
            self.plot_rows.append(tab[j % self.stride == 0])
        if self.on_block is not None:
            self.on_block(tab, res.stamps)
        if self.keep:
            self.tables.append(tab)
            self.stamps.append(res.stamps.astype(np.int64))
        if self.first_ns is None:
            self.first_ns = int(res.stamps[0])
        self.last_ns = int(res.stamps[-1])
        self.count += len(res.stamps)

    def _write_static(self, t: int) -> None:
        """/robot_description (the URDF) and /tf_static (the fixed joints), at the first output."""
        from . import urdf
        from .bagio import STRING_TYPE, TF_TYPE, tf_message

        text = urdf.build_urdf(self.tf_params, namespace=self.namespace)
        self.writer.write(
            self.crd, t,
            bytes(self.ts.serialize_cdr(self.ts.types[STRING_TYPE](data=text), STRING_TYPE)))
        fixed = urdf.fixed_transforms(self.tf_params, namespace=self.namespace)
        msg = tf_message(self.ts, fixed, None, *divmod(t, NS))
        self.writer.write(self.cst, t, bytes(self.ts.serialize_cdr(msg, TF_TYPE)))

    def _write_tf(self, res) -> None:
        """/tf: the moving joints' transforms at every output (robot_state_publisher's /tf)."""
        from . import urdf
        from .bagio import serialize_tf

        positions = {name: res.positions[:, i] for i, name in enumerate(res.names)}
        moving = urdf.model_transforms(self.model, positions, include_fixed=False)
        for t, raw in zip(res.stamps.tolist(), serialize_tf(self.ts, moving, res.stamps)):
            self.writer.write(self.tf, t, raw)

    def close(self) -> None:
        self.writer.close()
        if self.csv is not None:
            self.csv.close()
            self.csv = None

    def abort(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - the staging directory is removed anyway
            pass


def evaluate_bags(inputs: Sequence[str | Path], output: str | Path, params: dict[str, Any], *,
                  topics: dict[str, str] | None = None, explicit_topics: Iterable[str] = (),
                  namespace: str = "", storage: str = "mcap", csv: str | Path | None = None,
                  plot: str | Path | None = None, progress: Progress | None = None,
                  plot_title: str | None = None,
                  plot_phases: Sequence[tuple[float, float, str]] = (),
                  keep_table: bool = True, chunk_messages: int | None = None,
                  in_memory: bool = False, tf: bool = False, on_block=None) -> Summary:
    """Run the rotor over the input bags and write the output bag; return a `Summary`.

    The evaluator as a function (the demo and the tests use it; `main` is a thin wrapper).
    `params` is a validated parameter dict (`config.load_parameters`). Raises `EvalError`.
    Streams: the inputs are read `chunk_messages` at a time (`bagio.read_streams`, default
    `bagio.CHUNK_MESSAGES`) and the outputs written block by block; `keep_table` keeps the
    output table in `Summary.table` (memory grows with the bag: the CLI does not keep it).
    `on_block(table_rows, stamps)` sees every block of published outputs (the batch statistics).
    `tf` also writes /robot_description, /tf_static and /tf of the blade frames (DESIGN §10).
    `in_memory` reads everything first (`bagio.read_inputs`, the reference the streaming path is
    tested against: bit-identical outputs).
    """
    from .pipeline import Pipeline, grid_time

    start = time.monotonic()
    progress = progress or Progress(enabled=False)
    if storage not in ("mcap", "sqlite3"):
        raise EvalError(f"--storage must be mcap or sqlite3, got {storage!r}")
    check_namespace(namespace)
    output = Path(output)
    csv_p = Path(csv) if csv is not None else None
    plot_p = Path(plot) if plot is not None else None
    finals = check_outputs(output, [csv_p, plot_p], [Path(p) for p in inputs])
    tops = dict(DEFAULT_TOPICS)
    tops.update(topics or {})
    wind_topic = tops.pop("wind", "/wind")   # read on its own (bagio.read_side_inputs)
    summary = Summary()
    pipeline = Pipeline(params)
    staging = _Staging(finals)
    sink = None
    try:
        mark = time.perf_counter()
        if in_memory:
            data = read_inputs(inputs, tops, set(explicit_topics), summary, progress)
            streams = {k: ArrayStream(k, st) for k, st in data.streams.items()}

            def spans_of():
                return output_spans(data.streams, rate, pipeline.params["input_timeout"])
        else:
            streams = read_streams(inputs, tops, set(explicit_topics), summary, progress,
                                   staging.dirs[0], chunk_messages)

            def spans_of():
                return output_spans_stream(streams, rate, pipeline.params["input_timeout"])
        summary.phases["read"] = time.perf_counter() - mark
        mark = time.perf_counter()
        # inputs are fed a block ahead; advance_many keeps each instant causal
        pipeline.hold_inputs()
        rate = pipeline.params["publish_rate"]
        N = pipeline.rotor.N
        spans, summary.stale_spans, summary.stale_ns = spans_of()
        n_out = sum(k1 - k0 + 1 for k0, k1 in spans)
        sink = _Outputs(staging.temp(0), storage, namespace, pipeline.params["hub_frame_id"], N,
                        n_out, csv_p and staging.temp(1), plot_p is not None, keep_table,
                        pipeline.params if tf else None, on_block)

        # the wind (DESIGN §8) is read whole and never gates an output; the odometry's frame
        # ids resolve its frame (world or body)
        side = read_side_inputs(inputs, wind_topic, tops["odom"],
                                "wind" in set(explicit_topics))
        summary.read["wind"], summary.undecodable = (side.wind_read,
                                                     summary.undecodable + side.wind_undecodable)
        if side.odom_frames is not None:
            pipeline.set_odometry_frames(*side.odom_frames)
        wind_fed = [0]

        def feed_until(limit: int) -> None:
            """Every message stamped <= limit not fed yet, in stamp order per topic."""
            for kind, st in streams.items():
                t, body = st.take_until(limit)
                if not t.size:
                    continue
                if kind == "controls":
                    summary.skipped[kind] += pipeline.add_controls_many(t, list(body[0]))
                elif kind == "odom":   # the position gives the hub height (ground effect)
                    summary.skipped[kind] += pipeline.add_many(kind, t, *body[:3],
                                                               position=body[3])
                else:
                    summary.skipped[kind] += pipeline.add_many(kind, t, *body)
            if side.wind is not None:
                wt, wv, wf = side.wind
                a, b = wind_fed[0], int(np.searchsorted(wt, limit, side="right"))
                if b > a:
                    wind_fed[0] = b
                    summary.skipped["wind"] += pipeline.add_many("wind", wt[a:b], wv[a:b],
                                                                 frame_id=wf[a:b])

        done = 0
        for k0, k1 in spans:
            k = k0
            while k <= k1:
                # a span's first instant alone, as at the start
                kb = k if k == k0 else min(k1, k + BLOCK - 1)
                ts = [grid_time(kk, rate) for kk in range(k, kb + 1)]
                feed_until(ts[-1])
                # no integration through the stale span before it (after feeding the messages in
                # it, which would otherwise look rewound)
                if k == k0:
                    pipeline.resume_at(ts[0])
                res = pipeline.advance_many(ts)
                pipeline.trim_inputs()
                ok = (np.all(np.isfinite(res.force), 1) & np.all(np.isfinite(res.moment), 1)
                      & np.all(np.isfinite(res.positions), 1)
                      & np.all(np.isfinite(res.velocities), 1))
                sink.add(_select(res, ok))   # as the node: a non-finite output is not published
                done += kb - k + 1
                k = kb + 1
                progress.update("evaluating", done, n_out)
        progress.close()
        summary.outputs = sink.count
        if not summary.outputs:
            first = min(s.first_ns for s in streams.values())
            last = max(s.last_ns for s in streams.values())
            raise EvalError(f"the inputs span {(last - first) / NS:.3f} s and contain no output "
                            f"instant of the {rate:g} Hz grid")
        summary.first_ns, summary.last_ns = sink.first_ns, sink.last_ns
        h = pipeline.health
        summary.resets, summary.time_jumps = h.resets, h.time_jumps
        summary.wind_refused = h.wind_refused_frame
        summary.unknown_joints = set(h.unknown_joints)
        summary.columns = sink.columns
        if keep_table:
            summary.table = np.concatenate(sink.tables)
            summary.stamps = np.concatenate(sink.stamps)
        sink.close()
        summary.phases.update(sink.phases)
        summary.phases["compute"] = time.perf_counter() - mark - sum(sink.phases.values())
        if plot_p is not None:
            from .plotting import plot_table

            mark = time.perf_counter()
            plot_table(staging.temp(2 if csv_p is not None else 1), summary.columns,
                       np.concatenate(sink.plot_rows), N, title=plot_title, phases=plot_phases,
                       decimation=sink.stride, total=sink.count)
            summary.phases["plot"] = time.perf_counter() - mark
        staging.commit()
    except EvalError:
        if sink is not None:
            sink.abort()
        staging.cleanup()
        raise
    except OSError as exc:
        if sink is not None:
            sink.abort()
        staging.cleanup()
        raise EvalError(f"cannot write the outputs: {_one_line(exc)}") from None
    except BaseException:
        if sink is not None:
            sink.abort()
        staging.cleanup()
        raise
    summary.wall_time = time.monotonic() - start
    return summary


# -- command line ---------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit status 2 (as argparse)
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog=PROG,
                 description="Run the rotor_dynamics core over recorded ROS 2 bags "
                 "(no ROS needed) and write /hub_wrench and /blade_states to a new bag.")
    ap.add_argument("inputs", nargs="+", metavar="INPUT_BAG",
                    help="input bag directories or files (sqlite3 or mcap)")
    ap.add_argument("-o", "--output", required=True, metavar="OUTPUT_BAG",
                    help="output bag (must not exist)")
    ap.add_argument("--params", action="append", default=[], metavar="FILE",
                    help="ROS 2 parameter file (repeatable, later wins); "
                    "a shipped name such as uh60 also works")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="overrides",
                    help="override one parameter (YAML value, e.g. --set azimuth_step=0.1 "
                    "--set hub_position=[0,0,1.7])")
    for kind, topic in DEFAULT_TOPICS.items():
        ap.add_argument(f"--{kind}-topic", default=None, metavar="TOPIC",
                        help=f"{INPUT_TYPES[kind]} input (default {topic})")
    ap.add_argument("--wind-topic", default=None, metavar="TOPIC",
                    help=f"{WIND_TYPE} input, air velocity over the ground "
                    "(default /wind; optional)")
    ap.add_argument("--namespace", default="", metavar="NS",
                    help="write /NS/hub_wrench and /NS/blade_states")
    ap.add_argument("--storage", default="mcap", choices=("mcap", "sqlite3"),
                    help="output storage (default mcap)")
    ap.add_argument("--csv", default=None, metavar="FILE",
                    help="also write a table, one row per output")
    ap.add_argument("--plot", default=None, metavar="FILE",
                    help="also write a PNG overview (needs matplotlib)")
    ap.add_argument("--tf", action="store_true",
                    help="also write /robot_description (the URDF), /tf_static and /tf of the "
                    "blade frames")
    ap.add_argument("--quiet", action="store_true", help="no progress bar and no summary line")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        from .config import load_parameters
        from .core.schema import ParameterError

        overrides = parse_set(args.overrides)
        # outputs first: an existing output is refused before anything else is looked at
        check_outputs(Path(args.output),
                      [Path(args.csv) if args.csv else None,
                       Path(args.plot) if args.plot else None],
                      [Path(p) for p in args.inputs])
        if args.plot:
            if importlib.util.find_spec("matplotlib") is None:
                raise EvalError("--plot needs matplotlib (pip install matplotlib)")
        try:
            params = load_parameters(args.params, overrides, namespace=args.namespace)
        except ParameterError as exc:
            raise EvalError(f"invalid parameter: {exc}") from None
        topics = {k: getattr(args, f"{k}_topic") or DEFAULT_TOPICS[k] for k in DEFAULT_TOPICS}
        explicit = {k for k in DEFAULT_TOPICS if getattr(args, f"{k}_topic")}
        topics["wind"] = args.wind_topic or "/wind"
        if args.wind_topic:
            explicit.add("wind")
        summary = evaluate_bags(args.inputs, args.output, params, topics=topics,
                                explicit_topics=explicit, namespace=args.namespace,
                                storage=args.storage, csv=args.csv, plot=args.plot,
                                progress=Progress(enabled=False if args.quiet else None),
                                keep_table=False, tf=args.tf)
    except EvalError as exc:
        sys.stderr.write(f"{PROG}: error: {exc}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: interrupted; no output written\n")
        return 130
    except Exception as exc:  # noqa: BLE001 - never a traceback for a user (ROTOR_DYNAMICS_DEBUG=1 shows it)
        if os.environ.get("ROTOR_DYNAMICS_DEBUG"):
            raise
        sys.stderr.write(f"{PROG}: error: unexpected {type(exc).__name__}: {_one_line(exc)}\n")
        return 1
    if not args.quiet or summary.skipped_total or summary.resets:
        sys.stderr.write(summary.line(args.output) + "\n")
    if summary.unknown_joints and not args.quiet:
        sys.stderr.write(f"{PROG}: warning: ignored unknown control joints: "
                         f"{', '.join(sorted(summary.unknown_joints))}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
