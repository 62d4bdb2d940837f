"""The core's own components, registered through the same entry-point group as any plugin.

Factories are lazy ``"module:factory"`` references, so plugin discovery stays cheap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

from cuetrack.filtering.motion import ConstantVelocityParams
from cuetrack.filtering.particle_filter import ParticleFilterParams
from cuetrack.interfaces import Resampler
from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import (
    RegisterCalibrationLoader,
    RegisterMetric,
    RegisterMotion,
    RegisterResampler,
    RegisterTracker,
)

RESAMPLER_SUMMARIES = {
    "systematic": "systematic resampling (one uniform draw; lowest variance; default)",
    "stratified": "stratified resampling (one uniform draw per stratum)",
    "multinomial": "multinomial resampling (independent draws; the textbook baseline)",
    "residual": "residual resampling (deterministic copies, multinomial remainder)",
}


@dataclass(frozen=True)
class ResamplerFactory:
    """Factory of the built-in resampler ``name`` of :data:`cuetrack.filtering.resampling.RESAMPLERS`."""

    name: str

    def __call__(self, params: Any, context: Any) -> Resampler:
        from cuetrack.filtering.resampling import RESAMPLERS

        return cast(Resampler, RESAMPLERS[self.name])


@hookimpl
def cuetrack_register_motion_models(register: RegisterMotion) -> None:
    register(
        "constant_velocity",
        "cuetrack.filtering.motion:build_constant_velocity",
        schema=ConstantVelocityParams,
        summary="constant velocity with Gaussian noise on position, velocity and radius (Eq. 8)",
    )


@hookimpl
def cuetrack_register_resamplers(register: RegisterResampler) -> None:
    for name, summary in RESAMPLER_SUMMARIES.items():
        register(name, ResamplerFactory(name), summary=summary)


@hookimpl
def cuetrack_register_trackers(register: RegisterTracker) -> None:
    register(
        "particle_filter",
        "cuetrack.filtering.particle_filter:build_particle_filter",
        schema=ParticleFilterParams,
        summary="SIR particle filter over registered cues (Wildermann & Teich 2008)",
    )


@hookimpl
def cuetrack_register_calibration_loaders(register: RegisterCalibrationLoader) -> None:
    register(
        "opencv_yaml",
        "cuetrack.io.calibration:OpenCVYamlLoader.from_params",
        summary="calibration.yml (OpenCV FileStorage YAML)",
    )


@hookimpl
def cuetrack_register_metrics(register: RegisterMetric) -> None:
    from cuetrack.evaluation import metrics as m

    register(
        "position_error",
        m.build_position_error,
        schema=m.PositionErrorParams,
        summary="3D error vs ground truth: mean, median, RMSE, p95, capped (cm)",
    )
    register(
        "table1",
        m.build_table1,
        summary="the paper's Table 1 split: XZ-plane and Y-axis distance (cm)",
    )
    register(
        "coverage",
        m.build_coverage,
        schema=m.CoverageParams,
        summary="share of ground-truth frames with an estimate; lost frames; time to (re)acquire",
    )
    register(
        "clear_mot",
        m.build_clear_mot,
        schema=m.ClearMotParams,
        summary="CLEAR-MOT for one target: MOTP (mm), MOTA with a 500 mm match threshold",
    )
