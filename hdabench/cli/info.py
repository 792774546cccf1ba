"""``hdabench info``: what hdabench makes of a product."""

from __future__ import annotations

import argparse
from typing import Any

NAME = "info"


def add_parser(sub: Any, quiet: argparse.ArgumentParser) -> None:
    """The ``info`` subcommand and its options."""
    inf = sub.add_parser("info", parents=[quiet], help="what hdabench makes of a planetary product")
    inf.add_argument("product", help="PDS3 (.IMG/.LBL), PDS4 (.xml), ISIS3 (.cub), GeoTIFF, JP2 ...")
    inf.add_argument("--json", action="store_true", help="one JSON object")


def run(args: argparse.Namespace) -> int:
    """Run ``hdabench info``; returns the exit code."""
    from hdabench.loaders.product import format_info, inspect

    info = inspect(args.product)
    print(info.to_json() if args.json else format_info(info))
    return 0
