"""rotor-dynamics-batch: many bags and parameter variants on Dask distributed (DESIGN §9).

    rotor-dynamics-batch SPEC.yaml -o OUTPUT_DIR [--scheduler ADDRESS] [--workers N] [--spectra]

Every (bag, variant) is one Dask task that runs `evaluate.evaluate_bags`, the code path of
`rotor-dynamics-eval`, into `OUTPUT_DIR/.<run>.partial-*` and renames it to `OUTPUT_DIR/<run>`
when the bag, its statistics (`stats.json`) and, with --spectra, its rainflow histogram
(`spectra.csv`) are all written: a run directory that exists is complete, so a rerun skips it.
`OUTPUT_DIR/summary.csv` has one row per run (columns in docs/batch.md). A failed run gets its
one-line reason in `status`; the others run on. Every variant is validated by the parameter
schema before anything runs.
"""

from __future__ import annotations

import argparse
import csv
import glob
import itertools
import json
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

import numpy as np

PROG = "rotor-dynamics-batch"
SPEC_KEYS = {"bags", "params", "namespace", "set", "grid", "samples", "topics"}
LOAD_COLUMNS = ("fx", "fy", "fz", "mx", "my", "mz")
MOMENTS = ("mx", "my", "mz")
WOEHLER = (4, 10)  # Wöhler exponents of the damage-equivalent loads
EQUIVALENT_HZ = 1.0  # equivalent cycle frequency of the DELs
SPECTRUM_BINS = 50
FIXED_COLUMNS = ["run", "bag", "variant", "status", "output"]


class BatchError(Exception):
    """A bad spec or command line: one line, exit status 1."""


# -- the spec ---------------------------------------------------------------------------------
def _as_list(x) -> list:
    return list(x) if isinstance(x, (list, tuple)) else [x]


def load_spec(path: Path) -> dict[str, Any]:
    """SPEC.yaml (DESIGN §9), paths resolved relative to the spec file."""
    import yaml

    try:
        spec = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise BatchError(f"spec {path} does not exist") from None
    except (OSError, yaml.YAMLError) as exc:
        raise BatchError(f"cannot read spec {path}: {str(exc).splitlines()[0]}") from None
    if not isinstance(spec, dict):
        raise BatchError(f"spec {path} is not a mapping")
    unknown = set(spec) - SPEC_KEYS
    if unknown:
        raise BatchError(f"spec {path}: unknown keys {', '.join(sorted(unknown))}")
    base = path.parent
    bags = []
    for pattern in _as_list(spec.get("bags", [])):
        full = str(base / str(pattern))
        hits = sorted(glob.glob(full)) if glob.has_magic(full) else [full]
        if not hits:  # a glob that matches nothing is a row of its own, not a silent omission
            hits = [full]
        bags += [h for h in hits if h not in bags]
    if not bags:
        raise BatchError(f"spec {path}: no bags")
    params = spec.get("params")
    files = (
        [str(base / p) if not _shipped(p) else str(p) for p in _as_list(params)] if params else []
    )
    topics = spec.get("topics") or {}
    if not isinstance(topics, dict) or set(topics) - {"odom", "imu", "controls", "accel"}:
        raise BatchError(f"spec {path}: topics must map odom, imu, controls, accel to topic names")
    return {
        "bags": bags,
        "params": files,
        "namespace": str(spec.get("namespace") or ""),
        "set": _as_list(spec.get("set") or []),
        "grid": spec.get("grid") or {},
        "samples": spec.get("samples") or {},
        "topics": topics,
    }


def _shipped(name: str) -> bool:
    """Tell whether `name` is a shipped parameter file name (`uh60`) rather than a path."""
    return "/" not in str(name) and not str(name).endswith((".yaml", ".yml"))


def variants(spec: dict) -> tuple[list[str], list[dict[str, Any]]]:
    """Return (varied parameter names, one {name: value} per variant).

    Every combination of the grid, times `count` seeded random samples (uniform [lo, hi], normal
    [mean, std]); one empty variant when nothing varies.
    """
    grid = spec["grid"]
    if not isinstance(grid, dict) or not all(isinstance(v, list) and v for v in grid.values()):
        raise BatchError("grid must map parameter names to non-empty lists of values")
    combos = [dict(zip(grid, vals)) for vals in itertools.product(*grid.values())] or [{}]
    s = spec["samples"]
    draws = [{}]
    names = list(grid)
    if s:
        if not isinstance(s, dict) or set(s) - {"count", "seed", "uniform", "normal"}:
            raise BatchError("samples takes count, seed, uniform and normal")
        count, seed = s.get("count"), s.get("seed", 0)
        if not isinstance(count, int) or count < 1:
            raise BatchError("samples: count must be a positive integer")
        uni, nor = s.get("uniform") or {}, s.get("normal") or {}
        for kind, table in (("uniform", uni), ("normal", nor)):
            for name, pair in table.items():
                if not (
                    isinstance(pair, list)
                    and len(pair) == 2
                    and all(isinstance(x, (int, float)) for x in pair)
                ):
                    raise BatchError(
                        f"samples: {kind} {name} needs "
                        + ("[lo, hi]" if kind == "uniform" else "[mean, std]")
                    )
        rng = np.random.default_rng(seed)
        keys = sorted(uni) + sorted(nor)
        draws = []
        for _ in range(count):  # one draw per parameter per sample, in name order: reproducible
            d = {k: float(rng.uniform(*uni[k])) for k in sorted(uni)}
            d.update({k: float(rng.normal(*nor[k])) for k in sorted(nor)})
            draws.append(d)
        names += [k for k in keys if k not in names]
    return names, [{**c, **d} for c in combos for d in draws]


def plan(spec: dict) -> tuple[list[str], list[dict]]:
    """Validate every variant and name every run: (varied names, jobs).

    Raises BatchError with the parameter's reason for a bad variant, before anything runs.
    """
    from .config import load_parameters
    from .core.schema import ParameterError
    from .evaluate import EvalError, parse_set

    try:
        fixed = parse_set(spec["set"])
    except EvalError as exc:
        raise BatchError(f"set: {exc}") from None
    names, vs = variants(spec)
    width = max(3, len(str(len(vs) - 1)))
    labels = [f"v{i:0{width}d}" for i in range(len(vs))]
    for label, v in zip(labels, vs):
        try:
            load_parameters(spec["params"], {**fixed, **v}, namespace=spec["namespace"])
        except ParameterError as exc:
            what = ", ".join(f"{k}={v[k]!r}" for k in v) or "the fixed parameters"
            raise BatchError(f"variant {label} ({what}): invalid parameter: {exc}") from None
        except (OSError, ValueError) as exc:
            raise BatchError(f"params: {str(exc).splitlines()[0]}") from None
    stems: dict[str, int] = {}
    jobs = []
    for bag in spec["bags"]:
        stem = Path(bag.rstrip("/")).name.split(".")[0] or "bag"
        n = stems.get(stem, 0)
        stems[stem] = n + 1
        tag = stem if not n else f"{stem}_{n}"
        for label, v in zip(labels, vs):
            run = tag if len(vs) == 1 else f"{tag}__{label}"
            jobs.append(
                {
                    "run": run,
                    "bag": bag,
                    "variant": label,
                    "values": v,
                    "overrides": {**fixed, **v},
                    "params": spec["params"],
                    "namespace": spec["namespace"],
                    "topics": spec["topics"],
                }
            )
    return names, jobs


# -- statistics -------------------------------------------------------------------------------
def rainflow_cycles(series: np.ndarray) -> np.ndarray:
    """(range, count) rows of the ASTM E1049 rainflow count (half cycles count 0.5)."""
    import rainflow

    rows = [
        (r, c) for r, _, c, _, _ in rainflow.extract_cycles(np.asarray(series, float).tolist())
    ]
    return np.array(rows, float).reshape(-1, 2)


def damage_equivalent_load(
    cycles: np.ndarray, m: float, duration: float, f_eq: float = EQUIVALENT_HZ
) -> float:
    """Return the damage equivalent load DEL = (Σ n_i S_i^m / (f_eq T))^(1/m).

    DEL is the constant range that, at f_eq for T seconds, does the same Miner damage on a Wöhler
    curve of exponent m as the counted cycles.
    """
    if duration <= 0 or not cycles.size:
        return 0.0
    return float((np.sum(cycles[:, 1] * cycles[:, 0] ** m) / (f_eq * duration)) ** (1.0 / m))


class Reversals:
    """The turning points of a series fed block by block.

    They are the points `rainflow.reversals` finds in the whole series (first point, every strict
    turning point, last point; repeated values skipped): the rainflow count of these points equals
    that of the series, in memory that grows with the load cycles only.
    """

    def __init__(self) -> None:
        self.points: list[np.ndarray] = []
        self.x = None  # the last distinct value
        self.d = None  # the last non-zero difference
        self.count = 0  # points seen

    def add(self, block: np.ndarray) -> None:
        x = np.asarray(block, float)
        self.count += x.size
        if self.x is None:
            if not x.size:
                return
            self.points.append(x[:1].copy())
            self.x, x = float(x[0]), x[1:]
        seq = np.concatenate([[self.x], x])
        dif = np.diff(seq)
        keep = dif != 0
        vals = seq[1:][keep]  # the distinct successors
        if not vals.size:
            return
        prev = np.concatenate([[self.x], vals[:-1]])
        dd = vals - prev
        before = np.concatenate([[self.d if self.d is not None else dd[0]], dd[:-1]])
        turn = before * dd < 0  # prev is a turning point
        self.points.append(prev[turn])
        self.x, self.d = float(vals[-1]), float(dd[-1])

    def result(self) -> np.ndarray:
        pts = self.points + ([np.array([self.x])] if self.count >= 2 else [])  # the last point
        return np.concatenate(pts) if pts else np.zeros(0)


class RunStats:
    """Statistics of one run accumulated block by block (`evaluate_bags(on_block=...)`)."""

    def __init__(self, columns: Sequence[str], N: int) -> None:
        col = {c: i for i, c in enumerate(columns)}
        self.loads = [col[c] for c in LOAD_COLUMNS]
        self.blades = {
            q: [col[f"blade_{k}_{q}"] for k in range(1, N + 1)] for q in ("flap", "lag")
        }
        self.moments = {c: col[c] for c in MOMENTS}
        self.n = 0
        self.mean = np.zeros(len(LOAD_COLUMNS))
        self.m2 = np.zeros(len(LOAD_COLUMNS))
        self.lo = np.full(len(LOAD_COLUMNS), np.inf)
        self.hi = np.full(len(LOAD_COLUMNS), -np.inf)
        self.q = {q: [np.inf, -np.inf] for q in self.blades}
        self.rev = {c: Reversals() for c in MOMENTS}
        self.first = self.last = None

    def __call__(self, table: np.ndarray, stamps: np.ndarray) -> None:
        x = table[:, self.loads]
        k = x.shape[0]
        if not k:
            return
        m = x.mean(axis=0)  # Chan et al.: merge the block's mean and M2 into the running ones
        m2 = ((x - m) ** 2).sum(axis=0)
        n = self.n + k
        delta = m - self.mean
        self.mean = self.mean + delta * (k / n)
        self.m2 = self.m2 + m2 + delta**2 * (self.n * k / n)
        self.n = n
        self.lo, self.hi = np.minimum(self.lo, x.min(axis=0)), np.maximum(self.hi, x.max(axis=0))
        for q, idx in self.blades.items():
            v = table[:, idx]
            self.q[q] = [min(self.q[q][0], float(v.min())), max(self.q[q][1], float(v.max()))]
        for c, i in self.moments.items():
            self.rev[c].add(table[:, i])
        if self.first is None:
            self.first = int(stamps[0])
        self.last = int(stamps[-1])

    def result(self):
        duration = (self.last - self.first) / 1e9 if self.n else 0.0
        out: dict[str, float] = {"outputs": self.n, "duration": duration}
        std = np.sqrt(self.m2 / self.n) if self.n else np.zeros(len(LOAD_COLUMNS))
        for j, c in enumerate(LOAD_COLUMNS):
            out[f"{c}_min"], out[f"{c}_max"] = float(self.lo[j]), float(self.hi[j])
            out[f"{c}_mean"], out[f"{c}_std"] = float(self.mean[j]), float(std[j])
        for q, (lo, hi) in self.q.items():
            out[f"{q}_min"], out[f"{q}_max"] = lo, hi
        spectra = {}
        for c in MOMENTS:
            cyc = rainflow_cycles(self.rev[c].result())
            spectra[c] = cyc
            out[f"{c}_range_max"] = float(cyc[:, 0].max()) if cyc.size else 0.0
            out[f"{c}_cycles"] = float(cyc[:, 1].sum()) if cyc.size else 0.0
            for m in WOEHLER:
                out[f"{c}_del_m{m}"] = damage_equivalent_load(cyc, m, duration)
        return out, spectra


def stat_columns() -> list[str]:
    cols = ["outputs", "duration"]
    cols += [f"{c}_{s}" for c in LOAD_COLUMNS for s in ("min", "max", "mean", "std")]
    cols += [f"{q}_{s}" for q in ("flap", "lag") for s in ("min", "max")]
    cols += [
        f"{c}_{s}"
        for c in MOMENTS
        for s in ["range_max", "cycles"] + [f"del_m{m}" for m in WOEHLER]
    ]
    return cols


def write_spectra(path: Path, spectra: dict[str, np.ndarray]) -> None:
    """Write the rainflow histogram of each hub moment.

    SPECTRUM_BINS equal range bins from 0 to the largest range, cycles per bin (half cycles count
    0.5).
    """
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["component", "range_low", "range_high", "cycles"])
        for c, cyc in spectra.items():
            top = float(cyc[:, 0].max()) if cyc.size else 0.0
            edges = np.linspace(0.0, top if top > 0 else 1.0, SPECTRUM_BINS + 1)
            counts, _ = (
                np.histogram(cyc[:, 0], bins=edges, weights=cyc[:, 1])
                if cyc.size
                else (np.zeros(SPECTRUM_BINS), None)
            )
            for lo, hi, n in zip(edges[:-1], edges[1:], counts):
                w.writerow([c, repr(float(lo)), repr(float(hi)), repr(float(n))])


# -- one run (a Dask task) --------------------------------------------------------------------
def run_one(job: dict, out_dir: str, spectra: bool = False) -> dict:
    """Evaluate one (bag, variant) as rotor-dynamics-eval would; returns its summary row.

    Everything goes into a hidden staging directory renamed to OUTPUT_DIR/<run> at the end, so
    a run directory exists only complete. Errors become the row's one-line status.
    """
    from .config import load_parameters
    from .core.schema import ParameterError
    from .evaluate import DEFAULT_TOPICS, EvalError, _one_line, evaluate_bags, table_columns

    out = Path(out_dir)
    final = out / job["run"]
    row = {
        "run": job["run"],
        "bag": job["bag"],
        "variant": job["variant"],
        "output": str(final / "rotor"),
    }
    row.update({f"param.{k}": v for k, v in job["values"].items()})
    _test_hook(job["run"])
    tmp = Path(tempfile.mkdtemp(prefix=f".{job['run']}.partial-", dir=out))
    try:
        params = load_parameters(job["params"], job["overrides"], namespace=job["namespace"])
        topics = {k: job["topics"].get(k) or DEFAULT_TOPICS[k] for k in DEFAULT_TOPICS}
        acc = RunStats(table_columns(params["num_blades"]), params["num_blades"])
        evaluate_bags(
            [job["bag"]],
            tmp / "rotor",
            params,
            topics=topics,
            explicit_topics=set(job["topics"]),
            namespace=job["namespace"],
            keep_table=False,
            on_block=acc,
        )
        stats, spec = acc.result()
        if spectra:
            write_spectra(tmp / "spectra.csv", spec)
        row.update(stats)
        row["status"] = "ok"
        (tmp / "stats.json").write_text(json.dumps(row, sort_keys=True))
        os.rename(tmp, final)  # fails if another run of the same name finished meanwhile
        return row
    except (EvalError, ParameterError) as exc:
        row["status"] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    except OSError as exc:
        row["status"] = f"cannot write the outputs: {_one_line(exc)}"
    except Exception as exc:  # noqa: BLE001 - one run's bug must not stop the others
        row["status"] = f"unexpected {type(exc).__name__}: {_one_line(exc)}"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    row["output"] = ""
    return row


def _test_hook(run: str) -> None:
    """Inject a fault, for the tests only.

    ROTOR_DYNAMICS_BATCH_KILL=RUN:MARKER kills the worker process running RUN the first time (when
    MARKER does not exist yet; it is then created).
    """
    spec = os.environ.get("ROTOR_DYNAMICS_BATCH_KILL", "")
    name, _, marker = spec.partition(":")
    if name == run and marker and not os.path.exists(marker):
        Path(marker).write_text("killed")
        os._exit(17)


def completed(out: Path, run: str) -> dict | None:
    """Return the row of a complete earlier run (its directory and stats.json exist), else None."""
    p = out / run / "stats.json"
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return None


# -- the batch --------------------------------------------------------------------------------
def run_batch(
    spec_path: Path,
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int = 1,
    spectra: bool = False,
    progress: bool | None = None,
    log=None,
) -> list[dict]:
    """Run the whole batch; return the summary rows (also written to OUTPUT_DIR/summary.csv)."""
    log = log or (lambda text: sys.stderr.write(text + "\n"))
    spec = load_spec(spec_path)
    names, jobs = plan(spec)
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, dict] = {}
    todo = []
    for job in jobs:
        done = completed(out, job["run"])
        if done is not None:
            rows[job["run"]] = done
        else:
            todo.append(job)
    if todo:
        rows.update(_run_on_dask(todo, out, scheduler, workers, spectra, progress, log))
    result = [rows[j["run"]] for j in jobs]
    write_summary(out / "summary.csv", result, names)
    log(
        f"{PROG}: {sum(r['status'] == 'ok' for r in result)} of {len(result)} runs ok "
        f"({len(jobs) - len(todo)} complete before), summary in {out / 'summary.csv'}"
    )
    return result


def _run_on_dask(
    jobs, out: Path, scheduler, workers: int, spectra: bool, progress, log
) -> dict[str, dict]:
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    cluster = None
    if scheduler:
        client = Client(scheduler, timeout="20s")
    else:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,
        )
        client = Client(cluster)
    rows = {}
    try:
        futures = {
            client.submit(
                run_one,
                job,
                str(out),
                spectra,
                key=f"run-{job['run']}-{os.getpid()}",
                pure=False,
                retries=1,
            ): job
            for job in jobs
        }
        bar = tqdm(
            total=len(jobs),
            desc=PROG,
            unit="run",
            disable=(not sys.stderr.isatty()) if progress is None else not progress,
            file=sys.stderr,
        )
        for fut in as_completed(futures):
            job = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker lost for good, a scheduler error
                text = str(exc).splitlines()[0] if str(exc) else ""
                row = {
                    "run": job["run"],
                    "bag": job["bag"],
                    "variant": job["variant"],
                    "output": "",
                    "status": f"{type(exc).__name__}: {text}".rstrip(": "),
                }
                row.update({f"param.{k}": v for k, v in job["values"].items()})
            rows[job["run"]] = row
            bar.update(1)
        bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return rows


def write_summary(path: Path, rows: list[dict], names: list[str]) -> None:
    cols = FIXED_COLUMNS + [f"param.{n}" for n in names] + stat_columns()
    tmp = path.with_name(f".{path.name}.partial")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r.get(c, "")) for c in cols])
    os.replace(tmp, path)


def _cell(v) -> str:
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else str(v)
    return str(v)


# -- command line -----------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit status 2 (as argparse)
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog=PROG,
        description="Evaluate many bags and parameter variants with rotor_dynamics "
        "on Dask distributed (DESIGN §9); see docs/batch.md.",
    )
    ap.add_argument(
        "spec",
        metavar="SPEC.yaml",
        help="the batch spec (bags, params, set, grid, samples, topics)",
    )
    ap.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUTPUT_DIR",
        help="one directory per run plus summary.csv; complete runs are skipped on a rerun",
    )
    ap.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="an existing Dask scheduler (tcp://host:8786); default: a local cluster",
    )
    ap.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="worker processes of the local cluster (default: the number of cores)",
    )
    ap.add_argument(
        "--spectra",
        action="store_true",
        help="also write each run's rainflow histogram (OUTPUT_DIR/<run>/spectra.csv)",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.workers < 1:
        sys.stderr.write(f"{PROG}: error: --workers must be at least 1\n")
        return 1
    try:
        rows = run_batch(
            Path(args.spec),
            Path(args.output),
            scheduler=args.scheduler,
            workers=args.workers,
            spectra=args.spectra,
            progress=False if args.quiet else None,
        )
    except BatchError as exc:
        sys.stderr.write(f"{PROG}: error: {exc}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: interrupted; complete runs are kept, a rerun continues\n")
        return 130
    except OSError as exc:
        sys.stderr.write(f"{PROG}: error: {str(exc).splitlines()[0]}\n")
        return 1
    return 0 if all(r["status"] == "ok" for r in rows) else 3


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
