"""A label fuzzer: mutants of real PDS3, ISIS3 and PDS4 labels through ``hdabench info``.

Sources are the real products in ``../shared/realdata`` (attached PDS3 labels, ISIS3
cubes, a detached PDS3 label, PDS4 XML), read-only: each mutant is written to a temporary
folder (with the data file beside it where the label is detached). Mutations, chosen by a
seeded ``random.Random`` so that a case is reproduced from its number alone:

byte flips, truncation, duplicated / deleted / swapped lines, numbers made huge, NaN, inf
or negative, a number made text, a group or object replaced by a scalar (``Core = 5``),
and pointer tricks (``^IMAGE`` into another folder, absolute, empty, with a slash, with
offsets of 1e400, NaN or negative).

Each case runs ``hdabench info PATH --json`` in this process and ends in one outcome:

* ``ok``: exit 0 and strict JSON (no NaN or Infinity);
* ``error``: exit 2 with one line of at most :data:`MAX_ERROR` characters;
* ``traceback``: an exception escaped the CLI; ``bad-json``; ``long-error``; ``hang``: the
  case ran past its time limit (SIGALRM).

Used by ``tests/test_label_fuzz.py`` (a few hundred cases) and
``benchmarks/fuzz_labels.py --n 10000`` (counts by outcome).
"""

from __future__ import annotations

import contextlib
import io
import json
import random
import re
import shutil
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"
MAX_ERROR = 600


@dataclass(frozen=True)
class Source:
    """A real product: the label file, whether its label is attached (label text then data
    in one file), and data files to place beside a detached label."""

    label: Path
    attached: bool
    beside: tuple[Path, ...] = ()


def sources(root: Path = REALDATA) -> list[Source]:
    """The fuzzed products that exist under ``root``."""
    i3 = root / "isis3"
    cands = [
        Source(i3 / "isis2pds" / "ldem_4_reduced.cub", True),
        Source(i3 / "lrowacphomap" / "WAC_GLD100_V1.0_GLOBAL_with_LOLA_30M_POLE.16bit.reduced.cub", True),
        Source(i3 / "hidtmgen" / "dtm" / "Ares4_Marth_Crater_3557E_126N_ngate_03_lowres.cub", True),
        Source(i3 / "lronacpho" / "M143947267L.cal.echo.crop.cub", True),
        Source(i3 / "lronac" / "nacl.img", True),
        Source(i3 / "lrowac2isis" / "wac0000a1c4_cropped.img", True),
        Source(
            i3 / "kaguyatc2isis" / "TC1S2B0_01_00811N526E0443_mini.lbl",
            False,
            (i3 / "kaguyatc2isis" / "TC1S2B0_01_00811N526E0443_mini.img",),
        ),
        Source(
            i3 / "tgoCassis" / "tgocassis2isis" / "MY36_015782_024_0_PAN_cropped.xml",
            False,
            (i3 / "tgoCassis" / "tgocassis2isis" / "MY36_015782_024_0_PAN_cropped.dat",),
        ),
    ]
    return [s for s in cands if s.label.is_file() and all(b.is_file() for b in s.beside)]


_END = re.compile(rb"^[ \t]*END[ \t]*\r?$", re.IGNORECASE | re.MULTILINE)


def split_label(src: Source) -> tuple[str, bytes]:
    """(label text, the bytes after it) of a product."""
    raw = src.label.read_bytes()
    if not src.attached:
        return raw.decode("latin-1"), b""
    m = _END.search(raw)
    cut = m.end() if m else min(len(raw), 65536)
    return raw[:cut].decode("latin-1"), raw[cut:]


_NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w.])")
_WEIRD = (
    "1e400",
    "-1e400",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "-1",
    "-99999999999",
    "0",
    "1e308",
    "abc",
    '""',
    "()",
)
_GROUP = re.compile(r"^(\s*)(Object|Group|OBJECT|GROUP)\s*=\s*(\^?[\w:]+)\s*$", re.MULTILINE)
_POINTERS = (
    '("../x.img", 1 <BYTES>)', '("/etc/passwd", 1)', '("", 1)', '("a/b.img", 1)', '"../x.img"',
    "1e400 <BYTES>", "NaN <BYTES>", "-5 <BYTES>", "-3", "1e400", '("x.img", NaN)', "(1, 2, 3)", "5 <KM>",
)  # fmt: skip


def _lines(text: str, rng: random.Random) -> str:
    ls = text.splitlines(keepends=True)
    if len(ls) < 3:
        return text
    i, j = rng.randrange(len(ls)), rng.randrange(len(ls))
    op = rng.choice(("dup", "del", "swap", "eq"))
    if op == "dup":
        ls.insert(i, ls[i])
    elif op == "del":
        del ls[i]
    elif op == "swap":
        ls[i], ls[j] = ls[j], ls[i]
    else:  # a line that starts with '=' (once hung the PVL parser)
        ls[i] = "=   " + ls[i].lstrip()
    return "".join(ls)


def _number(text: str, rng: random.Random) -> str:
    found = list(_NUMBER.finditer(text))
    if not found:
        return text
    m = rng.choice(found)
    return text[: m.start()] + rng.choice(_WEIRD) + text[m.end() :]


def _scalar_for_group(text: str, rng: random.Random) -> str:
    found = list(_GROUP.finditer(text))
    if not found:
        return text
    m = rng.choice(found)
    name = m.group(3)
    end = re.compile(
        rf"^\s*End_{m.group(2)}\b.*$|^\s*END_{m.group(2).upper()}\b.*$", re.MULTILINE | re.IGNORECASE
    )
    e = end.search(text, m.end())
    stop = e.end() if e else m.end()
    return (
        text[: m.start()] + f"{m.group(1)}{name.lstrip('^')} = {rng.choice(('5', 'NaN', 'x'))}" + text[stop:]
    )


def _pointer(text: str, rng: random.Random) -> str:
    m = re.search(r"^(\s*\^\w+\s*=\s*)(.+)$", text, re.MULTILINE)
    if m is None:
        return _number(text, rng)
    return text[: m.start(2)] + rng.choice(_POINTERS) + text[m.end(2) :]


def _bytes(text: str, rng: random.Random) -> str:
    b = bytearray(text.encode("latin-1"))
    for _ in range(rng.randint(1, 8)):
        if b:
            b[rng.randrange(len(b))] = rng.randrange(256)
    return b.decode("latin-1")


def _truncate(text: str, rng: random.Random) -> str:
    return text[: rng.randrange(max(1, len(text)))]


MUTATORS: dict[str, Callable[[str, random.Random], str]] = {
    "bytes": _bytes, "truncate": _truncate, "lines": _lines, "number": _number,
    "scalar-for-group": _scalar_for_group, "pointer": _pointer,
}  # fmt: skip


def mutant(case: int, srcs: list[Source]) -> tuple[Source, str, str]:
    """Case number -> (source, mutation names, mutated label text), deterministic."""
    rng = random.Random(case)
    src = srcs[case % len(srcs)]
    text, _ = split_label(src)
    names = []
    for _ in range(rng.choice((1, 1, 1, 2, 3))):
        name = rng.choice(sorted(MUTATORS))
        names.append(name)
        text = MUTATORS[name](text, rng)
    return src, "+".join(names), text


class _Hang(BaseException):
    pass


def _alarm(signum: int, frame: object) -> None:
    raise _Hang()


def run_case(case: int, srcs: list[Source], work: Path, limit_s: int = 30) -> tuple[str, str]:
    """Run one case; (outcome, detail)."""
    from hdabench.cli import main

    src, names, text = mutant(case, srcs)
    d = work / f"case{case}"
    d.mkdir(parents=True, exist_ok=True)
    _, rest = split_label(src)
    target = d / src.label.name
    target.write_bytes(text.encode("latin-1") + rest)
    for b in src.beside:
        shutil.copyfile(b, d / b.name)
    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(limit_s)
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(["info", str(target), "--json"])
    except _Hang:
        return "hang", f"case {case} ({src.label.name}, {names}): over {limit_s} s"
    except SystemExit as e:
        rc = int(e.code or 0)
    except BaseException as e:
        return "traceback", f"case {case} ({src.label.name}, {names}): {type(e).__name__}: {str(e)[:200]}"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
        shutil.rmtree(d, ignore_errors=True)
    dt = time.perf_counter() - t0
    what = f"case {case} ({src.label.name}, {names}, {dt:.1f} s)"
    if rc == 0:
        try:
            json.loads(out.getvalue(), parse_constant=_refuse)
        except ValueError as e:
            return "bad-json", f"{what}: {e}"
        return "ok", what
    lines = err.getvalue().strip().splitlines()
    if rc == 2 and len(lines) == 1 and len(lines[0]) <= MAX_ERROR:
        return "error", f"{what}: {lines[0][:200]}"
    if rc == 2:
        return "long-error", f"{what}: {len(lines)} lines, {len(err.getvalue())} characters"
    return "traceback", f"{what}: exit {rc}: {err.getvalue()[-300:]}"


def _refuse(token: str) -> None:
    raise ValueError(f"non-standard JSON constant {token}")
