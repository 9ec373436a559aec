"""``ensemble``: run a study (docs/ensemble.md), one batch run per row, into a table.

    python -m uv_control_nodes.tools.ensemble STUDY [--samples N] [--out DIR] [--workers K]
        [--scheduler ADDRESS] [--csv] [--chunk-size C] [--no-pictures] [--export-sample I]

Writes ``OUT/table.parquet`` (``table.csv`` with ``--csv``), the summary on stdout, pictures
in ``OUT/``. Runs on a Dask ``LocalCluster`` of ``--workers`` processes (default: every core)
that it starts and stops, on ``--scheduler``'s cluster, or in this process with
``--workers 0``. Ctrl-C (or SIGTERM) stops it keeping the rows written; the same command resumes.
Exit codes: 0 done (failed rows included), 2 a bad study or argument (one line), 130
interrupted. ``scripts/ensemble.sh`` runs it.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from uv_control_nodes.core import ensemble
from uv_control_nodes.core.cluster import dask_client, dask_runner
from uv_control_nodes.core.ensemble import Progress, TableStore
from uv_control_nodes.core.ensemble_pictures import write_pictures
from uv_control_nodes.core.sensitivity import by_grid, failed, rank_correlations, summary
from uv_control_nodes.core.study import MAX_SAMPLES, Study, load_study
from uv_sim_node.core.errors import ConfigError, UvError

ROOT = Path(__file__).resolve().parents[3]
PACKAGE_VERSION = "0.1.0"  # setup.py's


def project_version() -> str:
    """``0.1.0+g<commit>[-dirty]`` from git when the tree is a checkout, else ``0.1.0``."""
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "describe", "--always", "--dirty", "--abbrev=12"],
            capture_output=True, text=True, timeout=5, check=True,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return PACKAGE_VERSION
    return f"{PACKAGE_VERSION}+g{out.stdout.strip()}"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ensemble", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("study", help="a study file (docs/study_file.md)")
    p.add_argument("--samples", type=int, help="draws per grid point (default: the study's)")
    p.add_argument("--out", type=Path, help="output folder (default runs/ensemble-<study>)")
    p.add_argument("--workers", type=int, help="local Dask workers; 0: in this process")
    p.add_argument("--scheduler", default="", help="a Dask scheduler, tcp://host:8786")
    p.add_argument("--csv", action="store_true", help="also write OUT/table.csv")
    p.add_argument("--chunk-size", type=int, help="rows per task (default: ~4 tasks a worker)")
    p.add_argument("--no-pictures", action="store_true", help="no PNGs")
    p.add_argument("--export-sample", type=int, metavar="I",
                   help="write row I's scenario and vehicle files to OUT and stop")  # fmt: skip
    return p


class Bar:
    """The progress line on stderr: in place on a terminal, every tenth in a log or a pipe."""

    def __init__(self, steps: int) -> None:
        self.steps = steps
        self.tty = sys.stderr.isatty()
        self.shown = -1

    def __call__(self, p: Progress) -> None:
        """Show ``p``."""
        frac = p.done / p.total if p.total else 1.0
        tenth = int(frac * 10)
        if not self.tty and tenth == self.shown and p.done < p.total:
            return
        self.shown = tenth
        width = 24
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        eta = "--" if p.eta == float("inf") else f"{p.eta:5.0f} s"
        line = (
            f"[{bar}] {p.done}/{p.total} rows ({frac:4.0%})  {p.rate:6.2f} rows/s  "
            f"{p.rate * self.steps:9.3g} vehicle-steps/s  left {eta}  failed {p.failed}"
        )
        end = "" if self.tty and p.done < p.total else "\n"
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)


def _check_args(args: argparse.Namespace) -> None:
    if args.samples is not None and not 1 <= args.samples <= MAX_SAMPLES:
        raise ConfigError("--samples", f"must be in [1, {MAX_SAMPLES}]", args.samples)
    if args.workers is not None and args.workers < 0:
        raise ConfigError("--workers", "must be >= 0", args.workers)
    if args.chunk_size is not None and args.chunk_size < 1:
        raise ConfigError("--chunk-size", "must be >= 1", args.chunk_size)
    if args.scheduler and not args.scheduler.startswith(("tcp://", "tls://", "inproc://", "ws")):
        raise ConfigError("--scheduler", "must be an address such as tcp://host:8786",
                          args.scheduler)  # fmt: skip


def _with_samples(study: Study, samples: int | None) -> Study:
    if samples is None:
        return study
    from dataclasses import replace  # noqa: PLC0415

    return replace(study, samples=samples)


def _report(study: Study, df: pd.DataFrame, out: Path, pictures: bool) -> None:
    """The summary on stdout and the pictures."""
    names = [n for n, _ in ensemble.columns(study)]
    inputs = [v.path for v in study.variables]
    figures = names[names.index("reason") + 1 :]
    pd.set_option("display.width", 160)
    pd.set_option("display.max_columns", 20)
    pd.set_option("display.max_rows", 100)
    counts = df["status"].value_counts().to_dict()
    print(f"study {study.name}: {len(df)} rows, " + ", ".join(f"{k} {v}" for k, v in counts.items())
          + f"; failed or contact: {int(failed(df).sum())}")  # fmt: skip
    print(summary(df, figures).to_string(float_format=lambda v: f"{v:.4g}"))
    grids = [v.path for v in study.grid]
    if grids and (df["status"] == "ok").any():
        print("\nper grid point: 5 %, median, 95 % of the rows that ran")
        table = by_grid(df, grids, figures).T
        print(table.to_string(float_format=lambda v: f"{v:.4g}"))
    corr = rank_correlations(df, inputs, figures)
    print("\nSpearman rank correlation (rows: inputs, columns: figures)")
    print(corr.T.to_string(float_format=lambda v: f"{v:+.2f}"))
    bad = df[df["status"] != "ok"]
    if len(bad):
        print("\nfailed rows (first 10):")
        print(bad[["sample", "status", "reason"]].head(10).to_string(index=False))
    if pictures:
        written = write_pictures(df, corr, inputs, figures, out, study.name)
        print(f"\n{len(written)} pictures in {out}", file=sys.stderr)


def run(argv: list[str]) -> int:
    """The command; returns the exit code."""
    args = _parser().parse_args(argv)
    _check_args(args)
    study = _with_samples(load_study(args.study), args.samples)
    ensemble.check_study(study)
    out = args.out if args.out is not None else ROOT / "runs" / f"ensemble-{study.name}"
    if args.export_sample is not None:
        scen, veh = ensemble.sample_files(study, args.export_sample, out)
        print(f"ensemble: row {args.export_sample}: {scen} (vehicle {veh})", file=sys.stderr)
        return 0
    store = TableStore(out, study, project_version())
    workers = os.cpu_count() or 1 if args.workers is None else args.workers
    tasks = max(1, workers) * 4
    chunk = args.chunk_size or max(1, min(64, -(-study.rows // tasks)))
    steps = ensemble.steps_per_row(study)
    where = args.scheduler or (f"{workers} local workers" if workers else "this process")
    print(f"ensemble: {study.name}: {study.rows} rows of {steps} steps on {where}, "
          f"{chunk} rows a task; out {out}", file=sys.stderr)  # fmt: skip
    start = time.perf_counter()
    bar = Bar(steps)
    if workers == 0 and not args.scheduler:
        df, last = ensemble.run_study(store, ensemble.serial_runner(study), rows=study.rows,
                                      chunk_size=chunk, progress=bar)  # fmt: skip
    else:
        with dask_client(workers, args.scheduler) as client:
            df, last = ensemble.run_study(store, dask_runner(study, client), rows=study.rows,
                                          chunk_size=chunk, progress=bar)  # fmt: skip
    wall = time.perf_counter() - start
    path = store.write_table(df, csv=args.csv)
    print(f"ensemble: {last.ran} rows run in {wall:.1f} s ({last.ran * steps / wall:.3g} "
          f"vehicle-steps/s); table {path}", file=sys.stderr)  # fmt: skip
    _report(study, df, out, not args.no_pictures)
    return 0


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point: errors become one line and an exit code, never a traceback.

    SIGTERM stops the study as Ctrl-C does (and SIGINT does so in a background job too, where
    the shell would have it ignored): the rows written are kept.
    """
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        return run(sys.argv[1:] if argv is None else argv)
    except ConfigError as exc:
        print(f"ensemble: error: {exc}", file=sys.stderr)
        return 2
    except UvError as exc:
        print(f"ensemble: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nensemble: interrupted; the rows written are kept: run the same command to "
              "resume", file=sys.stderr)  # fmt: skip
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
