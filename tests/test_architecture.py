"""The shape of the package (docs/architecture.md): wings that import only downwards, no
import circle (function-local and TYPE_CHECKING imports included), small files and
functions, and the light constants the CLI uses agreeing with the library's registries.

Read from the source with ``ast`` (nothing is imported), over the same folder mapping the
wheel is built from (setup.py), so a module the test cannot see cannot be in the wheel.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _mapped() -> dict[str, str]:
    """setup.py's MAPPED (installed namespace -> folder), read, not imported (it runs setup())."""
    for node in ast.parse((ROOT / "setup.py").read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", None) == "MAPPED":
            return dict(ast.literal_eval(node.value))
    raise AssertionError("setup.py has no MAPPED")


MAPPED = _mapped()
# floors, lowest first: a module may import its own wing and the wings on floors below
FLOORS: list[tuple[str, ...]] = [
    ("util",),
    ("model",),
    ("methods",),
    ("render",),
    ("io",),
    ("lidar",),
    ("truth",),
    ("synth",),
    ("exec",),
    ("metrics", "loaders", "baselines"),  # one floor; they never import each other
    ("datasets",),
    ("torchgeo",),  # the optional torchgeo adapter over datasets.tiles
    ("harness",),
    ("leaderboard",),
    ("cli",),
]
DEPRECATED = {
    "hdabench.atomic",
    "hdabench.cluster",
    "hdabench.colmap_text",
    "hdabench.crs",
    "hdabench.demo",
    "hdabench.errors",
    "hdabench.evaluate",
    "hdabench.fitting",
    "hdabench.fixedmath",
    "hdabench.interrupts",
    "hdabench.landers",
    "hdabench.leaderboard.render",
    "hdabench.lidar_cast",
    "hdabench.loaders.ingest_tiles",
    "hdabench.loaders.tiling",
    "hdabench.memory",
    "hdabench.method",
    "hdabench.paths",
    "hdabench.procs",
    "hdabench.registry",
    "hdabench.scene",
    "hdabench.scene_io",
    "hdabench.show",
    "hdabench.sites",
    "hdabench.suites",
    "hdabench.sweep",
    "hdabench.tiles",
    "hdabench.tomlfile",
    "hdabench.verify",
    "hdabench.workpool",
}
MAX_LINES = 400
MAX_FUNCTION_LINES = 80
NUMBA = ("njit", "jit", "vectorize", "guvectorize", "stencil")


def _modules() -> dict[str, Path]:
    out = {}
    for ns, folder in MAPPED.items():
        for p in (ROOT / folder).rglob("*.py"):
            parts = list(p.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([ns, *parts])] = p
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Our modules that ``name`` imports anywhere in its file (top, function, TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = name.split(".") if is_pkg else name.split(".")[:-1]
                pkg = pkg[: len(pkg) - node.level + 1]
                base = ".".join(pkg + ([base] if base else []))
            subs = [f"{base}.{a.name}" for a in node.names]
            targets = [s for s in subs if s in MODULES] or [base]
        for t in targets:
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t and t != name and t != "hdabench":  # the root holds only __version__
                found.add(t)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _wing(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and module not in DEPRECATED else None


def _floor(wing: str) -> int | None:
    return next((i for i, ws in enumerate(FLOORS) if wing in ws), None)


def test_every_module_is_in_a_wing() -> None:
    loose = [m for m in MODULES if m != "hdabench" and m not in DEPRECATED and m != "hdabench.__main__"
             and _floor(_wing(m) or "") is None]  # fmt: skip
    assert not loose, f"modules outside every wing of docs/architecture.md: {loose}"


def test_no_import_circle() -> None:
    """Tarjan's strongly connected components of the import graph: every one a single module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in GRAPH:
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


def test_wings_import_only_downwards() -> None:
    up = []
    for m, targets in GRAPH.items():
        wm = _wing(m)
        if wm is None or _floor(wm) is None:
            continue
        for t in targets:
            wt = _wing(t)
            if wt is None or wt == wm:
                continue
            fm, ft = _floor(wm), _floor(wt)
            if ft is None or fm is None or ft >= fm:
                up.append(f"{m} -> {t}")
    assert not up, "imports that run sideways or up a floor:\n" + "\n".join(sorted(up))


def test_nothing_imports_a_deprecated_alias() -> None:
    users = [f"{m} -> {t}" for m, ts in GRAPH.items() for t in ts if t in DEPRECATED]
    assert not users, users


def test_files_stay_small() -> None:
    big = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not big, f"files over {MAX_LINES} lines: {big}"


def _is_numba(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    for d in fn.decorator_list:
        target = d.func if isinstance(d, ast.Call) else d
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in NUMBA:
            return True
    return False


def test_functions_stay_short() -> None:
    long = []
    for m, p in MODULES.items():
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and not _is_numba(node):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{m}.{node.name}: {n} lines")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_the_cli_constants_are_the_librarys() -> None:
    from hdabench.datasets.suite_ref import SPLITS
    from hdabench.datasets.tiles import FORMATS, LAYERS
    from hdabench.harness.tracks import TRACKS
    from hdabench.model.crs import BODIES
    from hdabench.truth.compute import DEFINITIONS
    from hdabench.util import constants

    assert tuple(BODIES) == constants.BODY_NAMES
    assert tuple(TRACKS) == constants.TRACK_NAMES
    assert DEFINITIONS == constants.TRUTH_DEFINITIONS
    assert (
        SPLITS == constants.SPLITS and LAYERS == constants.TILE_LAYERS and FORMATS == constants.TILE_FORMATS
    )


@pytest.mark.parametrize(
    ("old", "new", "names"),
    [
        ("hdabench.scene", "hdabench.model.scene", ("Scene", "SceneInput", "TruthLayers", "Sun")),
        ("hdabench.method", "hdabench.methods.contract", ("Detection", "Site", "validate_detection")),
        ("hdabench.sites", "hdabench.methods.sites", ("region_centre_sites", "best_score_sites")),
        ("hdabench.tiles", "hdabench.datasets.tiles", ("TileDataset", "write_tiles")),
    ],
)
def test_the_0_1_names_still_import_with_a_deprecation_warning(
    old: str, new: str, names: tuple[str, ...]
) -> None:
    import importlib

    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        alias = importlib.import_module(old)
    target = importlib.import_module(new)
    for n in names:
        assert getattr(alias, n) is getattr(target, n)


def test_type_ignore_only_where_numba_needs_it() -> None:
    """mypy runs with ``disallow_untyped_defs`` and ``warn_unused_ignores``; the only
    exemptions are numba kernels (typed by their signatures at compile time) and numba's own
    untyped module attributes."""
    loose = []
    for m, p in MODULES.items():
        text = p.read_text(encoding="utf-8")
        kernels = {
            node.lineno
            for node in ast.walk(ast.parse(text))
            if isinstance(node, ast.FunctionDef) and _is_numba(node)
        }
        for i, line in enumerate(text.splitlines(), start=1):
            if "type: ignore" in line and i not in kernels and "numba." not in line:
                loose.append(f"{m}:{i}: {line.strip()}")
    assert not loose, loose


def test_every_dotted_name_in_docs_and_docstrings_exists() -> None:
    """``hdabench.x.y`` in a docstring, a comment or a page of docs/ names a module or an
    attribute that exists (names outlive the modules they named when code moves)."""
    import importlib
    import importlib.util
    import re
    import warnings

    pattern = re.compile(r"(?<![\w/.])hdabench(?:\.[A-Za-z_][A-Za-z0-9_]*)+")
    texts = [*MODULES.values(), ROOT / "README.md", ROOT / "setup.sh", ROOT / "pyproject.toml"]
    for folder, glob in (("docs", "*.md"), ("benchmarks", "*.py"), ("tests", "*.sh")):
        texts += sorted((ROOT / folder).glob(glob))

    def exists(name: str) -> bool:
        parts = name.split(".")
        for i in range(len(parts), 0, -1):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", DeprecationWarning)
                    obj: object = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                try:
                    spec = importlib.util.find_spec(".".join(parts[:i])) if i > 1 else None
                except (ImportError, AttributeError):  # a parent that is a module, not a package
                    spec = None
                if spec is None or spec.origin is None:  # not a module of ours at all
                    continue
                # ours, but needs an optional extra (hdabench.torchgeo): read its top-level names
                tree = ast.parse(Path(spec.origin).read_text(encoding="utf-8"))
                names = {t.name for t in tree.body if isinstance(t, ast.FunctionDef | ast.ClassDef)}
                names |= {
                    x.id
                    for t in tree.body
                    if isinstance(t, ast.Assign)
                    for x in t.targets
                    if isinstance(x, ast.Name)
                }
                return len(parts) - i == 0 or (len(parts) - i == 1 and parts[-1] in names)
            for attr in parts[i:]:
                if not hasattr(obj, attr):
                    return False
                obj = getattr(obj, attr)
            return True
        return False

    found = {(name, p) for p in texts for name in pattern.findall(p.read_text(encoding="utf-8"))}
    missing = sorted(
        f"{n} ({p.relative_to(ROOT)})" for n, p in found if n != "hdabench.__main__" and not exists(n)
    )
    assert not missing, missing
