"""``hdabench fetch``: download products."""

from __future__ import annotations

import argparse
from typing import Any

NAME = "fetch"


def add_parser(sub: Any, quiet: argparse.ArgumentParser) -> None:
    """The ``fetch`` subcommand and its options."""
    fe = sub.add_parser("fetch", parents=[quiet], help="download the products a recipe lists (resumable)")
    fe.add_argument("recipe", help="TOML recipe ([[product]] url, sha256, size, name) or a built-in name")
    fe.add_argument("--mirror", help="base URL replacing the recipe's base_url")
    fe.add_argument("--out", default=".", help="folder for the products")


def run(args: argparse.Namespace) -> int:
    """Run ``hdabench fetch``; returns the exit code."""
    from hdabench.loaders.fetch import fetch

    fetch(args.recipe, args.out, log=(lambda m: None) if args.quiet else print, mirror=args.mirror)
    return 0
