r"""Headroom and margin: a maneuver whose synthesis leaves room for feedback and errors.

A plan synthesised to the letter of its limits rides them: the most robust window is
bang-bang at the input bounds (feedback has no authority left) and runs along the
boundary of the goal preimage (any state error makes the transition fail).  Two
parameters tighten the problem every synthesis mode solves:

headroom :math:`h`
    The plan uses :math:`u_{lo} + h \le u \le u_{hi} - h` (every input coordinate), so a
    feedback law keeps at least :math:`h` of authority in both directions.
margin :math:`\mu`
    A transition counts as successful only where the goal margin is
    :math:`m(x) \le -\mu`: the window stays in the *tightened preimage*
    :math:`\{x : m(x) \le -\mu\}`.

:func:`tightened` wraps any :class:`~robustjump.core.maneuver.Maneuver` so that the
convex subset (certified against :math:`m + \mu \le 0`), the grid viability kernel, the
kernel read-offs, the SCP and the window checks all solve the tightened problem with no
change of their own: the wrapper reports the shrunk input bounds and the shifted margin
:math:`m(x) + \mu`, shifts the certified margin bounds and the local goal constraints
(which are in the units of the margin) by the same :math:`\mu`, and leaves the dynamics
alone.  With :math:`h = \mu = 0` it returns the system itself, so every result is
bit-identical to the untightened one.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.errors import ConfigError

__all__ = ["TightenedManeuver", "tightened", "check_tightening"]

FloatArray = NDArray[np.float64]


def check_tightening(system: Maneuver, headroom: float, margin: float) -> tuple[float, float]:
    """Checked ``(headroom, margin)``: both finite and ``>= 0``, the input range non-empty.

    Raises
    ------
    ConfigError
        If a value is negative or not finite, or ``2 * headroom`` is not below the width
        of every input range.
    """
    checks.maneuver(system)
    h = checks.non_negative(headroom, "headroom")
    mu = checks.non_negative(margin, "margin")
    lo, hi = input_bounds(system)
    width = float(np.min(hi - lo))
    if not 2.0 * h < width:
        raise ConfigError(
            f"headroom must leave a non-empty input range: 2 * headroom = {2.0 * h:g} is not "
            f"below the narrowest input range {width:g}"
        )
    return h, mu


class TightenedManeuver:
    """A maneuver with input bounds shrunk by ``headroom`` and its margin shifted by ``margin``.

    Every attribute not listed here is the wrapped system's (its dynamics, Jacobians, names,
    the motion after the transition, optional fast paths such as ``dynamics_scalar``).

    Parameters
    ----------
    system : Maneuver
    headroom : float
        :math:`h \\ge 0`, in the units of the input.
    margin : float
        :math:`\\mu \\ge 0`, in the units of the goal margin.
    """

    def __init__(self, system: Maneuver, headroom: float, margin: float) -> None:
        self.base = system
        self.headroom, self.margin = check_tightening(system, headroom, margin)
        lo, hi = input_bounds(system)
        self._lo = lo + self.headroom
        self._hi = hi - self.headroom

    def __getattr__(self, name: str) -> Any:
        # only reached for attributes not defined here: the wrapped system's
        if name == "base":
            raise AttributeError(name)
        return getattr(self.base, name)

    @property
    def input_lower(self) -> FloatArray:
        """The system's lower input bound plus the headroom."""
        return self._lo.copy()

    @property
    def input_upper(self) -> FloatArray:
        """The system's upper input bound minus the headroom."""
        return self._hi.copy()

    def goal_margin(self, x: ArrayLike) -> FloatArray:
        """:math:`m(x) + \\mu`: ``<= 0`` exactly where the system's margin is ``<= -mu``."""
        return np.asarray(self.base.goal_margin(x), dtype=float) + self.margin

    def goal_constraints(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The system's local goal constraints, every row tightened by ``margin``."""
        values, grads = self.base.goal_constraints(x)
        return np.asarray(values, dtype=float) + self.margin, grads

    def margin_upper_bound(self, centres: ArrayLike,
                           half_widths: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The system's certified upper bound plus ``margin`` (the weights unchanged)."""
        upper, weights = self.base.margin_upper_bound(centres, half_widths)
        return np.asarray(upper, dtype=float) + self.margin, weights

    def margin_lower_bound(self, centres: ArrayLike, half_widths: ArrayLike) -> FloatArray:
        """The system's certified lower bound plus ``margin``."""
        return np.asarray(self.base.margin_lower_bound(centres, half_widths),
                          dtype=float) + self.margin

    def margin_bounds(self, centres: ArrayLike, half_widths: ArrayLike
                      ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The system's ``margin_bounds`` (when it has them), margin and bound shifted."""
        both = getattr(self.base, "margin_bounds", None)
        if both is None:
            raise AttributeError("margin_bounds")
        m, upper, weights = both(centres, half_widths)
        return (np.asarray(m, dtype=float) + self.margin,
                np.asarray(upper, dtype=float) + self.margin, weights)

    def __repr__(self) -> str:
        return (f"TightenedManeuver({self.base!r}, headroom={self.headroom!r}, "
                f"margin={self.margin!r})")


def tightened(system: Maneuver, headroom: float = 0.0, margin: float = 0.0) -> Maneuver:
    """``system`` with headroom and margin (module notes); the system itself for ``0, 0``.

    Parameters
    ----------
    system : Maneuver
    headroom : float
        Input headroom :math:`h \\ge 0` kept on both sides of every input range.
    margin : float
        State margin :math:`\\mu \\ge 0`: the tightened preimage is ``goal_margin <= -mu``.

    Returns
    -------
    Maneuver
        A :class:`TightenedManeuver`, or ``system`` unchanged when both are zero.
    """
    checks.maneuver(system)
    h, mu = check_tightening(system, headroom, margin)
    if h == 0.0 and mu == 0.0:
        return system
    return cast(Maneuver, TightenedManeuver(system, h, mu))
