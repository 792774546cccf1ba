"""The suite catalog: every named suite as data (terrain classes x sun elevations x
replicates, size, pixel size, seed, lander, truth definition, descent frames), and the split
rule that gives each scene its split; and the suites whose splits are defined in TOML files
(:mod:`.split_defs`: synth-moon-v2). ``hdabench list suites`` prints it; building is
:mod:`.build`."""

from __future__ import annotations

from dataclasses import dataclass

from hdabench.datasets.split_defs import DrawnSuiteDef, drawn_suites
from hdabench.render.trajectory import GlideApproach
from hdabench.synth.classes import MOON_CLASSES
from hdabench.synth.descent import DescentSpec
from hdabench.synth.scene_gen import SceneSpec
from hdabench.synth.terrain import TerrainClass
from hdabench.util.errors import InputError, did_you_mean


@dataclass(frozen=True)
class SuiteDef:
    """A named suite: terrain classes x sun elevations x replicates, with split rules."""

    name: str
    description: str
    classes: tuple[TerrainClass, ...]
    sun_elevations_deg: tuple[float, ...]
    replicates: int
    size: int
    gsd_m: float
    seed: int
    lander: str = "nova-c"
    definition: str = "pads"
    frames: int = 0  # descent frames per scene (the sequence track); 0: none
    frame_px: int = 1024
    approach: GlideApproach | None = None  # None: the default glide of hdabench.render.trajectory
    split_cycle: tuple[str, ...] = ("test", "val", "train", "train")  # with one replicate (below)

    def specs(self, seed: int | None = None) -> list[tuple[SceneSpec | DescentSpec, str]]:
        """Every scene spec with its split (train / val / test), in build order.

        Replicate 0 of every (class, sun) cell is train; replicate 1 is test or val
        alternating over the cells; further replicates are train. With one replicate, the
        cells cycle through ``split_cycle`` (test, val, train, train) along each class's sun
        elevations (shifted by one per class), so every class and every sun elevation has
        test scenes.
        """
        s = self.seed if seed is None else seed
        out: list[tuple[SceneSpec | DescentSpec, str]] = []
        index = 0
        for ci, tc in enumerate(self.classes):
            for ei, elev in enumerate(self.sun_elevations_deg):
                for rep in range(self.replicates):
                    if self.replicates == 1:  # one scene per cell: each class has a test and a val scene
                        split = self.split_cycle[(ci + ei) % len(self.split_cycle)]
                    else:
                        split = "train" if rep != 1 else ("test" if (ci + ei) % 2 == 0 else "val")
                    spec = SceneSpec(
                        self.name,
                        index,
                        tc,
                        elev,
                        self.size,
                        self.gsd_m,
                        s,
                        self.lander,
                        self.definition,
                        site_lat_deg=-8.0 + 4.0 * ci,
                        site_lon_deg=20.0 + 3.0 * ei,
                    )
                    if self.frames:
                        out.append(
                            (
                                DescentSpec(
                                    spec,
                                    self.frames,
                                    self.frame_px,
                                    approach=self.approach or GlideApproach(),
                                ),
                                split,
                            )
                        )
                    else:
                        out.append((spec, split))
                    index += 1
        return out


SUITES: dict[str, SuiteDef | DrawnSuiteDef] = {
    "synth-moon-v1": SuiteDef(
        name="synth-moon-v1",
        description="32 lunar scenes, 1024x1024 at 0.1 m/px: 4 terrain classes x sun elevation 5-20 deg x 2",
        classes=MOON_CLASSES,
        sun_elevations_deg=(5.0, 10.0, 15.0, 20.0),
        replicates=2,
        size=1024,
        gsd_m=0.1,
        seed=2026,
    ),
    "synth-moon-tiny": SuiteDef(
        name="synth-moon-tiny",
        description="4 small lunar scenes, 256x256 at 0.1 m/px: smoke tests of an install, not for ranking",
        classes=MOON_CLASSES[1:2],
        sun_elevations_deg=(10.0, 20.0),
        replicates=2,
        size=256,
        gsd_m=0.1,
        seed=2026,
    ),
    "synth-moon-descent-v1": SuiteDef(
        name="synth-moon-descent-v1",
        description=(
            "16 lunar descent scenes: 4 terrain classes x sun elevation 5-20 deg, 1024x1024 landing areas "
            "at 0.1 m/px, each with 20 perspective frames of 1024x1024 from 400 m to 150 m (sequence track)"
        ),
        classes=MOON_CLASSES,
        sun_elevations_deg=(5.0, 10.0, 15.0, 20.0),
        replicates=1,
        size=1024,
        gsd_m=0.1,
        seed=2027,
        frames=20,
    ),
    "synth-moon-descent-v2": SuiteDef(
        name="synth-moon-descent-v2",
        description=(
            "24 lunar descent scenes (12 test, 8 val, 4 train): 4 terrain classes x 6 sun elevations "
            "5-20 deg, 1024x1024 landing areas at 0.1 m/px, each with 20 perspective frames of 1024x1024 "
            "from 400 m to 150 m (sequence track)"
        ),
        classes=MOON_CLASSES,
        sun_elevations_deg=(5.0, 8.0, 11.0, 14.0, 17.0, 20.0),
        replicates=1,
        size=1024,
        gsd_m=0.1,
        seed=2030,
        frames=20,
        split_cycle=("test", "val", "test", "train", "test", "val"),
    ),
}


SUITES.update(drawn_suites())  # synth-moon-v2 and any suite defined as data


def get_suite(name: str) -> SuiteDef | DrawnSuiteDef:
    """A registered suite by name, with "did you mean" on a typo."""
    if name not in SUITES:
        raise InputError(f"unknown suite {name!r}{did_you_mean(name, list(SUITES))}")
    return SUITES[name]
