"""Rigs and point samplers shared by the geometry tests."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pytest

from cuetrack.geometry import Camera, Rig

# Cameras 0-3 of /work/shared/data/caliscope/charuco_calibration/camera_array.toml, copied so the
# tests run without the data (test_rig.py checks the copy against the file when it is present).
# World to camera: x_cam = rotation @ X + translation; distortions in OpenCV order k1 k2 p1 p2 k3.
CALISCOPE = {
    0: dict(
        matrix=[
            [903.550124089999, 0.0, 618.3086297620227],
            [0.0, 907.8788668762852, 394.213230569746],
            [0.0, 0.0, 1.0],
        ],
        distortions=[
            -0.3320992998866297,
            0.04641968621160267,
            -0.004295771569519648,
            0.004113240100199701,
            0.0665682301495769,
        ],
        translation=[0.12300856355436324, -0.20907747237613664, 0.6679490544839296],
        rotation=[
            [0.5302040555527485, -0.8353410787251668, -0.14522032113203856],
            [-0.13087387636468498, 0.08859307015233471, -0.9874326794299774],
            [0.8377085937011143, 0.5425463575725654, -0.06235191997078319],
        ],
    ),
    1: dict(
        matrix=[
            [760.3305587590094, 0.0, 630.0834586308533],
            [0.0, 761.0214920664032, 372.2111850875609],
            [0.0, 0.0, 1.0],
        ],
        distortions=[
            0.09857460999203672,
            -0.2196844398091716,
            0.0004112118034431541,
            -0.0026048045376547454,
            0.08066364623684687,
        ],
        translation=[0.30872148305699454, -0.14760639347661925, 0.8486976063733689],
        rotation=[
            [-0.720246286828973, -0.6528906505179072, 0.23447619234237946],
            [-0.3098376306753893, 0.00033990280789523346, -0.9507894231024774],
            [0.6206818258387603, -0.7574520994309704, -0.20253490598185134],
        ],
    ),
    2: dict(
        matrix=[
            [650.801908585405, 0.0, 647.3391995946636],
            [0.0, 654.4652152401134, 392.19105369229516],
            [0.0, 0.0, 1.0],
        ],
        distortions=[
            0.18039827881295703,
            -0.25603810782846814,
            0.003209768150056599,
            0.0022377311012611876,
            0.12402327219756225,
        ],
        translation=[0.10706089301638763, 0.05770174248442657, 0.6492768156220774],
        rotation=[
            [0.11102116485005521, -0.9932206616771301, -0.03445313008973246],
            [-0.4129032259818126, -0.0145647024433454, -0.9106584405893072],
            [0.9039829793359764, 0.1153281694139813, -0.4117210055492325],
        ],
    ),
    3: dict(
        matrix=[
            [639.8834321530571, 0.0, 657.2701926797533],
            [0.0, 639.5401432267563, 336.26480544286756],
            [0.0, 0.0, 1.0],
        ],
        distortions=[
            0.16889026717338923,
            -0.22656481380801907,
            0.0014291725779222067,
            0.00041512649462704715,
            0.10610964089301607,
        ],
        translation=[-0.232559863408334, -0.030988394950239567, 0.7773694969610552],
        rotation=[
            [0.44247371806379737, -0.8903029269162192, -0.10759975440126286],
            [-0.2532710511298678, -0.00896183462831603, -0.9673538443504872],
            [0.8602736677839039, 0.4552805550915915, -0.22945333441273283],
        ],
    ),
}
CALISCOPE_SIZE = (1280, 720)

# The paper's set-up: two webcams 20 cm apart, parallel axes; intrinsics of OpenCV's stereo
# sample (640x480, f ~ 536 px) with a typical webcam's barrel distortion.
PARALLEL_K = np.array([[536.1, 0.0, 342.4], [0.0, 536.0, 235.5], [0.0, 0.0, 1.0]])
PARALLEL_D = np.array([-0.28, 0.09, 0.0012, -0.0008, -0.012])
BASELINE = 0.2


def caliscope_camera(i: int) -> Camera:
    entry = CALISCOPE[i]
    return Camera(entry["matrix"], entry["distortions"], *CALISCOPE_SIZE)


def build_caliscope_rig(indices: Sequence[int]) -> Rig:
    """The caliscope cameras ``indices``, referenced to the first (formula of the data README)."""
    cams = [caliscope_camera(i) for i in indices]
    R = [np.array(CALISCOPE[i]["rotation"]) for i in indices]
    t = [np.array(CALISCOPE[i]["translation"]) for i in indices]
    # R_ab = R_b R_a^T, T_ab = t_b - R_ab t_a, written out here rather than via Rig.from_world so
    # the tests check the library against the documented formula.
    Ra, ta = R[0], t[0]
    Rs = np.stack([Rb @ Ra.T for Rb in R])
    Ts = np.stack([tb - (Rb @ Ra.T) @ ta for Rb, tb in zip(R, t)])
    return Rig(tuple(cams), Rs, Ts)


@pytest.fixture(scope="session")
def caliscope_rig() -> Callable[[Sequence[int]], Rig]:
    return build_caliscope_rig


@pytest.fixture(scope="session")
def parallel_rig() -> Rig:
    cam = Camera(PARALLEL_K, PARALLEL_D, 640, 480)
    # The right camera sits at x = +0.2 m of the left one: p_right = p_left - (0.2, 0, 0).
    return Rig.stereo(cam, cam, np.eye(3), [-BASELINE, 0.0, 0.0])


def sample_visible_points(
    rig: Rig, rng: np.random.Generator, n: int, depth: tuple[float, float] = (0.4, 3.0)
) -> np.ndarray:
    """``(n, 3)`` reference-frame points visible in every camera of ``rig``.

    Drawn uniformly over camera 0's image and over depth along its optical axis, then kept if
    every camera sees them.
    """
    cam = rig.cameras[0]
    kept: list[np.ndarray] = []
    total = 0
    for _ in range(200):  # rejection sampling in batches (the loop is over batches, not points)
        m = 4 * n
        uv = rng.uniform([0.0, 0.0], [cam.width - 1, cam.height - 1], size=(m, 2))
        xy = np.linalg.solve(cam.K, np.column_stack([uv, np.ones(m)]).T).T[:, :2]
        z = rng.uniform(*depth, size=m)
        pts = np.column_stack([xy * z[:, None], z])
        _, _, visible = rig.project(pts)
        batch = pts[visible.all(axis=0)]
        kept.append(batch)
        total += batch.shape[0]
        if total >= n:
            break
    pts = np.concatenate(kept)
    assert pts.shape[0] >= n, "too few points visible in all cameras"
    return pts[:n]


@pytest.fixture(scope="session")
def visible_points() -> Callable[..., np.ndarray]:
    return sample_visible_points
