"""The one input-to-step pipeline shared by the rclpy node and the offline bag evaluator.

Adapters hand it plain numbers (no ROS types): `add_odometry` (with the message's frame ids,
which resolve the wind's frame), `add_imu`, `add_controls`, `add_accel`, `add_wind`, each with the
message's header stamp in integer nanoseconds, then call `advance(t_ns)` for every output
instant. Wind (DESIGN §8) goes into the kernel's `U_WIND` (air velocity over the ground, hub-body
axes), which the aerodynamics and inflow subtract; control accelerations into `U_ACCS`
(`add_controls` says how they are estimated). Physics time is the header stamp (measurement time),
never the receive time, so a bag and a live run of the same messages give the same numbers.

Causality and determinism: `advance(t)` uses only samples stamped at or before t, interpolated
linearly between samples and held after the last one (rates held at the slope of the last
interval). Samples stamped later stay queued for the next call. The core is integrated from the
previous output time to t in n equal RK4 steps, n = ceil(Δt / (azimuth_step/Ω)), so every step
is at most one azimuth step and the last lands exactly on t.

Many instants at once (the offline evaluator): after `hold_inputs`, inputs may be fed ahead, in
stamp order, and `advance_many(times)` returns what `advance(t)` would for each t had only the
samples stamped <= t been fed: every input row carries the causal limit of its own output
interval (`input_rows`), and one compiled call integrates all the intervals (the same numbers).

Bad input never poisons the state: a sample with a NaN/Inf field is refused (counted, reported),
a stamp more than `MAX_REWIND` before the last output restarts the time base (a bag restarting),
a gap longer than `MAX_CATCHUP` is skipped without integrating (the state is held), and a
non-finite or unphysical state resets the blades to equilibrium and reports an error. Bogus
header stamps are screened before the pipeline: live by `StampScreen` (the node), offline by
`outlying_stamps` (the evaluator); `resume_at` continues after a span the evaluator skipped.

Output instants: both adapters advance on the absolute grid t_k = k / publish_rate, computed
exactly in integer nanoseconds by `grid_time(k, rate)` (floor of k·10⁹/rate, the rate taken as
an exact fraction) with `grid_index(t, rate)` the last k whose t_k <= t.
"""
from __future__ import annotations

import bisect
import functools
import math
from fractions import Fraction
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .core import inflow, kernel, live
from .core.rotor import Rotor
from .core.schema import BY_NAME, validate
from .frames import FLU_TO_FRD, HubFrame, specific_force_at_cg, world_to_body_rows

NS = 1_000_000_000
MAX_REWIND_NS = 1_000_000          # 1 ms backwards = a new time base
MAX_CATCHUP_NS = 2 * NS            # longer gaps are skipped, not integrated
MAX_STAMP_JUMP_NS = MAX_CATCHUP_NS # this far from its topic's neighbours: a bogus stamp
STAMP_CONFIRM = 3                  # consecutive messages that agree on a new time base (live)
MAX_ANGLE = math.radians(100.0)    # |β|, |ζ| beyond this is not a rigid articulated blade any more
MAX_RATE = 500.0                   # rad/s
CONTROL_JOINTS = ("collective", "lateral_cyclic", "longitudinal_cyclic")
ROTOR_JOINT = "rotor"
WIND_PENDING_MAX = 100             # wind messages held until the odometry's frame ids are known
# control rate from 3 positions only if their 2 spacings agree this well
RATE_SPACING_RATIO = 2.0


@functools.lru_cache(maxsize=16)
def _ratio(rate: float) -> tuple[int, int]:
    """Return the rate as an exact fraction, (numerator, denominator), cached.

    (numerator, denominator) of the rate as an exact fraction (Fraction() costs µs: the
    node computes grid instants on every input message).
    """
    r = Fraction(rate)
    return r.numerator, r.denominator


def grid_time(k: int, rate: float) -> int:
    """Return output instant k of the grid at `rate` Hz: floor(k·10⁹ / rate) ns.

    Exact integer arithmetic.
    """
    num, den = _ratio(rate)
    return (int(k) * NS * den) // num


def grid_index(t_ns: int, rate: float) -> int:
    """Return the largest k with grid_time(k, rate) <= t_ns."""
    num, den = _ratio(rate)
    k = (int(t_ns) * num) // (NS * den)
    while grid_time(k + 1, rate) <= t_ns:
        k += 1
    while grid_time(k, rate) > t_ns:
        k -= 1
    return k


_MIN = np.minimum.reduce   # ndarray.min without its Python wrapper


class Signal:
    """A time series of vector samples (stamp ns, value) with causal linear interpolation."""

    def __init__(self, maxlen: int = 64) -> None:
        self.maxlen = maxlen           # interpolation sees the last `maxlen` samples <= the limit
        self.hold_ns = math.inf        # the held slope lasts this long after the last sample
        # samples held (None: unbounded, see Pipeline.hold_inputs)
        self.capacity: int | None = maxlen
        self.stamps: list[int] = []
        self.values: list[np.ndarray] = []
        # The held samples as arrays for the compiled live step (`held`): buffers whose rows
        # [_s, _e) equal the lists, kept in step by an in-order `add`; None = rebuild when asked.
        self._bt: np.ndarray | None = None
        self._bv: np.ndarray | None = None
        self._s = self._e = 0
        self._views: tuple | None = None   # (buffer, s, e, the views `held` returned for them)
        # the earliest stamp appended since `changed_from` was last reset to inf, -inf after any
        # other change (Pipeline.prepare_live: which integrated-ahead input rows still hold)
        self.changed_from = math.inf
        self.appended = 0   # samples appended since then

    def add(self, t_ns: int, value: np.ndarray) -> None:
        if self.stamps and t_ns <= self.stamps[-1]:
            # out of order or a repeated stamp: keep the buffer sorted, the newest value wins
            self._bt = None
            self.changed_from = -math.inf
            i = int(np.searchsorted(self.stamps, t_ns))
            if i < len(self.stamps) and self.stamps[i] == t_ns:
                self.values[i] = value
                return
            self.stamps.insert(i, t_ns)
            self.values.insert(i, value)
        else:
            self.stamps.append(t_ns)
            self.values.append(value)
            if t_ns < self.changed_from:
                self.changed_from = t_ns
            self.appended += 1
            bt = self._bt
            if bt is not None:
                s0, e, bv = self._s, self._e, self._bv
                if e == bt.size and s0 > 0:   # full: move the held rows to the front
                    bt[:e - s0], bv[:e - s0] = bt[s0:e].copy(), bv[s0:e].copy()
                    self._s, e = 0, e - s0
                if e == bt.size or len(value) != bv.shape[1]:
                    self._bt = None
                else:
                    bt[e] = t_ns
                    bv[e] = value
                    self._e = e + 1
        if self.capacity is not None and len(self.stamps) > self.capacity:
            del self.stamps[0], self.values[0]
            self._s += 1

    def extend(self, stamps: Sequence[int], values: np.ndarray) -> None:
        """Append samples with strictly increasing stamps, all later than the held ones.

        Append samples with strictly increasing stamps, all later than the held ones (the
        same as `add` one by one, which the caller guarantees), without the capacity trim.
        """
        self.stamps.extend(int(t) for t in stamps)
        self.values.extend(np.asarray(values, float))
        self._bt = None
        self.changed_from = -math.inf

    def trim(self, limit_ns: int) -> None:
        """Drop samples no output after limit_ns can see: keep `maxlen` at or before it."""
        n = int(np.searchsorted(self.stamps, limit_ns, side="right"))
        if n > self.maxlen:
            del self.stamps[:n - self.maxlen], self.values[:n - self.maxlen]
            self._bt = None
            self.changed_from = -math.inf

    def clear(self) -> None:
        self.stamps.clear()
        self.values.clear()
        self._bt = None
        self.changed_from = -math.inf

    def held(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the held samples as views of buffers, for the compiled live step.

        (stamps int64 (S,), values (S, d)) of the held samples, as views of buffers that an
        in-order `add` extends in place (the live path's cheap `arrays`; do not write to them).
        Rebuilt from the lists after anything else changed them.
        """
        bt, s, e = self._bt, self._s, self._e
        views = self._views
        if views is not None and views[0] is bt and views[1] == s and views[2] == e:
            return views[3]   # nothing appended since (most signals, at most instants)
        if bt is None or e - s != len(self.stamps) or (e > s and bt[e - 1] != self.stamps[-1]):
            S = len(self.stamps)
            d = len(self.values[0]) if S else 1
            bt = np.empty(max(2 * S, 2 * (self.capacity or 0), 16), np.int64)
            bv = np.empty((bt.size, d))
            if S:
                bt[:S] = self.stamps
                bv[:S] = self.values
            self._bt, self._bv, self._s, self._e = bt, bv, 0, S
            s, e = 0, S
        held = (bt[s:e], self._bv[s:e])
        self._views = (bt, s, e, held)
        return held

    def latest_stamp(self, limit_ns: int) -> int | None:
        i = int(np.searchsorted(self.stamps, limit_ns, side="right"))
        return self.stamps[i - 1] if i else None

    def sample(self, times_ns: np.ndarray, limit_ns: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(values, slopes per second), each (K, d), at times from samples stamped <= limit_ns.

        Linear between samples; before the first sample its value; after the last one the last
        value, with the slope of the last interval (zero with a single sample) for `hold_ns`
        (the pipeline's input_timeout), zero after that: a held value does not change.
        """
        stamps = self.stamps
        n = bisect.bisect_right(stamps, limit_ns)
        if n == 0:
            return None
        lo = max(0, n - self.maxlen)   # 0 unless more than maxlen samples are held
        times = np.asarray(times_ns, float)
        # Only the samples from the one at or before the earliest time on are used (and at least
        # the last two, for the held slope): the same numbers from a much smaller array.
        first = bisect.bisect_right(stamps, float(_MIN(times))) - 1 if times.size else lo
        lo = max(lo, min(first, n - 2))
        t = np.array(stamps[lo:n], np.int64)
        vals = self.values[lo:n]
        # = np.array(vals)
        v = np.concatenate(vals).reshape(len(vals), -1).astype(float, copy=False)
        # the window holds only samples <= limit_ns, at most maxlen: every row sees all of them
        val, sl, _ = kernel.interp_rows(t, v, times, np.full(times.size, t[-1]), self.maxlen,
                                        float(NS), float(self.hold_ns))
        return val, sl

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the held samples: (stamps int64 (S,), values (S, d))."""
        if not self.stamps:
            return np.zeros(0, np.int64), np.zeros((0, 1))
        return np.array(self.stamps, dtype=np.int64), np.array(self.values, dtype=float)

    def sample_rows(self, times_ns: np.ndarray, limits_ns: np.ndarray, held=None):
        """Interpolate like `sample`, with a causal limit per row.

        `sample` with a causal limit per row: (values, slopes, count) where count[r] is the
        number of samples <= limits_ns[r]. Row r has exactly the numbers of
        `sample(times_ns[r:r+1], limits_ns[r])` when count[r] > 0 (rows with count 0 are garbage:
        the caller splits on them).
        """
        st, v = held if held is not None else self.arrays()
        times = np.asarray(times_ns, float)
        limits = np.asarray(limits_ns, np.int64)
        if st.size < 2:
            cnt = np.searchsorted(st, limits, side="right")
            d = v.shape[1] if v.size else 1
            val = np.repeat(v[:1], times.size, 0) if st.size else np.zeros((times.size, d))
            return val, np.zeros((times.size, d)), cnt
        return kernel.interp_rows(st, v, times, limits, self.maxlen, float(NS),
                                  float(self.hold_ns))


@dataclass
class Output:
    """One published sample."""

    stamp_ns: int
    force: np.ndarray          # published hub frame (x fwd, y left, z up), N
    moment: np.ndarray         # N·m, about the hub centre
    names: list[str]
    positions: np.ndarray
    velocities: np.ndarray
    thrust: float
    torque: float
    power: float
    inflow: np.ndarray         # λ0, λs, λc
    coning: float
    health: dict[str, Any] = field(default_factory=dict)
    # `Pipeline.advance_live`: the flat output (`core.live.P_*`) of which the arrays above are
    # views
    packed: np.ndarray | None = field(default=None, repr=False, compare=False)


class LiveOutput(Output):
    """An `Output` over the packed vector of `advance_live` (`core.live.P_*`).

    Its fields are views of `packed` (and floats from it), made when read: the node reads only
    `packed`, `stamp_ns` and `names` on its per-instant path.
    """

    def __init__(self, stamp_ns: int, packed: np.ndarray, names: list[str]) -> None:
        self.stamp_ns, self.packed, self._names, self.health = stamp_ns, packed, names, {}

    def _at(self, at: int, n: int) -> np.ndarray:
        return self.packed[at:at + n]

    names = property(lambda self: list(self._names))
    force = property(lambda self: self._at(live.P_FORCE, 3))
    moment = property(lambda self: self._at(live.P_MOMENT, 3))
    positions = property(lambda self: self._at(live.P_JOINTS, len(self._names)))
    velocities = property(lambda self: self._at(live.P_JOINTS + len(self._names),
                                                len(self._names)))
    thrust = property(lambda self: float(self.packed[live.P_THRUST]))
    torque = property(lambda self: float(self.packed[live.P_TORQUE]))
    power = property(lambda self: float(self.packed[live.P_POWER]))
    inflow = property(lambda self: self._at(live.P_INFLOW, 3))
    coning = property(lambda self: float(self.packed[live.P_CONING]))


@dataclass
class Health:
    dropped: dict[str, int] = field(default_factory=lambda: {"odom": 0, "imu": 0, "controls": 0,
                                                             "accel": 0, "wind": 0})
    wind_refused_frame: int = 0   # wind messages in a frame that is neither odometry frame
    wind_last_refused: str = ""   # the frame_id of the last one
    resets: int = 0
    time_jumps: int = 0
    last_error: str = ""
    unknown_joints: set[str] = field(default_factory=set)
    steps: int = 0


_RESET_REASONS = {1: "non-finite rotor state",
                  2: f"flap or lag angle beyond {math.degrees(MAX_ANGLE):.0f} deg",
                  3: f"flap or lag rate beyond {MAX_RATE:g} rad/s"}


@dataclass
class OutputBlock:
    """Many `Output`s as arrays (row j = output j); `output(j)` gives the `Output` itself."""

    stamps: np.ndarray         # int64 ns
    force: np.ndarray          # (B, 3)
    moment: np.ndarray
    names: list[str]
    positions: np.ndarray      # (B, 3N + 1)
    velocities: np.ndarray
    thrust: np.ndarray         # (B,)
    torque: np.ndarray
    power: np.ndarray
    inflow: np.ndarray         # (B, 3)
    coning: np.ndarray

    def __len__(self) -> int:
        return len(self.stamps)

    def output(self, j: int) -> Output:
        return Output(stamp_ns=int(self.stamps[j]), force=self.force[j].copy(),
                      moment=self.moment[j].copy(), names=list(self.names),
                      positions=self.positions[j].copy(), velocities=self.velocities[j].copy(),
                      thrust=float(self.thrust[j]), torque=float(self.torque[j]),
                      power=float(self.power[j]), inflow=self.inflow[j].copy(),
                      coning=float(self.coning[j]))

    @classmethod
    def of(cls, pipeline: "Pipeline", outs: list[Output]) -> "OutputBlock":
        N = pipeline.rotor.N
        m = 3 * N + 1
        st = lambda xs, d: np.array(xs, float).reshape(len(outs), d)  # noqa: E731
        return cls(np.array([o.stamp_ns for o in outs], np.int64), st([o.force for o in outs], 3),
                   st([o.moment for o in outs], 3), _joint_names(N),
                   st([o.positions for o in outs], m), st([o.velocities for o in outs], m),
                   np.array([o.thrust for o in outs], float),
                   np.array([o.torque for o in outs], float),
                   np.array([o.power for o in outs], float), st([o.inflow for o in outs], 3),
                   np.array([o.coning for o in outs], float))

    @classmethod
    def from_arrays(cls, pipeline: "Pipeline", stamps, Y, OUT, PITCH, u_rows) -> "OutputBlock":
        """Build the block as `Pipeline._output` does, row by row.

        The same operations on (B, .) arrays.
        """
        rotor, F = pipeline.rotor, pipeline.frame
        N = rotor.N
        force, moment = OUT[:, kernel.O_F:kernel.O_F + 3], OUT[:, kernel.O_M:kernel.O_M + 3]
        # the integrated Ω with the free rotor speed (DESIGN §8), else the controls' Ω
        Om = Y[:, 4 * N + 4] if rotor.free else u_rows[:, kernel.U_OM]
        B = len(stamps)
        pos = np.empty((B, 3 * N + 1))
        vel = np.empty((B, 3 * N + 1))
        pos[:, 0:3 * N:3], pos[:, 1:3 * N:3], pos[:, 2:3 * N:3] = (Y[:, :N], Y[:, N:2 * N],
                                                                   PITCH[:, 0])
        vel[:, 0:3 * N:3], vel[:, 1:3 * N:3], vel[:, 2:3 * N:3] = (Y[:, 2 * N:3 * N],
                                                                   Y[:, 3 * N:4 * N], PITCH[:, 1])
        pos[:, -1], vel[:, -1] = np.remainder(Y[:, 4 * N], 2.0 * math.pi), Om
        torque = moment[:, 2].copy()
        mom = -(moment @ F.M.T) if F.clockwise else moment
        return cls(np.asarray(stamps, np.int64), (force @ F.M.T) @ FLU_TO_FRD.T,
                   mom @ FLU_TO_FRD.T, _joint_names(N), pos, vel, -force[:, 2], torque,
                   torque * Om, Y[:, 4 * N + 1:4 * N + 4].copy(), np.mean(Y[:, :N], axis=1))


def _joint_names(N: int) -> list[str]:
    return [f"blade_{k + 1}_{q}" for k in range(N) for q in ("flap", "lag", "pitch")] + ["rotor"]


def _joint_map(names: Sequence[str]) -> tuple[tuple[tuple[int, int], ...], int | None,
                                               tuple[str, ...]]:
    """Map a JointState's names to what they mean to `add_controls`.

    (message index, CONTROL_JOINTS index) of each control joint in message order (so a repeated
    name's last entry wins), the index of the last ROTOR_JOINT entry (or None), and the names not
    recognised. Cached: a publisher sends the same names in every message.
    """
    return _joint_map_of(tuple(names))


@functools.lru_cache(maxsize=64)
def _joint_map_of(names: tuple[str, ...]) -> tuple[tuple[tuple[int, int], ...], int | None,
                                                    tuple[str, ...]]:
    controls, rotor, unknown = [], None, []
    for k, name in enumerate(names):
        if name in CONTROL_JOINTS:
            controls.append((k, CONTROL_JOINTS.index(name)))
        elif name == ROTOR_JOINT:
            rotor = k
        else:
            unknown.append(name)
    return tuple(controls), rotor, tuple(unknown)


def _no_inf(values) -> bool:
    """No ±Inf (NaN allowed: a velocity not known)."""
    try:
        return not any(math.isinf(x) for x in values)
    except TypeError:
        return not np.any(np.isinf(np.asarray(values, float)))


def position_rates(stamps: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Return the rate of each control sample from its positions.

    The rate of each control sample from its positions (stamps int64 ns (M,), positions
    (M, d)): the slope of the parabola through it and the two samples before it (the derivative at
    the newest point, a 3-point backward difference, O(h²)), or the slope of the last interval when
    only one sample precedes it or the two spacings differ by more than `RATE_SPACING_RATIO` (a
    parabola through unevenly spaced points overshoots); 0 for the first sample. Elementwise, so
    any number of rows gives the same numbers for a row with the same predecessors.
    """
    t = np.asarray(stamps, np.int64)
    x = np.asarray(positions, float)
    r = np.zeros(x.shape)
    if t.size >= 2:
        h = (t[1:] - t[:-1]).astype(float) / NS                  # exact spacings, as interp_rows
        sl = (x[1:] - x[:-1]) / h[:, None]
        r[1:] = sl
        if t.size >= 3:
            ha, hb, sa, sb = h[:-1], h[1:], sl[:-1], sl[1:]
            ratio = hb / ha
            even = (ratio >= 1.0 / RATE_SPACING_RATIO) & (ratio <= RATE_SPACING_RATIO)
            # Newton form p(t) = x_i + s_b (t − t_i) + D (t − t_i)(t − t_{i−1}):
            # p'(t_i) = s_b + D h_b
            quad = sb + (sb - sa) * (hb / (ha + hb))[:, None]
            r[2:] = np.where(even[:, None], quad, sb)
    return r


def _floats(row) -> list:
    """Return a row (array or list) as a list of Python floats."""
    return row.tolist() if isinstance(row, np.ndarray) else row


def _position_rate(stamps: Sequence[int], positions: Sequence) -> list[float]:
    """Return the newest sample's rate as `position_rates` does, in Python floats.

    `position_rates(stamps, positions)[-1]` for at most 3 samples (the controls message being
    added and its held predecessors; the first 3 components of each row), in Python floats:
    the same IEEE operations in the same order, so the same numbers (test_live_step.py), at a
    fraction of numpy's cost for 3 rows on the node's per-message path.
    """
    M = len(stamps)
    if M < 2:
        return [0.0, 0.0, 0.0]
    xb, xc = _floats(positions[-2]), _floats(positions[-1])
    hb = float(stamps[-1] - stamps[-2]) / NS
    sb = [(xc[i] - xb[i]) / hb for i in range(3)]
    if M < 3:
        return sb
    xa = _floats(positions[-3])
    ha = float(stamps[-2] - stamps[-3]) / NS
    ratio = hb / ha
    if not (1.0 / RATE_SPACING_RATIO <= ratio <= RATE_SPACING_RATIO):
        return sb
    w = hb / (ha + hb)
    return [sb[i] + (sb[i] - (xb[i] - xa[i]) / ha) * w for i in range(3)]


def admissible(kind: str, *fields: np.ndarray) -> np.ndarray:
    """Return which rows of an odom / imu / accel batch the pipeline accepts.

    Which rows of an odom / imu / accel batch the pipeline accepts (fields as `add_many`'s,
    one row per sample): every number finite and, for odometry, a quaternion that can be
    normalised. The one rule of `add_many`, also used by the evaluator's freshness gate.
    """
    ok = np.all(np.isfinite(np.concatenate(fields, 1)), axis=1)
    if kind == "odom":
        q = fields[0]
        ok &= np.sqrt(np.sum(q * q, axis=1)) >= 1e-9
    return ok


class StampScreen:
    """Live admission of header stamps (the node's input path, before the pipeline).

    A stamp more than `MAX_STAMP_JUMP_NS` from the last stamp accepted on its topic *and* from the
    clock (the second opinion) is refused: a sensor glitch such as sec = 2**31 - 1 or a stamp
    from another clock. A genuine change of time base (a bag restart, a clock reset) is taken
    when the clock follows it, or when `STAMP_CONFIRM` consecutive messages of the topic agree
    on it (each within the threshold of the previous one): then only the first two are lost.
    The first message of a topic has nothing to be compared with and is accepted. O(1) per
    message.
    """

    def __init__(self) -> None:
        self.last: dict[str, int] = {}
        self._pending: dict[str, tuple[int, int]] = {}   # kind -> (last refused stamp, run length)
        self.refused: dict[str, int] = {}

    def admit(self, kind: str, t_ns: int, now_ns: int) -> bool:
        last = self.last.get(kind)
        if (last is None or abs(t_ns - last) <= MAX_STAMP_JUMP_NS
                or abs(t_ns - now_ns) <= MAX_STAMP_JUMP_NS):
            self.last[kind] = t_ns
            self._pending.pop(kind, None)
            return True
        prev = self._pending.get(kind)
        run = prev[1] + 1 if prev is not None and abs(t_ns - prev[0]) <= MAX_STAMP_JUMP_NS else 1
        if run >= STAMP_CONFIRM:
            self.last[kind] = t_ns
            self._pending.pop(kind, None)
            return True
        self._pending[kind] = (t_ns, run)
        self.refused[kind] = self.refused.get(kind, 0) + 1
        return False


def outlying_stamps(stamps: np.ndarray, record: np.ndarray, half: int = 4) -> np.ndarray:
    """Screen stamps offline (the evaluator).

    Which messages of one topic, in recording order, carry a header stamp far outside their
    neighbours'.

    Message i is refused when its stamp differs by more than `MAX_STAMP_JUMP_NS` from the median
    stamp of the 2·half + 1 messages around it (itself included; fewer at the ends) *and* its
    offset stamp − record time differs by more than that from the median offset there: the
    record time is the second opinion, so a sparse topic (controls sent on change) whose stamps
    are far apart but follow the record time is kept. An outlier run of up to `half` messages
    is refused; a change of time base that at least half + 1 later messages follow (a restart,
    a clock reset) is kept, since the centred median follows a step at once. Windows of fewer
    than 3 messages refuse nothing. Work O(len · half), independent of the stamps' values.
    """
    t = np.asarray(stamps, np.int64)
    n = t.size
    out = np.zeros(n, bool)
    if n < 3:
        return out
    d = t - np.asarray(record, np.int64)
    if int(d.max()) - int(d.min()) <= MAX_STAMP_JUMP_NS:
        return out   # a median lies between its window's extremes: no offset is that far
    w = 2 * half + 1

    def centred_median(x: np.ndarray) -> np.ndarray:
        pad = np.full(n + 2 * half, np.nan)
        pad[half:half + n] = x
        win = np.lib.stride_tricks.sliding_window_view(pad, w)
        return np.nanmedian(win, axis=1)

    tf, df = t.astype(float), d.astype(float)
    return ((np.abs(tf - centred_median(tf)) > MAX_STAMP_JUMP_NS)
            & (np.abs(df - centred_median(df)) > MAX_STAMP_JUMP_NS))


def _norm(q) -> float:
    """Euclidean norm of a short sequence, summed in order as `admissible`'s np.sum does."""
    s = 0.0
    for x in q:
        s += x * x
    return math.sqrt(s)


def _finite(*arrays) -> bool:
    """Every element of every (short) sequence is a finite number."""
    try:
        return all(math.isfinite(x) for a in arrays for x in a)
    except TypeError:  # nested or non-numeric: the general path
        return all(np.all(np.isfinite(np.asarray(a, float))) for a in arrays)


def ground_effect_rows(position: np.ndarray, q: np.ndarray | None, hub_position: np.ndarray,
                       ground_height: float, radius: float) -> np.ndarray:
    """Return the ground-effect strength (R/4z)² per row.

    (R/4z)² per row (`inflow.ground_effect_strength`, vectorized): z = z_base + (R(q) h).z
    − ground_height, the hub's height over flat ground, with h = `hub_position` (base frame)
    rotated into the world by the odometry orientation q (level without one).
    """
    if q is None:
        hz = np.full(position.shape[0], hub_position[2])
    else:   # third row of the body -> world rotation matrix, dotted with h
        x, y, z, w = q.T
        hz = (2 * (x * z - y * w) * hub_position[0] + 2 * (y * z + x * w) * hub_position[1]
              + (1 - 2 * (x * x + y * y)) * hub_position[2])
    height = np.maximum(position[:, 2] + hz - ground_height, inflow.GROUND_MIN_HEIGHT * radius)
    return (radius / (4.0 * height)) ** 2


class Pipeline:
    """Inputs in, rotor states and hub loads out; see the module docstring."""

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        self.params = validate(params or {})
        self.health = Health()
        self.odom_pose = Signal()      # quaternion (x, y, z, w)
        self.odom_twist = Signal()     # v (3), ω (3) in the base frame
        self.odom_position = Signal()  # base-frame origin in the world (ENU), m: the hub height
        self.imu = Signal()            # f (3), ω (3)
        self.accel = Signal()          # a (3), ω̇ (3)
        self.controls = Signal()       # θ0, A1s, B1s, θ̇0, Ȧ1s, Ḃ1s (last known values)
        self.rotor_speed = Signal()    # Ω
        self.drive_torque = Signal()   # Q_drive, the rotor joint effort (free rotor speed)
        # the has-rate flags after each controls sample (for input_rows)
        self._rate_flags = Signal()
        # θ̇0, Ȧ1s, Ḃ1s at each controls sample: its slope is θ̈0, Ä1s, B̈1s
        self.control_rates = Signal()
        self.wind = Signal()           # air velocity over the ground: world ENU (3) + body FLU (3)
        self.odom_frames: tuple[str, str] | None = None   # (header.frame_id, child_frame_id)
        self._wind_pending: list[tuple[int, np.ndarray, str]] = []   # frames not known yet
        # ("world" | "body", m/s) last accepted
        self.wind_last: tuple[str, np.ndarray] | None = None
        self._control_state = np.zeros(6)
        self._control_has_rate = np.zeros(3, bool)
        self._build(self.params, restart=True)
        self.t_ns: int | None = None
        # steps integrated ahead of the next instant (prepare_live)
        self._ahead: tuple | None = None

    # -- parameters ---------------------------------------------------------------------
    def _build(self, p: dict, restart: bool) -> None:
        old = getattr(self, "rotor", None)
        self.rotor = Rotor(p)
        self.frame = HubFrame(p["shaft_tilt_forward"], p["shaft_tilt_lateral"],
                              p["rotation_direction"] == "cw")
        self.rotor.hub_offset = self.frame.polar(p["hub_position"])
        self.imu_position = np.asarray(p["imu_position"], float)
        for sg in self._signals():
            sg.hold_ns = p["input_timeout"] * NS
        if restart or old is None:
            self.y = self.rotor.initial_state()
            self._settle = True   # the next advance starts the blades at their equilibrium
            return
        if old.free != self.rotor.free:
            # rotor_speed_mode switched at run time: free starts from the current Ω (the
            # controls' Ω, as prescribed used it); back to prescribed drops Ω, the controls' Ω
            # takes over (DESIGN §8)
            N = self.rotor.N
            if self.rotor.free:
                self._y = np.append(self._y[:4 * N + 4], self._prescribed_speed())
            else:
                self._y = self._y[:4 * N + 4].copy()
        # otherwise the state vector keeps its meaning and shape: keep it, except that a
        # prescribed inflow is a parameter, not a state: λ0 has zero rate, so a new
        # inflow_ratio (or a switch to prescribed) must be written into the state to act.
        if (p["inflow_model"] if p["air_density"] > 0.0 else "prescribed") == "prescribed":
            N = self.rotor.N
            y = self._y.copy()
            y[4 * N + 1:4 * N + 4] = (p["inflow_ratio"], 0.0, 0.0)
            self._y = y

    @property
    def y(self) -> np.ndarray:
        """Return the rotor state vector (layout in `core.rotor`).

        Assigning it (e.g. a trimmed state) replaces the equilibrium start.
        """
        return self._y

    @y.setter
    def y(self, value: np.ndarray) -> None:
        self._y = value
        self._settle = False

    def _equilibrium(self, u_row: np.ndarray, azimuth: float,
                     rotor_speed: float | None = None) -> np.ndarray:
        """Return the equilibrium state for these inputs: the clean start and the reset state.

        Blades at rest in the rotor frame at their equilibrium for these inputs (coning, mean
        lag, inflow; `Rotor.equilibrium_state`) — the clean start and the reset state. With the
        free rotor speed, at Ω = rotor_speed (default: the `rotor_speed` parameter, the start).
        """
        u = Rotor.inputs_from_vector(u_row)
        if self.rotor.free:
            u.rotor_speed, u.rotor_accel = (self.params["rotor_speed"] if rotor_speed is None
                                            else rotor_speed), 0.0
        return self.rotor.equilibrium_state(u, azimuth=azimuth)

    def _prescribed_speed(self) -> float:
        """Return the controls' Ω now (the U_OM column of `input_table`), else the parameter."""
        if self.t_ns is not None:
            om = self.rotor_speed.sample(np.array([float(self.t_ns)]), self.t_ns)
            if om is not None:
                return float(om[0][0, 0])
        return float(self.params["rotor_speed"])

    def _step_speed(self, om: np.ndarray) -> np.ndarray:
        """Return the Ω that sets the step.

        Ω that sets the step: the controls' Ω, or with the free rotor speed the nominal
        `rotor_speed` (known in advance, so `advance_many` and `advance` take the same steps).
        """
        return np.full_like(om, float(self.params["rotor_speed"])) if self.rotor.free else om

    def set_parameters(self, changes: Mapping[str, Any]) -> None:
        """Validate and apply; raises ParameterError (nothing changed) on a bad value."""
        new = validate(changes, self.params)
        restart = any(BY_NAME[k].restart and new[k] != self.params[k] for k in changes)
        self._build(new, restart)
        self.params = new

    # -- inputs (return False when refused) ------------------------------------------------
    def _admit(self, kind: str, t_ns: int, ok: bool) -> bool:
        """Count a refused sample; for an accepted one, restart the time base if it rewinds."""
        if not ok:
            self.health.dropped[kind] += 1
            return False
        self._maybe_rewind(t_ns)
        return True

    def add_odometry(self, t_ns: int, orientation, linear, angular, frame_id: str | None = None,
                     child_frame_id: str | None = None, position=None) -> bool:
        """Add an odometry sample; returns False when it is refused.

        Odometry; `frame_id` / `child_frame_id` (the message's header.frame_id and
        child_frame_id, optional) are what a `wind` message's frame is resolved against.
        `position` (pose.pose.position, world ENU, m; optional) gives the hub height above
        `ground_height` for the ground effect (DESIGN §8); a non-finite one is not kept.
        """
        if not self._admit("odom", t_ns, (_finite(orientation, linear, angular)
                                          and _norm(orientation) >= 1e-9)):
            return False
        self.odom_pose.add(t_ns, np.array(orientation, float))
        self.odom_twist.add(t_ns, np.array((*linear, *angular), float))
        if position is not None and _finite(position):
            self.odom_position.add(t_ns, np.array(position, float).reshape(3))
        if frame_id is not None:
            self.set_odometry_frames(frame_id, child_frame_id or "")
        return True

    def set_odometry_frames(self, frame_id: str, child_frame_id: str) -> None:
        """Set the odometry's frame ids (world, body).

        Wind messages waiting for them are resolved.
        """
        frames = (str(frame_id), str(child_frame_id))
        if frames == self.odom_frames:
            return
        self.odom_frames = frames
        pending, self._wind_pending = self._wind_pending, []
        for t_ns, v, frame in pending:
            self._store_wind(t_ns, v, frame)

    def add_wind(self, t_ns: int, velocity, frame_id: str = "") -> bool:
        """Add a wind sample: the air's velocity over the ground in the frame `frame_id`.

        The air's velocity over the ground (m/s, DESIGN §8), in the frame `frame_id`: empty or
        the odometry's header.frame_id is the world (ENU), rotated into the body with the
        odometry orientation at each instant; the odometry's child_frame_id is the body (FLU).
        Any other frame is refused (counted in `health.wind_refused_frame`). A non-finite value
        is dropped. Before any odometry frame ids are known, a message in a named frame waits
        (up to `WIND_PENDING_MAX`) and is resolved when they come. Returns False if refused.
        """
        v = np.asarray(velocity, float).reshape(3)
        if not _finite(v):
            self.health.dropped["wind"] += 1
            return False
        # A wind message may come late (it does not hold back the node's input trigger): only a
        # stamp before the last output by more than MAX_CATCHUP is a new time base (a restart).
        if self.t_ns is not None and t_ns < self.t_ns - MAX_CATCHUP_NS:
            self.restart_time()
        frame = str(frame_id)
        if frame and self.odom_frames is None:
            if len(self._wind_pending) >= WIND_PENDING_MAX:
                del self._wind_pending[0]
                self.health.wind_refused_frame += 1
            self._wind_pending.append((int(t_ns), v, frame))
            return True
        return self._store_wind(int(t_ns), v, frame)

    def _add_wind_many(self, t: np.ndarray, vel: np.ndarray, frames: list[str]) -> int | None:
        """Add a batch of wind samples with numpy; return the number refused.

        The same result as `add_wind` one by one, for the usual batch: stamps strictly
        increasing, after the held wind, no time restart, no wind waiting for the odometry's
        frame ids and unbounded buffers (`hold_inputs`). Anything else returns None (the caller
        adds them one by one).
        """
        held = self.wind.stamps
        if (not t.size or self.wind.capacity is not None or self._wind_pending
                or np.any(t[1:] <= t[:-1]) or (held and int(t[0]) <= held[-1])
                or (self.t_ns is not None and int(t[0]) < self.t_ns - MAX_CATCHUP_NS)
                or (self.odom_frames is None and any(frames))):
            return None
        finite = np.all(np.isfinite(vel), axis=1)
        sides = [self._wind_side(f) for f in frames]
        world = np.array([sd == "world" for sd in sides], bool)
        body = np.array([sd == "body" for sd in sides], bool)
        refused = finite & ~world & ~body
        self.health.dropped["wind"] += int(t.size - np.count_nonzero(finite))
        if refused.any():
            self.health.wind_refused_frame += int(np.count_nonzero(refused))
            self.health.wind_last_refused = str(frames[int(np.flatnonzero(refused)[-1])])
        keep = finite & (world | body)
        if keep.any():
            rows = np.zeros((int(np.count_nonzero(keep)), 6))
            w, b = world[keep], body[keep]
            rows[w, :3] = vel[keep][w]
            rows[b, 3:] = vel[keep][b]
            self.wind.extend(t[keep], rows)
            last = int(np.flatnonzero(keep)[-1])
            self.wind_last = ("world" if world[last] else "body", vel[last].copy())
        return int(t.size - np.count_nonzero(keep))

    def _wind_side(self, frame: str) -> str | None:
        """Return "world" (empty or the odometry's frame), "body" (its child) or None (refused)."""
        if not frame or (self.odom_frames is not None and frame == self.odom_frames[0]):
            return "world"
        if self.odom_frames is not None and frame == self.odom_frames[1]:
            return "body"
        return None

    def _store_wind(self, t_ns: int, v: np.ndarray, frame: str) -> bool:
        side = self._wind_side(frame)
        if side is None:
            self.health.wind_refused_frame += 1
            self.health.wind_last_refused = frame
            return False
        world = side == "world"
        self.wind.add(t_ns, np.concatenate([v, np.zeros(3)]) if world
                      else np.concatenate([np.zeros(3), v]))
        self.wind_last = (side, v)
        return True

    def add_imu(self, t_ns: int, angular, linear_acceleration) -> bool:
        if not self._admit("imu", t_ns, _finite(angular, linear_acceleration)):
            return False
        self.imu.add(t_ns, np.array((*linear_acceleration, *angular), float))
        return True

    def add_accel(self, t_ns: int, linear, angular) -> bool:
        if not self._admit("accel", t_ns, _finite(linear, angular)):
            return False
        self.accel.add(t_ns, np.array((*linear, *angular), float))
        return True

    def add_controls(self, t_ns: int, names: Sequence[str], positions: Sequence[float],
                     velocities: Sequence[float], efforts: Sequence[float] = ()) -> list[str]:
        """Add a controls sample (a JointState); return the joint names not recognised.

        Returns the joint names not recognised (ignored). A non-finite position, an infinite
        velocity or fields of the wrong length drop the message; a NaN velocity means "not
        known" (DESIGN §4): that control's rate then comes from its positions, and a NaN `rotor`
        velocity leaves Ω as it was.

        Rates and accelerations: a control's rate is its velocity when the latest message gave
        one, else the slope of its interpolated positions (as before). Each message also adds
        one sample to `control_rates`: the velocity when given, else `position_rates` (the
        3-point backward difference); the slope of that signal, interpolated like every input,
        is the control acceleration θ̈0, Ä1s, B̈1s (kernel `U_ACCS`). A joint absent from the
        message keeps its position, velocity, flag and rate. The `rotor` joint's effort, when
        given and finite, is a sample of the drive torque (N·m; used by the free rotor speed).
        """
        pos = list(positions)
        vel = list(velocities)
        eff = list(efforts)
        if (not _finite(pos) or not _no_inf(vel) or (vel and len(vel) != len(names))
                or len(pos) not in (0, len(names)) or len(eff) not in (0, len(names))):
            self.health.dropped["controls"] += 1
            return []
        self._maybe_rewind(t_ns)
        controls, rotor, unknown = _joint_map(names)
        # Python floats for these few numbers (numpy's per-element cost is the larger one here);
        # the same doubles go into the arrays
        state = self._control_state.tolist()
        has_rate = self._control_has_rate.tolist()
        for k, i in controls:
            if pos:
                state[i] = float(pos[k])
            if vel and not math.isnan(vel[k]):
                state[3 + i] = float(vel[k])
                has_rate[i] = True
            else:
                has_rate[i] = False
        omega = vel[rotor] if vel and rotor is not None and not math.isnan(vel[rotor]) else None
        # the rate sample: predecessors are the held samples stamped before this one
        st = self.controls.stamps
        j = bisect.bisect_left(st, t_ns)
        lo = max(0, j - 2)
        derived = _position_rate(st[lo:j] + [t_ns], self.controls.values[lo:j] + [state])
        rv = self.control_rates.values
        rate = rv[j - 1].tolist() if j and len(rv) >= j else [0.0, 0.0, 0.0]
        for _, i in controls:
            rate[i] = state[3 + i] if has_rate[i] else derived[i]
        self._control_state = np.array(state)
        self._control_has_rate = np.array(has_rate, bool)
        self.controls.add(t_ns, self._control_state.copy())
        self._rate_flags.add(t_ns, np.array(has_rate, float))
        self.control_rates.add(t_ns, np.array(rate))
        if omega is not None:
            self.rotor_speed.add(t_ns, np.array([float(omega)]))
        if eff and rotor is not None and math.isfinite(eff[rotor]):
            self.drive_torque.add(t_ns, np.array([float(eff[rotor])]))
        if unknown:
            self.health.unknown_joints.update(unknown)
        return list(unknown)

    def add(self, kind: str, t_ns: int, payload: tuple) -> tuple[bool, list[str]]:
        """Feed one message by kind; return (accepted, unknown joint names).

        Feed one message by kind ('odom', 'imu', 'accel', 'controls', 'wind') with the fields
        of the matching add_* method (odom: 3 fields, or 5 with the frame ids); returns
        (accepted, unknown joint names). Node and evaluator both feed the pipeline through here.
        """
        if kind == "odom":
            return self.add_odometry(t_ns, *payload), []
        if kind == "imu":
            return self.add_imu(t_ns, *payload), []
        if kind == "accel":
            return self.add_accel(t_ns, *payload), []
        if kind == "wind":
            return self.add_wind(t_ns, *payload), []
        before = self.health.dropped["controls"]
        unknown = self.add_controls(t_ns, *payload)
        return self.health.dropped["controls"] == before, unknown

    def add_many(self, kind: str, stamps: np.ndarray, *fields: np.ndarray, frame_id=None,
                 child_frame_id: str | None = None, position: np.ndarray | None = None) -> int:
        """Add many odometry, IMU, accel or wind samples at once; return the number refused.

        `add_odometry` / `add_imu` / `add_accel` / `add_wind` for many samples at once (kind
        "odom", "imu", "accel", "wind"; fields as those methods' arguments, one row per sample),
        sorted by stamp with ties in arrival order. The same result as adding them one by one;
        returns the number refused. Odometry takes the batch's frame ids (`frame_id`,
        `child_frame_id`: one string each, as all its messages carry; optional); wind takes
        `frame_id` as one string for the batch or one per sample (default "": world). Odometry
        takes an optional `position` array (N, 3), as `add_odometry`'s.
        """
        t = np.asarray(stamps, np.int64)
        if kind == "wind":
            frames = ([frame_id or ""] * t.size if frame_id is None or isinstance(frame_id, str)
                      else list(frame_id))
            vel = np.asarray(fields[0], float).reshape(t.size, 3)
            fast = self._add_wind_many(t, vel, frames)
            if fast is not None:
                return fast
            return sum(not self.add_wind(int(ti), vel[j], frames[j]) for j, ti in enumerate(t))
        if t.size == 0:
            return 0
        if kind == "odom" and frame_id is not None:
            refused = self.add_many("odom", t, *fields, position=position)
            if refused < t.size:   # as add_odometry: the frame ids of an accepted message
                self.set_odometry_frames(frame_id, child_frame_id or "")
            return refused
        fields = tuple(np.asarray(f, float).reshape(t.size, -1) for f in fields)
        pos = (None if position is None or kind != "odom"
               else np.asarray(position, float).reshape(t.size, 3))
        if kind == "odom":
            targets = (self.odom_pose, self.odom_twist)
        else:
            targets = (self.imu if kind == "imu" else self.accel,)
        held = targets[0].stamps
        if (np.any(t[1:] < t[:-1]) or (held and int(t[0]) <= held[-1])
                or (self.t_ns is not None and int(t[0]) < self.t_ns - MAX_REWIND_NS)):
            add = {"odom": self.add_odometry, "imu": self.add_imu, "accel": self.add_accel}[kind]
            if pos is not None:
                return sum(not self.add_odometry(int(ti), *(f[j] for f in fields), position=pos[j])
                           for j, ti in enumerate(t))
            return sum(not add(int(ti), *(f[j] for f in fields)) for j, ti in enumerate(t))
        ok = admissible(kind, *fields)
        refused = int(t.size - np.count_nonzero(ok))
        self.health.dropped[kind] += refused
        t = t[ok]
        fields = tuple(f[ok] for f in fields)
        last = np.append(t[1:] != t[:-1], True)    # equal stamps: the newest value wins
        t = t[last]
        fields = tuple(f[last] for f in fields)
        if pos is not None:   # as add_odometry: a non-finite position is not kept
            pos = pos[ok][last]
            fin = np.isfinite(pos).all(1)
            self.odom_position.extend(t[fin], pos[fin])
        if kind == "odom":
            self.odom_pose.extend(t, fields[0])
            self.odom_twist.extend(t, np.concatenate([fields[1], fields[2]], 1))
        elif kind == "imu":
            self.imu.extend(t, np.concatenate([fields[1], fields[0]], 1))
        else:
            self.accel.extend(t, np.concatenate([fields[0], fields[1]], 1))
        return refused

    def add_controls_many(self, stamps: np.ndarray, payloads: Sequence[tuple]) -> int:
        """Add many controls messages at once; return the number refused.

        `add_controls` for many messages (payload = (names, positions, velocities)) in stamp
        order: the same result as one by one; returns the number refused. Runs of messages with
        the same joint names and field lengths are done with numpy; anything unusual (unsorted or
        repeated stamps, a rewind, bounded buffers) goes one by one.
        """
        t = np.asarray(stamps, np.int64)
        if t.size == 0:
            return 0
        sigs = (self.controls, self._rate_flags, self.rotor_speed, self.control_rates,
                self.drive_torque)
        if (np.any(t[1:] <= t[:-1]) or any(sg.capacity is not None for sg in sigs)
                or any(len(pl) > 3 and len(pl[3]) for pl in payloads)   # efforts: one by one
                or any(sg.stamps and int(t[0]) <= sg.stamps[-1] for sg in sigs)
                or (self.t_ns is not None and int(t[0]) < self.t_ns - MAX_REWIND_NS)):
            before = self.health.dropped["controls"]
            for ti, payload in zip(t, payloads):
                self.add_controls(int(ti), *payload)
            return self.health.dropped["controls"] - before
        refused = 0
        a, n = 0, t.size
        while a < n:
            names, pos, vel = payloads[a][:3]   # a 4th field (efforts) is empty here
            shape = (len(pos), len(vel))
            b = a + 1
            while (b < n and (len(payloads[b][1]), len(payloads[b][2])) == shape
                   and payloads[b][0] == names):
                b += 1
            refused += self._controls_run(t[a:b], list(names), payloads[a:b], *shape)
            a = b
        return refused

    def _controls_run(self, t: np.ndarray, names: list[str], payloads: Sequence[tuple],
                      n_pos: int, n_vel: int) -> int:
        """Add messages with the same names and field lengths (add_controls_many)."""
        K, m = t.size, len(names)
        if (n_vel and n_vel != m) or n_pos not in (0, m):
            self.health.dropped["controls"] += K
            return K
        P = np.asarray([p[1] for p in payloads], float).reshape(K, n_pos)
        V = np.asarray([p[2] for p in payloads], float).reshape(K, n_vel)
        ok = np.all(np.isfinite(P), 1) & ~np.any(np.isinf(V), 1)   # NaN velocity: not known
        refused = int(K - np.count_nonzero(ok))
        self.health.dropped["controls"] += refused
        if refused == K:
            return refused
        t, P, V = t[ok], P[ok], V[ok]
        K = t.size
        controls, rotor, unknown = _joint_map(names)
        state = np.tile(self._control_state, (K, 1))
        flags = np.tile(self._control_has_rate, (K, 1))
        known = np.isfinite(V)
        for i in {i for _, i in controls}:
            entries = [k for k, c in controls if c == i]   # in message order: the last one wins
            if n_pos:
                state[:, i] = P[:, entries[-1]]
            # per row, the value of the last entry with a known velocity (add_controls' loop)
            got = np.zeros(K, bool)
            val = np.zeros(K)
            for k in entries:
                if n_vel:
                    val = np.where(known[:, k], V[:, k], val)
                    got |= known[:, k]
            flags[:, i] = known[:, entries[-1]] if n_vel else False
            # the held velocity: forward-filled from the rows that gave one
            last = np.maximum.accumulate(np.where(got, np.arange(K), -1))
            state[:, 3 + i] = np.where(last >= 0, val[np.maximum(last, 0)],
                                       self._control_state[3 + i])
        omega_ok = known[:, rotor] if n_vel and rotor is not None else np.zeros(K, bool)
        held_t, held_v = self.controls.stamps[-2:], [v[:3] for v in self.controls.values[-2:]]
        derived = position_rates(np.array(held_t + t.tolist(), np.int64),
                                 np.concatenate([np.array(held_v).reshape(-1, 3),
                                                 state[:, :3]]))[len(held_t):]
        rv = self.control_rates.values
        rate = np.tile(rv[-1] if rv else np.zeros(3), (K, 1))
        for i in {i for _, i in controls}:
            rate[:, i] = np.where(flags[:, i], state[:, 3 + i], derived[:, i])
        self._control_state, self._control_has_rate = state[-1].copy(), flags[-1].copy()
        self.controls.extend(t, state)
        self._rate_flags.extend(t, flags.astype(float))
        self.control_rates.extend(t, rate)
        if np.any(omega_ok):
            self.rotor_speed.extend(t[omega_ok], V[omega_ok, rotor][:, None])
        self.health.unknown_joints.update(unknown)
        return refused

    def hold_inputs(self) -> None:
        """Let the input buffers grow (inputs fed ahead of `advance_many`).

        `trim_inputs` bounds them.
        """
        for sg in self._signals():
            sg.capacity = None

    def trim_inputs(self) -> None:
        """Drop held samples that no output after the last one can see."""
        if self.t_ns is not None:
            for sg in self._signals():
                sg.trim(self.t_ns)

    def resume_at(self, t_ns: int) -> None:
        """Continue from t_ns without integrating up to it.

        Continue from t_ns without integrating up to it: a span without fresh inputs was
        skipped (the evaluator). The blade state is held and the inputs are kept, exactly as
        `advance` treats a gap longer than `MAX_CATCHUP` (without counting a time jump).
        """
        if self.t_ns is not None and int(t_ns) > self.t_ns:
            self.t_ns = int(t_ns)

    def _maybe_rewind(self, t_ns: int) -> None:
        if self.t_ns is not None and t_ns < self.t_ns - MAX_REWIND_NS:
            self.restart_time()

    def _signals(self) -> tuple[Signal, ...]:
        return (self.odom_pose, self.odom_twist, self.imu, self.accel, self.controls,
                self.rotor_speed, self._rate_flags, self.control_rates, self.wind,
                self.drive_torque, self.odom_position)

    def restart_time(self) -> None:
        """Start a new time base (bag restarted, clock reset).

        Forget inputs, keep the blade states.
        """
        for s in self._signals():
            s.clear()
        self._wind_pending.clear()
        self.t_ns = None
        self.health.time_jumps += 1

    # -- input assembly ----------------------------------------------------------------------
    def input_table(self, times_ns: np.ndarray, limit_ns: int) -> np.ndarray:
        """Kernel input rows (`kernel.U_*`, hub-body axes, mirrored for cw) at the given times."""
        times = np.asarray(times_ns, float)
        return self._assemble(times.size, self.odom_pose.sample(times, limit_ns),
                              self.odom_twist.sample(times, limit_ns),
                              self.imu.sample(times, limit_ns), self.accel.sample(times, limit_ns),
                              self.controls.sample(times, limit_ns),
                              self.rotor_speed.sample(times, limit_ns),
                              self._control_has_rate[None, :],
                              self.control_rates.sample(times, limit_ns),
                              self.wind.sample(times, limit_ns),
                              self.drive_torque.sample(times, limit_ns),
                              self.odom_position.sample(times, limit_ns))

    def input_rows(self, times_ns: np.ndarray, limits_ns: np.ndarray) -> np.ndarray:
        """Return kernel input rows like `input_table`, with a causal limit per row.

        `input_table` with a causal limit per row: row r equals
        `input_table(times_ns[r:r+1], limits_ns[r])[0]` for inputs fed in stamp order (the
        controls' has-rate flags are those after the last controls sample <= limits_ns[r]).
        Limits must be non-decreasing.
        """
        times = np.asarray(times_ns, float)
        limits = np.asarray(limits_ns, np.int64)
        sigs = (self.odom_pose, self.odom_twist, self.imu, self.accel, self.controls,
                self.rotor_speed, self._rate_flags, self.control_rates, self.wind,
                self.drive_torque, self.odom_position)
        res = [sg.sample_rows(times, limits) for sg in sigs]
        present = np.stack([r[2] > 0 for r in res], 1)   # (K, signals), monotone along the rows
        flags_row = res[6][0] > 0.5                            # (K, 3)
        U = np.empty((times.size, kernel.NU))
        change = np.flatnonzero(np.any(present[1:] != present[:-1], axis=1)) + 1
        for a, b in zip(np.r_[0, change], np.r_[change, times.size]):
            got = [(r[0][a:b], r[1][a:b]) if present[a, j] else None for j, r in enumerate(res)]
            has_rate = flags_row[a:b] if present[a, 6] else self._control_has_rate[None, :]
            U[a:b] = self._assemble(b - a, *got[:6], has_rate, *got[7:])
        return U

    def _assemble(self, K: int, pose, twist, imu, acc, ctl, om, has_rate, ctl_rates=None,
                  wind=None, torque=None, position=None) -> np.ndarray:
        p = self.params
        F = self.frame
        zeros = np.zeros((K, 3))
        q = None
        if pose is not None:  # gravity in the base frame: g_base = R^T (0, 0, −g), third row of R
            q = pose[0] / np.linalg.norm(pose[0], axis=1, keepdims=True)
            x, y, z, w = q.T
            g_base = -p["gravity"] * np.stack((2 * (x * z - y * w), 2 * (y * z + x * w),
                                               1 - 2 * (x * x + y * y)), -1)
        else:
            g_base = np.tile([0.0, 0.0, -p["gravity"]], (K, 1))
        v = twist[0][:, :3] if twist is not None else zeros
        if twist is not None:
            w_, wdot_diff, vdot = twist[0][:, 3:], twist[1][:, 3:], twist[1][:, :3]
        elif imu is not None:
            w_, wdot_diff, vdot = imu[0][:, 3:], imu[1][:, 3:], zeros
        else:
            w_, wdot_diff, vdot = zeros, zeros, zeros
        wdot = acc[0][:, 3:] if acc is not None else wdot_diff
        # a − g at the c.g. in the base frame: IMU (REP-145) first, then accel, then odometry.
        if imu is not None:
            f = specific_force_at_cg(imu[0][:, :3], w_, wdot, self.imu_position)
            a_minus_g = f if p["imu_includes_gravity"] else f - g_base
        elif acc is not None:
            a_minus_g = acc[0][:, :3] - g_base
        else:
            a_minus_g = vdot + np.cross(w_, v) - g_base   # eq. 28: a_o = ∂v/∂t + ω × v
        if ctl is not None:
            cs = ctl[0]
            rates = np.where(has_rate, cs[:, 3:], ctl[1][:, :3])
        else:
            cs, rates = np.zeros((K, 6)), zeros
        U = np.zeros((K, kernel.NU))
        U[:, kernel.U_V:kernel.U_V + 3] = F.polar_rows(v)
        U[:, kernel.U_A:kernel.U_A + 3] = F.polar_rows(a_minus_g)
        U[:, kernel.U_W:kernel.U_W + 3] = F.axial_rows(w_)
        U[:, kernel.U_WD:kernel.U_WD + 3] = F.axial_rows(wdot)
        if om is not None:
            U[:, kernel.U_OM], U[:, kernel.U_OMD] = om[0][:, 0], om[1][:, 0]
        else:
            U[:, kernel.U_OM] = p["rotor_speed"]
        if torque is not None:   # positive in the sense of rotation, either direction (no mirror)
            U[:, kernel.U_QDRIVE] = torque[0][:, 0]
        lat = -1.0 if F.clockwise else 1.0
        U[:, kernel.U_TH0], U[:, kernel.U_A1S], U[:, kernel.U_B1S] = (cs[:, 0], lat * cs[:, 1],
                                                                      cs[:, 2])
        U[:, kernel.U_RATES] = rates[:, 0]
        U[:, kernel.U_RATES + 1] = lat * rates[:, 1]
        U[:, kernel.U_RATES + 2] = rates[:, 2]
        if ctl_rates is not None:   # θ̈0, Ä1s, B̈1s: the slope of the control rate signal
            U[:, kernel.U_ACCS] = ctl_rates[1][:, 0]
            U[:, kernel.U_ACCS + 1] = lat * ctl_rates[1][:, 1]
            U[:, kernel.U_ACCS + 2] = ctl_rates[1][:, 2]
        # The air's velocity over the ground, in the body (DESIGN §8): world ENU rotated with the
        # odometry orientation (level when there is none), plus a body-frame wind; the
        # `wind_velocity` parameter (world) until a wind message is held. The kernel subtracts it
        # from the hub and element velocities (aerodynamics and inflow only; inertia uses the
        # ground-relative motion).
        if wind is not None:
            w_world, w_body = wind[0][:, :3], wind[0][:, 3:]
        else:
            w_world, w_body = np.asarray(p["wind_velocity"], float)[None, :], None
        if np.any(w_world) or w_body is not None:
            w = (world_to_body_rows(q, np.broadcast_to(w_world, (K, 3))) if q is not None
                 else np.broadcast_to(w_world, (K, 3)))
            if w_body is not None:
                w = w + w_body
            U[:, kernel.U_WIND:kernel.U_WIND + 3] = F.polar_rows(w)
        if p["ground_effect_model"] == "cheeseman_bennett" and position is not None:
            U[:, kernel.U_GE] = ground_effect_rows(position[0], q,
                                                   np.asarray(p["hub_position"], float),
                                                   p["ground_height"], p["radius"])
        return U

    def input_ages(self, t_ns: int) -> dict[str, float | None]:
        out = {}
        for name, sig in (("odom", self.odom_twist), ("imu", self.imu),
                          ("controls", self.controls), ("accel", self.accel), ("wind", self.wind)):
            last = sig.latest_stamp(t_ns)
            out[name] = None if last is None else (t_ns - last) / NS
        return out

    # -- stepping --------------------------------------------------------------------------
    def advance(self, t_ns: int) -> Output:
        """Integrate to t_ns and return the output sample stamped t_ns."""
        t_ns = int(t_ns)
        if self.t_ns is None or t_ns < self.t_ns - MAX_REWIND_NS:
            if self.t_ns is not None:
                self.restart_time()
            self.t_ns = t_ns
        elif t_ns - self.t_ns > MAX_CATCHUP_NS:
            self.health.time_jumps += 1
            self.t_ns = t_ns
        rotor = self.rotor
        t0 = self.t_ns
        if self._settle:
            self.y = self._equilibrium(self.input_table(np.array([t0]), t_ns)[0],
                                       float(self.y[4 * rotor.N]))
        if t_ns > t0:
            om = self.rotor_speed.sample(np.array([t0]), t_ns)   # the U_OM column of input_table
            om0 = self._step_speed(np.array([om[0][0, 0] if om is not None
                                             else self.params["rotor_speed"]]))[0]
            span = (t_ns - t0) / NS
            n = max(1, math.ceil(span / rotor.time_step(om0) - 1e-9))
            dt = span / n
            times = t0 + np.arange(2 * n + 1) * (0.5 * dt * NS)
            times[-1] = t_ns
            U = self.input_table(times, t_ns)
            self.y = self._checked(rotor.integrate(self.y, dt, n, U), U[-1])
            self.health.steps += n
            u_row = U[-1]
        else:
            u_row = self.input_table(np.array([t_ns]), t_ns)[0]
        self.t_ns = t_ns
        return self._output(t_ns, u_row)

    def advance_many(self, times_ns: Sequence[int]) -> "OutputBlock":
        """`advance(t)` for every t of an increasing sequence, in one call: the same numbers.

        For inputs fed ahead (`hold_inputs`), in stamp order, up to the last instant: every row of
        interval (t_{j-1}, t_j] is built with the causal limit t_j, exactly what `advance(t_j)`
        sees when the samples stamped <= t_j (and no later ones) have been fed, and one compiled
        call integrates all the intervals, checks the state after each (`_checked`) and evaluates
        the loads at each instant. Falls back to `advance` one by one where its special cases
        apply (first instant, a rewind or gap, no compiled kernel).
        """
        ts = [int(t) for t in times_ns]
        rotor = self.rotor
        fast = (rotor.use_kernel and bool(ts) and self.t_ns is not None and not self._settle
                and all(b > a for a, b in zip([self.t_ns] + ts[:-1], ts))
                and all(b - a <= MAX_CATCHUP_NS for a, b in zip([self.t_ns] + ts[:-1], ts)))
        if not fast:
            return OutputBlock.of(self, [self.advance(t) for t in ts])
        t_end = np.array(ts, np.int64)
        t_beg = np.r_[np.int64(self.t_ns), t_end[:-1]]
        # the U_OM column of input_table
        om_val, _, om_cnt = self.rotor_speed.sample_rows(t_beg, t_end)
        om0 = self._step_speed(np.where(om_cnt > 0, om_val[:, 0],
                                        float(self.params["rotor_speed"])))
        step = self.params["azimuth_step"]
        aom = np.abs(om0)
        dtmax = np.where(aom > step / 0.005, step / np.where(aom > 0, aom, 1.0), 0.005)
        span = (t_end - t_beg) / NS
        n = np.maximum(1, np.ceil(span / dtmax - 1e-9)).astype(np.int64)
        dt = span / n
        rows = 2 * n + 1
        offs = np.r_[0, np.cumsum(rows)]
        seg = np.repeat(np.arange(len(ts)), rows)
        j = np.arange(offs[-1]) - offs[seg]
        times = t_beg.astype(float)[seg] + j.astype(float) * ((0.5 * dt) * NS)[seg]
        times[offs[1:] - 1] = t_end.astype(float)
        U = self.input_rows(times, t_end[seg])
        Y, OUT, PITCH, codes = kernel.integrate_block(rotor._icfg, rotor._cfg, rotor._elem,
                                                      *rotor._table,
                                                      np.ascontiguousarray(self.y, float), dt, n,
                                                      offs, U, float(self.params["inflow_ratio"]),
                                                      MAX_ANGLE, MAX_RATE)
        bad = np.flatnonzero(codes > 0)
        if bad.size:
            # A reset inside the block: keep the intervals before it and redo the rest one by
            # one, so that the reset state is `advance`'s (the equilibrium at that instant).
            k = int(bad[0])
            self.health.steps += int(n[:k].sum())
            head = OutputBlock.from_arrays(self, t_end[:k], Y[:k], OUT[:k], PITCH[:k],
                                           U[offs[1:k + 1] - 1])
            if k:
                self.y, self.t_ns = Y[k - 1].copy(), ts[k - 1]
            outs = [head.output(j) for j in range(k)] + [self.advance(t) for t in ts[k:]]
            return OutputBlock.of(self, outs)
        self.health.steps += int(n.sum())
        self.y = Y[-1].copy()
        self.t_ns = ts[-1]
        return OutputBlock.from_arrays(self, t_end, Y, OUT, PITCH, U[offs[1:] - 1])

    # -- the live step (the node) ------------------------------------------------------------
    def _live_signals(self) -> tuple[Signal, ...]:
        """Return the input signals in the order `core.live.S_*`."""
        return (self.odom_pose, self.odom_twist, self.imu, self.accel, self.controls,
                self.rotor_speed, self.control_rates, self.wind, self.drive_torque,
                self.odom_position)

    def _live_config(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        """Return the configuration of `core.live.step` for the current parameters, cached.

        (acfg, maxlen, hold, joint names) of `core.live.step` for the current parameters,
        rebuilt when the parameters, the frame or the rotor object change.
        """
        cached = getattr(self, "_live_cache", None)
        if cached is not None and self._same_config(cached[0]):
            return cached[1]
        key = (self.params, self.frame, self.rotor)
        p, F = self.params, self.frame
        a = np.zeros(live.NA)
        a[live.A_G] = p["gravity"]
        a[live.A_IMU:live.A_IMU + 3] = self.imu_position
        a[live.A_IMU_GRAVITY] = 1.0 if p["imu_includes_gravity"] else 0.0
        a[live.A_LAT] = -1.0 if F.clockwise else 1.0
        a[live.A_OMEGA] = p["rotor_speed"]
        a[live.A_WIND:live.A_WIND + 3] = p["wind_velocity"]
        a[live.A_GE] = 1.0 if p["ground_effect_model"] == "cheeseman_bennett" else 0.0
        a[live.A_HUB:live.A_HUB + 3] = p["hub_position"]
        a[live.A_GROUND], a[live.A_RADIUS], a[live.A_GMIN] = (p["ground_height"], p["radius"],
                                                              inflow.GROUND_MIN_HEIGHT)
        a[live.A_STEP], a[live.A_FREE] = p["azimuth_step"], 1.0 if self.rotor.free else 0.0
        a[live.A_MAX_ANGLE], a[live.A_MAX_RATE] = MAX_ANGLE, MAX_RATE
        polar = F.M @ F.T                                   # HubFrame.polar_rows
        a[live.A_POLAR:live.A_POLAR + 9] = polar.ravel()
        a[live.A_AXIAL:live.A_AXIAL + 9] = (-polar if F.clockwise else F.T).ravel()   # axial_rows
        a[live.A_FOUT:live.A_FOUT + 9] = (FLU_TO_FRD @ F.M).ravel()   # OutputBlock.from_arrays
        a[live.A_MOUT:live.A_MOUT + 9] = (FLU_TO_FRD
                                          @ (-F.M if F.clockwise else np.eye(3))).ravel()
        sigs = self._live_signals()
        config = (a, np.array([sg.maxlen for sg in sigs], np.int64),
                  np.array([float(sg.hold_ns) for sg in sigs]), _joint_names(self.rotor.N))
        self._live_cache = (key, config)
        return config

    def _same_config(self, key: tuple) -> bool:
        """Whether `key` (params, frame, rotor) names the current objects."""
        return key[0] is self.params and key[1] is self.frame and key[2] is self.rotor

    def _unpack(self, t_ns: int, P: np.ndarray, names: list[str]) -> Output:
        """Return the `Output` whose arrays are views of the packed vector P (`core.live.P_*`)."""
        return LiveOutput(t_ns, P, names)

    def prepare_live(self, t_ns: int) -> None:
        """Integrate toward the coming output instant t_ns as far as the held inputs fix it.

        Integrate toward the coming output instant t_ns as far as the held inputs already fix
        the input rows (the node calls this after each input message that does not complete the
        instant), so that `advance_live(t_ns)` has only the last steps left when the completing
        message comes: the same steps and the same numbers, less work after that message.

        Input rows at times before H, the earliest of the newest samples (stamped <= t_ns) of the
        signals that have one at or after the last output, interpolate between samples that are
        all held; they stay valid while every signal receives only samples stamped after H, and
        only signals whose newest sample was at or after H receive any (`_ahead_valid`). Anything
        else (a late or first sample, a rewind, new parameters, a changed state, other has-rate
        flags) discards the work, and `advance_live` does every step as without it.
        """
        t0, rotor = self.t_ns, self.rotor
        if (not rotor.use_kernel or self._settle or t0 is None
                or not 0 < t_ns - t0 <= MAX_CATCHUP_NS):
            return
        sigs = self._live_signals()
        horizon = None
        for sg in sigs:
            st = sg.stamps
            if st:
                t_new = (st[-1] if st[-1] <= t_ns
                         else st[bisect.bisect_right(st, t_ns) - 1] if st[0] <= t_ns else -1)
                if t_new >= t0 and (horizon is None or t_new < horizon):
                    horizon = t_new
        a = self._ahead
        if horizon is None or (a is not None and a[0] == t_ns and horizon <= a[4]):
            return   # nothing new is fixed (the common case within one burst of messages)
        newest, room = [], []
        for sg in sigs:
            st = sg.stamps
            c = bisect.bisect_right(st, t_ns)
            newest.append(st[c - 1] if c else -1)
            # samples the interpolation window (maxlen) can still take before its lower bound
            # could reach the sample at or before t0, which would change rows of this interval
            room.append(sg.maxlen - (c - max(bisect.bisect_right(st, t0) - 1, 0)))
        if a is not None and a[0] == t_ns and self._ahead_valid(a):
            y, m0 = a[2], a[3]
        else:
            y, m0 = np.ascontiguousarray(self._y, float), 0
        acfg, maxlen, hold, _ = self._live_config()
        ST, VA = zip(*[sg.held() for sg in sigs])
        y, _, n, m1, _, _ = live.step(rotor._icfg, rotor._cfg, rotor._elem, *rotor._table, y, t0,
                                      t_ns, ST, VA, maxlen, hold, self._control_has_rate, acfg,
                                      m0, horizon)
        for sg in sigs:
            sg.changed_from, sg.appended = math.inf, 0
        # (instant, state it started from, state after m1 steps, m1, horizon, newest per signal,
        #  room per signal, has-rate flags, configuration key)
        self._ahead = (t_ns, self._y, y, m1, horizon, newest, room,
                       self._control_has_rate.tolist(), self._live_cache[0]) if m1 > 0 else None

    def _ahead_valid(self, a: tuple) -> bool:
        """Whether the integrated-ahead steps `a` (see `prepare_live`) still hold."""
        _, y_from, _, _, horizon, newest, room, flags, key = a
        if (y_from is not self._y or self.t_ns is None or self._settle
                or flags != self._control_has_rate.tolist() or not self._same_config(key)):
            return False
        for sg, t_new, free in zip(self._live_signals(), newest, room):
            changed = sg.changed_from
            if changed != math.inf and (changed <= horizon or t_new < horizon
                                        or sg.appended > free):
                return False
        return True

    def advance_live(self, t_ns: int) -> Output:
        """Advance to t_ns in one compiled call: the node's path, the numbers of `advance`.

        `advance(t_ns)` with the input rows, the integration and the output in one compiled
        call (`core.live.step`): the node's path, the same numbers (test_live_step.py). The
        returned `Output` carries `packed`. Falls back on `advance` (and packs its output) for
        its special cases: the first instant, a rewind or a gap, the equilibrium start, no
        compiled kernel, a state reset.
        """
        t_ns = int(t_ns)
        t0 = self.t_ns
        rotor = self.rotor
        acfg, maxlen, hold, names = self._live_config()
        if (not rotor.use_kernel or self._settle or t0 is None or t_ns < t0 - MAX_REWIND_NS
                or t_ns - t0 > MAX_CATCHUP_NS):
            self._ahead = None
            return self._packed(self.advance(t_ns), names)
        a, self._ahead = self._ahead, None
        if a is not None and a[0] == t_ns and self._ahead_valid(a):
            y, m0 = a[2], a[3]   # the steps prepare_live did
        else:
            y, m0 = np.ascontiguousarray(self._y, float), 0
        ST, VA = zip(*[sg.held() for sg in self._live_signals()])
        y, code, n, _, u_row, P = live.step(rotor._icfg, rotor._cfg, rotor._elem, *rotor._table,
                                            y, t0, t_ns, ST, VA, maxlen, hold,
                                            self._control_has_rate, acfg, m0, -1)
        self.health.steps += n
        self.t_ns = t_ns
        if code:
            self.y = self._checked(y, u_row)   # the reset and its report, as advance
            return self._packed(self._output(t_ns, u_row), names)
        self.y = y
        return self._unpack(t_ns, P, names)

    def _packed(self, out: Output, names: list[str]) -> Output:
        """`out` re-laid on a packed vector (`core.live.P_*`), for `advance_live`'s fallbacks."""
        finite = (np.isfinite(out.force).all() and np.isfinite(out.moment).all()
                  and np.isfinite(out.positions).all() and np.isfinite(out.velocities).all())
        P = np.concatenate([out.force, out.moment, [out.thrust, out.torque, out.power], out.inflow,
                            [out.coning, 1.0 if finite else 0.0], out.positions, out.velocities])
        return self._unpack(out.stamp_ns, P, names)

    def _checked(self, y: np.ndarray, u_row: np.ndarray) -> np.ndarray:
        """y, or the equilibrium at u_row if y is not finite or not physical (an ERROR)."""
        N = self.rotor.N
        if not np.isfinite(y).all():
            code = 1
        elif np.abs(y[:2 * N]).max() > MAX_ANGLE:
            code = 2
        elif np.abs(y[2 * N:4 * N]).max() > MAX_RATE:
            code = 3
        else:
            return y
        self.health.resets += 1  # (kernel.integrate_block makes the same checks: _RESET_REASONS)
        self.health.last_error = _RESET_REASONS[code] + ": blades reset to equilibrium"
        om = float(y[4 * N + 4]) if self.rotor.free and np.isfinite(y[4 * N + 4]) else None
        return self._equilibrium(u_row, float(y[4 * N]) if np.isfinite(y[4 * N]) else 0.0, om)

    def _output(self, t_ns: int, u_row: np.ndarray) -> Output:
        """Build the output at t_ns.

        The output at t_ns: loads from the kernel (or the numpy path), laid out as one row of
        `OutputBlock.from_arrays`, so single and block outputs are built by the same code.
        """
        rotor = self.rotor
        if rotor.use_kernel:
            _, out, pitch = rotor.fast_evaluate(self.y, u_row)
        else:
            u = Rotor.inputs_from_vector(u_row)
            ev = rotor.evaluate(self.y, u)
            loads = rotor.hub_loads(self.y, u, ev)
            out = np.zeros(kernel.NO)
            out[kernel.O_F:kernel.O_F + 3], out[kernel.O_M:kernel.O_M + 3] = (loads.force,
                                                                              loads.moment)
            pitch = np.stack([ev.pitch, ev.pitch_rate])
        block = OutputBlock.from_arrays(self, np.array([t_ns], np.int64), self.y[None, :],
                                        out[None, :], pitch[None, :, :], u_row[None, :])
        return block.output(0)
