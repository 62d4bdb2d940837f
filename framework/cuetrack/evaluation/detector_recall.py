"""Recall of the face detectors on the frontal views of simulated scenes (exact ground truth).

A view counts when the face is turned towards that camera (``visibility.csv``) and at least
``--min-width`` pixels wide; it is *found* when a box's centre lies within half a face width of
the projected head centre and the box is 0.5-2 face widths wide; every other box is a false
box. Each detector is a face-search configuration (:class:`FaceSearchConfig`)::

    python -m cuetrack.evaluation.detector_recall walk@1 occlusion@2 --every 4

prints one row per detector: views, recall, false boxes per view and CPU milliseconds per view.
Scenes are ``FAMILY@SEED`` (rendered once into the cache). Use development seeds (below 10,000)
to choose a detector.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cuetrack.errors import CuetrackError
from cuetrack.evaluation.frontal_coverage import frontal_frames
from cuetrack.vision.face_search import FaceSearch
from cuetrack.vision.face_search_config import FaceSearchConfig

#: The detectors compared by default: name -> face-search settings.
DETECTORS: dict[str, dict[str, object]] = {
    "haar_skin": {"detector": "haar", "use_skin_roi": True},
    "haar": {"detector": "haar", "use_skin_roi": False},
    "mtcnn_plain": {"detector": "mtcnn", "use_skin_roi": False, "local_contrast": False},
    "mtcnn": {"detector": "mtcnn", "use_skin_roi": False},
}


@dataclass
class Tally:
    """Counts of one detector."""

    views: int = 0
    found: int = 0
    false_boxes: int = 0
    seconds: float = 0.0

    def row(self, name: str) -> str:
        n = max(self.views, 1)
        return (
            f"| {name} | {self.views} | {100.0 * self.found / n:.1f} | "
            f"{self.false_boxes / n:.3f} | {1000.0 * self.seconds / n:.1f} |"
        )


def found_face(boxes: np.ndarray, centre: np.ndarray, width: float) -> np.ndarray:
    """``(K,) bool``: which ``(K, 4)`` boxes are the face at pixel ``centre``, ``width`` wide."""
    centres = boxes[:, :2] + boxes[:, 2:] / 2.0
    near = np.linalg.norm(centres - centre, axis=1) < 0.5 * width
    return near & (boxes[:, 2] > 0.5 * width) & (boxes[:, 2] < 2.0 * width)


def measure(
    scenes: Sequence[str], detectors: dict[str, dict[str, object]], every: int, min_width: float
) -> dict[str, Tally]:
    """Tallies per detector over the frontal views of every ``every``-th frame of ``scenes``."""
    from cuetrack.api import open_sequence
    from cuetrack.config.build import BuildContext
    from cuetrack.plugin_host.host import default_host

    # The skin plugin's cue hands over its (default) skin model; the core ships none.
    skin = BuildContext(registry=default_host().registry).build("cue", "skin").model
    searches = {
        name: FaceSearch(FaceSearchConfig(**settings), skin_model=skin)  # type: ignore[arg-type]
        for name, settings in detectors.items()
    }
    tallies = {name: Tally() for name in detectors}
    for scene in scenes:
        family, _, seed = scene.partition("@")
        if not seed.isdigit():
            raise CuetrackError(f"scene {scene!r}: give FAMILY@SEED, e.g. walk@1")
        sequence = open_sequence(f"family:{family}", scene_seed=int(seed))
        views = frontal_frames(sequence.path)
        truth = sequence.groundtruth
        assert truth is not None  # a simulated scene always has its ground truth
        for index, frame in enumerate(sequence):
            if index % every:
                continue
            for cam, image in enumerate(frame.images):
                width = views.face_width[cam, index]
                if image is None or not views.frontal[cam, index] or width < min_width:
                    continue
                point = sequence.rig.to_camera(truth.xyz[index][None], cam)
                centre = sequence.rig.cameras[cam].project(point)[0][0]
                for name, search in searches.items():
                    start = time.process_time()
                    boxes = search.boxes_in(image)
                    tally = tallies[name]
                    tally.seconds += time.process_time() - start
                    good = found_face(boxes, centre, width)
                    tally.views += 1
                    tally.found += int(good.any())
                    tally.false_boxes += int((~good).sum())
    return tallies


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cuetrack.evaluation.detector_recall", description=__doc__.split("\n")[0]
    )
    parser.add_argument("scenes", nargs="+", help="FAMILY@SEED, e.g. walk@1 (development seeds)")
    parser.add_argument("--detectors", default=",".join(DETECTORS), help="names, comma-separated")
    parser.add_argument("--every", type=int, default=4, help="every this-many-th frame")
    parser.add_argument("--min-width", type=float, default=20.0, help="smallest face (pixels)")
    args = parser.parse_args(argv)
    unknown = [d for d in args.detectors.split(",") if d not in DETECTORS]
    if unknown or args.every < 1:
        what = f"unknown detector {unknown[0]!r}" if unknown else "--every must be >= 1"
        print(f"detector_recall: {what} (detectors: {', '.join(DETECTORS)})", file=sys.stderr)
        return 2
    chosen = {d: DETECTORS[d] for d in args.detectors.split(",")}
    try:
        tallies = measure(args.scenes, chosen, args.every, args.min_width)
    except CuetrackError as err:
        print(f"detector_recall: {err}", file=sys.stderr)
        return 2
    print("| detector | frontal views | recall (%) | false boxes per view | CPU ms per view |")
    print("|---|---:|---:|---:|---:|")
    for name, tally in tallies.items():
        print(tally.row(name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
