"""Shared fixtures: seeded randomness and the real data in ../shared/data (skipped when absent)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# Property tests draw the same examples every run (a failure in CI reproduces anywhere); their
# settings decorators add to this profile.
settings.register_profile("cuetrack", derandomize=True, database=None)
settings.load_profile("cuetrack")

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("CUETRACK_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture
def rng() -> np.random.Generator:
    """The one seeded generator a test draws from."""
    return np.random.default_rng(20081)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data``: the project's real data; tests using it skip where it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real data not found at {SHARED_DATA} (set CUETRACK_SHARED_DATA)")
    return SHARED_DATA


@pytest.fixture(scope="module")
def skin_model(shared_data):
    """The shipped skin model (or, before it is built, the same one trained from the UCI data)."""
    from cuetrack.errors import DataError
    from cuetrack.vision.skin_model import SkinModel
    from cuetrack_plugins.skin.default_model import default_skin_model

    try:
        return default_skin_model()
    except DataError:  # the shipped model not built yet: train the same one from the UCI data
        return SkinModel.from_uci_file(shared_data / "uci_skin_segmentation" / "Skin_NonSkin.txt")


def pytest_configure(config: pytest.Config) -> None:
    """A suite started in the background of a non-interactive shell (``cmd &``) inherits SIGINT
    ignored, and every command a test starts would too (an ignored signal survives exec): the
    Ctrl-C tests then saw their commands run to the end. Python's own handler is restored, so
    the commands start with the default."""
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
