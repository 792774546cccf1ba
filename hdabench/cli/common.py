"""What every command module shares: the parser class (errors are one line, exit 2; help
shows defaults), a progress bar that logs around itself, ``--bbox`` and ``--param`` parsing."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any, NoReturn

from hdabench.util.errors import InputError


class Help(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` for options that have a default value (not for None or flags)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        d = action.default  # identity: 0 and 0.0 are defaults worth showing, False is a flag
        if d is None or d is False or d is argparse.SUPPRESS or (isinstance(d, list) and not d):
            return action.help
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """Errors raise InputError (one line, exit 2); help shows every option's default."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", Help)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        raise InputError(message)


class Progress:
    """A lazily created tqdm bar on stderr (none with --quiet), plus a log that does not break it."""

    def __init__(self, quiet: bool, unit: str, desc: str, only_tty: bool = False) -> None:
        self.quiet, self.unit, self.desc, self.only_tty = quiet, unit, desc, only_tty
        self.bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self.quiet:
            return
        if self.bar is None:
            from tqdm import tqdm

            # disable=None: no bar when stderr is not a terminal (logs, CI)
            self.bar = tqdm(
                total=total,
                unit=self.unit,
                desc=self.desc,
                file=sys.stderr,
                leave=False,
                disable=None if self.only_tty else False,
            )
        self.bar.update(done - self.bar.n)

    def log(self, msg: str) -> None:
        if not self.quiet:
            (self.bar.write if self.bar is not None else print)(msg, file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class BboxAction(argparse.Action):
    """``--bbox W S E N`` or ``--bbox=W,S,E,N``: four finite numbers (deg)."""

    def __call__(self, parser: Any, namespace: Any, values: Any, option: Any = None) -> None:
        parts = [p for v in values for p in str(v).replace(",", " ").split()]
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            nums = []
        if len(nums) != 4 or not all(math.isfinite(v) for v in nums):
            parser.error(
                f"--bbox needs four finite numbers W S E N (or --bbox=W,S,E,N), got {' '.join(parts)!r}"
            )
        setattr(namespace, self.dest, nums)


BODY_HELP = (
    "the body the product is on (default: from its CRS's ellipsoid or IAU code, else its label, "
    "else moon); a product that says another body is refused"
)


def parse_params(items: list[str]) -> dict[str, object]:
    import json

    out: dict[str, object] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise InputError(f"--param {item!r}: expected NAME=VALUE")
        try:
            out[name] = json.loads(value)
        except json.JSONDecodeError:
            out[name] = value
    return out
