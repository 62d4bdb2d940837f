"""The shipped default skin model, which the skin plugin hands to every component that needs one.

A hue-saturation histogram (30 x 32 bins) trained on the UCI Skin Segmentation data set
(``models/NOTICE``); the core (:mod:`cuetrack.vision.skin_model`) reads models but ships none.
"""

from __future__ import annotations

from functools import cache
from importlib import resources

from cuetrack.vision.skin_model import SkinModel

RESOURCE = "models/uci_skin_hs30x32.npz"


@cache
def default_skin_model() -> SkinModel:
    """The shipped model, loaded once per process (components share it, and its per-frame maps)."""
    resource = resources.files("cuetrack_plugins.skin").joinpath(RESOURCE)
    with resources.as_file(resource) as path:
        return SkinModel.load(path)
