"""``hdabench fetch`` against a real HTTP server on loopback (no test touches the internet)."""

from __future__ import annotations

import hashlib
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import ClassVar

import pytest

from hdabench.cli import main
from hdabench.loaders.fetch import fetch, load_recipe
from hdabench.util.errors import InputError

PAYLOAD = bytes(range(256)) * 4096  # 1 MiB


class _Handler(BaseHTTPRequestHandler):
    files: ClassVar[dict[str, bytes]] = {}
    ranges: ClassVar[list[str]] = []
    honour_range: ClassVar[bool] = True

    def do_GET(self):
        data = self.files.get(self.path)
        if data is None:
            self.send_error(404, "Not Found")
            return
        rng = self.headers.get("Range")
        self.ranges.append(rng or "")
        start = 0
        if rng and self.honour_range and rng.startswith("bytes="):
            start = int(rng[6:].split("-")[0])
            if start >= len(data):
                self.send_error(416, "Range Not Satisfiable")
                return
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
        else:
            self.send_response(200)
        body = data[start:]
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):  # keep test output quiet
        pass


@pytest.fixture
def server():
    _Handler.files = {"/data/product.img": PAYLOAD, "/data/other.bin": b"hello"}
    _Handler.ranges = []
    _Handler.honour_range = True
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


def _recipe(tmp_path: Path, base: str, sha: str | None = None, size: int | None = None) -> Path:
    r = tmp_path / "recipe.toml"
    digest = sha or hashlib.sha256(PAYLOAD).hexdigest()
    r.write_text(
        f'[[product]]\nurl = "{base}/data/product.img"\nsha256 = "{digest}"\n'
        f"size = {size if size is not None else len(PAYLOAD)}\n"
        f'[[product]]\nurl = "{base}/data/other.bin"\nsha256 = "{hashlib.sha256(b"hello").hexdigest()}"\n'
        'size = 5\nname = "renamed.bin"\n'
    )
    return r


def test_download_verify_and_skip(tmp_path, server):
    out = tmp_path / "out"
    logs: list[str] = []
    paths = fetch(_recipe(tmp_path, server), out, log=logs.append)
    assert paths[0].read_bytes() == PAYLOAD and paths[1].name == "renamed.bin"
    assert logs == ["product.img: downloaded", "renamed.bin: downloaded"]
    logs.clear()
    fetch(_recipe(tmp_path, server), out, log=logs.append)
    assert logs == ["product.img: present", "renamed.bin: present"]
    assert not list(out.glob("*.part"))


def test_resume_uses_range(tmp_path, server):
    out = tmp_path / "out"
    out.mkdir()
    (out / "product.img.part").write_bytes(PAYLOAD[:300_000])
    logs: list[str] = []
    fetch(_recipe(tmp_path, server), out, log=logs.append)
    assert logs[0] == "product.img: resumed" and "bytes=300000-" in _Handler.ranges
    assert (out / "product.img").read_bytes() == PAYLOAD


def test_server_ignoring_range_restarts(tmp_path, server):
    _Handler.honour_range = False
    out = tmp_path / "out"
    out.mkdir()
    (out / "product.img.part").write_bytes(b"garbage" * 100)
    fetch(_recipe(tmp_path, server), out, log=lambda m: None)
    assert (out / "product.img").read_bytes() == PAYLOAD


def test_bad_hash_size_404_and_recipe(tmp_path, server, capsys):
    out = tmp_path / "out"
    with pytest.raises(InputError, match="does not match"):
        fetch(_recipe(tmp_path, server, sha="0" * 64), out, log=lambda m: None)
    assert not (out / "product.img").exists() and not (out / "product.img.part").exists()
    with pytest.raises(InputError, match="the recipe says"):
        fetch(_recipe(tmp_path, server, size=len(PAYLOAD) + 10), out, log=lambda m: None)
    r = tmp_path / "r404.toml"
    r.write_text(f'[[product]]\nurl = "{server}/nope.img"\nsha256 = "{"a" * 64}"\nsize = 1\n')
    assert main(["fetch", str(r), "--out", str(out)]) == 2
    assert "HTTP 404" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('[[product]]\nurl = "ftp://x/y"\nsha256 = "zz"\nsize = 1\n')
    with pytest.raises(InputError, match="http"):
        load_recipe(bad)


def test_builtin_recipe_hashes_match_the_real_files():
    from conftest import REALDATA

    items = load_recipe("isis3-testdata")
    assert len(items) == 15 and all(
        i.url.startswith("https://raw.githubusercontent.com/DOI-USGS/ISIS3/") for i in items
    )
    root = REALDATA / "isis3"
    if not root.is_dir():
        pytest.skip(f"realdata not present at {REALDATA}")
    for it in items:
        rel = it.url.split("/isis/tests/data/", 1)[1]
        data = (root / rel).read_bytes()
        assert (len(data), hashlib.sha256(data).hexdigest()) == (it.size, it.sha256), rel


def test_builtin_recipe_fetched_from_a_mirror(server, tmp_path, capsys):
    from conftest import REALDATA

    root = REALDATA / "isis3"
    if not root.is_dir():
        pytest.skip(f"realdata not present at {REALDATA}")
    _Handler.files = {
        f"/mirror/{p.relative_to(root)}": p.read_bytes() for p in root.rglob("*") if p.is_file()
    }
    out = tmp_path / "isis3"
    assert (
        main(["fetch", "isis3-testdata", "--mirror", f"{server}/mirror/", "--out", str(out), "--quiet"]) == 0
    )
    assert len(list(out.iterdir())) == 15
    assert main(["info", str(out / "ldem_4_reduced.cub"), "--json"]) == 0
    assert '"kind": "dem"' in capsys.readouterr().out
    assert main(["list", "recipes"]) == 0 and "isis3-testdata" in capsys.readouterr().out
    assert main(["fetch", "isis3-testdat", "--out", str(out)]) == 2
    assert "did you mean 'isis3-testdata'" in capsys.readouterr().err


class _Endless(BaseHTTPRequestHandler):
    """A mirror that streams without Content-Length and never stops (bounded: 64 MiB)."""

    sent: ClassVar[list[int]] = []

    def do_GET(self):
        self.send_response(200)
        self.end_headers()
        n = 0
        try:
            while n < 64 << 20:
                self.wfile.write(PAYLOAD[:65536])
                n += 65536
        except (BrokenPipeError, ConnectionResetError):
            pass
        self.sent.append(n)

    def log_message(self, *args):
        pass


def test_a_stream_longer_than_the_recipe_says_stops_at_its_size(tmp_path):
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), _Endless)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        base = f"http://127.0.0.1:{httpd.server_address[1]}"
        r = tmp_path / "recipe.toml"
        r.write_text(f'[[product]]\nurl = "{base}/big.img"\nsha256 = "{"0" * 64}"\nsize = 300000\n')
        out = tmp_path / "out"
        with pytest.raises(InputError, match=r"more than the recipe's 300000 bytes"):
            fetch(r, out, log=lambda m: None)
        assert not (out / "big.img.part").exists() and not (out / "big.img").exists()
    finally:
        httpd.shutdown()
        httpd.server_close()


def test_a_name_with_a_directory_is_refused_as_such(tmp_path, server):
    r = tmp_path / "recipe.toml"
    r.write_text(
        f'[[product]]\nurl = "{server}/data/other.bin"\nsha256 = "{hashlib.sha256(b"hello").hexdigest()}"\n'
        'size = 5\nname = "../../evil.bin"\n'
    )
    with pytest.raises(InputError, match=r"must be a plain file name, without a directory"):
        load_recipe(r)
