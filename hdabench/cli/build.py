"""``hdabench build``: build a suite."""

from __future__ import annotations

import argparse
import time
from typing import Any

from hdabench.cli.common import Progress
from hdabench.util import constants

NAME = "build"


def add_parser(sub: Any, quiet: argparse.ArgumentParser) -> None:
    """The ``build`` subcommand and its options."""
    b = sub.add_parser("build", parents=[quiet], help="build a suite of scenes into the data dir")
    b.add_argument(
        "suite", nargs="?", default=constants.DEFAULT_SUITE, help="suite name (hdabench list suites)"
    )
    b.add_argument("--out", help="suite folder (default: $HDABENCH_DATA/suites/SUITE)")
    b.add_argument("--workers", type=int, default=0, help="parallel processes (0: all CPUs)")
    b.add_argument("--seed", type=int, help="draw a different, equally valid suite")
    b.add_argument(
        "--frames", type=int, help="descent frames per scene of a sequence suite (2-50; default 20)"
    )
    b.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT",
        help="build the scenes on this Dask cluster (its workers must see --out / the data dir)",
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Run ``hdabench build``; returns the exit code."""
    from hdabench.datasets.build import build_suite

    progress = Progress(args.quiet, "scene", f"build {args.suite}")

    t0 = time.perf_counter()
    try:
        folder = build_suite(
            args.suite,
            args.out,
            args.workers,
            args.seed,
            log=progress.log,
            progress=progress,
            frames=args.frames,
            scheduler=args.scheduler,
        )
    finally:
        progress.close()
    if not args.quiet:
        print(f"{args.suite}: {folder} ({time.perf_counter() - t0:.0f} s)")
    return 0
