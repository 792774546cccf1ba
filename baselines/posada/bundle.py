"""Bundle adjustment of the tracked block with pycolmap (Ceres), and the similarity that
puts the adjusted block on the navigation poses (the scene's map frame)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from hdabench.baselines.posada.config import PosadaConfig
from hdabench.model.scene import DescentFrame

Pose = tuple[NDArray[np.float64], NDArray[np.float64]]  # R (3x3), t (3): x_cam = R X + t
Track = tuple[NDArray[np.int64], NDArray[np.float64]]  # frame indices, (n, 2) pixel (x, y), COLMAP convention


def align_to_navigation(
    R_block: NDArray[np.float64],
    C_block: NDArray[np.float64],
    R_nav: NDArray[np.float64],
    C_nav: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """The similarity X_map = s A X_block + T that best puts an adjusted block on the
    navigation poses. A glide's camera centres lie almost on a line, so centres alone leave
    the roll about that line free (a centre-only fit, e.g. Umeyama's, picks it from noise);
    the rotation A is therefore the chordal mean of R_nav_i^T R_block_i over the frames (the
    camera attitudes fix it), then s and T are least squares on the centres given A."""
    M = np.einsum("kji,kjl->il", R_nav, R_block)  # sum of R_nav^T R_block
    u, _, vt = np.linalg.svd(M)
    A = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
    D = C_block @ A.T
    dc, cc = D - D.mean(axis=0), C_nav - C_nav.mean(axis=0)
    denom = float(np.sum(dc * dc))
    s = float(np.sum(dc * cc) / denom) if denom > 0 else 1.0
    return s, A, C_nav.mean(axis=0) - s * D.mean(axis=0)


def _rigid(R: NDArray[np.float64], t: NDArray[np.float64]) -> Any:
    import pycolmap

    return pycolmap.Rigid3d(np.hstack([R, t.reshape(3, 1)]))


def bundle_adjust(
    frames: tuple[DescentFrame, ...],
    trks: list[Track],
    points: NDArray[np.float64],
    cfg: PosadaConfig,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], list[Pose]]:
    """Refine points and poses with pycolmap's bundle adjuster, intrinsics held, then fix the
    gauge on the navigation centres. Returns points, their reprojection errors (px), the
    navigation and refined camera centres, and the refined poses (R, t)."""
    import pycolmap

    h, w = frames[0].image.shape
    rec = pycolmap.Reconstruction()
    nav_c = np.array([-f.R.T @ f.t for f in frames])
    # each image's observations, in track order: (track, point2D index) per frame
    kp: list[list[tuple[float, float]]] = [[] for _ in frames]
    elems: list[list[tuple[int, int]]] = []
    for fr, uv in trks:
        el = []
        for f_, (x, y) in zip(fr, uv, strict=True):
            el.append((int(f_) + 1, len(kp[f_])))
            kp[f_].append((float(x), float(y)))
        elems.append(el)
    for k, f in enumerate(frames):
        K = f.K
        cam = pycolmap.Camera(
            model="PINHOLE", width=w, height=h, params=[K[0, 0], K[1, 1], K[0, 2], K[1, 2]], camera_id=k + 1
        )
        rec.add_camera_with_trivial_rig(cam)
        im = pycolmap.Image(
            name=f"{k:04d}",
            keypoints=np.array(kp[k], np.float64).reshape(-1, 2),
            camera_id=k + 1,
            image_id=k + 1,
        )
        rec.add_image_with_trivial_frame(im, _rigid(f.R, f.t))
    ids = []
    for el, X in zip(elems, points, strict=True):
        track = pycolmap.Track()
        for image_id, idx in el:
            track.add_element(image_id, idx)
        ids.append(rec.add_point3D(X, track))
    opts = pycolmap.BundleAdjustmentOptions()
    opts.refine_focal_length = False
    opts.refine_principal_point = False
    opts.refine_extra_params = False
    opts.print_summary = False
    opts.ceres.loss_function_type = pycolmap.LossFunctionType.CAUCHY
    opts.ceres.solver_options.max_num_iterations = cfg.ba_iterations
    opts.ceres.solver_options.num_threads = 1  # deterministic: 2 threads varied results run to run
    if cfg.ba_iterations > 0:
        config = pycolmap.BundleAdjustmentConfig()
        for k in range(len(frames)):
            config.add_image(k + 1)
        config.fix_gauge(pycolmap.BundleAdjustmentGauge.TWO_CAMS_FROM_WORLD)
        pycolmap.create_default_bundle_adjuster(opts, config, rec).solve()
    ref_c = np.array([rec.image(k + 1).projection_center() for k in range(len(frames))])
    ref_R = np.array([rec.image(k + 1).cam_from_world().rotation.matrix() for k in range(len(frames))])
    scale, rot, trans = align_to_navigation(ref_R, ref_c, np.array([f.R for f in frames]), nav_c)
    rec.transform(pycolmap.Sim3d(scale, pycolmap.Rotation3d(rot), trans))
    rec.update_point_3d_errors()
    # the adjuster may drop degenerate points: they come back as NaN
    pts = np.array([rec.point3D(i).xyz if rec.exists_point3D(i) else (np.nan,) * 3 for i in ids]).reshape(
        -1, 3
    )
    err = np.array([rec.point3D(i).error if rec.exists_point3D(i) else np.inf for i in ids])
    ref_c = np.array([rec.image(k + 1).projection_center() for k in range(len(frames))])
    poses = []
    for k in range(len(frames)):
        m = rec.image(k + 1).cam_from_world().matrix()
        poses.append((np.array(m[:, :3]), np.array(m[:, 3])))
    return pts, err, nav_c, ref_c, poses
