"""Write the scene families' contact sheets: ``docs/results/families/<family>.png``.

Each sheet shows the first frame (left camera; with --right the right camera beside it) of
development seeds 0-7 of one family, labelled with family, seed, split, image size and frame
rate, so that one sees what a family's seed varies.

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
LABEL_HEIGHT = 38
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


def cell(family: str, seed: int, right: bool = False) -> np.ndarray:
    """The first frame of one scene (left camera, or left and right) under a three-line label."""
    cfg = draw_scene(family, seed)
    images = SimulatedSource(cfg).images(0)
    blank = np.zeros((THUMB[1], THUMB[0], 3), np.uint8)
    tiles = [thumbnail(im) if im is not None else blank for im in images[: 2 if right else 1]]
    gap = np.full((THUMB[1], 2, 3), 255, np.uint8)
    body = np.hstack([tiles[0], gap, tiles[1]]) if right else tiles[0]
    label = np.full((LABEL_HEIGHT, body.shape[1], 3), 255, np.uint8)
    lines = (
        f"{family}, seed {seed}",
        SPLIT_NAMES[split_of(seed)],
        f"{cfg.width}x{cfg.height}, {cfg.fps:g} fps, {cfg.scenario.duration:g} s",
    )
    for k, text in enumerate(lines):
        cv2.putText(
            label, text, (2, 10 + 12 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.32, (0, 0, 0), 1, cv2.LINE_AA
        )
    return np.vstack([label, body])


def contact_sheet(family: str, seeds: list[int], right: bool = False) -> np.ndarray:
    """A grid of :func:`cell` of every seed, COLUMNS per row, white gaps."""
    cells = [cell(family, s, right) for s in seeds]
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
    parser.add_argument("--right", action="store_true", help="show the right camera too")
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
        cv2.imwrite(
            str(path),
            contact_sheet(family, args.seeds, args.right),
            [cv2.IMWRITE_PNG_COMPRESSION, 9],
        )
        print(f"{path} ({path.stat().st_size // 1024} KiB, {time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main()
