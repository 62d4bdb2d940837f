"""Write the scene families' contact sheets: ``docs/results/families/<family>.png``.

Each sheet shows the first frame (left and right camera) of development seeds 0-7 of one family,
labelled with family, seed and split, so that one sees what a family's seed varies.

    .venv/bin/python docs/gen_contact_sheets.py                 # every family
    .venv/bin/python docs/gen_contact_sheets.py walk fast       # some
    .venv/bin/python docs/gen_contact_sheets.py --out /tmp/sheets --seeds 0 1

Figures in the docs come from the development split (seeds 0-999), never from held-out seeds.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from cuetrack.sim.families import draw_scene, list_families, split_of
from cuetrack.sim.source import SimulatedSource

THUMB = (160, 120)  # width, height of one camera's thumbnail
LABEL_HEIGHT = 16
COLUMNS = 4
SPLIT_NAMES = {"dev": "development split", "heldout": "held-out split"}


def thumbnail(image: np.ndarray) -> np.ndarray:
    """``image`` letterboxed into a THUMB-sized black tile (aspect kept)."""
    h, w = image.shape[:2]
    scale = min(THUMB[0] / w, THUMB[1] / h)
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    small = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    tile = np.zeros((THUMB[1], THUMB[0], 3), np.uint8)
    y0, x0 = (THUMB[1] - size[1]) // 2, (THUMB[0] - size[0]) // 2
    tile[y0 : y0 + size[1], x0 : x0 + size[0]] = small
    return tile


def cell(family: str, seed: int) -> np.ndarray:
    """Left and right first frames of one scene with a label line above."""
    cfg = draw_scene(family, seed)
    images = SimulatedSource(cfg).images(0)
    tiles = [
        thumbnail(im if im is not None else np.zeros((120, 160, 3), np.uint8)) for im in images
    ]
    body = np.hstack([tiles[0], np.full((THUMB[1], 2, 3), 255, np.uint8), tiles[1]])
    label = np.full((LABEL_HEIGHT, body.shape[1], 3), 255, np.uint8)
    text = (
        f"{family} seed {seed} ({SPLIT_NAMES[split_of(seed)]}) "
        f"{cfg.width}x{cfg.height} {cfg.fps:g}fps"
    )
    cv2.putText(label, text, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (0, 0, 0), 1, cv2.LINE_AA)
    return np.vstack([label, body])


def contact_sheet(family: str, seeds: list[int]) -> np.ndarray:
    """A grid of :func:`cell` of every seed, COLUMNS per row, white gaps."""
    cells = [cell(family, s) for s in seeds]
    gap = 4
    h, w = cells[0].shape[:2]
    rows = -(-len(cells) // COLUMNS)
    sheet = np.full((rows * (h + gap) + gap, COLUMNS * (w + gap) + gap, 3), 255, np.uint8)
    for k, c in enumerate(cells):
        r, col = divmod(k, COLUMNS)
        y, x = gap + r * (h + gap), gap + col * (w + gap)
        sheet[y : y + h, x : x + w] = c
    return sheet


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("families", nargs="*", default=list_families())
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(8)))
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).resolve().parent / "results" / "families"
    )
    args = parser.parse_args()
    for seed in args.seeds:
        if split_of(seed) != "dev":
            parser.error(f"seed {seed}: the docs show development seeds (0-999) only")
    args.out.mkdir(parents=True, exist_ok=True)
    for family in args.families:
        started = time.perf_counter()
        path = args.out / f"{family}.png"
        cv2.imwrite(str(path), contact_sheet(family, args.seeds), [cv2.IMWRITE_PNG_COMPRESSION, 9])
        print(f"{path} ({path.stat().st_size // 1024} KiB, {time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main()
