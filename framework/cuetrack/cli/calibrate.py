"""``cuetrack-calibrate``: stereo calibration from chessboard or ChArUco views, written as
calibration.yml.

Examples::

    cuetrack-calibrate left='DIR/left*.jpg' right='DIR/right*.jpg' \\
        board.columns=9 board.rows=6 board.square=0.025 output=calibration.yml
    cuetrack-calibrate left=left.mp4 right=right.mp4 every=10 board.columns=9 board.rows=6 \\
        board.square=0.025 output=calibration.yml
    cuetrack-calibrate left=cam_0.mp4 right=cam_1.mp4 board.file=charuco.toml \\
        intrinsics=camera_array.toml intrinsics_cameras=[0,1] output=calibration.yml
    cuetrack-calibrate 'inputs=[cam_0.mp4,cam_1.mp4,cam_2.mp4,cam_3.mp4]' \\
        board.file=charuco.toml intrinsics=camera_array.toml output=calibration.yml

Chessboard: ``board.columns`` and ``board.rows`` count inner corners. ChArUco
(``board.kind=charuco``, or ``board.file=charuco.toml`` from caliscope): they count squares.
``board.square`` is in metres. Nothing is written unless every check passes, and an existing
``output`` is kept unless ``overwrite=true``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from cuetrack.cli.common import cli_entry
from cuetrack.errors import ConfigError

USAGE = (
    "cuetrack-calibrate left='DIR/left*.jpg' right='DIR/right*.jpg' "
    "board.columns=9 board.rows=6 board.square=0.025 output=calibration.yml"
)


def resolve_path(value: str) -> Path:
    """A user-given path or glob, relative to the directory the command was started in."""
    from hydra.utils import to_absolute_path

    return Path(to_absolute_path(str(value)))


def check_output(path: Path, overwrite: bool) -> None:
    """Refuse an existing output (unless ``overwrite``) and a missing folder, before any work."""
    if path.is_dir():
        raise ConfigError(f"output '{path}' is a folder; give a file name such as calibration.yml")
    if path.exists() and not overwrite:
        raise ConfigError(f"output '{path}' exists; choose another output= or pass overwrite=true")
    if not path.parent.is_dir():
        raise ConfigError(f"output '{path}': folder {path.parent} does not exist")


def check_known_keys(cfg: Any) -> None:
    """Refuse keys the schema does not have (``+key=value`` adds them past Hydra's struct check)."""
    from dataclasses import fields

    from cuetrack.calib.config import BoardConfig, CalibrateConfig
    from cuetrack.cli.schemas import with_plugins

    known = {f.name for f in fields(with_plugins(CalibrateConfig))}  # as stored: with `plugins`
    known_board = {f.name for f in fields(BoardConfig)}
    extra = sorted(set(cfg.keys()) - known)
    extra += sorted(f"board.{k}" for k in set(cfg.board.keys()) - known_board)
    if extra:
        raise ConfigError(
            f"unknown config key '{extra[0]}'; known: {', '.join(sorted(known - {'board'}))}, "
            f"{', '.join(f'board.{k}' for k in sorted(known_board))}"
        )


def _intrinsics_text(camera: Any) -> str:
    K, D = camera.K, camera.D
    k = "  ".join(f"{name} {value:+.3f}" for name, value in zip(("k1", "k2"), D[:2]))
    return (
        f"fx {K[0, 0]:.1f}  fy {K[1, 1]:.1f}  cx {K[0, 2]:.1f}  cy {K[1, 2]:.1f}   "
        f"({camera.width}x{camera.height})   {k}"
    )


def report_lines(result: Any, source: str) -> list[str]:
    """The human-readable summary of a :class:`~cuetrack.calib.zhang.StereoCalibration`."""
    n_used, n_rejected = len(result.used_pairs), len(result.rejected_pairs)
    n_outliers = len(result.outlier_pairs)
    lines = [
        f"pairs: {n_used} used, {n_rejected} rejected (board not found) "
        + (f"and {n_outliers} left out (error far above the others) " if n_outliers else "")
        + f"of {n_used + n_rejected + n_outliers} under {source}"
    ]
    if result.rejected_pairs:
        lines.append(f"rejected: {', '.join(result.rejected_pairs)}")
    if result.outlier_pairs:
        lines.append(f"left out: {', '.join(result.outlier_pairs)}")
    estimated = result.estimated or result.rig.cameras[:2]
    for i, (side, rms) in enumerate((("left ", result.rms_left), ("right", result.rms_right))):
        lines.append(f"{side} camera: RMS {rms:.3f} px   {_intrinsics_text(estimated[i])}")
        if result.estimated is not None:
            lines.append(f"  given (used): {' ' * 9}{_intrinsics_text(result.rig.cameras[i])}")
    worst = int(np.argmax(result.per_view_errors.max(axis=1)))
    fixed = " with the given intrinsics" if result.estimated is not None else ""
    lines.append(
        f"stereo{fixed}: RMS {result.rms_stereo:.3f} px (worst pair {result.used_pairs[worst]}: "
        f"{result.per_view_errors[worst].max():.3f} px)"
    )
    direction = result.baseline_direction
    axis = "xyz"[int(np.argmax(np.abs(direction)))]
    R = result.rig.R[1]
    angle = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))
    lines.append(
        f"baseline: |T| = {result.baseline:.4f} m ({result.baseline / result.square:.3f} squares), "
        f"direction ({direction[0]:+.3f}, {direction[1]:+.3f}, {direction[2]:+.3f}), "
        f"mostly along {axis}; rotation {angle:.2f} deg"
    )
    return lines


def board_spec(board: Any) -> Any:
    """A :class:`~cuetrack.calib.charuco.CharucoBoardSpec` from ``board.*`` (``kind=charuco``
    or ``board.file``), or None for a chessboard (checked here: one-line errors)."""
    from omegaconf import OmegaConf

    from cuetrack.calib.charuco import CharucoBoardSpec
    from cuetrack.calib.config import BOARD_KINDS, check_square_size
    from cuetrack.errors import CuetrackError

    if board.kind not in BOARD_KINDS:
        raise ConfigError(f"board.kind: unknown board '{board.kind}' ({', '.join(BOARD_KINDS)})")
    if board.file is not None:
        given = [k for k in ("columns", "rows", "square") if not OmegaConf.is_missing(board, k)]
        if given:
            raise ConfigError(
                f"board.file sets the whole board; drop board.{given[0]} (or drop board.file)"
            )
        return CharucoBoardSpec.from_caliscope(resolve_path(board.file))
    if board.kind == "chessboard":
        return None
    missing = [k for k in ("columns", "rows", "square") if OmegaConf.is_missing(board, k)]
    if missing:
        raise ConfigError(
            f"missing required key board.{missing[0]} (board.kind=charuco: squares across and "
            "down, square side in metres; or give caliscope's board.file=charuco.toml)"
        )
    square = check_square_size(board.square, "board.square")
    marker = 0.75 * square if board.marker is None else float(board.marker)
    try:
        return CharucoBoardSpec(
            columns=board.columns,
            rows=board.rows,
            square=square,
            marker=marker,
            dictionary=board.dictionary,
            inverted=bool(board.inverted),
        )
    except CuetrackError as exc:
        raise ConfigError(f"board: {exc}") from None


def given_intrinsics(cfg: Any, n_cameras: int = 2) -> Any:
    """The ``n_cameras`` cameras of ``cfg.intrinsics`` (held fixed; left, right for two), or
    None."""
    from cuetrack.config.rigs import load_rig

    if cfg.intrinsics is None:
        if cfg.intrinsics_cameras is not None:
            raise ConfigError("intrinsics_cameras is given without intrinsics=PATH")
        return None
    path = resolve_path(cfg.intrinsics)
    if not path.exists():
        raise ConfigError(f"intrinsics: '{path}' not found")
    cameras = None if cfg.intrinsics_cameras is None else [int(c) for c in cfg.intrinsics_cameras]
    which = (
        "two cameras (left, right)" if n_cameras == 2 else f"{n_cameras} cameras (one per input)"
    )
    if cameras is not None and len(cameras) != n_cameras:
        raise ConfigError(f"intrinsics_cameras must name {which}, got {cameras}")
    rig = load_rig(path, cameras)
    if cameras is None and rig.n_cameras != n_cameras:
        raise ConfigError(
            f"intrinsics: {path} has {rig.n_cameras} cameras; say which are the {which} with "
            f"intrinsics_cameras=[...]"
        )
    return tuple(rig.cameras)


def _angle_deg(R: Any) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


def rig_report_lines(result: Any, sources: list[str]) -> list[str]:
    """The summary of a :class:`~cuetrack.calib.charuco_rig.RigCalibration`."""
    from cuetrack.calib.charuco_rig import AS_IS, MIRRORED_IMAGES

    rig = result.rig
    lines = [
        f"joint fit of {rig.n_cameras} cameras over {result.moments} moments: RMS "
        f"{result.rms:.3f} px" + (" with the given intrinsics" if result.intrinsics_given else "")
    ]
    if result.outliers:
        lines.append(f"left out (error far above the others): {', '.join(result.outliers)}")
    for c, source in enumerate(sources):
        lines.append(
            f"camera {c} ({source}): {result.views[c]} views, RMS {result.camera_rms[c]:.3f} px"
        )
        mode = result.mirrored[c]
        if mode != AS_IS:
            behind, mirrored = result.mirror_rms[c]
            lines.append(
                f"  camera {c}: the board is found only in its images flipped left-right; "
                + (
                    f"its images are mirrored (RMS {mirrored:.3f} px, {behind:.3f} px as seen "
                    "from behind): this calibration is of the flipped images, flip its frames "
                    "(cv2.flip(frame, 1)) before tracking"
                    if mode == MIRRORED_IMAGES
                    else f"it sees the board from behind (RMS {behind:.3f} px, {mirrored:.3f} px "
                    "if its images were mirrored): its frames are used as they are"
                )
            )
        estimated = result.estimated[c]
        if estimated is None:
            lines.append("  estimated: too few views to estimate its intrinsics")
        else:
            lines.append(
                f"  estimated: RMS {result.estimated_rms[c]:.3f} px  {_intrinsics_text(estimated)}"
            )
        if result.intrinsics_given:
            lines.append(f"  given (used): {' ' * 9}{_intrinsics_text(rig.cameras[c])}")
    for a in range(rig.n_cameras):
        for b in range(a + 1, rig.n_cameras):
            R = rig.R[b] @ rig.R[a].T
            T = rig.T[b] - R @ rig.T[a]
            lines.append(
                f"cameras {a}-{b}: distance {np.linalg.norm(T):.4f} m "
                f"({np.linalg.norm(T) / result.square:.3f} squares), rotation {_angle_deg(R):.2f} deg"
            )
    return lines


def calibrate(cfg: Any) -> None:
    """The Hydra task: validate, calibrate, report, then (only then) write ``cfg.output``."""
    from omegaconf import OmegaConf

    from cuetrack.calib.charuco_stereo import calibrate_stereo_charuco
    from cuetrack.calib.zhang import calibrate_stereo, check_board

    check_known_keys(cfg)
    missing = sorted(OmegaConf.missing_keys(cfg))
    if cfg.board.file is not None or cfg.board.kind == "charuco":
        missing = [k for k in missing if not k.startswith("board.")]  # checked by board_spec
    if cfg.inputs is not None:
        given = [k for k in ("left", "right") if k not in missing]
        if given:
            raise ConfigError(f"inputs=[...] names every camera's views; drop {given[0]}=")
        missing = [k for k in missing if k not in ("left", "right")]
    if missing:
        raise ConfigError(f"missing required key(s) {', '.join(missing)}; usage: {USAGE}")
    spec = board_spec(cfg.board)
    if spec is None:
        check_board(cfg.board.columns, cfg.board.rows, cfg.board.square)
    output = resolve_path(cfg.output)
    check_output(output, cfg.overwrite)
    if cfg.inputs is not None:
        lines, rig = _calibrate_rig(cfg, spec)
        _finish(cfg, output, rig, lines)
        return
    left, right = resolve_path(cfg.left), resolve_path(cfg.right)
    intrinsics = given_intrinsics(cfg)

    if spec is None:
        result = calibrate_stereo(
            str(left), str(right), cfg.board.columns, cfg.board.rows, cfg.board.square,
            every=cfg.every, intrinsics=intrinsics,
        )  # fmt: skip
    else:
        result = calibrate_stereo_charuco(
            str(left), str(right), spec, every=cfg.every, intrinsics=intrinsics,
            min_corners=cfg.min_corners,
        )  # fmt: skip
    _finish(cfg, output, result.rig, report_lines(result, str(left)))


def _calibrate_rig(cfg: Any, spec: Any) -> tuple[list[str], Any]:
    """``inputs=[...]``: every camera jointly (ChArUco only); the report lines and the rig."""
    from cuetrack.calib.charuco_rig import calibrate_rig_charuco

    if spec is None:
        raise ConfigError(
            "inputs=[...] (a joint calibration of every camera) needs a ChArUco board: "
            "board.kind=charuco or board.file=charuco.toml; a chessboard takes left= and right="
        )
    sources = [str(resolve_path(p)) for p in cfg.inputs]
    if len(sources) < 2:
        raise ConfigError(f"inputs must name at least two cameras' views, got {len(sources)}")
    result = calibrate_rig_charuco(
        sources, spec, every=cfg.every, intrinsics=given_intrinsics(cfg, len(sources)),
        min_corners=cfg.min_corners,
    )  # fmt: skip
    return rig_report_lines(result, sources), result.rig


def _finish(cfg: Any, output: Path, rig: Any, lines: list[str]) -> None:
    """Print and save the report, then (only then) write the calibration."""
    from hydra.core.hydra_config import HydraConfig

    from cuetrack.io.atomic import atomic_write_text
    from cuetrack.io.calibration import validate_rig, write_calibration

    validate_rig(rig, output)
    for line in lines:
        print(line)
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    atomic_write_text(run_dir / "report.txt", "\n".join(lines) + "\n")
    check_output(output, cfg.overwrite)  # again: the file may have appeared meanwhile
    write_calibration(output, rig)
    print(f"calibration: {output}")


@cli_entry
def main(argv: list[str] | None = None) -> None:
    """Entry point of ``cuetrack-calibrate`` (Hydra app on ``conf/calibrate.yaml``)."""
    from cuetrack.calib.config import store_calibrate_schema
    from cuetrack.cli.common import run_hydra_command

    store_calibrate_schema()  # before Hydra composes: the schema is the config's first default
    run_hydra_command("calibrate", calibrate, argv)


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1:])
