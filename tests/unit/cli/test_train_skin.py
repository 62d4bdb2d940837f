"""cuetrack-train-skin: UCI and image/mask training, held-out accuracy, one-line errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.cli.train_skin import main
from cuetrack.vision.skin_model import SkinModel

SKIN_HSV = (10, 130, 200)


def _bgr(hsv):
    return cv2.cvtColor(np.array([[hsv]], np.uint8), cv2.COLOR_HSV2BGR)[0, 0]


def _uci_file(path, rng, n=400):
    skin = _bgr(SKIN_HSV).astype(int) + rng.integers(-3, 4, (n, 3))
    other = rng.integers(0, 256, (n, 3))
    other[:, 0] = rng.integers(180, 256, n)  # blue-ish: far from skin hues
    rows = [f"{b} {g} {r} 1" for b, g, r in np.clip(skin, 0, 255)]
    rows += [f"{b} {g} {r} 2" for b, g, r in other]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_uci_training_prints_size_and_accuracy(tmp_path, rng, capsys):
    out = tmp_path / "model.npz"
    assert (
        main(
            [
                "--uci",
                str(_uci_file(tmp_path / "skin.txt", rng)),
                "--out",
                str(out),
                "--bins-h",
                "15",
                "--bins-s",
                "16",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "trained on 400 skin pixels of 800" in text and "held-out accuracy" in text
    accuracy = float(text.split("held-out accuracy ")[1].split()[0])
    assert accuracy > 0.95
    model = SkinModel.load(out)
    assert model.histogram.shape == (15, 16) and "skin.txt" in model.provenance


def test_images_and_masks(tmp_path, rng, capsys):
    images, masks = tmp_path / "images", tmp_path / "masks"
    images.mkdir()
    masks.mkdir()
    for i in range(2):
        image = np.tile(_bgr((110, 200, 200)), (40, 50, 1))
        mask = np.zeros((40, 50), np.uint8)
        mask[10:30, 15:35] = 255
        image[mask > 0] = _bgr(SKIN_HSV)
        cv2.imwrite(str(images / f"p{i}.png"), image)
        cv2.imwrite(str(masks / f"p{i}.png"), mask)
    out = tmp_path / "m.npz"
    assert main(["--images", str(images), "--masks", str(masks), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "trained on 800 skin pixels of 4000" in text and "held-out accuracy 1.0000" in text
    assert SkinModel.load(out).skin_mask(cv2.imread(str(images / "p0.png")))[20, 25]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--uci", "ABSENT"], "UCI skin file not found"),
        ([], "no training data"),
        (["--images", "ABSENT", "--masks", "ABSENT"], "--images folder not found"),
        (["--uci", "SKIN", "--bins-h", "0"], "--bins-h"),
    ],
)
def test_errors_are_one_line_and_exit_2(tmp_path, rng, capsys, args, message):
    skin = _uci_file(tmp_path / "skin.txt", rng, n=10)
    args = [str(skin) if a == "SKIN" else str(tmp_path / a) if a == "ABSENT" else a for a in args]
    assert main([*args, "--out", str(tmp_path / "m.npz")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cuetrack: ") and message in err and err.count("\n") == 1


def test_missing_mask_names_the_image(tmp_path, capsys):
    (tmp_path / "i").mkdir()
    (tmp_path / "m").mkdir()
    cv2.imwrite(str(tmp_path / "i" / "a.png"), np.zeros((4, 4, 3), np.uint8))
    assert (
        main(
            [
                "--images",
                str(tmp_path / "i"),
                "--masks",
                str(tmp_path / "m"),
                "--out",
                str(tmp_path / "x.npz"),
            ]
        )
        == 2
    )
    assert "a.png" in capsys.readouterr().err
