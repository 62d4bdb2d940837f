"""``cuetrack-train-skin``: train a hue-saturation skin model (Eq. 15) and save it as ``.npz``.

Every option is ``key=value`` like the other commands' (``out=skin.npz``, ``bins_h=30``,
``overwrite=true``) or the flag of the same name (``--out skin.npz``, ``--bins-h 30``).

Examples::

    cuetrack-train-skin uci=Skin_NonSkin.txt out=skin.npz [bins_h=30 bins_s=32]
    cuetrack-train-skin images=DIR masks=DIR out=skin.npz
    cuetrack-train-skin --uci Skin_NonSkin.txt --out skin.npz --overwrite   # replace skin.npz

Masks have the same file stem as their image (any format ``cv2.imread`` reads); white (> 127) is
skin. The command prints the training size and the accuracy on a held-out half of the labelled
pixels (a seeded 50/50 split: train on one half, classify the other with the paper's threshold),
then trains the saved model on all the skin pixels.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cuetrack.cli.common import cli_entry
from cuetrack.errors import CuetrackError, DataError
from cuetrack.vision.skin_model import PAPER_SKIN_THRESHOLD, SkinModel, read_uci_file

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm", ".webp")


def build_parser() -> argparse.ArgumentParser:
    from cuetrack.cli.help import clean_doc, version_line

    parser = argparse.ArgumentParser(
        prog="cuetrack-train-skin",
        description=clean_doc(__doc__ or ""),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=version_line("cuetrack-train-skin"))
    source = parser.add_argument_group("training data (either --uci or --images with --masks)")
    source.add_argument(
        "--uci", type=Path, help="UCI Skin Segmentation file: lines 'B G R label', 1 = skin"
    )
    source.add_argument("--images", type=Path, help="folder of BGR images")
    source.add_argument(
        "--masks", type=Path, help="folder of skin masks (same stem as the image; white = skin)"
    )
    parser.add_argument("--out", type=Path, required=True, help="model file to write (.npz)")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing model file at --out"
    )
    parser.add_argument("--bins-h", type=int, default=30, help="hue bins (default 30)")
    parser.add_argument("--bins-s", type=int, default=32, help="saturation bins (default 32)")
    parser.add_argument(
        "--threshold",
        type=float,
        default=PAPER_SKIN_THRESHOLD,
        help=f"skin threshold for the held-out accuracy (default {PAPER_SKIN_THRESHOLD}, the paper's)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the 50/50 split (default 0)")
    parser.add_argument(
        "--provenance", default="", help="text appended to the model's provenance (e.g. a citation)"
    )
    return parser


def load_image_masks(images_dir: Path, masks_dir: Path) -> tuple[np.ndarray, np.ndarray, int]:
    """Labelled pixels of every image that has a mask.

    Returns
    -------
    pixels : (M, 3) uint8 BGR
    labels : (M,) bool, True = skin
    n_images : int
    """
    import cv2

    for folder, what in ((images_dir, "--images"), (masks_dir, "--masks")):
        if not folder.is_dir():
            raise DataError(f"{what} folder not found", path=folder)
    masks = {p.stem: p for p in sorted(masks_dir.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES}
    images = [p for p in sorted(images_dir.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES]
    pixel_chunks, label_chunks = [], []
    for image_path in images:
        mask_path = masks.get(image_path.stem)
        if mask_path is None:
            raise DataError(f"no mask named '{image_path.stem}.*' in {masks_dir}", path=image_path)
        image = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
        if image is None:
            raise DataError("cannot read image", path=image_path)
        mask = cv2.imread(str(mask_path), cv2.IMREAD_GRAYSCALE)
        if mask is None:
            raise DataError("cannot read mask", path=mask_path)
        if mask.shape != image.shape[:2]:
            raise DataError(
                f"mask is {mask.shape[1]}x{mask.shape[0]}, image {image.shape[1]}x{image.shape[0]}",
                path=mask_path,
            )
        pixel_chunks.append(image.reshape(-1, 3))
        label_chunks.append(mask.ravel() > 127)
    if not pixel_chunks:
        raise DataError("no images found", path=images_dir)
    return np.concatenate(pixel_chunks), np.concatenate(label_chunks), len(pixel_chunks)


def held_out_accuracy(
    pixels: np.ndarray,
    is_skin: np.ndarray,
    n_h: int,
    n_s: int,
    threshold: float,
    rng: np.random.Generator,
) -> dict[str, float]:
    """Train on a random half of the labelled pixels, classify the other half.

    Returns accuracy, true positive rate (skin found) and false positive rate (non-skin called skin).
    """
    order = rng.permutation(pixels.shape[0])
    train, test = order[: order.size // 2], order[order.size // 2 :]
    train_skin = pixels[train][is_skin[train]]
    if train_skin.shape[0] == 0:
        raise DataError("the training half has no skin pixels")
    model = SkinModel.from_pixels(train_skin, n_h, n_s)
    predicted = model.classify_pixels(pixels[test], threshold)
    truth = is_skin[test]
    return {
        "accuracy": float(np.mean(predicted == truth)),
        "tpr": float(predicted[truth].mean()) if truth.any() else float("nan"),
        "fpr": float(predicted[~truth].mean()) if (~truth).any() else float("nan"),
        "n_test": float(test.size),
    }


def check_out(args: argparse.Namespace) -> None:
    """Refuse, before any work, an --out that is a folder, an input, or an existing model."""
    from cuetrack.io.atomic import refuse_input_overlap

    out: Path = args.out
    refuse_input_overlap(out, [args.uci, args.images, args.masks], "--out")
    if out.is_dir():
        raise DataError("--out is a folder; give a file name such as skin.npz", path=out)
    if out.exists() and not args.overwrite:
        raise DataError(
            "--out exists; choose another file or pass --overwrite to replace it", path=out
        )
    if not out.absolute().parent.is_dir():
        raise DataError("output folder does not exist", path=out.absolute().parent)


def run(args: argparse.Namespace) -> str:
    check_out(args)
    if args.uci is not None and (args.images is not None or args.masks is not None):
        raise CuetrackError("give either --uci or --images with --masks, not both")
    if not (1 <= args.bins_h <= 180):
        raise CuetrackError(f"--bins-h must be in [1, 180], got {args.bins_h}")
    if not (1 <= args.bins_s <= 256):
        raise CuetrackError(f"--bins-s must be in [1, 256], got {args.bins_s}")
    if args.uci is not None:
        pixels, labels = read_uci_file(args.uci)
        is_skin = labels == 1
        provenance = f"UCI Skin Segmentation ({args.uci.name})"
    elif args.images is not None and args.masks is not None:
        pixels, is_skin, n_images = load_image_masks(args.images, args.masks)
        provenance = f"{n_images} images from {args.images.name} with masks from {args.masks.name}"
    else:
        raise CuetrackError("no training data: give --uci FILE, or --images DIR and --masks DIR")
    n_skin = int(is_skin.sum())
    if n_skin == 0:
        raise DataError("the training data has no skin pixels", path=args.uci or args.masks)
    scores = held_out_accuracy(
        pixels, is_skin, args.bins_h, args.bins_s, args.threshold, np.random.default_rng(args.seed)
    )
    model = SkinModel.from_pixels(
        pixels[is_skin],
        args.bins_h,
        args.bins_s,
        provenance=f"{provenance}: {n_skin} skin pixels, {args.bins_h}x{args.bins_s} HS bins"
        + (f"; {args.provenance}" if args.provenance else ""),
    )
    model.save(args.out, overwrite=args.overwrite)
    return (
        f"trained on {n_skin} skin pixels of {pixels.shape[0]} labelled ({args.bins_h}x{args.bins_s} bins)\n"
        f"held-out accuracy {scores['accuracy']:.4f} (skin found {scores['tpr']:.4f}, "
        f"non-skin called skin {scores['fpr']:.4f}) on {int(scores['n_test'])} pixels, "
        f"threshold {args.threshold:g}\n"
        f"wrote {args.out}"
    )


@cli_entry
def main(argv: Sequence[str] | None = None) -> int:
    from cuetrack.cli.help import key_values_as_flags

    parser = build_parser()
    try:
        args = parser.parse_args(
            key_values_as_flags(sys.argv[1:] if argv is None else argv, parser)
        )
        print(run(args))
    except CuetrackError as exc:
        print(f"cuetrack: {exc}", file=sys.stderr)
        return exc.exit_code
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
