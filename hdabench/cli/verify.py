"""``hdabench verify``: check a suite's hashes."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hdabench.util.errors import InputError

NAME = "verify"


def add_parser(sub: Any, quiet: argparse.ArgumentParser) -> None:
    """The ``verify`` subcommand and its options."""
    ve = sub.add_parser(
        "verify", parents=[quiet],
        help="check a suite: suite.json, every scene.json and every layer against their sha256",
    )  # fmt: skip
    ve.add_argument("suite", help="suite name or folder (built, ingested or a sweep variant)")


def run(args: argparse.Namespace) -> int:
    """Run ``hdabench verify``; returns the exit code."""
    import json

    from hdabench.datasets.suite_ref import no_suite_message
    from hdabench.datasets.verify import verify_suite
    from hdabench.util.paths import suite_dir

    p = Path(args.suite)
    folder = p if (p / "suite.json").exists() else suite_dir(args.suite)
    if not (folder / "suite.json").is_file():
        raise InputError(no_suite_message(args.suite, folder / "suite.json"))
    try:
        meta = json.loads((folder / "suite.json").read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{folder / 'suite.json'}: not valid JSON ({err})") from None
    rep = verify_suite(folder, meta)
    for line in rep.problems:
        print(f"differs: {line}")
    for line in rep.notes:
        print(f"note: {line}")
    verdict = "OK" if rep.ok else f"{len(rep.problems)} difference(s)"
    print(f"{folder}: suite {rep.suite}, {rep.scenes} scenes, {rep.files} files checked: {verdict}")
    return 0 if rep.ok else 1
