"""``hdabench leaderboard``: rank evaluated methods."""

from __future__ import annotations

import argparse
from typing import Any

NAME = "leaderboard"


def add_parser(sub: Any, quiet: argparse.ArgumentParser) -> None:
    """The ``leaderboard`` subcommand and its options."""
    lb = sub.add_parser("leaderboard", parents=[quiet], help="rank evaluated methods")
    lb.add_argument("results", nargs="*", default=["results"], help="result folders")
    lb.add_argument("--format", default="md", choices=("md", "html", "csv"), help="output format")
    lb.add_argument(
        "--gallery",
        metavar="METHOD",
        help="html: the method whose per-scene maps the gallery shows "
        "(default: the best complete run that is not the oracle)",
    )
    lb.add_argument("--out", help="write to this file instead of stdout")


def run(args: argparse.Namespace) -> int:
    """Run ``hdabench leaderboard``; returns the exit code."""
    from hdabench.leaderboard.publish import collect, render
    from hdabench.util.atomic import write_text_atomic

    text = render(collect(args.results), args.format, args.out, args.gallery)
    if args.out:
        write_text_atomic(args.out, text)
    else:
        print(text, end="")
    return 0
