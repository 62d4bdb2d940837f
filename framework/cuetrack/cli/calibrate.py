"""``cuetrack-calibrate``: stereo calibration from chessboard views, written as calibration.yml.

    cuetrack-calibrate left='DIR/left*.jpg' right='DIR/right*.jpg' \\
        board.columns=9 board.rows=6 board.square=0.025 output=calibration.yml
    cuetrack-calibrate left=left.mp4 right=right.mp4 every=10 board.columns=9 board.rows=6 \\
        board.square=0.025 output=calibration.yml

``board.columns`` and ``board.rows`` count inner corners; ``board.square`` is in metres. Nothing is
written unless every check passes, and an existing ``output`` is kept unless ``overwrite=true``.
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

    from cuetrack.calib.config import CalibrateConfig, ChessboardConfig

    known = {f.name for f in fields(CalibrateConfig)}
    known_board = {f.name for f in fields(ChessboardConfig)}
    extra = sorted(set(cfg.keys()) - known)
    extra += sorted(f"board.{k}" for k in set(cfg.board.keys()) - known_board)
    if extra:
        raise ConfigError(
            f"unknown config key '{extra[0]}'; known: {', '.join(sorted(known - {'board'}))}, "
            f"{', '.join(f'board.{k}' for k in sorted(known_board))}"
        )


def report_lines(result: Any, source: str) -> list[str]:
    """The human-readable summary of a :class:`~cuetrack.calib.zhang.StereoCalibration`."""
    n_used, n_rejected = len(result.used_pairs), len(result.rejected_pairs)
    lines = [
        f"pairs: {n_used} used, {n_rejected} rejected (board not found) "
        f"of {n_used + n_rejected} under {source}"
    ]
    if result.rejected_pairs:
        lines.append(f"rejected: {', '.join(result.rejected_pairs)}")
    for side, rms, camera in (
        ("left ", result.rms_left, result.rig.cameras[0]),
        ("right", result.rms_right, result.rig.cameras[1]),
    ):
        K = camera.K
        lines.append(
            f"{side} camera: RMS {rms:.3f} px   fx {K[0, 0]:.1f}  fy {K[1, 1]:.1f}  "
            f"cx {K[0, 2]:.1f}  cy {K[1, 2]:.1f}   ({camera.width}x{camera.height})"
        )
    worst = int(np.argmax(result.per_view_errors.max(axis=1)))
    lines.append(
        f"stereo: RMS {result.rms_stereo:.3f} px (worst pair {result.used_pairs[worst]}: "
        f"{result.per_view_errors[worst].max():.3f} px)"
    )
    direction = result.baseline_direction
    axis = "xyz"[int(np.argmax(np.abs(direction)))]
    lines.append(
        f"baseline: |T| = {result.baseline:.4f} m ({result.baseline / result.square:.3f} squares), "
        f"direction ({direction[0]:+.3f}, {direction[1]:+.3f}, {direction[2]:+.3f}), "
        f"mostly along {axis}"
    )
    return lines


def calibrate(cfg: Any) -> None:
    """The Hydra task: validate, calibrate, report, then (only then) write ``cfg.output``."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from cuetrack.calib.zhang import calibrate_stereo, check_board
    from cuetrack.io.atomic import atomic_write_text
    from cuetrack.io.calibration import validate_rig, write_calibration

    check_known_keys(cfg)
    missing = sorted(OmegaConf.missing_keys(cfg))
    if missing:
        raise ConfigError(f"missing required key(s) {', '.join(missing)}; usage: {USAGE}")
    check_board(cfg.board.columns, cfg.board.rows, cfg.board.square)
    output = resolve_path(cfg.output)
    check_output(output, cfg.overwrite)
    left, right = resolve_path(cfg.left), resolve_path(cfg.right)

    result = calibrate_stereo(
        str(left), str(right), cfg.board.columns, cfg.board.rows, cfg.board.square, every=cfg.every
    )
    validate_rig(result.rig, output)
    lines = report_lines(result, str(left))
    for line in lines:
        print(line)
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    atomic_write_text(run_dir / "report.txt", "\n".join(lines) + "\n")

    check_output(output, cfg.overwrite)  # again: the file may have appeared meanwhile
    write_calibration(output, result.rig)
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
