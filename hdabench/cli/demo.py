"""``hdabench demo``: an example DEM and its truth."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

NAME = "demo"


def add_parser(sub: Any, quiet: argparse.ArgumentParser) -> None:
    """The ``demo`` subcommand and its options."""
    d = sub.add_parser(
        "demo", parents=[quiet], help="generate an example DEM and compute its truth with both definitions"
    )
    d.add_argument("--out", default="out/demo", help="output folder")
    d.add_argument("--lander", default="nova-c", help="lander profile")
    d.add_argument("--size", type=int, default=1024, help="DEM size (px)")
    d.add_argument("--seed", type=int, default=0, help="terrain seed")


def run(args: argparse.Namespace) -> int:
    """Run ``hdabench demo``; returns the exit code."""
    from hdabench.datasets.demo import write_demo

    return write_demo(Path(args.out), args.lander, args.size, args.seed, quiet=args.quiet)
