"""Particle weights kept as logs: normalisation, effective sample size, weighted moments.

Products of per-camera, per-cue likelihoods underflow double precision long before they mean
"impossible", so the filter keeps ``(N,)`` log weights and only exponentiates after subtracting
the maximum (log-sum-exp). Entries of ``-inf`` are particles with zero weight; if every entry is
``-inf`` the set carries no information and the weights fall back to uniform (never NaN).
"""

from __future__ import annotations

import numpy as np


def _as_log_weights(log_w: np.ndarray) -> tuple[np.ndarray, float]:
    """``log_w`` as ``(N,) float64`` and its maximum, checked in that one pass: the maximum is
    NaN if any entry is NaN and ``+inf`` if any is ``+inf``."""
    log_w = np.asarray(log_w, dtype=np.float64)
    if log_w.ndim != 1 or log_w.size == 0:
        raise ValueError(f"log weights must be a non-empty (N,) array, got shape {log_w.shape}")
    peak = float(log_w.max())
    if not peak < np.inf:
        if np.isnan(log_w).any():
            # A cue must never return NaN (interfaces.Cue); hiding it here would hide the bug.
            raise ValueError("log weights contain NaN")
        raise ValueError("log weights contain +inf")
    return log_w, peak


def log_sum_exp(log_w: np.ndarray) -> float:
    """``log(sum(exp(log_w)))`` without overflow or underflow; ``-inf`` if every entry is ``-inf``.

    Parameters
    ----------
    log_w : (N,) float64
        Finite values or ``-inf``; NaN and ``+inf`` raise ``ValueError``.
    """
    log_w, peak = _as_log_weights(log_w)
    if peak == -np.inf:
        return -np.inf
    return peak + float(np.log(np.sum(np.exp(log_w - peak))))


def normalise_log_weights(log_w: np.ndarray) -> tuple[np.ndarray, float]:
    """Normalised weights from log weights, and the log of their mean likelihood.

    Parameters
    ----------
    log_w : (N,) float64
        Unnormalised log weights; ``-inf`` marks a zero weight. NaN and ``+inf`` raise
        ``ValueError`` (cues never return them).

    Returns
    -------
    w : (N,) float64
        Non-negative, summing to 1. Uniform ``1/N`` when every entry is ``-inf``.
    log_mean_likelihood : float
        ``log(mean(exp(log_w)))`` = log-sum-exp minus ``log N``: the (log) marginal likelihood
        estimate of the step when ``log_w`` are log likelihoods of equally weighted particles;
        ``-inf`` when every entry is ``-inf`` (the filter lost the target).
    """
    log_w, peak = _as_log_weights(log_w)
    n = log_w.size
    if peak == -np.inf:
        return np.full(n, 1.0 / n), -np.inf
    # After subtracting the peak, the largest term is exp(0) = 1, so the sum is in [1, N].
    unnorm = np.exp(log_w - peak)
    total = float(unnorm.sum())
    return unnorm / total, peak + float(np.log(total)) - float(np.log(n))


def effective_sample_size(log_w: np.ndarray) -> float:
    """Effective sample size ``N_eff = 1 / sum_i w_i^2`` of the normalised weights (Eq. 6).

    Computed from log weights as ``exp(2 LSE(l) - LSE(2 l))``, which equals ``1/sum(w^2)`` for
    ``w = exp(l) / sum(exp(l))`` and never under- or overflows.

    Parameters
    ----------
    log_w : (N,) float64
        Unnormalised log weights (``-inf`` allowed).

    Returns
    -------
    float
        In ``[1, N]``. ``N`` when every entry is ``-inf`` (the weights fall back to uniform, as in
        :func:`normalise_log_weights`).
    """
    log_w, peak = _as_log_weights(log_w)
    if peak == -np.inf:
        return float(log_w.size)
    shifted = np.exp(log_w - peak)
    n_eff = float(shifted.sum()) ** 2 / float(np.sum(shifted * shifted))
    # Round-off can push it a hair outside the mathematical range.
    return float(min(max(n_eff, 1.0), log_w.size))


def _check_pair(states: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    states = np.asarray(states, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    if states.ndim != 2 or w.ndim != 1 or states.shape[0] != w.shape[0]:
        raise ValueError(f"need states (N, D) and weights (N,), got {states.shape} and {w.shape}")
    return states, w


def weighted_mean(states: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The filter's estimate ``E[X] = sum_i w_i x_i`` (Eq. 25).

    Parameters
    ----------
    states : (N, D) float64
    w : (N,) float64
        Normalised weights (summing to 1).

    Returns
    -------
    (D,) float64
    """
    states, w = _check_pair(states, w)
    return w @ states


def weighted_cov(states: np.ndarray, w: np.ndarray, mean: np.ndarray | None = None) -> np.ndarray:
    """Weighted covariance ``sum_i w_i (x_i - m)(x_i - m)^T`` of the particle cloud.

    This is the covariance of the weighted empirical distribution (no small-sample correction):
    the spread the filter actually represents.

    Parameters
    ----------
    states : (N, D) float64
    w : (N,) float64
        Normalised weights (summing to 1).
    mean : (D,) float64, optional
        ``weighted_mean(states, w)`` if already computed.

    Returns
    -------
    (D, D) float64, symmetric positive semi-definite.
    """
    states, w = _check_pair(states, w)
    m = weighted_mean(states, w) if mean is None else np.asarray(mean, dtype=np.float64)
    centred = states - m
    cov = (centred * w[:, None]).T @ centred
    return 0.5 * (cov + cov.T)
