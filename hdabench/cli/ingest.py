"""``hdabench ingest``: real products into a suite."""

from __future__ import annotations

import argparse
from typing import Any

from hdabench.cli.common import BODY_HELP, BboxAction
from hdabench.util import constants
from hdabench.util.errors import InputError

NAME = "ingest"


def add_parser(sub: Any, quiet: argparse.ArgumentParser) -> None:
    """The ``ingest`` subcommand and its options."""
    ig = sub.add_parser("ingest", parents=[quiet], help="real DEM products -> a suite of tiled scenes")
    ig.add_argument("products", nargs="+", help="DEM products (PDS3, PDS4, ISIS3, GeoTIFF, ...)")
    ig.add_argument("--image", help="ortho image to resample onto the DEM grid (else rendered from the DEM)")
    ig.add_argument(
        "--image-band", default=None, metavar="N|luminance",
        help="band of a multi-band --image to use (1-based), or 'luminance' (Rec. 709 weights of R, G, B); "
        "an alpha band is no-data; default: the only band, or luminance of an RGB(A) image",
    )  # fmt: skip
    ig.add_argument("--gsd", type=float, help="DEM pixel size (m) when the product has no metric CRS")
    ig.add_argument("--body", choices=constants.BODY_NAMES, help=BODY_HELP)
    ig.add_argument("--target-gsd", type=float, help="resample tiles to this pixel size (m)")
    ig.add_argument(
        "--augment", metavar="CLASS",
        help="add the sub-resolution craters and rocks of a synthetic terrain class (e.g. rocky-mare) "
        "as labels; needs --target-gsd finer than the DEM",
    )  # fmt: skip
    ig.add_argument("--seed", type=int, default=0, help="seed of the augmentation")
    ig.add_argument(
        "--definition", choices=constants.TRUTH_DEFINITIONS, default="pads-v2", help="truth definition"
    )
    ig.add_argument(
        "--bbox", nargs="+", action=BboxAction, metavar="W S E N",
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


def run(args: argparse.Namespace) -> int:
    """Run ``hdabench ingest``; returns the exit code."""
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
