"""Resampling: ancestor indices drawn from normalised particle weights (paper Sec. 3, Eq. 6).

Four schemes, all vectorised (``np.cumsum`` + ``np.searchsorted``, no loop over particles), each
``f(weights (N,), rng) -> (N,) int64 indices`` (the :class:`cuetrack.interfaces.Resampler`
protocol), plus the deterministic core of each taking explicit uniform draws in ``[0, 1)``, so the
draws can be compared with other implementations:

================ ===================================== ==========================================
scheme           uniforms                              copies ``n_i`` of particle ``i``
================ ===================================== ==========================================
systematic       one ``u0``; positions ``(k + u0)/N``  ``floor(N w_i)`` or ``ceil(N w_i)``
stratified       one per stratum; ``(k + u_k)/N``      ``|n_i - N w_i| < 2``
multinomial      ``N`` independent                     Multinomial(N, w)
residual         ``R = N - sum floor(N w_i)``          ``floor(N w_i)`` + Multinomial(R, residuals)
================ ===================================== ==========================================

All are unbiased (``E[n_i] = N w_i``); multinomial has the largest copy-count variance.

Round-off: the cumulative sum of the weights is clamped to 1 and set to exactly 1 from the last
positive weight on, and a position is matched to the first cumulative value strictly greater than
it (``side="right"``). So every position in ``[0, 1)`` lands on a particle with positive weight,
and a zero-weight particle is never selected, whatever the round-off. (filterpy's
``multinomial_resample`` uses ``side="left"``; the two differ only when a draw equals a cumulative
value exactly.)

filterpy's ``residual_resample`` subtracts the copy counts from the weights instead of from
``N w`` (filterpy issue #290), so its residual stage draws from the wrong distribution; the
residual scheme here follows Liu & Chen (1998).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = [
    "RESAMPLERS",
    "multinomial",
    "multinomial_from_uniforms",
    "residual",
    "residual_from_uniforms",
    "residual_copies",
    "stratified",
    "stratified_from_uniforms",
    "systematic",
    "systematic_from_uniform",
]


def _normalised(weights: np.ndarray) -> np.ndarray:
    """Validate ``(N,)`` weights and scale them to sum to 1 (without overflow)."""
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"weights must be a non-empty (N,) array, got shape {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and non-negative")
    peak = w.max()
    if peak <= 0:
        raise ValueError("weights are all zero")
    w = w / peak  # in [0, 1] with max 1: the sum cannot overflow, tiny weights keep precision
    return w / w.sum()


def _cumulative(w: np.ndarray) -> tuple[np.ndarray, int]:
    """Cumulative weights ending in exactly 1, and the index of the last positive weight."""
    cum = np.minimum(np.cumsum(w), 1.0)  # monotone: weights are non-negative
    last = int(np.flatnonzero(w > 0)[-1])
    cum[last:] = 1.0  # round-off guard: no position in [0, 1) falls past the last positive weight
    return cum, last


def _search(cum: np.ndarray, last: int, positions: np.ndarray) -> np.ndarray:
    """First index whose cumulative weight is strictly greater than each position."""
    idx = np.searchsorted(cum, positions, side="right")
    # (k + u)/N can round up to 1.0 for u just below 1: that position belongs to the last particle.
    return np.minimum(idx, last).astype(np.int64)


def _uniforms(u: np.ndarray, n: int, name: str) -> np.ndarray:
    u = np.asarray(u, dtype=np.float64)
    if u.shape != (n,):
        raise ValueError(f"{name}: need ({n},) uniforms, got shape {u.shape}")
    if np.any((u < 0) | (u >= 1)) or np.isnan(u).any():
        raise ValueError(f"{name}: uniforms must lie in [0, 1)")
    return u


def systematic_from_uniform(weights: np.ndarray, u0: float) -> np.ndarray:
    """Systematic resampling with the single offset ``u0`` in ``[0, 1)``.

    Positions ``(k + u0) / N`` for ``k = 0..N-1``; the same as filterpy's
    ``systematic_resample`` given ``u0 = np.random.random()``.

    Parameters
    ----------
    weights : (N,) float64
        Non-negative, not all zero (scaled to sum 1 here).
    u0 : float

    Returns
    -------
    (N,) int64 ancestor indices, non-decreasing.
    """
    w = _normalised(weights)
    n = w.size
    if not 0.0 <= u0 < 1.0:
        raise ValueError("systematic: u0 must lie in [0, 1)")
    cum, last = _cumulative(w)
    return _search(cum, last, (np.arange(n) + u0) / n)


def stratified_from_uniforms(weights: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Stratified resampling: one uniform per stratum, positions ``(k + u_k) / N``.

    The same as filterpy's ``stratified_resample`` given ``u = np.random.random(N)``.

    Parameters
    ----------
    weights : (N,) float64
    u : (N,) float64 in ``[0, 1)``

    Returns
    -------
    (N,) int64 ancestor indices, non-decreasing.
    """
    w = _normalised(weights)
    n = w.size
    u = _uniforms(u, n, "stratified")
    cum, last = _cumulative(w)
    return _search(cum, last, (np.arange(n) + u) / n)


def multinomial_from_uniforms(weights: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Multinomial resampling: ``N`` independent draws by inverting the cumulative weights.

    The same as filterpy's ``multinomial_resample`` given ``u = np.random.random(N)``.

    Parameters
    ----------
    weights : (N,) float64
    u : (N,) float64 in ``[0, 1)``

    Returns
    -------
    (N,) int64 ancestor indices, in the order of ``u``.
    """
    w = _normalised(weights)
    u = _uniforms(u, w.size, "multinomial")
    cum, last = _cumulative(w)
    return _search(cum, last, u)


def residual_copies(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """The deterministic part of residual resampling.

    Returns
    -------
    copies : (N,) int64
        ``floor(N w_i)``.
    residuals : (N,) float64
        ``N w_i - copies_i`` (not normalised; they sum to ``R``).
    r : int
        ``R = N - sum(copies)``, the number of draws left for the multinomial stage.
    """
    w = _normalised(weights)
    n = w.size
    scaled = n * w
    copies = np.floor(scaled).astype(np.int64)
    # Round-off could make the floors sum to N + 1 in theory; the largest count absorbs it.
    excess = int(copies.sum()) - n
    if excess > 0:
        copies[int(np.argmax(copies))] -= excess
    residuals = np.maximum(scaled - copies, 0.0)
    return copies, residuals, n - int(copies.sum())


def residual_from_uniforms(weights: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Residual resampling (Liu & Chen 1998) with explicit uniforms for the random stage.

    ``floor(N w_i)`` copies of particle ``i`` are kept deterministically; the remaining
    ``R = N - sum floor(N w_i)`` indices are multinomial draws from the normalised residuals
    ``(N w_i - floor(N w_i)) / R``.

    Parameters
    ----------
    weights : (N,) float64
    u : (M,) float64 in ``[0, 1)`` with ``M >= R``
        Only the first ``R`` are used (``R`` is known only after the deterministic stage, see
        :func:`residual_copies`); passing ``N`` uniforms always suffices.

    Returns
    -------
    (N,) int64 ancestor indices: the deterministic copies (sorted), then the ``R`` random draws.
    """
    copies, residuals, r = residual_copies(weights)
    n = copies.size
    kept = np.repeat(np.arange(n, dtype=np.int64), copies)
    if r == 0:
        return kept
    u = np.asarray(u, dtype=np.float64)
    if u.ndim != 1 or u.size < r:
        raise ValueError(f"residual: need at least {r} uniforms, got shape {u.shape}")
    u = _uniforms(u[:r], r, "residual")
    cum, last = _cumulative(residuals / residuals.sum())
    return np.concatenate([kept, _search(cum, last, u)])


def systematic(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Systematic resampling (one uniform draw). The lowest-variance default."""
    return systematic_from_uniform(weights, float(rng.random()))


def stratified(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Stratified resampling (one uniform draw per stratum)."""
    n = int(np.asarray(weights).shape[0])
    return stratified_from_uniforms(weights, rng.random(n))


def multinomial(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Multinomial resampling (``N`` independent draws)."""
    n = int(np.asarray(weights).shape[0])
    return multinomial_from_uniforms(weights, rng.random(n))


def residual(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Residual resampling (deterministic copies, then ``R`` multinomial draws)."""
    _, _, r = residual_copies(weights)
    return residual_from_uniforms(weights, rng.random(r))


RESAMPLERS: dict[str, Callable[[np.ndarray, np.random.Generator], np.ndarray]] = {
    "systematic": systematic,
    "stratified": stratified,
    "multinomial": multinomial,
    "residual": residual,
}
