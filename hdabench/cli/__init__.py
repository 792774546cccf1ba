"""The ``hdabench`` command line: one module per command (``add_parser(sub, quiet)`` and
``run(args)``), registered in :data:`COMMANDS`. ``main(argv)`` returns the exit code (tests
call it). Errors a user can cause print one line, ``hdabench: error: ...``, and exit with 2.

Each command module imports only the parser helpers and :mod:`hdabench.util.constants` at
its top; what a command runs is imported when it runs, so ``hdabench --help`` and a
mistyped option answer at once.
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from hdabench import __version__
from hdabench.cli import (
    build,
    demo,
    evaluate,
    export,
    fetch,
    info,
    ingest,
    leaderboard,
    listing,
    score,
    show,
    sweep,
    tiles,
    truth,
    verify,
)
from hdabench.cli.common import BODY_HELP as BODY_HELP  # 0.1's hdabench.cli had these names
from hdabench.cli.common import Parser
from hdabench.util import interrupts
from hdabench.util.constants import BODY_NAMES as BODY_NAMES
from hdabench.util.errors import HdabenchError

COMMANDS: dict[str, ModuleType] = {
    m.NAME: m
    for m in (
        truth,
        build,
        evaluate,
        export,
        score,
        sweep,
        leaderboard,
        show,
        ingest,
        tiles,
        verify,
        fetch,
        info,
        listing,
        demo,
    )
}


def build_parser() -> argparse.ArgumentParser:
    """The whole parser: the global options, then each command's subparser."""
    p = Parser(prog="hdabench", description="Benchmark for planetary landing hazard detection and avoidance.")
    p.add_argument("--version", action="version", version=f"hdabench {__version__}")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    quiet = Parser(add_help=False)
    quiet.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS, help="no progress output")
    for module in COMMANDS.values():
        module.add_parser(sub, quiet)
    return p


MAX_MESSAGE = 400  # characters of an error message (a parser may quote a whole file)
_ACCESS_ERRNOS = {errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM}


def _one_line(text: str) -> str:
    text = " ".join(str(text).split())
    if len(text) > MAX_MESSAGE:
        text = f"{text[:MAX_MESSAGE]}... ({len(text) - MAX_MESSAGE} more characters)"
    return text


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    Errors are one line on stderr with exit 2; SIGINT exits 130 and SIGTERM 143, saying how
    to resume (work already finished is kept); a closed stdout (``| head``) ends quietly.
    Both handlers are installed here, SIGINT's too: a process started with SIGINT ignored
    (a background job of a shell script, as CI runs them) would otherwise ignore a Ctrl-C
    or ``kill -INT`` and run on with its workers."""
    import signal
    import threading
    import warnings

    old_term = old_int = None
    interrupts.reset()
    if threading.current_thread() is threading.main_thread():
        old_term = signal.signal(signal.SIGTERM, interrupts.on_signal)
        old_int = signal.signal(signal.SIGINT, interrupts.on_signal)
    resume = "the work finished so far is kept; run the same command again to resume"
    said = {signal.SIGINT: ("interrupted (SIGINT)", 130), signal.SIGTERM: ("terminated (SIGTERM)", 143)}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # numpy's on NaN-laden products
            args = build_parser().parse_args(argv)
            return int(COMMANDS[args.command].run(args))
    except HdabenchError as err:
        print(f"hdabench: error: {_one_line(str(err))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hdabench: interrupted (SIGINT): {resume}", file=sys.stderr)
        return 130
    except interrupts.Terminated:
        print(f"hdabench: terminated (SIGTERM): {resume}", file=sys.stderr)
        return 143
    except BrokenPipeError:
        # the reader went away (hdabench info ... | head): nothing more to say, nowhere to say it
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as err:  # where an output or input path cannot be used
        placed = {
            NotADirectoryError: "a part of the path is a file, not a folder",
            FileExistsError: "a file is in the way",
            IsADirectoryError: "a folder is in the way",
        }
        where = err.filename or "the output"
        if type(err) in placed:
            print(
                f"hdabench: error: cannot write {where}: {placed[type(err)]} (choose another --out)",
                file=sys.stderr,
            )
        elif err.errno in _ACCESS_ERRNOS:
            print(f"hdabench: error: cannot access {where}: {err.strerror}", file=sys.stderr)
        else:
            raise
        return 2
    except BaseException:
        sig = interrupts.pending()
        if sig is None:
            raise
        # the signal's exception was turned into another one (an extension's ImportError)
        what, code = said[signal.Signals(sig)]
        print(f"hdabench: {what}: {resume}", file=sys.stderr)
        return code
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)
        interrupts.reset()  # a caller that goes on (a notebook) is not interrupted again later


def entry_point() -> None:
    """Console-script entry point."""
    sys.exit(main())
