"""Recolouring a face photo to a skin tone: the skin changes, eyes and teeth stay bright."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cuetrack.sim import config as sim_config
from cuetrack.sim import textures
from cuetrack.sim.config import FACE_RECOLOUR_VERSION, compose_config, config_hash
from cuetrack.sim.families import SKIN_TONES, draw_scene

DARKEST, LIGHTEST = SKIN_TONES[-1], SKIN_TONES[0]


def _bgr(text: str) -> tuple[float, float, float]:
    r, g, b = (int(text[i : i + 2], 16) / 255.0 for i in (1, 3, 5))
    return (b, g, r)


def _lab(bgr: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(np.asarray(bgr, np.float32), cv2.COLOR_BGR2Lab)


def _feature_contrast(image: np.ndarray, name: str) -> float:
    """Grey level of the brightest eye and mouth pixels (98th percentile) above the skin's median."""
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    h, w = grey.shape
    features = textures._soft_boxes(h, w, textures.EYES_AND_MOUTH) > 0.99
    skin = textures.face_skin_weight(name) > 0.8
    return float(np.percentile(grey[features], 98) - np.median(grey[skin]))


@pytest.mark.parametrize("name", textures.list_faces())
def test_dark_skin_keeps_the_eyes_and_teeth_bright(name):
    photo, _ = textures.face_texture(name)
    recoloured = textures.recolour_face(name, _bgr(DARKEST))
    multiplied = np.clip(
        photo * (np.array(_bgr(DARKEST)) / np.median(textures._cheeks(photo), 0)), 0, 1
    )
    # Eye whites and teeth stand out of dark skin at least as much as out of the photo's own...
    assert _feature_contrast(recoloured, name) >= 0.9 * _feature_contrast(photo, name)
    # ... where multiplying every pixel by the colour ratio dims them with the skin.
    assert _feature_contrast(multiplied.astype(np.float32), name) < 0.8 * _feature_contrast(
        photo, name
    )


@pytest.mark.parametrize("tone", [DARKEST, SKIN_TONES[3], LIGHTEST])
@pytest.mark.parametrize("name", textures.list_faces())
def test_the_skin_takes_the_target_colour(name, tone):
    recoloured = textures.recolour_face(name, _bgr(tone))
    skin = textures.face_skin_weight(name) > 0.8
    assert skin.mean() > 0.15  # the mask finds the skin of every photo
    target = _lab(np.array(_bgr(tone)).reshape(1, 1, 3))[0, 0]
    delta_e = np.linalg.norm(_lab(recoloured)[skin].mean(axis=0) - target)
    assert delta_e < 6.0, f"{name} in {tone}: skin mean is {delta_e:.1f} Lab units off"
    # Shading survives: the skin is not one flat colour.
    assert _lab(recoloured)[skin][:, 0].std() > 1.0


def test_only_the_skin_changes_chroma():
    name = textures.DEFAULT_FACE
    photo, _ = textures.face_texture(name)
    recoloured = textures.recolour_face(name, _bgr(DARKEST))
    weight = textures.face_skin_weight(name)
    not_skin = (weight < 0.01) & (_lab(photo)[..., 0] > 20) & (_lab(recoloured)[..., 0] > 20)
    assert not_skin.sum() > 100
    chroma = np.abs(_lab(recoloured)[..., 1:] - _lab(photo)[..., 1:])[not_skin]
    assert np.median(chroma) < 1.0


def test_recoloured_family_faces_have_their_own_cache_key(monkeypatch):
    """A family scene (chosen face photos) hashes with the recolouring's version, so renders of
    an older recolouring are not served from the cache; a shipped scenario (the default photo,
    multiplied as before) hashes without it, so its cache folder keeps its name."""
    family = draw_scene("walk", 0)
    scenario = compose_config("distractor", seed=0, n_frames=2, width=96, height=72)
    before = config_hash(family), config_hash(scenario)
    monkeypatch.setattr(sim_config, "FACE_RECOLOUR_VERSION", FACE_RECOLOUR_VERSION + 1)
    assert config_hash(family) != before[0]
    assert config_hash(scenario) == before[1]
