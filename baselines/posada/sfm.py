"""The 3D branch of the reference pipeline: structure from motion over the descent frames.

Seed thesis (Posada 2020) sec. 2.2.5 (ORB), 2.2.7 (structure from motion) and 2.2.8 (plane
fitting, eqs. 2.9-2.14). The thesis runs a generic SfM pipeline (Fig. 2.14) on the descent
frames; here the poses are not unknown: the lander's navigation gives every frame's pose
with errors of about 1 m and 0.05 deg, so the branch is *known-pose* SfM:

1. ORB keypoints (OpenCV; Rublee et al. 2011), as the thesis chose them for their speed on
   flight hardware, tracked through the frames by pyramidal Lucas-Kanade against
   ground-plane-warped frames (:func:`track_features` says why not descriptor matching);
   each step is checked forward-backward and by a fundamental matrix (USAC-MAGSAC).
2. Tracks of at least ``min_track`` frames are triangulated with the navigation poses
   (linear multi-view DLT, Hartley & Zisserman 2004 sec. 12.2).
3. Bundle adjustment with pycolmap (Ceres) refines poses and points with the intrinsics
   held, on the ``ba_max_points`` longest tracks; the gauge (position, attitude and scale of
   the whole block) is then fixed by :func:`align_to_navigation`, so the cloud is in the
   scene's map frame with the navigation errors averaged over all frames; every track is
   then triangulated with the adjusted poses. A first, sparse pass finds the ground level
   the warps of the second need (:func:`reconstruct`).
4. Points with a reprojection error above ``max_reproj_px`` or rays meeting at less than
   ``min_tri_angle_deg`` are dropped, then open3d's statistical outlier removal (the
   thesis' outlier filter before the plane fit, sec. 2.2.8).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.baselines.posada.bundle import Pose, Track, bundle_adjust
from hdabench.baselines.posada.bundle import align_to_navigation as align_to_navigation  # 0.1's home
from hdabench.baselines.posada.config import PosadaConfig
from hdabench.model.scene import DescentFrame


@dataclass
class Cloud:
    """The reconstructed point cloud and what made it.

    ``points`` (N x 3, m, scene map frame); ``reproj_px`` each point's mean reprojection
    error after adjustment; ``n_views`` its track length; ``angle_deg`` the widest angle
    between its rays; ``centres_nav`` and ``centres_refined`` the camera centres (F x 3, m)
    before and after adjustment; ``poses_refined`` the adjusted (R, t) per frame.
    """

    points: NDArray[np.float64]
    reproj_px: NDArray[np.float64]
    n_views: NDArray[np.int64]
    angle_deg: NDArray[np.float64]
    centres_nav: NDArray[np.float64]
    centres_refined: NDArray[np.float64]
    poses_refined: list[Pose] = field(default_factory=list)
    n_features: int = 0
    n_tracks: int = 0
    times_s: dict[str, float] = field(default_factory=dict)


def _u8(image: NDArray[np.float32]) -> NDArray[np.uint8]:
    """A frame as 8 bits for feature tracking: a global square-root stretch between the
    0.5 and 99.5 percentiles (monotonic and the same over the whole frame, so brightness
    constancy between frames holds; the root lifts the dark terrain of low-sun frames)."""
    step = max(1, int(math.sqrt(image.size / 250_000)))
    lo, hi = np.percentile(image[::step, ::step], [0.5, 99.5])
    x = np.clip((image - lo) / max(float(hi - lo), 1e-12), 0.0, 1.0)
    return np.rint(np.sqrt(x) * 255.0).astype(np.uint8)


def _detect(
    img: NDArray[np.uint8], mask: NDArray[np.uint8], n: int, cfg: PosadaConfig
) -> NDArray[np.float32]:
    """ORB keypoints (OpenCV's FAST corners with the Harris ranking of ORB, over an image
    pyramid) where ``mask`` is non-zero; pixel (x, y), OpenCV convention."""
    if n <= 0:
        return np.zeros((0, 2), np.float32)
    orb = cv2.ORB.create(nfeatures=n, fastThreshold=cfg.orb_fast_threshold, edgeThreshold=15, patchSize=15)
    kps = orb.detect(img, mask)
    return np.array([k.pt for k in kps], np.float32).reshape(-1, 2)


INIT_REPROJ_PX = 20.0
INIT_ANGLE_DEG = 1.0


def ground_homography(
    K: NDArray[np.float64],
    pose_a: tuple[NDArray[np.float64], NDArray[np.float64]],
    pose_b: tuple[NDArray[np.float64], NDArray[np.float64]],
    ground_z: float,
) -> NDArray[np.float64]:
    """The homography that maps pixels of view a to view b through the level plane z = ground_z
    (Hartley & Zisserman 2004 eq. 13.2, plane-induced homography)."""
    (Ra, ta), (Rb, tb) = pose_a, pose_b

    def plane_to_image(R: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
        # X = (x, y, ground_z): x_img ~ K (R[:, 0] x + R[:, 1] y + R[:, 2] z0 + t)
        return K @ np.column_stack([R[:, 0], R[:, 1], R[:, 2] * ground_z + t])

    return plane_to_image(Rb, tb) @ np.linalg.inv(plane_to_image(Ra, ta))


def track_features(
    frames: tuple[DescentFrame, ...],
    cfg: PosadaConfig,
    poses: list[tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None,
    ground_z: float | None = None,
    imgs: list[NDArray[np.uint8]] | None = None,
) -> tuple[list[Track], int]:
    """ORB keypoints tracked through the sequence with pyramidal Lucas-Kanade (Bouguet 2000).

    Why not ORB descriptor matching: ORB locates a keypoint only as well as its pyramid
    level allows (about 0.5 px here), and between frames of a glide the rays to a ground
    point meet at a few degrees, so 0.5 px becomes metres of depth. Lucas-Kanade follows
    each point to a few hundredths of a pixel per step and keeps it through all the frames,
    which gives the whole trajectory's 15 deg of parallax. Lucas-Kanade's translation model
    is biased when the view zooms (about 5 % per frame on the glide), and the bias runs
    along the epipolar lines, where it becomes depth error without reprojection error; so
    when ``poses`` and a ``ground_z`` are given, the previous frame is first warped by the
    homography of the level ground plane (:func:`ground_homography`) and the points are
    refined against that warped frame. Every step is checked by
    tracking back (forward-backward error <= ``klt_fb_px``) and by a fundamental matrix
    (USAC-MAGSAC, ``ransac_px``); when fewer than ``redetect_below`` x ``orb_features``
    points are live, new ORB keypoints away from the live ones top them up. Returns the
    tracks of at least ``min_track`` frames (in the order they ended, then by birth) and
    the number of keypoints detected. ``imgs``: the frames as :func:`_u8` gives them.
    """
    imgs = imgs if imgs is not None else [_u8(f.image) for f in frames]
    h, w = imgs[0].shape
    lk: dict[str, Any] = {"winSize": (cfg.klt_window_px, cfg.klt_window_px), "maxLevel": cfg.klt_levels,
          "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)}  # fmt: skip
    live_pts = _detect(imgs[0], np.full((h, w), 255, np.uint8), cfg.orb_features, cfg)
    live_ids = np.arange(len(live_pts), dtype=np.int64)  # ids grow with birth: the live list stays sorted
    seen = [(live_ids, np.zeros(len(live_pts), np.int64), live_pts)]  # (ids, frame, (x, y)) per frame
    n_detected = len(live_pts)
    for k in range(1, len(frames)):
        if len(live_pts):
            homography = None
            if poses is not None and ground_z is not None:
                homography = ground_homography(frames[k].K, poses[k - 1], poses[k], ground_z)
            nxt, ok = _track_step(imgs[k - 1], imgs[k], live_pts, homography, lk, cfg)
            live_ids, live_pts = live_ids[ok], np.asarray(nxt[ok], np.float32)
            seen.append((live_ids, np.full(len(live_ids), k, np.int64), live_pts))
        want = cfg.orb_features - len(live_pts)
        late = k >= len(frames) - cfg.min_track + 1  # a new point could no longer reach min_track
        if not late and want > 0 and len(live_pts) < cfg.redetect_below * cfg.orb_features:
            mask = np.full((h, w), 255, np.uint8)
            for x, y in live_pts:
                cv2.circle(mask, (int(x), int(y)), cfg.klt_min_distance_px, 0, -1)
            new = _detect(imgs[k], mask, want, cfg)
            new_ids = np.arange(n_detected, n_detected + len(new), dtype=np.int64)
            n_detected += len(new)
            live_pts = np.vstack([live_pts.reshape(-1, 2), new]).astype(np.float32)
            live_ids = np.concatenate([live_ids, new_ids])
            seen.append((new_ids, np.full(len(new), k, np.int64), new))
    return _assemble_tracks(seen, cfg.min_track), n_detected


def _assemble_tracks(
    seen: list[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float32]]], min_track: int
) -> list[Track]:
    """Tracks of at least ``min_track`` frames from every (ids, frame, (x, y)) sighting, ordered
    by the frame each was last seen in, then by id (the order they were retired in as they
    were lost, the survivors last); pixel (x, y) in the COLMAP convention (+0.5)."""
    ids = np.concatenate([a for a, _, _ in seen])
    fr = np.concatenate([b for _, b, _ in seen])
    xy = np.concatenate([c.reshape(-1, 2) for _, _, c in seen]).astype(np.float64) + 0.5
    order = np.lexsort((fr, ids))
    ids, fr, xy = ids[order], fr[order], xy[order]
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    ends = np.r_[starts[1:], ids.size]
    long = (ends - starts) >= min_track
    starts, ends = starts[long], ends[long]
    last = fr[ends - 1]
    done = np.lexsort((ids[starts], last))
    return [(fr[starts[i] : ends[i]].copy(), xy[starts[i] : ends[i]].copy()) for i in done]


def _track_step(
    prev: NDArray[np.uint8],
    img: NDArray[np.uint8],
    live_pts: NDArray[np.float32],
    homography: NDArray[np.float64] | None,
    lk: dict[str, Any],
    cfg: PosadaConfig,
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """One step of :func:`track_features`: where the live points of ``prev`` are in ``img``,
    and which of them survive the forward-backward check, the image bounds and the
    fundamental-matrix check; ``prev`` warped by the ground-plane ``homography`` first."""
    h, w = img.shape
    start: Any = live_pts
    warped: Any = prev
    if homography is not None:
        # pixel centres are at integer coordinates in OpenCV's convention here
        warped = cv2.warpPerspective(prev, homography, (w, h), flags=cv2.INTER_LINEAR)
        start = (
            cv2.perspectiveTransform(live_pts.reshape(-1, 1, 2), homography).reshape(-1, 2).astype(np.float32)
        )
    nxt, st, _ = cv2.calcOpticalFlowPyrLK(warped, img, start, None, **lk)
    back, st2, _ = cv2.calcOpticalFlowPyrLK(img, warped, nxt, None, **lk)
    ok = (st.ravel() == 1) & (st2.ravel() == 1)
    ok &= np.linalg.norm(back - start, axis=1) <= cfg.klt_fb_px
    ok &= (nxt[:, 0] >= 0) & (nxt[:, 0] <= w - 1) & (nxt[:, 1] >= 0) & (nxt[:, 1] <= h - 1)
    if ok.sum() >= 16:
        try:
            _, inl = cv2.findFundamentalMat(
                live_pts[ok], nxt[ok], cv2.USAC_MAGSAC, cfg.ransac_px, 0.999, 10_000
            )
        except cv2.error:  # degenerate point set (e.g. all on a line): no model
            inl = np.zeros((int(ok.sum()), 1), np.uint8)
        if inl is not None:
            sel = np.flatnonzero(ok)
            ok[sel[inl.ravel() == 0]] = False
    return np.asarray(nxt, np.float32), ok


def _by_length(trks: list[Track]) -> list[list[int]]:
    """Track indices grouped by track length (each group is one batched array operation)."""
    by_len: dict[int, list[int]] = {}
    for k, (fr, _) in enumerate(trks):
        by_len.setdefault(fr.size, []).append(k)
    return list(by_len.values())


def triangulate(
    trks: list[Track],
    projections: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Linear multi-view triangulation (DLT), batched by track length; N x 3 points."""
    pts = np.zeros((len(trks), 3))
    for ks in _by_length(trks):
        fr = np.array([trks[k][0] for k in ks])  # (m, n)
        uv = np.array([trks[k][1] for k in ks], np.float64)  # (m, n, 2)
        P = projections[fr]  # (m, n, 3, 4)
        rows_u = uv[..., 0:1] * P[..., 2, :] - P[..., 0, :]
        rows_v = uv[..., 1:2] * P[..., 2, :] - P[..., 1, :]
        A = np.concatenate([rows_u, rows_v], axis=1)  # (m, 2n, 4)
        A /= np.linalg.norm(A, axis=2, keepdims=True)
        _, _, vt = np.linalg.svd(A)
        X = vt[:, -1, :]
        pts[ks] = X[:, :3] / X[:, 3:4]
    return pts


def reprojection_px(
    trks: list[Track], projections: NDArray[np.float64], points: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Mean reprojection error (px) of every track's point over its observations."""
    out = np.full(len(trks), np.inf)
    for ks in _by_length(trks):
        fr = np.array([trks[k][0] for k in ks])
        uv = np.array([trks[k][1] for k in ks], np.float64)
        X = np.c_[points[ks], np.ones(len(ks))]  # (m, 4)
        x = np.einsum("mnij,mj->mni", projections[fr], X)
        with np.errstate(divide="ignore", invalid="ignore"):
            e = np.linalg.norm(x[..., :2] / x[..., 2:3] - uv, axis=2)
        e[~(x[..., 2] > 0)] = np.inf
        out[ks] = e.mean(axis=1)
    return out


def triangulation_angle_deg(
    points: NDArray[np.float64], centres: NDArray[np.float64], trks: list[Track]
) -> NDArray[np.float64]:
    """Angle (deg) at each point between the rays to the first and last camera of its track
    (frames are in flight order, so these are the widest-apart views)."""
    first = centres[np.array([fr.min() for fr, _ in trks])]
    last = centres[np.array([fr.max() for fr, _ in trks])]
    a, b = first - points, last - points
    cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def initial_points(
    trks: list[Track], projections: NDArray[np.float64], nav_centres: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """DLT points with the navigation poses, and which are fit to start the adjustment: in
    front of every camera, within ``INIT_REPROJ_PX`` of every observation (the navigation
    errors alone move a point by a few pixels) and seen over at least ``INIT_ANGLE_DEG``."""
    pts = triangulate(trks, projections)
    ok = np.isfinite(pts).all(axis=1) & (triangulation_angle_deg(pts, nav_centres, trks) >= INIT_ANGLE_DEG)
    for k, (fr, uv) in enumerate(trks):
        if not ok[k]:
            continue
        x = projections[fr] @ np.r_[pts[k], 1.0]  # (n, 3)
        if (x[:, 2] <= 0).any() or (np.abs(x[:, :2] / x[:, 2:3] - uv).max() > INIT_REPROJ_PX):
            ok[k] = False
    return pts, ok


def reconstruct(frames: tuple[DescentFrame, ...], cfg: PosadaConfig) -> Cloud:
    """Known-pose structure from motion over the frames (module docstring); the cloud in the map frame.

    Two passes: the first tracks a quarter of the keypoints without warping to find the
    ground level (median height of its cloud) and refined poses; the second tracks all of
    them against ground-plane-warped frames (:func:`track_features`) and gives the cloud.
    """
    times: dict[str, float] = {}
    t = time.perf_counter()

    def tick(name: str) -> None:
        nonlocal t
        now = time.perf_counter()
        times[name] = times.get(name, 0.0) + now - t
        t = now

    nav_c = np.array([-f.R.T @ f.t for f in frames]).reshape(-1, 3)
    empty = Cloud(
        np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64), np.zeros(0), nav_c, nav_c, times_s=times
    )
    if len(frames) < max(2, cfg.min_track):
        return empty
    P = np.array([f.K @ np.hstack([f.R, f.t.reshape(3, 1)]) for f in frames])
    first = replace(
        cfg,
        orb_features=max(100, cfg.orb_features // 8),
        ba_iterations=min(cfg.ba_iterations, 15),
        klt_levels=3,
        klt_window_px=21,
    )
    imgs = [_u8(f.image) for f in frames]
    trks, _ = track_features(frames, first, imgs=imgs)
    tick("klt_pass1")
    pts, ok = initial_points(trks, P, nav_c)
    trks = [tr for tr, o in zip(trks, ok, strict=True) if o]
    if len(trks) < 8:
        return empty
    pts, err, _, _, poses = bundle_adjust(frames, trks, pts[ok], first)
    ok = np.isfinite(pts).all(axis=1) & (err <= cfg.max_reproj_px)
    if ok.sum() < 8:
        return empty
    ground_z = float(np.median(pts[ok, 2]))
    tick("ba_pass1")
    trks, empty.n_features = track_features(frames, cfg, poses, ground_z, imgs)
    empty.n_tracks = len(trks)
    tick("klt_pass2")
    pts, ok = initial_points(trks, P, nav_c)
    trks = [tr for tr, o in zip(trks, ok, strict=True) if o]
    pts = pts[ok]
    tick("triangulate")
    if len(trks) < 8:
        return empty
    # the poses are adjusted on the longest tracks (they fix the geometry best); every
    # track is then triangulated with the adjusted poses
    sub = np.argsort([-fr.size for fr, _ in trks], kind="stable")[: cfg.ba_max_points]
    _, _, nav_c, ref_c, poses = bundle_adjust(frames, [trks[i] for i in sub], pts[sub], cfg)
    P_ref = np.array([f.K @ np.hstack([R, t.reshape(3, 1)]) for f, (R, t) in zip(frames, poses, strict=True)])
    pts = triangulate(trks, P_ref)
    err = reprojection_px(trks, P_ref, pts)
    tick("ba_pass2")
    n_views = np.array([fr.size for fr, _ in trks], np.int64)
    angle = triangulation_angle_deg(pts, ref_c, trks)
    keep = np.isfinite(pts).all(axis=1) & (err <= cfg.max_reproj_px) & (angle >= cfg.min_tri_angle_deg)
    pts, err, n_views, angle = pts[keep], err[keep], n_views[keep], angle[keep]
    if len(pts) > cfg.sor_neighbours:
        import open3d as o3d

        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        _, kept = pcd.remove_statistical_outlier(nb_neighbors=cfg.sor_neighbours, std_ratio=cfg.sor_std_ratio)
        idx = np.asarray(kept, np.int64)
        pts, err, n_views, angle = pts[idx], err[idx], n_views[idx], angle[idx]
    tick("outliers")
    return Cloud(pts, err, n_views, angle, nav_c, ref_c, poses, empty.n_features, empty.n_tracks, times)
