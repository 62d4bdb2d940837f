"""The cue contract, held at run time: cues read the particles, never write them, and return
one finite-or-``-inf`` log likelihood per particle.

A cue is third-party code inside the filter's hot path. Two mistakes would otherwise go unseen:
writing into ``views.states`` moves the filter's own particles, and a result of the wrong shape
(a scalar, ``(1, N)``) is broadcast silently. So the arrays of :class:`ParticleViews` are
read-only views (writing raises ``ValueError: assignment destination is read-only``), and every
result is checked here, at the cost of one shape check and one pass over ``N`` values.

Values: finite, or ``-inf`` for a particle the cue rules out (zero likelihood; if every
particle is ruled out the filter starts over). NaN and ``+inf`` are errors.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np

from cuetrack.errors import CuetrackError
from cuetrack.interfaces import Cue, Frame, ParticleViews


class CueContractError(CuetrackError):
    """A cue broke the contract of :class:`cuetrack.interfaces.Cue` (one line, exit status 2)."""


def read_only(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array`` (the array itself stays writeable for its owner)."""
    view = array.view()
    view.flags.writeable = False
    return view


def read_only_views(
    states: np.ndarray, centres: np.ndarray, radii: np.ndarray, visible: np.ndarray
) -> ParticleViews:
    """:class:`ParticleViews` whose arrays cues cannot write into."""
    return ParticleViews(
        states=read_only(states),
        centres=read_only(centres),
        radii=read_only(radii),
        visible=read_only(visible),
    )


def _cue_name(cue: Any) -> str:
    return str(getattr(cue, "name", type(cue).__name__))


def check_log_likelihood(cue: Any, result: Any, n_particles: int) -> np.ndarray:
    """``result`` if it is a ``(n_particles,)`` real float array without NaN or ``+inf``.

    Raises
    ------
    CueContractError
        Naming the cue and what was wrong, e.g. ``cue 'x' returned shape (), expected (400,)``.
    """
    if (
        isinstance(result, np.ndarray)
        and result.shape == (n_particles,)
        and result.dtype.kind == "f"
        and bool((result < np.inf).all())  # one pass: False for NaN and for +inf
    ):
        return result
    name = _cue_name(cue)
    if not isinstance(result, np.ndarray):
        shape = getattr(result, "shape", None)  # a numpy scalar has one
        got = f"shape {shape}" if shape is not None else f"a {type(result).__name__}"
        expected = (
            f"({n_particles},)" if shape is not None else f"an array of shape ({n_particles},)"
        )
        raise CueContractError(f"cue '{name}' returned {got}, expected {expected}")
    if result.shape != (n_particles,):
        raise CueContractError(
            f"cue '{name}' returned shape {result.shape}, expected ({n_particles},)"
        )
    if result.dtype.kind != "f":
        raise CueContractError(
            f"cue '{name}' returned dtype {result.dtype}, expected real floats (float64)"
        )
    n_nan = int(np.isnan(result).sum())
    what = f"NaN for {n_nan}" if n_nan else f"+inf for {int(np.isposinf(result).sum())}"
    raise CueContractError(
        f"cue '{name}' returned {what} of {n_particles} particles "
        f"(log likelihoods are finite, or -inf for an impossible particle)"
    )


@contextlib.contextmanager
def no_writes_into_views(cue: Any) -> Iterator[None]:
    """Turn numpy's error for a write into the read-only views into a :class:`CueContractError`."""
    try:
        yield
    except ValueError as exc:
        if "read-only" not in str(exc):
            raise
        raise CueContractError(
            f"cue '{_cue_name(cue)}' wrote into the particle views, which are read-only ({exc}); "
            f"copy an array before changing it"
        ) from exc


def checked_log_likelihood(cue: Cue, views: ParticleViews, frame: Frame) -> np.ndarray:
    """``cue``'s log likelihoods of ``views``, held to the contract (:class:`CueContractError`)."""
    with no_writes_into_views(cue):
        result = cue.log_likelihood(views, frame)
    return check_log_likelihood(cue, result, views.n_particles)


def summed_log_likelihood(cues: list[Cue], views: ParticleViews, frame: Frame) -> np.ndarray:
    """``(N,) float64``: the sum of the cues' checked log likelihoods (Eqs. 11, 19)."""
    log_lik = np.zeros(views.n_particles)
    for cue in cues:
        log_lik += checked_log_likelihood(cue, views, frame)
    return log_lik


__all__ = [
    "CueContractError",
    "check_log_likelihood",
    "checked_log_likelihood",
    "no_writes_into_views",
    "read_only",
    "read_only_views",
    "summed_log_likelihood",
]
