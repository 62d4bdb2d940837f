"""Hook implementations of the caliscope plugin (thin: the loader, and cv2, load when it is built)."""

from __future__ import annotations

from cuetrack.plugin_host.hookspecs import hookimpl
from cuetrack.plugin_host.registry import RegisterCalibrationLoader


@hookimpl
def cuetrack_register_calibration_loaders(register: RegisterCalibrationLoader) -> None:
    register(
        "caliscope",
        "cuetrack_plugins.caliscope.loader:CaliscopeLoader.from_params",
        summary="caliscope camera_array.toml (a session folder or the file); cameras by cam_id",
    )
