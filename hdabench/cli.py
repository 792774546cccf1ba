"""The ``hdabench`` command line. ``main(argv)`` returns the exit code (tests call it).

Errors a user can cause print one line, ``hdabench: error: ...``, and exit with 2.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hdabench import __version__, interrupts
from hdabench.errors import HdabenchError, InputError


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` for options that have a default value (not for None or flags)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        d = action.default  # identity: 0 and 0.0 are defaults worth showing, False is a flag
        if d is None or d is False or d is argparse.SUPPRESS or (isinstance(d, list) and not d):
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """Errors raise InputError (one line, exit 2); help shows every option's default."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Help)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        raise InputError(message)


class _Progress:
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


class _BboxAction(argparse.Action):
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


BODY_NAMES = ("moon", "mars", "earth")  # hdabench.crs.BODIES, kept here for a light start-up
BODY_HELP = (
    "the body the product is on (default: from its CRS's ellipsoid or IAU code, else its label, "
    "else moon); a product that says another body is refused"
)


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="hdabench", description="Benchmark for planetary landing hazard detection and avoidance."
    )
    p.add_argument("--version", action="version", version=f"hdabench {__version__}")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    quiet = _Parser(add_help=False)
    quiet.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS, help="no progress output")

    t = sub.add_parser(
        "truth", parents=[quiet], help="hazard truth (slope, roughness, safe, valid) from a DEM"
    )
    t.add_argument("dem", help="DEM raster (any format rasterio reads), heights in metres")
    t.add_argument("--lander", required=True, help="lander profile name, or a .toml file with one profile")
    t.add_argument("--landers", help="TOML file of extra lander profiles")
    t.add_argument(
        "--definition",
        choices=("pads", "pads-v2", "plane"),
        default="pads-v2",
        help="truth definition (pads = pads-v1, kept for suites built with it; docs/truth.md)",
    )
    t.add_argument("--gsd", type=float, help="pixel size in metres (required for degree or missing CRS)")
    t.add_argument("--shadow", help="0/1 shadow raster on the DEM grid")
    t.add_argument("--step", type=float, default=10.0, help="orientation step for pads (deg)")
    t.add_argument("--tile", type=int, default=1024, help="tile size for windowed processing (px)")
    t.add_argument(
        "--bbox", nargs="+", action=_BboxAction, metavar="W S E N",
        help="only this longitude/latitude box of the DEM (deg, east longitudes in -180..180 or "
        "0..360; four numbers, or --bbox=W,S,E,N)",
    )  # fmt: skip
    t.add_argument("--body", choices=BODY_NAMES, help=BODY_HELP)
    t.add_argument("--out", required=True, help="output GeoTIFF")

    b = sub.add_parser("build", parents=[quiet], help="build a suite of scenes into the data dir")
    b.add_argument("suite", nargs="?", default="synth-moon-v1", help="suite name (hdabench list suites)")
    b.add_argument("--out", help="suite folder (default: $HDABENCH_DATA/suites/SUITE)")
    b.add_argument("--workers", type=int, default=0, help="parallel processes (0: all CPUs)")
    b.add_argument("--seed", type=int, help="draw a different, equally valid suite")
    b.add_argument(
        "--frames", type=int, help="descent frames per scene of a sequence suite (2-50; default 20)"
    )
    b.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT",
        help="build the scenes on this Dask cluster (its workers must see --out / the data dir)",
    )  # fmt: skip

    e = sub.add_parser("eval", parents=[quiet], help="evaluate a method on a suite")
    e.add_argument("method", help="registered name, entry point, module:attr, or file.py[:attr]")
    e.add_argument("--suite", default="synth-moon-v1", help="suite name (data dir) or suite folder")
    e.add_argument("--split", default="test", choices=("train", "val", "test", "all"), help="scenes to run")
    e.add_argument(
        "--track",
        default="2d",
        help="inputs the method may use: the nadir image (2d), or also the descent frames with navigation "
        "poses (sequence; needs a sequence suite such as synth-moon-descent-v1), or also a lidar DEM (lidar)",
    )
    e.add_argument(
        "--lidar",
        default="alhat-flash-lidar",
        help="lidar profile of the lidar track (default: alhat-flash-lidar)",
    )
    e.add_argument(
        "--workers",
        type=int,
        default=1,
        help="parallel method processes (0: all CPUs; capped at CPUs and scenes)",
    )
    e.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run the method on this Dask distributed cluster instead of local processes",
    )
    e.add_argument(
        "--timeout",
        type=float,
        default=300.0,
        metavar="SECONDS",
        help="a scene whose method runs longer fails with reason 'timeout' (default 300; 0: no limit)",
    )
    e.add_argument("--out", default="results", help="results root")
    e.add_argument("--run", default="default", help="run name; re-running the same name resumes")
    e.add_argument("--limit", type=int, help="only the first N scenes (marks the run partial)")
    e.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="method parameter")
    e.add_argument(
        "--retry-failed", action="store_true", help="when resuming, run the scenes that failed again"
    )
    e.add_argument(
        "--model",
        metavar="PATH",
        help="for a method that is fitted (learned): reuse the fitted model of another run (its folder "
        "or model.pkl) of the same method, parameters and suite instead of fitting again",
    )

    sw = sub.add_parser("sweep", parents=[quiet], help="evaluate a method while one factor varies")
    sw.add_argument("method", help="registered name, entry point, module:attr, or file.py[:attr]")
    sw.add_argument("--suite", default="synth-moon-v1", help="a synthetic suite (name or folder)")
    sw.add_argument("--split", default="test", choices=("train", "val", "test"), help="scenes to vary")
    sw.add_argument(
        "--over", required=True, metavar="FACTOR=V1,V2,...",
        help="the factor and its values: sun_elevation (deg), noise (camera read noise, electrons) "
        "or gsd (image pixel size, m)",
    )  # fmt: skip
    sw.add_argument("--workers", type=int, default=1, help="parallel processes (0: all CPUs)")
    sw.add_argument("--out", default="results", help="results root")
    sw.add_argument("--run", default="default", help="run name of each variant's evaluation")
    sw.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="method parameter")
    sw.add_argument("--timeout", type=float, default=300.0, metavar="SECONDS", help="per-scene time limit")
    sw.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="build and evaluate the variants on a Dask cluster"
    )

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

    sh = sub.add_parser("show", parents=[quiet], help="figure of one scene")
    sh.add_argument("scene", help="scene folder, scene id in a built suite, or an image raster")
    sh.add_argument("--out", required=True, help="PNG file")
    sh.add_argument("--method", help="draw this method's answer (with --stages: its stage figure)")
    sh.add_argument("--stages", action="store_true", help="the method's intermediate stages")
    sh.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="method parameter")
    sh.add_argument("--gsd", type=float, help="pixel size (m) for an image raster without a metric CRS")
    sh.add_argument("--lander", default="nova-c", help="lander for an image raster")

    ig = sub.add_parser("ingest", parents=[quiet], help="real DEM products -> a suite of tiled scenes")
    ig.add_argument("products", nargs="+", help="DEM products (PDS3, PDS4, ISIS3, GeoTIFF, ...)")
    ig.add_argument("--image", help="ortho image to resample onto the DEM grid (else rendered from the DEM)")
    ig.add_argument(
        "--image-band", default=None, metavar="N|luminance",
        help="band of a multi-band --image to use (1-based), or 'luminance' (Rec. 709 weights of R, G, B); "
        "an alpha band is no-data; default: the only band, or luminance of an RGB(A) image",
    )  # fmt: skip
    ig.add_argument("--gsd", type=float, help="DEM pixel size (m) when the product has no metric CRS")
    ig.add_argument("--body", choices=BODY_NAMES, help=BODY_HELP)
    ig.add_argument("--target-gsd", type=float, help="resample tiles to this pixel size (m)")
    ig.add_argument(
        "--augment", metavar="CLASS",
        help="add the sub-resolution craters and rocks of a synthetic terrain class (e.g. rocky-mare) "
        "as labels; needs --target-gsd finer than the DEM",
    )  # fmt: skip
    ig.add_argument("--seed", type=int, default=0, help="seed of the augmentation")
    ig.add_argument(
        "--definition", choices=("pads", "pads-v2", "plane"), default="pads-v2", help="truth definition"
    )
    ig.add_argument(
        "--bbox", nargs="+", action=_BboxAction, metavar="W S E N",
        help="only this longitude/latitude box of each product (deg, east longitudes in -180..180 or "
        "0..360; four numbers, or --bbox=W,S,E,N)",
    )  # fmt: skip
    ig.add_argument("--tile", type=int, default=1024, help="tile size (px)")
    ig.add_argument("--overlap", type=int, default=0, help="pixels shared by neighbouring tiles")
    ig.add_argument("--lander", default="nova-c", help="lander profile name, or a .toml file with one")
    ig.add_argument(
        "--sun-elevation", type=float,
        help="sun elevation (deg); default: the labels' incidence, else 10 (printed when used)",
    )  # fmt: skip
    ig.add_argument(
        "--sun-azimuth", type=float,
        help="sun azimuth (deg clockwise from north); default: the labels', else 270 (printed)",
    )  # fmt: skip
    ig.add_argument("--name", help="suite name (default: ingest-<first product>)")
    ig.add_argument(
        "--splits", metavar="TRAIN,VAL,TEST",
        help="split the scenes by these fractions (e.g. 0.5,0.25,0.25); default: all in test",
    )  # fmt: skip
    ig.add_argument("--split-seed", type=int, default=0, help="seed of the split permutation")
    ig.add_argument(
        "--frames", metavar="DIR",
        help="descent frames (8/16-bit single-band PNG or TIFF, named as in images.txt): sequence track",
    )  # fmt: skip
    ig.add_argument(
        "--poses", metavar="DIR",
        help="COLMAP text model of the frames (cameras.txt, images.txt; poses in the DEM CRS; flight order)",
    )  # fmt: skip
    ig.add_argument("--out", required=True, help="suite folder")
    ig.add_argument(
        "--workers", type=int, default=1,
        help="parallel processes making the tiles' scenes (0: all CPUs; default 1: one tile in memory)",
    )  # fmt: skip
    ig.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT",
        help="make the tiles' scenes on this Dask cluster (its workers must see the products and --out)",
    )  # fmt: skip

    tl = sub.add_parser("tiles", parents=[quiet], help="labelled training tiles of a suite")
    tl.add_argument("suite", help="suite name or folder (built or ingested)")
    tl.add_argument(
        "--split", default="all", choices=("train", "val", "test", "all"), help="split (default: all)"
    )
    tl.add_argument("--size", type=int, default=256, help="tile size (px; default: 256)")
    tl.add_argument("--stride", type=int, default=256, help="tile step (px; default: 256)")
    tl.add_argument(
        "--format", default="geotiff", choices=("geotiff", "npz"), help="tile files (default: geotiff)"
    )
    tl.add_argument(
        "--layers",
        help="comma-separated layers (default: image,safe,valid,slope_deg,roughness_m,shadow,hazard)",
    )
    tl.add_argument("--workers", type=int, default=0, help="parallel processes (0: all CPUs)")
    tl.add_argument("--out", required=True, help="output folder")

    ve = sub.add_parser(
        "verify", parents=[quiet],
        help="check a suite: suite.json, every scene.json and every layer against their sha256",
    )  # fmt: skip
    ve.add_argument("suite", help="suite name or folder (built, ingested or a sweep variant)")

    fe = sub.add_parser("fetch", parents=[quiet], help="download the products a recipe lists (resumable)")
    fe.add_argument("recipe", help="TOML recipe ([[product]] url, sha256, size, name) or a built-in name")
    fe.add_argument("--mirror", help="base URL replacing the recipe's base_url")
    fe.add_argument("--out", default=".", help="folder for the products")

    inf = sub.add_parser("info", parents=[quiet], help="what hdabench makes of a planetary product")
    inf.add_argument("product", help="PDS3 (.IMG/.LBL), PDS4 (.xml), ISIS3 (.cub), GeoTIFF, JP2 ...")
    inf.add_argument("--json", action="store_true", help="one JSON object")

    ls = sub.add_parser(
        "list", parents=[quiet], help="list known landers, suites, methods, recipes, terrains, lidars"
    )
    ls.add_argument("what", choices=("landers", "suites", "methods", "recipes", "terrains", "lidars"))
    ls.add_argument("--landers", help="TOML file of extra lander profiles")

    d = sub.add_parser(
        "demo", parents=[quiet], help="generate an example DEM and compute its truth with both definitions"
    )
    d.add_argument("--out", default="out/demo", help="output folder")
    d.add_argument("--lander", default="nova-c", help="lander profile")
    d.add_argument("--size", type=int, default=1024, help="DEM size (px)")
    d.add_argument("--seed", type=int, default=0, help="terrain seed")
    return p


def _cmd_truth(args: argparse.Namespace) -> int:
    from hdabench.landers import get_lander
    from hdabench.loaders.truth_file import truth_file

    lander = get_lander(args.lander, args.landers)
    if not Path(args.dem).exists():
        raise InputError(f"{args.dem}: no such file")
    progress = _Progress(args.quiet, "tile", "truth", only_tty=True)
    t0 = time.perf_counter()
    try:
        s = truth_file(
            args.dem, args.out, lander, args.definition, args.gsd, args.shadow, args.step, args.tile,
            progress, bbox=tuple(args.bbox) if args.bbox else None, body=args.body,
        )  # fmt: skip
    finally:
        progress.close()
    if not args.quiet:
        frac = s.n_safe / max(s.n_valid, 1)
        print(
            f"{s.out}: {s.shape[0]}x{s.shape[1]} px at {s.gsd_m:g} m/px, lander {lander.name}, "
            f"{args.definition}: {s.n_valid} valid centres, {frac:.1%} of them safe "
            f"({time.perf_counter() - t0:.2f} s)"
        )
    return 0


def _cmd_tiles(args: argparse.Namespace) -> int:
    from hdabench.tiles import LAYERS, write_tiles

    progress = _Progress(args.quiet, "scene", f"tiles {args.suite}")
    layers = tuple(v.strip() for v in args.layers.split(",") if v.strip()) if args.layers else LAYERS
    try:
        rep = write_tiles(
            args.suite,
            args.out,
            args.split,
            args.size,
            args.stride,
            args.format,
            layers,
            args.workers,
            progress,
        )
    finally:
        progress.close()
    if not args.quiet:
        print(
            f"{rep.folder}: {rep.n_tiles} tiles from {rep.n_scenes} scenes ({rep.reused} scenes already done)"
        )
    return 0


def _cmd_build(args: argparse.Namespace) -> int:
    from hdabench.suites import build_suite

    progress = _Progress(args.quiet, "scene", f"build {args.suite}")

    t0 = time.perf_counter()
    try:
        folder = build_suite(
            args.suite,
            args.out,
            args.workers,
            args.seed,
            log=progress.log,
            progress=progress,
            frames=args.frames,
            scheduler=args.scheduler,
        )
    finally:
        progress.close()
    if not args.quiet:
        print(f"{args.suite}: {folder} ({time.perf_counter() - t0:.0f} s)")
    return 0


def _parse_params(items: list[str]) -> dict[str, object]:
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


def _cmd_eval(args: argparse.Namespace) -> int:
    from hdabench.evaluate import evaluate, format_summary

    progress = _Progress(args.quiet, "scene", f"eval {args.method}")

    try:
        res = evaluate(
            args.method,
            args.suite,
            args.split,
            args.workers,
            args.out,
            args.run,
            args.limit,
            _parse_params(args.param),
            args.track,
            log=progress.log,
            progress=progress,
            retry_failed=args.retry_failed,
            lidar=args.lidar,
            model=args.model,
            timeout_s=args.timeout,
            scheduler=args.scheduler,
        )
    finally:
        progress.close()
    if not args.quiet:
        print(format_summary(res.summary))
        print(f"results: {res.folder}")
    if res.all_failed:
        raise HdabenchError(
            f"every scene failed ({len(res.table)}), the first with {res.first_failure()}; "
            "after fixing the method, rerun with --retry-failed"
        )
    return 0


def _cmd_ingest(args: argparse.Namespace) -> int:
    from hdabench.loaders.ingest import ingest

    ingest(
        args.products,
        args.out,
        args.image,
        args.gsd,
        args.tile,
        args.overlap,
        args.lander,
        definition=args.definition,
        sun_elevation_deg=args.sun_elevation,
        sun_azimuth_deg=args.sun_azimuth,
        target_gsd_m=args.target_gsd,
        augment=args.augment,
        seed=args.seed,
        bbox=tuple(args.bbox) if args.bbox else None,
        log=(lambda m: None) if args.quiet else print,
        name=args.name,
        splits=_parse_splits(args.splits),
        split_seed=args.split_seed,
        frames_dir=args.frames,
        poses_dir=args.poses,
        workers=args.workers,
        scheduler=args.scheduler,
        body=args.body,
        image_band=args.image_band,
    )
    return 0


def _parse_splits(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    try:
        parts = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--splits {text!r}: expected three numbers TRAIN,VAL,TEST") from None
    if len(parts) != 3:
        raise InputError(f"--splits {text!r}: expected three numbers TRAIN,VAL,TEST")
    return (parts[0], parts[1], parts[2])


def _cmd_fetch(args: argparse.Namespace) -> int:
    from hdabench.loaders.fetch import fetch

    fetch(args.recipe, args.out, log=(lambda m: None) if args.quiet else print, mirror=args.mirror)
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from hdabench.loaders.product import format_info, inspect

    info = inspect(args.product)
    print(info.to_json() if args.json else format_info(info))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from hdabench.sweep import sweep

    log = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    res = sweep(
        args.method, args.suite, args.split, args.over, args.out, args.run, args.workers,
        _parse_params(args.param), log, args.timeout, args.scheduler,
    )  # fmt: skip
    if not args.quiet:
        print((res.folder / "sweep.md").read_text(encoding="utf-8"), end="")
        print(f"sweep: {res.folder}")
    return 0


def _cmd_leaderboard(args: argparse.Namespace) -> int:
    from hdabench.atomic import write_text_atomic
    from hdabench.leaderboard.render import collect, render

    text = render(collect(args.results), args.format, args.out, args.gallery)
    if args.out:
        write_text_atomic(args.out, text)
    else:
        print(text, end="")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from hdabench.scene_io import read_scene
    from hdabench.show import show_scene
    from hdabench.suites import find_scene

    if args.method is None:
        if args.stages:
            raise InputError("--stages needs --method")
        out = show_scene(read_scene(find_scene(args.scene)), args.out)
    else:
        from hdabench.registry import load_method

        loaded = load_method(args.method, _parse_params(args.param))
        method = loaded.method
        if not args.stages:
            from hdabench.method import MethodOutputError, validate_detection
            from hdabench.scene_io import read_scene
            from hdabench.show import show_detection

            scene = read_scene(find_scene(args.scene))
            try:
                det = validate_detection(method(scene if loaded.needs_truth else scene.input), scene.shape)
            except MethodOutputError as err:
                raise InputError(f"method {args.method!r} on {scene.id}: {err}") from None
            out = show_detection(scene, det.safety, det.sites, loaded.name, args.out)
            if not args.quiet:
                print(out)
            return 0
        if not hasattr(method, "draw_stages"):
            raise InputError(f"method {args.method!r} has no stage figure (draw_stages)")
        path = Path(args.scene)
        if path.is_file():
            from hdabench.loaders.dem import read_image

            image, gsd = read_image(path, args.gsd)
            title, lander = path.name, args.lander
            out = method.draw_stages(image, gsd, lander, title, args.out)
        else:
            scene = read_scene(find_scene(args.scene))
            si = scene.input
            import inspect

            if (
                "scene" in inspect.signature(method.draw_stages).parameters
            ):  # figures of the frames, truth beside
                out = method.draw_stages(
                    si.image, si.gsd_m, si.lander, si.id, args.out, scene=si, truth=scene.truth
                )
            else:
                out = method.draw_stages(si.image, si.gsd_m, si.lander, si.id, args.out)
    if not args.quiet:
        for p in out if isinstance(out, list | tuple) else [out]:
            print(p)
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from hdabench.landers import builtin_profiles, load_profiles

    if args.what == "methods":
        from hdabench.registry import registered

        for name, target in sorted(registered().items()):
            print(f"{name:<12} {target}")
        return 0
    if args.what == "terrains":
        from hdabench.suites import TERRAIN_CLASSES

        print(f"{'name':<18} {'body':<5} {'rock_k':>6} {'crater_age_gyr':>14} {'eq_fraction':>11}")
        for tc in TERRAIN_CLASSES:
            c = tc.craters
            print(f"{tc.name:<18} {c.body:<5} {tc.rock_k:>6g} {c.age_gyr:>14g} {c.equilibrium_fraction:>11g}")
        return 0
    if args.what == "recipes":
        from hdabench.loaders.fetch import builtin_recipes, load_recipe

        for name, path in builtin_recipes().items():
            items = load_recipe(path)
            print(f"{name:<16} {len(items)} products, {sum(i.size for i in items) / 1e6:.1f} MB")
        return 0
    if args.what == "lidars":
        from hdabench.lidar import lidar_profiles

        print(f"{'name':<24} {'model':<11} {'range_m':>7} {'off_nadir':>9} {'sigma_m':>7} {'post_m':>6}")
        for lp in lidar_profiles().values():
            print(f"{lp.name:<24} {lp.model:<11} {lp.altitude_m:>7g} {lp.off_nadir_deg:>9g} "
                  f"{lp.range_sigma_m:>7g} {lp.post_spacing_m:>6g}")  # fmt: skip
        return 0
    if args.what == "suites":
        from hdabench.suites import SUITES

        for d in SUITES.values():
            print(f"{d.name:<16} {d.description}")
        return 0

    profiles = builtin_profiles()
    if args.landers:
        profiles.update(load_profiles(args.landers))
    print(
        f"{'name':<12} {'footprint_m':>11} {'pads':>4} {'pad_m':>6} {'slope_deg':>9} {'rough_m':>7} "
        f"{'sigma_m':>7} {'shadow':>6}  description"
    )
    for p in profiles.values():
        print(
            f"{p.name:<12} {p.footprint_diameter_m:>11g} {p.n_pads:>4} {p.pad_diameter_m:>6g} "
            f"{p.max_slope_deg:>9g} {p.max_roughness_m:>7g} {p.dispersion_sigma_m:>7g} "
            f"{'hazard' if p.shadow_is_hazard else '-':>6}  {p.description}"
        )
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from hdabench.demo import write_demo

    return write_demo(Path(args.out), args.lander, args.size, args.seed, quiet=args.quiet)


def _cmd_verify(args: argparse.Namespace) -> int:
    import json

    from hdabench.evaluate import _no_suite
    from hdabench.paths import suite_dir
    from hdabench.verify import verify_suite

    p = Path(args.suite)
    folder = p if (p / "suite.json").exists() else suite_dir(args.suite)
    if not (folder / "suite.json").is_file():
        raise InputError(_no_suite(args.suite, folder / "suite.json"))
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


_COMMANDS = {
    "verify": _cmd_verify,
    "truth": _cmd_truth,
    "build": _cmd_build,
    "eval": _cmd_eval,
    "leaderboard": _cmd_leaderboard,
    "sweep": _cmd_sweep,
    "info": _cmd_info,
    "fetch": _cmd_fetch,
    "ingest": _cmd_ingest,
    "tiles": _cmd_tiles,
    "show": _cmd_show,
    "list": _cmd_list,
    "demo": _cmd_demo,
}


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
            args = _build_parser().parse_args(argv)
            return _COMMANDS[args.command](args)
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
