"""The one window iterator: tiles over a grid, for truth, ingest and the training tiles."""

from __future__ import annotations

from hdabench.util.errors import InputError


def tile_windows(
    rows: int, cols: int, tile: int, overlap: int = 0, cover: bool = True
) -> list[tuple[int, int, int, int]]:
    """The one tile iterator: (row, col, height, width) of every tile over a rows x cols grid,
    row-major, stepping by ``tile - overlap``. ``cover=True`` (``truth``): tiles cover the
    grid, the last of a row or column cut at the edge; ``cover=False`` (``ingest``: scenes
    of one size): only tiles that fit whole, or one cut tile where the grid is smaller."""
    step = tile - overlap
    if step < 1:
        raise InputError(f"overlap {overlap} must be smaller than the tile ({tile} px)")

    def starts(n: int) -> list[int]:
        return list(range(0, n if cover else max(n - tile, 0) + 1, step)) or [0]

    return [(r, c, min(tile, rows - r), min(tile, cols - c)) for r in starts(rows) for c in starts(cols)]
