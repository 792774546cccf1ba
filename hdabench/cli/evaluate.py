"""``hdabench eval``: evaluate a method on a suite."""

from __future__ import annotations

import argparse
from typing import Any

from hdabench.cli.common import Progress, parse_params
from hdabench.util import constants
from hdabench.util.errors import HdabenchError

NAME = "eval"


def add_parser(sub: Any, quiet: argparse.ArgumentParser) -> None:
    """The ``eval`` subcommand and its options."""
    e = sub.add_parser("eval", parents=[quiet], help="evaluate a method on a suite")
    e.add_argument("method", help="registered name, entry point, module:attr, or file.py[:attr]")
    e.add_argument("--suite", default=constants.DEFAULT_SUITE, help="suite name (data dir) or suite folder")
    e.add_argument(
        "--split",
        default="test",
        metavar="SPLIT",
        help="scenes to run: train, val, test, all, or a split the suite names (test-ood-sun)",
    )
    e.add_argument(
        "--track",
        default="2d",
        help="inputs the method may use: the nadir image (2d), or also the descent frames with navigation "
        "poses (sequence; needs a sequence suite such as synth-moon-descent-v1), or also a lidar DEM "
        "(lidar), "
        "or the descent flown in time order with latency, reach and divert cost (landing; docs/methods.md)",
    )
    _landing_options(e)
    e.add_argument(
        "--lidar",
        default=constants.DEFAULT_LIDAR,
        help="lidar profile of the lidar track (default: alhat-flash-lidar)",
    )
    e.add_argument(
        "--workers",
        type=int,
        default=1,
        help="parallel method processes (0: all CPUs; capped at CPUs and scenes)",
    )
    e.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run the method on this Dask distributed cluster instead of local processes",
    )
    e.add_argument(
        "--timeout",
        type=float,
        default=constants.DEFAULT_TIMEOUT_S,
        metavar="SECONDS",
        help="a scene whose method runs longer fails with reason 'timeout' (default 300; 0: no limit)",
    )
    e.add_argument("--out", default="results", help="results root")
    e.add_argument("--run", default="default", help="run name; re-running the same name resumes")
    e.add_argument("--limit", type=int, help="only the first N scenes (marks the run partial)")
    e.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="method parameter")
    e.add_argument(
        "--retry-failed", action="store_true", help="when resuming, run the scenes that failed again"
    )
    e.add_argument(
        "--model",
        metavar="PATH",
        help="for a method that is fitted (learned): reuse the fitted model of another run (its folder "
        "or model.pkl) of the same method and parameters, fitted on any suite, instead of fitting again",
    )
    e.add_argument(
        "--save-predictions",
        metavar="DIR",
        help="also write each scene's answer as hdabench-predictions-1 files, which hdabench score "
        "scores to the same rows (a published run anyone can re-score without the method)",
    )
    e.add_argument(
        "--metrics",
        action="append",
        default=[],
        metavar="GROUP",
        help="also score this metric group besides the track's own (hda-v2: pooled, threshold-free, "
        "calibration, hazard-class and divert-limited site-query figures; docs/metrics.md); the run "
        "folder's name gets -GROUP",
    )
    e.add_argument(
        "--fit-suite",
        metavar="SUITE",
        help="for a fitted method: fit it on this suite's train split (cached: once per suite) and score "
        "it on --suite, which then needs no train split",
    )


def _landing_options(e: argparse.ArgumentParser) -> None:
    """The landing track's options."""
    e.add_argument(
        "--flight-factor",
        type=float,
        metavar="F",
        help="landing track: a decision's latency is its cost times F, a flight processor's slowness "
        "against the reference CPU (default 10; 1: as fast as the reference)",
    )
    e.add_argument(
        "--cost",
        choices=("declared", "wall"),
        help="landing track: a decision's cost is the method's declared decision_cost_s (default; "
        "reproducible) or the call's measured wall time (wall; depends on the machine's load)",
    )


def landing_config(args: argparse.Namespace) -> Any:
    """The landing track's settings from ``--flight-factor`` and ``--cost`` (None when neither is
    given: the track's defaults, or no landing track)."""
    if args.flight_factor is None and args.cost is None:
        return None
    from dataclasses import replace

    from hdabench.metrics.landing_v1 import LandingConfig

    cfg = LandingConfig()
    if args.flight_factor is not None:
        cfg = replace(cfg, flight_factor=float(args.flight_factor))
    return replace(cfg, cost=args.cost) if args.cost is not None else cfg


def run(args: argparse.Namespace) -> int:
    """Run ``hdabench eval``; returns the exit code."""
    from hdabench.harness.evaluate import evaluate, format_summary

    progress = Progress(args.quiet, "scene", f"eval {args.method}")

    try:
        res = evaluate(
            args.method,
            args.suite,
            args.split,
            args.workers,
            args.out,
            args.run,
            args.limit,
            parse_params(args.param),
            args.track,
            log=progress.log,
            progress=progress,
            retry_failed=args.retry_failed,
            lidar=args.lidar,
            model=args.model,
            fit_suite=args.fit_suite,
            timeout_s=args.timeout,
            scheduler=args.scheduler,
            save_predictions=args.save_predictions,
            metrics=tuple(args.metrics),
            landing=landing_config(args),
        )
    finally:
        progress.close()
    if not args.quiet:
        print(format_summary(res.summary))
        print(f"results: {res.folder}")
    if res.all_failed:
        raise HdabenchError(
            f"every scene failed ({len(res.table)}), the first with {res.first_failure()}; "
            "after fixing the method, rerun with --retry-failed"
        )
    return 0
