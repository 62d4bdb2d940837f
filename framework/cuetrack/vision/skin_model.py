"""The skin colour model of Eq. 15: a hue-saturation histogram of skin pixels.

``p(S | x) = q_skin[b(I(u))]``: the normalised histogram's value at the hue-saturation bin of a
pixel. Value (brightness) is ignored, and unlike the body histograms of Eq. 12 every pixel is
looked up by its hue-saturation bin (there is no grey/dark value bin): skin almost never has
S <= 0.1 or V <= 0.2 (none of the 50,859 UCI skin pixels does), so such pixels simply land in bins
of near-zero skin probability.

Normalisation: the histogram sums to 1 over its ``n_h * n_s`` bins (960 by default), so a bin's
value is the fraction of the training skin pixels that fell into it; the uniform density is
``1 / 960 = 0.00104``. The paper's detection threshold 0.006 (:meth:`SkinModel.skin_mask`) is
read in this normalisation: "bins that hold at least 0.6 % of the skin mass", 5.8 times the
uniform density. On the shipped UCI model 33 of its 63 occupied bins pass, holding 97 % of the
skin mass; held-out accuracy is 0.992 (true positive rate 0.967, false positive rate 0.0015).
Normalising to max = 1 would make 0.006 keep almost every bin in which skin was ever seen (its
equivalent sum-1 threshold is 0.0004), which is too permissive for a noisier training set.
"""

from __future__ import annotations

import zipfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from cuetrack.errors import DataError
from cuetrack.interfaces import Frame
from cuetrack.vision.colour import frame_hsv, hue_bin, level_bin

FORMAT_VERSION = 1
REQUIRED_KEYS = ("histogram", "n_h", "n_s", "format_version", "provenance")

PAPER_SKIN_THRESHOLD = 0.006


@dataclass(frozen=True, eq=False)
class SkinModel:
    """A normalised hue-saturation skin histogram (Eq. 15).

    Attributes
    ----------
    histogram : (n_h, n_s) float64
        Non-negative, sums to 1. ``histogram[h_bin, s_bin]`` with OpenCV 8-bit hue bins
        ``h * n_h // 180`` and saturation bins ``s * n_s // 256``.
    provenance : str
        Where the model came from (data set, size, date); stored in the file.
    """

    histogram: np.ndarray
    provenance: str = ""

    def __post_init__(self) -> None:
        hist = np.asarray(self.histogram, dtype=np.float64)
        _check_histogram(hist)
        object.__setattr__(self, "histogram", hist)
        # Lookup table over raw (H, S): index (H << 8) | S; hue codes 180..255 wrap like hue_bin.
        h = np.arange(256)
        table = hist[hue_bin(h, self.n_h)[:, None], level_bin(h, self.n_s)[None, :]]
        object.__setattr__(self, "_table", np.ascontiguousarray(table, dtype=np.float32).ravel())

    @property
    def n_h(self) -> int:
        return int(self.histogram.shape[0])

    @property
    def n_s(self) -> int:
        return int(self.histogram.shape[1])

    # -- construction --------------------------------------------------------------------------

    @classmethod
    def from_pixels(
        cls, bgr: np.ndarray, n_h: int = 30, n_s: int = 32, provenance: str = ""
    ) -> SkinModel:
        """Train from skin pixels.

        Parameters
        ----------
        bgr : (M, 3) uint8 BGR
            Skin pixels (M >= 1).
        n_h, n_s : int
            Hue and saturation bins (paper: 30 x 32).
        """
        bgr = np.asarray(bgr)
        if bgr.ndim != 2 or bgr.shape[1] != 3 or bgr.shape[0] == 0:
            raise ValueError(f"expected (M, 3) BGR skin pixels with M >= 1, got shape {bgr.shape}")
        hsv = cv2.cvtColor(bgr.astype(np.uint8).reshape(-1, 1, 3), cv2.COLOR_BGR2HSV).reshape(-1, 3)
        index = hue_bin(hsv[:, 0], n_h) * n_s + level_bin(hsv[:, 1], n_s)
        counts = np.bincount(index, minlength=n_h * n_s).astype(np.float64)
        text = provenance or f"{bgr.shape[0]} skin pixels"
        return cls(counts.reshape(n_h, n_s) / counts.sum(), text)

    @classmethod
    def from_uci_file(cls, path: str | Path, n_h: int = 30, n_s: int = 32) -> SkinModel:
        """Train from the UCI Skin Segmentation file (lines ``B G R label``, label 1 = skin)."""
        pixels, labels = read_uci_file(path)
        skin = pixels[labels == 1]
        if skin.shape[0] == 0:
            raise DataError("no skin pixels (label 1) in the file", path=path)
        return cls.from_pixels(
            skin,
            n_h,
            n_s,
            provenance=f"UCI Skin Segmentation ({Path(path).name}): {skin.shape[0]} skin pixels",
        )

    @classmethod
    def from_images(
        cls,
        images: Iterable[np.ndarray],
        masks: Iterable[np.ndarray],
        n_h: int = 30,
        n_s: int = 32,
        provenance: str = "",
    ) -> SkinModel:
        """Train from images and their skin masks.

        Parameters
        ----------
        images : iterable of (H, W, 3) uint8 BGR
        masks : iterable of (H, W) bool or uint8 (non-zero = skin), same sizes as the images
        """
        chunks = []
        for i, (image, mask) in enumerate(zip(images, masks, strict=True)):
            mask = np.asarray(mask)
            if mask.shape[:2] != image.shape[:2]:
                raise ValueError(f"mask {i} has shape {mask.shape[:2]}, image {image.shape[:2]}")
            selected = mask[..., 0] if mask.ndim == 3 else mask
            chunks.append(image[selected.astype(bool)])
        pixels = np.concatenate(chunks) if chunks else np.empty((0, 3), np.uint8)
        if pixels.shape[0] == 0:
            raise ValueError("the masks select no skin pixels")
        text = provenance or f"{len(chunks)} images, {pixels.shape[0]} skin pixels"
        return cls.from_pixels(pixels, n_h, n_s, provenance=text)

    # -- files ---------------------------------------------------------------------------------

    def save(self, path: str | Path, *, overwrite: bool = True) -> None:
        """Write the model as ``.npz``: histogram, n_h, n_s, format_version, provenance.

        Written through a temporary file and a rename (:mod:`cuetrack.io.atomic`); with
        ``overwrite=False`` an existing file is kept (DataError).
        """
        import io

        from cuetrack.io.atomic import atomic_write_bytes

        buffer = io.BytesIO()  # a file object: np.savez would otherwise append ".npz"
        np.savez_compressed(
            buffer,
            histogram=self.histogram,
            n_h=np.int64(self.n_h),
            n_s=np.int64(self.n_s),
            format_version=np.int64(FORMAT_VERSION),
            provenance=np.str_(self.provenance),
        )
        atomic_write_bytes(path, buffer.getvalue(), overwrite=overwrite)

    @classmethod
    def load(cls, path: str | Path) -> SkinModel:
        """Read a model written by :meth:`save`; any problem is a one-line :class:`DataError`."""
        from cuetrack.io.limits import check_archive_size

        path = Path(path)
        if not path.is_file():
            raise DataError("skin model file not found", path=path)
        check_archive_size(path)  # before np.load: a small file may expand to gigabytes
        try:
            loaded = np.load(path, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise DataError("not a skin model: an .npy array, not an .npz archive", path=path)
            with loaded as data:
                missing = [k for k in REQUIRED_KEYS if k not in data.files]
                if missing:
                    raise DataError(
                        f"not a skin model: missing key(s) {', '.join(missing)}", path=path
                    )
                version = int(data["format_version"])
                hist = np.asarray(data["histogram"], dtype=np.float64)
                n_h, n_s = int(data["n_h"]), int(data["n_s"])
                provenance = str(data["provenance"])
        except DataError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, TypeError) as exc:
            raise DataError(
                f"not a readable .npz skin model ({type(exc).__name__})", path=path
            ) from None
        if version != FORMAT_VERSION:
            raise DataError(
                f"unsupported skin model format_version {version} (expected {FORMAT_VERSION})",
                path=path,
            )
        if hist.shape != (n_h, n_s):
            raise DataError(
                f"histogram has shape {hist.shape}, expected (n_h, n_s) = ({n_h}, {n_s})", path=path
            )
        try:
            _check_histogram(hist)
        except ValueError as exc:
            raise DataError(str(exc), path=path) from None
        return cls(hist, provenance)

    # -- use -----------------------------------------------------------------------------------

    def probability_of_hsv(self, h: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``q_skin`` of 8-bit hues and saturations (integer arrays of one shape): float32."""
        key = (np.asarray(h, dtype=np.intp) << 8) | np.asarray(s, dtype=np.intp)
        return np.take(self._table, key)  # type: ignore[attr-defined]

    def probability_image_hsv(self, hsv: np.ndarray) -> np.ndarray:
        """``(H, W) float32`` skin probability of an ``(H, W, 3) uint8`` HSV image."""
        return self.probability_of_hsv(hsv[..., 0], hsv[..., 1])

    def probability_image(self, bgr: np.ndarray) -> np.ndarray:
        """``(H, W) float32`` skin probability ``q_skin[b(pixel)]`` of an ``(H, W, 3) uint8`` BGR image."""
        return self.probability_image_hsv(cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV))

    def skin_mask(self, bgr: np.ndarray, threshold: float = PAPER_SKIN_THRESHOLD) -> np.ndarray:
        """``(H, W) bool``: pixels whose skin probability is at least ``threshold``.

        The default 0.006 is the paper's (Sec. 6); with this model's sum-1 normalisation it keeps
        the bins holding at least 0.6 % of the training skin pixels (see the module docstring).
        """
        return self.probability_image(bgr) >= threshold

    def classify_pixels(
        self, bgr: np.ndarray, threshold: float = PAPER_SKIN_THRESHOLD
    ) -> np.ndarray:
        """``(M,) bool`` skin decision for ``(M, 3) uint8`` BGR pixels."""
        hsv = cv2.cvtColor(np.asarray(bgr, np.uint8).reshape(-1, 1, 3), cv2.COLOR_BGR2HSV).reshape(
            -1, 3
        )
        return self.probability_of_hsv(hsv[:, 0], hsv[:, 1]) >= threshold


def frame_skin_probability(frame: Frame, cam: int, model: SkinModel) -> np.ndarray | None:
    """``(H, W) float32`` skin probability image of camera ``cam``, memoised per frame and model."""

    def compute() -> np.ndarray | None:
        hsv = frame_hsv(frame, cam)
        return None if hsv is None else model.probability_image_hsv(hsv)

    return frame.cache.get(("skin_probability", cam, id(model)), compute)


def read_uci_file(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read the UCI Skin Segmentation text file.

    Returns
    -------
    pixels : (M, 3) uint8 BGR
    labels : (M,) int64 (1 = skin, 2 = non-skin)
    """
    path = Path(path)
    if not path.is_file():
        raise DataError("UCI skin file not found", path=path)
    try:
        data = np.loadtxt(path, dtype=np.int64, ndmin=2)
    except ValueError as exc:
        raise DataError(
            f"not a UCI skin file (lines 'B G R label'): {str(exc).splitlines()[0]}", path=path
        ) from None
    if data.shape[0] == 0 or data.shape[1] != 4:
        raise DataError(f"expected 4 columns 'B G R label', got {data.shape[1]}", path=path)
    if data[:, :3].min() < 0 or data[:, :3].max() > 255:
        raise DataError("colour values outside [0, 255]", path=path)
    if not np.isin(data[:, 3], (1, 2)).all():
        raise DataError("labels must be 1 (skin) or 2 (non-skin)", path=path)
    return data[:, :3].astype(np.uint8), data[:, 3]


def _check_histogram(hist: np.ndarray) -> None:
    if hist.ndim != 2 or min(hist.shape) < 1:
        raise ValueError(f"skin histogram must be 2-d (n_h, n_s), got shape {hist.shape}")
    if hist.shape[0] > 180 or hist.shape[1] > 256:
        raise ValueError(f"skin histogram shape {hist.shape} exceeds (180, 256) bins")
    if not np.all(np.isfinite(hist)):
        raise ValueError("skin histogram has NaN or infinite values")
    if np.any(hist < 0):
        raise ValueError("skin histogram has negative values")
    total = float(hist.sum())
    if abs(total - 1.0) > 1e-6:
        raise ValueError(f"skin histogram is not normalised (sums to {total:.6g}, expected 1)")
