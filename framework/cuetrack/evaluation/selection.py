"""Metrics picked by registry name (``metrics=[position_error,coverage]``), validated and run.

Every metric is a registered component of kind ``metric`` (``cuetrack-plugins`` lists them),
built with its parameters from ``metric_params.<name>`` and fed one frame at a time.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from cuetrack.config.build import BuildContext, to_params
from cuetrack.errors import ConfigError
from cuetrack.interfaces import Estimate
from cuetrack.plugin_host.registry import Registry


def _params_of(metric_params: Any) -> dict[str, Any]:
    if metric_params is None:
        return {}
    if isinstance(metric_params, DictConfig):
        return dict(OmegaConf.to_container(metric_params, resolve=True))  # type: ignore[arg-type]
    return dict(metric_params)


def check_metrics(registry: Registry, names: Sequence[str], metric_params: Any = None) -> None:
    """Raise a one-line ConfigError for an unregistered metric or a bad parameter.

    Parameters
    ----------
    registry : Registry
    names : sequence of str
        Registry names of kind ``metric``.
    metric_params : mapping of name -> parameters, optional
    """
    names = [str(n) for n in names]
    if not names:
        raise ConfigError("metrics=[]: name at least one metric")
    for name in names:
        try:
            registry.get("metric", name)
        except ConfigError as exc:
            raise ConfigError(f"metrics: {exc}") from None
    for name, params in _params_of(metric_params).items():
        if name not in names:
            raise ConfigError(f"metric_params.{name}: '{name}' is not in metrics={names}")
        to_params(registry.get("metric", name).schema, params, f"metric_params.{name}")


def build_metrics(
    registry: Registry, names: Sequence[str], metric_params: Any = None, seed: int = 0
) -> dict[str, Any]:
    """``{name: metric}`` built from the registry (:class:`cuetrack.interfaces.Metric`)."""
    check_metrics(registry, names, metric_params)
    params = _params_of(metric_params)
    context = BuildContext(registry=registry, seed=seed)
    return {
        str(n): context.build("metric", str(n), params.get(str(n)), path=f"metrics.{n}")
        for n in names
    }


def _takes_timestamp(metric: Any) -> bool:
    try:
        return "timestamp" in inspect.signature(metric.update).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins without a signature
        return False


def run_metrics(
    metrics: dict[str, Any],
    frames: np.ndarray,
    positions: np.ndarray,
    truth: np.ndarray,
    timestamps: np.ndarray,
) -> dict[str, float]:
    """Feed every frame to every metric; one flat dict of their results.

    Parameters
    ----------
    metrics : dict of name -> Metric
    frames : (F,) int
    positions : (F, 3) float64, NaN where the tracker had no estimate
    truth : (F, 3) float64, NaN where the head is absent
    timestamps : (F,) float64 seconds

    Raises
    ------
    ConfigError
        Two metrics return the same key.
    """
    out: dict[str, float] = {}
    owner: dict[str, str] = {}
    for name, metric in metrics.items():
        with_time = _takes_timestamp(metric)
        for f, p, t, ts in zip(frames, positions, truth, timestamps):
            estimate = Estimate(position=np.asarray(p, dtype=np.float64))
            # an all-NaN row is no head; any other row (an invalid one too) reaches the metric
            gt = None if np.all(np.isnan(t)) else t
            if with_time:
                metric.update(int(f), estimate, gt, timestamp=float(ts))
            else:
                metric.update(int(f), estimate, gt)
        for key, value in metric.result().items():
            if key in owner and owner[key] != name:
                raise ConfigError(f"metrics '{owner[key]}' and '{name}' both report '{key}'")
            owner[key] = name
            out[key] = float(value)
    return out
