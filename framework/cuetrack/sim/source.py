"""``SimulatedSource``: a scenario rendered on the fly as a :class:`cuetrack.interfaces.Source`."""

from __future__ import annotations

import os
import zlib
from collections.abc import Iterator
from typing import Any

import numpy as np
from omegaconf import DictConfig

from cuetrack.interfaces import Frame
from cuetrack.sim.config import compose_config
from cuetrack.sim.render import RenderedFrame, StereoRenderer
from cuetrack.sim.scene import Scene
from cuetrack.sim.schema import FaultConfig, ScenarioConfig, SimulateConfig

_FRAME_STREAM = zlib.crc32(b"sim.frame")


def frame_rng(seed: int, frame_index: int) -> np.random.Generator:
    """The generator of frame ``frame_index``'s flicker and noise: independent of render order."""
    return np.random.default_rng(
        np.random.SeedSequence(int(seed), spawn_key=(_FRAME_STREAM, int(frame_index)))
    )


class SimulatedSource:
    """Renders a scenario frame by frame; nothing is written, memory stays flat.

    Parameters
    ----------
    scenario : str, path, ScenarioConfig, dict, DictConfig or SimulateConfig
        A shipped scenario name (``"walk"``), a scenario YAML file, a scenario config, or a full
        :class:`SimulateConfig` (then ``seed``, ``n_frames`` and ``overrides`` must be omitted).
    seed : int
    n_frames : int or None
        None: the scenario's duration times fps.
    loop_frames : int or None
        Render only the first ``loop_frames`` frames (once, kept in memory) and deliver them over
        and over with increasing timestamps: a stream of ``n_frames`` frames for long-run (soak)
        tests at the cost of ``loop_frames`` renders. The ground truth loops with the images;
        a scenario whose trajectory ends where it starts loops without a jump.
    **overrides
        :class:`SimulateConfig` fields (``fps=30, width=320, camera={"baseline": 0.3}``).

    Attributes
    ----------
    config : SimulateConfig
    rig : Rig
    name : str
    fps : float
    description : str
    groundtruth : GroundTruth
        Every frame's head centre and radius (what ``groundtruth.csv`` of the folder holds).

    Raises
    ------
    ConfigError
        A bad config, or a head that is outside both views in every frame.

    Examples
    --------
    >>> source = SimulatedSource("walk", seed=1, n_frames=3, width=160, height=120)
    >>> [f.index for f in source]
    [0, 1, 2]
    """

    def __init__(
        self,
        scenario: str
        | os.PathLike[str]
        | ScenarioConfig
        | SimulateConfig
        | dict
        | DictConfig = "walk",
        seed: int = 0,
        n_frames: int | None = None,
        *,
        loop_frames: int | None = None,
        **overrides: Any,
    ) -> None:
        if isinstance(scenario, SimulateConfig):
            if overrides or n_frames is not None or seed != 0:
                raise TypeError("pass either a SimulateConfig or scenario/seed/overrides, not both")
            from cuetrack.sim.config import validate

            validate(scenario)
            cfg = scenario
        else:
            cfg = compose_config(scenario, seed=seed, n_frames=n_frames, **overrides)
        self.config = cfg
        self.scene = Scene(cfg)
        self.scene.check_visible()
        self.rig = self.scene.rig
        self.name = cfg.scenario.name
        self.description = cfg.scenario.description
        self.fps = self.scene.fps
        self._renderer: StereoRenderer | None = None
        self._frozen: dict[tuple[int, int], np.ndarray] = {}
        if loop_frames is not None and not 1 <= loop_frames <= len(self):
            raise ValueError(f"loop_frames must be in 1..{len(self)}, got {loop_frames}")
        self.loop_frames = loop_frames
        self._looped: dict[int, RenderedFrame] = {}

    @property
    def renderer(self) -> StereoRenderer:
        """The renderer (its background is built on first use)."""
        if self._renderer is None:
            self._renderer = StereoRenderer(self.scene)
        return self._renderer

    def __len__(self) -> int:
        return self.scene.n_frames

    def timestamp(self, frame_index: int) -> float:
        """Seconds: ``frame_index / fps``."""
        return self.scene.time_of(frame_index)

    def truth_at(self, frame_index: int) -> np.ndarray | None:
        """``(4,)`` head centre (left-camera metres) and radius, or None outside the sequence."""
        if not 0 <= frame_index < len(self):
            return None
        return self.scene.truth(self.timestamp(self._rendered_index(frame_index)))

    def truth_table(self) -> np.ndarray:
        """``(F, 4)`` ground truth of every frame (x, y, z, r)."""
        table = self.scene.truth_table()
        if self.loop_frames is None:
            return table
        return table[np.arange(len(self)) % self.loop_frames]

    def _rendered_index(self, frame_index: int) -> int:
        """The frame whose pixels frame ``frame_index`` shows (itself unless looping)."""
        return frame_index if self.loop_frames is None else frame_index % self.loop_frames

    @property
    def groundtruth(self) -> Any:
        """Every frame's truth as a :class:`cuetrack.io.groundtruth.GroundTruth` (as a folder's)."""
        from cuetrack.io.groundtruth import GroundTruth

        table = self.truth_table()
        return GroundTruth(np.arange(len(self)), table[:, :3], table[:, 3])

    def render(self, frame_index: int) -> RenderedFrame:
        """Render frame ``frame_index`` without faults: images, label images, head visibility."""
        if not 0 <= frame_index < len(self):
            raise IndexError(f"frame {frame_index} outside 0..{len(self) - 1}")
        index = self._rendered_index(frame_index)
        if self.loop_frames is None:
            return self.renderer.render(index, frame_rng(self.config.seed, index))
        if index not in self._looped:
            self._looped[index] = self.renderer.render(index, frame_rng(self.config.seed, index))
        return self._looped[index]

    def _fault(self, camera: int, t: float) -> FaultConfig | None:
        for fault in self.config.scenario.faults:
            if fault.camera == camera and fault.t0 <= t < fault.t1:
                return fault
        return None

    def images(
        self, frame_index: int, rendered: RenderedFrame | None = None
    ) -> tuple[np.ndarray | None, ...]:
        """The images a camera delivers at ``frame_index``, faults applied (None: no image)."""
        rendered = self.render(frame_index) if rendered is None else rendered
        t = self.timestamp(frame_index)
        out: list[np.ndarray | None] = []
        for camera, image in enumerate(rendered.images):
            fault = self._fault(camera, t)
            if fault is None:
                out.append(image)
            elif fault.kind == "black":
                out.append(np.zeros_like(image))
            elif fault.kind == "missing":
                out.append(None)
            else:  # frozen: the last image before the fault began
                out.append(self._frozen_image(camera, fault))
        return tuple(out)

    def _frozen_image(self, camera: int, fault: FaultConfig) -> np.ndarray:
        last = max(0, int(np.ceil(fault.t0 * self.fps)) - 1)
        key = (camera, last)
        if key not in self._frozen:
            self._frozen[key] = self.render(last).images[camera]
        return self._frozen[key]

    def frame(self, frame_index: int) -> Frame:
        """Frame ``frame_index`` as the trackers see it."""
        return Frame(frame_index, self.timestamp(frame_index), self.images(frame_index))

    def __iter__(self) -> Iterator[Frame]:
        for index in range(len(self)):
            yield self.frame(index)

    def __repr__(self) -> str:
        cfg = self.config
        return (
            f"SimulatedSource({self.name!r}, seed={cfg.seed}, n_frames={len(self)}, "
            f"{cfg.width}x{cfg.height} @ {cfg.fps:g} fps"
            + ("" if self.loop_frames is None else f", loop_frames={self.loop_frames}")
            + ")"
        )
