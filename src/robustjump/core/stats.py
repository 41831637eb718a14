"""Binomial success estimates: a Monte-Carlo success rate with its confidence interval.

The intervals are scipy's (:func:`scipy.stats.binomtest` ``.proportion_ci``): the Wilson
score interval without continuity correction (Newcombe 1998) or the exact
Clopper-Pearson interval (scipy's ``"exact"``).  The two-sided interval at level ``c`` is
assembled from scipy's one-sided bounds at level ``0.5 + c / 2`` (the same numbers:
scipy's two-sided interval uses ``(1 - c) / 2`` in each tail), because a two-sided
``binomtest`` also computes a two-sided p-value, which costs about 4 ms for ``n = 2000``
and is not used here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from robustjump.core import checks
from robustjump.core.record import Record
from robustjump.errors import ConfigError

__all__ = ["CI_METHODS", "binomial_ci", "SuccessEstimate", "curve"]

#: Interval methods, by the name the settings use, and scipy's name for each.
CI_METHODS: dict[str, str] = {"wilson": "wilson", "clopper-pearson": "exact"}


def binomial_ci(
    successes: int, samples: int, confidence: float = 0.95, method: str = "wilson"
) -> tuple[float, float]:
    """Two-sided confidence interval of a binomial proportion.

    Parameters
    ----------
    successes, samples : int
        Observed successes ``k`` out of ``n`` trials, ``0 <= k <= n``, ``n >= 1``.
    confidence : float
        Confidence level in (0, 1).
    method : {"wilson", "clopper-pearson"}
        Wilson score interval, or the exact Clopper-Pearson interval.

    Returns
    -------
    (low, high) : tuple of float

    Raises
    ------
    ConfigError
        If the counts, the confidence or the method are invalid.
    """
    k = checks.integer(successes, "successes", 0, 2**53)
    n = checks.integer(samples, "samples", 0, 2**53)
    if n < 1 or not 0 <= k <= n:
        raise ConfigError(f"need 0 <= successes <= samples and samples >= 1, got {k} of {n}")
    level = checks.in_open_interval(confidence, "confidence", 0.0, 1.0)
    if not isinstance(method, str) or method not in CI_METHODS:
        raise ConfigError(f'ci method must be "wilson" or "clopper-pearson", got {method!r:.60}')
    return _interval(k, n, level, CI_METHODS[method])


@lru_cache(maxsize=4096)
def _interval(k: int, n: int, level: float, method: str) -> tuple[float, float]:
    tail = 0.5 + 0.5 * level  # as scipy computes the two-sided Wilson quantile
    # scipy.stats takes most of a second to import: loaded on the first interval
    from scipy.stats import binomtest

    low = binomtest(k, n, alternative="greater").proportion_ci(tail, method).low
    high = binomtest(k, n, alternative="less").proportion_ci(tail, method).high
    return max(0.0, float(low)), min(1.0, float(high))


@dataclass(frozen=True)
class SuccessEstimate(Record):
    """A Monte-Carlo success probability with its confidence interval.

    Attributes
    ----------
    successes, samples : int
    ci_low, ci_high : float
        The confidence interval of the success probability.
    """

    successes: int
    samples: int
    ci_low: float
    ci_high: float

    @property
    def rate(self) -> float:
        """Observed success rate ``successes / samples``."""
        return self.successes / self.samples

    @classmethod
    def from_outcomes(
        cls, outcomes: ArrayLike, confidence: float = 0.95, method: str = "wilson"
    ) -> SuccessEstimate:
        """Estimate from a boolean array of per-sample outcomes."""
        ok = np.asarray(outcomes, dtype=bool)
        k, n = int(np.count_nonzero(ok)), int(ok.size)
        lo, hi = binomial_ci(k, n, confidence, method)
        return cls(successes=k, samples=n, ci_low=lo, ci_high=hi)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: counts, ``success_rate`` and the interval."""
        return {"successes": self.successes, "samples": self.samples, "success_rate": self.rate,
                "ci_low": self.ci_low, "ci_high": self.ci_high}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SuccessEstimate:
        """Inverse of :meth:`to_dict`."""
        return cls(int(data["successes"]), int(data["samples"]), float(data["ci_low"]),
                   float(data["ci_high"]))


def curve(estimates: Sequence[SuccessEstimate]) -> dict[str, list[Any]]:
    """Several estimates as parallel lists: ``success_rate``, ``ci_low``, ``ci_high``,
    ``successes``."""
    estimates = checks.instances(estimates, "estimates", SuccessEstimate)
    return {
        "success_rate": [e.rate for e in estimates],
        "ci_low": [e.ci_low for e in estimates],
        "ci_high": [e.ci_high for e in estimates],
        "successes": [e.successes for e in estimates],
    }
