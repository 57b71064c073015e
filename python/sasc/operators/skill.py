"""Skill learning: what an operator takes from the flying it has done.

Two things change with experience, and only with the operator's own experience
(never with the paradigm's label):

* an internal model of the dynamics — how hard the main engine pushes per unit of
  power (``a_main``, m/s^2) and how fast the side engines spin the lander per unit
  of power (``b_side``, rad/s^2) — estimated by recursive least squares on the
  transitions flown. The prior counts as ``prior_weight_s`` seconds of flight, so a
  naive operator's wrong beliefs fade over minutes of practice, not in one second.
  The controller divides its wanted accelerations by these estimates, so an
  under-estimated side engine *is* over-steering;
* practice: accumulated airborne flight time lowers the lapse rate and the residual
  over-steering (exponential decays with time constant ``practice_tau_s``).

A crash ends a trial early, so a paradigm that prevents crashes gives more practice
per trial: that, not a label, is what makes shared-first operators better later.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sasc._sasc import action_to_engine
from sasc.envs.lander import GRAVITY
from sasc.errors import InvalidArgumentError
from sasc.operators.base import Transition


class ScalarRls:
    """Recursive least squares for one gain ``y = k * u`` with a pseudo-count prior.

    The estimate after data ``(u_i, y_i)`` is ``(w0 k0 + sum u_i y_i) / (w0 + sum u_i^2)``,
    i.e. the prior acts as ``w0`` units of regressor energy. Plain floats; O(1) per update.
    """

    __slots__ = ("num", "den")

    def __init__(self, k0: float, w0: float) -> None:
        if not (math.isfinite(k0) and math.isfinite(w0) and w0 > 0.0):
            raise InvalidArgumentError(f"prior must be finite with weight > 0, got {k0}, {w0}")
        self.num = k0 * w0
        self.den = w0

    @property
    def value(self) -> float:
        """The current estimate of ``k``."""
        return self.num / self.den

    def update(self, u: float, y: float) -> None:
        """Add one observation ``y ≈ k u``."""
        self.num += u * y
        self.den += u * u


@dataclass
class SkillState:
    """The learning state of one operator (JSON-able through :meth:`to_dict`).

    Attributes:
        a_main: RLS estimate of main-engine acceleration per unit power (m/s^2).
        b_side: RLS estimate of side-engine angular acceleration per unit signed
            power (rad/s^2; negative: a positive side command turns clockwise).
        flight_time: Accumulated airborne flight time (s).
        trials: Trials flown.
        crashes: Trials that ended in a crash or leaving the world.
        successes: Trials that crossed the finish line.
    """

    a_main: ScalarRls
    b_side: ScalarRls
    flight_time: float = 0.0
    trials: int = 0
    crashes: int = 0
    successes: int = 0

    @classmethod
    def naive(cls, a_main0: float, b_side0: float, prior_weight_s: float) -> SkillState:
        """A fresh operator with prior beliefs weighted as ``prior_weight_s`` seconds.

        Args:
            a_main0: Believed main acceleration per unit power (m/s^2, > 0).
            b_side0: Believed side angular acceleration per unit power (rad/s^2, != 0).
            prior_weight_s: How many seconds of flying the prior is worth (> 0).

        Returns:
            The skill state.
        """
        if not a_main0 > 0.0:
            raise InvalidArgumentError(f"a_main0 must be > 0, got {a_main0}")
        if b_side0 == 0.0 or not math.isfinite(b_side0):
            raise InvalidArgumentError(f"b_side0 must be finite and non-zero, got {b_side0}")
        if not prior_weight_s > 0.0:
            raise InvalidArgumentError(f"prior_weight_s must be > 0, got {prior_weight_s}")
        # prior_weight_s seconds of typical flight as RLS weight (docs/operators.md).
        w = prior_weight_s * 50.0 * 0.3
        return cls(ScalarRls(a_main0, w), ScalarRls(b_side0, w))

    def learn(self, tr: Transition) -> None:
        """Update the model and practice from one flown step."""
        self.learn_raw(tr.state, tr.action[0], tr.action[1], tr.next_state, tr.dt, tr.airborne)

    def learn_raw(
        self,
        s0: Sequence[float],
        main: float,
        side: float,
        s1: Sequence[float],
        dt: float,
        airborne: bool,
    ) -> None:
        """:meth:`learn` without building a :class:`Transition` (the study's hot loop).

        Args:
            s0: State before the step.
            main: Applied main stick command.
            side: Applied side stick command.
            s1: State after the step.
            dt: Step length (s).
            airborne: Whether the lander was free of ground contact.
        """
        if not airborne:
            return
        self.flight_time += dt
        # The env's stick -> engine rule, from the core (faster than inlined Python).
        pm, ps = action_to_engine(main, side)
        if pm > 0.0:
            # Thrust along body-up: vertical acceleration beyond gravity = a_main pm cos.
            u = pm * math.cos(s0[2])
            if u > 0.05:
                ay = (s1[4] - s0[4]) / dt + GRAVITY  # gravity known: people know how things fall
                if math.isfinite(ay):
                    am = self.a_main
                    am.num += u * ay
                    am.den += u * u
        if ps != 0.0:
            alpha = (s1[5] - s0[5]) / dt
            if math.isfinite(alpha):
                bs = self.b_side
                bs.num += ps * alpha
                bs.den += ps * ps

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (the RLS sufficient statistics and counters)."""
        return {
            "a_main": [float(self.a_main.num), float(self.a_main.den)],
            "b_side": [float(self.b_side.num), float(self.b_side.den)],
            "flight_time": float(self.flight_time),
            "trials": self.trials,
            "crashes": self.crashes,
            "successes": self.successes,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SkillState:
        """Inverse of :meth:`to_dict`.

        Raises:
            InvalidArgumentError: When a key is missing or a value is not finite.
        """
        try:
            am, bs = d["a_main"], d["b_side"]
            a = ScalarRls(float(am[0]) / float(am[1]), float(am[1]))
            b = ScalarRls(float(bs[0]) / float(bs[1]), float(bs[1]))
            return cls(
                a,
                b,
                float(d["flight_time"]),
                int(d["trials"]),
                int(d["crashes"]),
                int(d["successes"]),
            )
        except (KeyError, TypeError, IndexError, ZeroDivisionError) as e:
            raise InvalidArgumentError(f"operator skill state is malformed: {e!r}") from e


def practice_factor(flight_time: float, tau_s: float) -> float:
    """How much of a naive flaw remains after ``flight_time`` seconds of flight (1 → 0)."""
    return math.exp(-flight_time / tau_s)


__all__ = ["ScalarRls", "SkillState", "practice_factor"]
