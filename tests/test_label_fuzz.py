"""Hostile labels (issue 13): every malformed label gives one line naming the file and the
keyword, never a traceback or a hang; a few hundred fuzzed mutants of the real labels."""

from __future__ import annotations

import collections
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REALDATA
from label_fuzz import Source, run_case, sources, split_label

from hdabench.cli import main

pytestmark = pytest.mark.skipif(
    not REALDATA.is_dir(), reason="../shared/realdata is not present in this clone"
)

LOLA = Source(REALDATA / "isis3" / "isis2pds" / "ldem_4_reduced.cub", True)
NAC = Source(REALDATA / "isis3" / "lronac" / "nacl.img", True)
KAGUYA = REALDATA / "isis3" / "kaguyatc2isis" / "TC1S2B0_01_00811N526E0443_mini.lbl"


def _mutated(src: Source, tmp: Path, pattern: str, repl: str) -> Path:
    text, rest = split_label(src)
    new = re.sub(pattern, repl, text, count=1, flags=re.MULTILINE)
    assert new != text, pattern
    out = tmp / src.label.name
    out.write_bytes(new.encode("latin-1") + rest)
    return out


def _info(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    t0 = time.perf_counter()
    rc = main(["info", str(path), "--json"])
    assert time.perf_counter() - t0 < 10
    return rc, capsys.readouterr().err.strip()


ISIS_CASES = [
    (r"^(\s*)Lines(\s*)=", r"\1=   Lines\2=", "starts with '='"),  # once hung pvl for 10+ minutes
    (r"^  Group = Instrument$|^  Group = Archive$", "  Archive = 5\n  Group = Junk", "Archive is 5"),
    (r"^  Object = Core$", "  Core = 5\n  Object = Junk", "Core is 5"),
    (r"CenterLongitude(\s*)= [\d.]+", r"CenterLongitude\1= NaN", "CenterLongitude = nan"),
    (r"CenterLongitude(\s*)= [\d.]+", r"CenterLongitude\1= inf", "CenterLongitude = inf"),
    (r"PixelResolution(\s*)= [\d.]+", r"PixelResolution\1= NaN", "PixelResolution = nan"),
    (r"Multiplier(\s*)= [\d.]+", r"Multiplier\1= inf", "Multiplier = inf"),
]


@pytest.mark.parametrize(("pattern", "repl", "says"), ISIS_CASES)
def test_hostile_isis3_labels_are_one_line(
    tmp_path: Path, capsys, pattern: str, repl: str, says: str
) -> None:  # type: ignore[no-untyped-def]
    rc, err = _info(_mutated(LOLA, tmp_path, pattern, repl), capsys)
    assert rc == 2 and len(err.splitlines()) == 1 and says in err and LOLA.label.name in err, err


POINTERS = [
    ('("../x.img", 1 <BYTES>)', "plain file name"),
    ('("/etc/passwd", 1)', "plain file name"),
    ('("", 1)', "plain file name"),
    ('("a/b.img", 1)', "plain file name"),
    ("1e400 <BYTES>", "whole number >= 1"),
    ("NaN <BYTES>", "whole number >= 1"),
    ("-5 <BYTES>", "whole number >= 1"),
    ("0", "whole number >= 1"),
]


@pytest.mark.parametrize(("value", "says"), POINTERS)
def test_pointer_tricks_are_refused(tmp_path: Path, capsys, value: str, says: str) -> None:  # type: ignore[no-untyped-def]
    path = _mutated(NAC, tmp_path, r"^(\^IMAGE\s*=\s*).+$", rf"\g<1>{value}")
    rc, err = _info(path, capsys)
    assert rc == 2 and len(err.splitlines()) == 1 and says in err and "^IMAGE" in err, err


@pytest.mark.parametrize("group", ["IMAGE", "IMAGE_MAP_PROJECTION", "COMPRESSED_FILE"])
def test_a_scalar_for_a_pds3_object_is_refused(tmp_path: Path, capsys, group: str) -> None:  # type: ignore[no-untyped-def]
    text = KAGUYA.read_text(encoding="latin-1")
    m = re.search(rf"^(\s*)OBJECT\s*=\s*{group}\s*$.*?^\s*END_OBJECT(\s*=\s*{group})?\s*$", text, re.M | re.S)
    if m is not None:  # the object, replaced by a scalar
        text = text[: m.start()] + f"{m.group(1)}{group} = 7" + text[m.end() :]
    else:  # a scalar where the label would hold the object
        text = re.sub(r"^END\s*$", f"{group} = 7\nEND", text, count=1, flags=re.M)
    (tmp_path / KAGUYA.name).write_text(text, "latin-1")
    img = KAGUYA.with_suffix(".img")
    (tmp_path / img.name).write_bytes(img.read_bytes())
    rc, err = _info(tmp_path / KAGUYA.name, capsys)
    assert rc == 2 and f"{group} is 7" in err and len(err.splitlines()) == 1, err


def test_info_to_a_closed_pipe_ends_quietly() -> None:
    r = subprocess.run(
        f"{sys.executable} -m hdabench info {LOLA.label} | head -c 10 > /dev/null",
        shell=True, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.stderr == "", r.stderr


def test_a_few_hundred_fuzzed_labels_give_no_traceback_or_hang(tmp_path: Path) -> None:
    srcs = sources(REALDATA)
    counts: collections.Counter[str] = collections.Counter()
    bad = []
    for case in range(200):
        outcome, detail = run_case(case, srcs, tmp_path, limit_s=30)
        counts[outcome] += 1
        if outcome not in ("ok", "error"):
            bad.append(detail)
    assert not bad, (counts, bad[:10])
    assert counts["ok"] > 20 and counts["error"] > 100, counts  # the fuzzer reaches both outcomes
