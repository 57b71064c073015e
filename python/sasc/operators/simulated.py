"""A simulated participant: a route-following pilot with human flaws and learning.

Each control tick (every ``tick_steps`` env steps — people correct intermittently) the
pilot looks at a *delayed* view of the lander (reaction delay) and runs a cascade:

* route → target velocity (cruise speed along x, a height-tracking vertical speed),
* velocity error → wanted acceleration → target tilt and main-engine power, using its
  internal estimate of the main engine's strength,
* tilt error → wanted spin rate → wanted angular acceleration → side stick, using its
  internal estimate of the side engines' strength (an under-estimate over-steers),

The delayed view is brought forward over part of the delay (anticipation): by its
velocities, or (``internal_model``) by an internal model of the lander, the operator's
own commands since that view through the engines as it believes them, including the
side engines' dead zone. With ``tap_threshold`` a side push too small to light a side
engine becomes a tap just past the dead zone.

then the flaws go on top: an extra naive over-gain on the attitude loop, motor noise,
bang-bang stick use (inputs pushed to the extremes), lapses (no input, or a stuck
input), impatience (a high cruise speed and a wide tilt it will accept) and
over-control of its height while threading a gap (it overshoots there). Moving
obstacles are dodged by climbing over / ducking under them or waiting for them to
pass. Flaws fade, and the internal model sharpens, with the operator's own airborne
flight time (:mod:`sasc.operators.skill`).
"""

from __future__ import annotations

import math
import numbers
import random
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from itertools import islice
from typing import Any

import numpy as np

from sasc.envs.lander import GRAVITY
from sasc.errors import InvalidArgumentError
from sasc.operators.base import DT, StepLearner, Transition, engine_power
from sasc.operators.route import Route, plan_route
from sasc.operators.skill import SkillState, practice_factor

#: True strengths of the lander's engines (measured on the Gymnasium lander): main
#: acceleration per unit power (m/s^2) and side angular acceleration per unit power
#: (rad/s^2, a positive side command spins clockwise). Used only to express an
#: operator's prior beliefs as ratios; the operator never reads the truth while flying.
TRUE_A_MAIN = 17.5
TRUE_B_SIDE = -4.94


def known_fields(cls: Any, d: dict[str, Any]) -> dict[str, Any]:
    """``d``, refused if it has a key that is not a field of the dataclass ``cls``."""
    extra = set(d) - {f.name for f in fields(cls)}
    if extra:
        raise InvalidArgumentError(f"unknown {cls.__name__} keys: {sorted(extra)}")
    return d


@dataclass(frozen=True)
class OperatorParams:
    """One participant's traits (drawn by :func:`sasc.operators.population.make_population`).

    Attributes:
        participant: Participant index.
        seed: Seed of this participant's own randomness.
        delay_s: Reaction delay (s): it acts on what it saw this long ago.
        tick_steps: Env steps between control corrections.
        motor_noise: Std of stick noise per correction.
        overgain: Naive extra gain of the attitude loop (1 = none), fades with practice.
        bang_bang: Probability that a correction is pushed to the stick's extremes.
        lapse_rate: Naive lapses per second of flight, fades with practice.
        lapse_s: Mean lapse length (s).
        stuck_prob: Probability a lapse holds the last input rather than releasing it.
        cruise_speed: Wanted speed along the route (m/s) — impatience.
        max_tilt_deg: Largest tilt it will command (deg).
        cruise_height: Preferred height above the ground (m).
        margin: Clearance it wants from obstacles (m).
        aim_sd: Std of its aiming error through gaps (m).
        a_main_belief: Prior belief of main strength as a ratio of the truth.
        b_side_belief: Prior belief of side strength as a ratio of the truth.
        prior_weight_s: Seconds of flight the prior beliefs are worth.
        practice_tau_s: Practice (s, on the ``practice_per_trial_s`` clock) over which
            naive flaws fade.
        dodge_up: Probability it climbs over (rather than ducks under) a moving obstacle.
        wait_prob: Probability it waits for a moving obstacle instead of dodging.
        dodge_speed: Share of its wanted forward speed it keeps while it dodges a moving
            obstacle (1 = all): people ease off the forward stick while they climb over
            or duck under something coming at them, their attention on the vertical
            manoeuvre and on the obstacle.
        wait_aside: A waiting pilot holds its x and steps out of the obstacle's way (to
            the height a dodger would take) until it has passed, as people who wait for
            a ball coming at them do; False (both named populations): it hovers where it
            is, in the path of an obstacle that comes at its height.
        sprint: Extra speed wanted at the finish line, as a multiple of the cruise
            speed (people speed up when the line is near).
        anticipation: Naive share of its own delay it compensates by extrapolating
            what it sees (1 = all); the rest is learnt with practice.
        reaim_s: Flight time without 1 m of progress after which it aims afresh
            through the gaps (a new aiming error): held back in front of a passage,
            people try another height rather than pushing at the same one.
        dash_dist: Distance before the finish line (m) at which, once past every
            static obstacle, it races flat out for the line (0: never): people race
            to the line and cross it fast and tilted.
        dash_tilt_deg: Tilt it accepts during that dash (deg): a late, hard tilt.
        hesitate_s: Naive time (s) it holds position at the start of a trial before
            setting off (getting a feel for the lander); fades with practice.
        internal_model: Anticipate with an internal model (its own commands since the
            view it acts on, through the engines as it believes them and as they fire)
            instead of extrapolating the view's velocities.
        tap_threshold: Smallest wanted side command (stick units) it turns into a tap
            just past the side engines' dead zone (``_TAP_STICK``; 0 = never).
        tight_gain: Naive multiplier (>= 1) of both gains of its height loop where the
            route threads a gap between static obstacles (from ``_TIGHT_LEAD_M`` before
            the gap to its far end): a precision task makes people over-control, and
            with their delay the stiffer loop overshoots and oscillates (a pilot-induced
            oscillation); fades with practice.
        height_drift: Naive sd (m) of a slowly drifting misjudgement of its own height
            (an Ornstein-Uhlenbeck error with correlation time ``_DRIFT_TAU_S``, added to
            the height it sees): people estimate their position with an error that
            wanders over seconds (the estimation error of the optimal-control model of
            the human operator, which filters noisy observations). It is there in
            every world; only where the height matters to a fraction of a metre, in a
            gap, does it make the pilot fail. Shrinks with practice to 30% (as the aim
            through a gap); 0 = none.
        practice_per_trial_s: Practice clock. 0: practice is the airborne flight time
            flown so far. > 0: every trial flown counts as this many seconds of
            practice whatever its length, and practice does not advance within a
            trial (people learn from attempts: the power law of practice is in
            trials, and hovering before a gap for a minute teaches little).
    """

    participant: int = 0
    seed: int = 0
    delay_s: float = 0.25
    tick_steps: int = 2
    motor_noise: float = 0.1
    overgain: float = 1.5
    bang_bang: float = 0.2
    lapse_rate: float = 0.1
    lapse_s: float = 0.5
    stuck_prob: float = 0.5
    cruise_speed: float = 3.0
    max_tilt_deg: float = 25.0
    cruise_height: float = 5.0
    margin: float = 1.5
    aim_sd: float = 0.3
    a_main_belief: float = 0.8
    b_side_belief: float = 0.6
    prior_weight_s: float = 60.0
    practice_tau_s: float = 200.0
    dodge_up: float = 0.7
    wait_prob: float = 0.2
    wait_aside: bool = False
    dodge_speed: float = 1.0
    anticipation: float = 0.5
    sprint: float = 0.5
    reaim_s: float = 6.0
    dash_dist: float = 0.0
    dash_tilt_deg: float = 45.0
    hesitate_s: float = 0.0
    tight_gain: float = 1.0
    height_drift: float = 0.0
    internal_model: bool = False
    tap_threshold: float = 0.0
    practice_per_trial_s: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, numbers.Real):
                raise InvalidArgumentError(f"OperatorParams.{f.name} must be a number, got {v!r}")
            if not math.isfinite(v):
                raise InvalidArgumentError(f"OperatorParams.{f.name} must be finite, got {v}")
        positive: tuple[str, ...] = ("delay_s", "lapse_s", "cruise_speed", "max_tilt_deg")
        positive += ("cruise_height",)
        positive += ("a_main_belief", "b_side_belief", "prior_weight_s", "practice_tau_s")
        positive += ("reaim_s", "dash_tilt_deg")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise InvalidArgumentError(f"OperatorParams.{name} must be > 0")
        unit: tuple[str, ...] = ("bang_bang", "stuck_prob", "dodge_up", "wait_prob")
        unit += ("dodge_speed",)
        for name in (*unit, "anticipation", "tap_threshold"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InvalidArgumentError(f"OperatorParams.{name} must lie in [0, 1]")
        if self.tick_steps < 1:
            raise InvalidArgumentError("OperatorParams.tick_steps must be >= 1")
        if self.overgain < 1.0 or self.tight_gain < 1.0:
            raise InvalidArgumentError("overgain and tight_gain must be >= 1")
        nonneg = ("motor_noise", "lapse_rate", "practice_per_trial_s", "height_drift")
        for name in nonneg:
            if getattr(self, name) < 0.0:
                raise InvalidArgumentError(f"OperatorParams.{name} must be >= 0")
        if self.dash_dist < 0.0 or self.dash_tilt_deg > 90.0 or self.hesitate_s < 0.0:
            raise InvalidArgumentError(
                "dash_dist and hesitate_s must be >= 0 and dash_tilt_deg <= 90"
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> OperatorParams:
        """Inverse of :meth:`to_dict` (unknown keys are an error)."""
        return cls(**known_fields(cls, d))


# Cascade gains of a skilled pilot (1/s); the flaws act on top of these.
_K_Y = 0.8  # height error -> vertical speed
_VY_MAX = 3.0
_K_V = 1.2  # velocity error -> acceleration
_K_TH = 2.0  # tilt error -> spin rate
_K_OM = 4.0  # spin-rate error -> angular acceleration
_DODGE_HORIZON_S = 3.0
_DASH_SPEED = 40.0  # m/s wanted in the dash to the line: "flat out", never reached
_DASH_FLOOR_M = 2.0  # m above the ground below which the dive gives way to holding height
_DASH_FLOOR_S = 0.5  # s of its descent rate added to that floor
_TIGHT_LEAD_M = 4.0  # m before a gap at which the precision task (tight_gain) begins
# Correlation time of the drifting height misjudgement (height_drift): seconds, the
# time scale over which people's position estimates wander (not fitted).
_DRIFT_TAU_S = 2.0
# Share of a precision flaw (the aim through a gap, the height misjudgement) that a
# practised pilot keeps (not fitted).
_PRACTISED_SHARE = 0.3
# A tap: the smallest side stick that lights a side engine (Gymnasium fires it above
# |side| = 0.5, at that power), and a margin the pilot pushes past it.
_TAP_STICK = 0.55


def _precision_left(practice: float) -> float:
    """The share of a precision flaw left at ``practice`` (a practice_factor, 1 -> 0)."""
    return _PRACTISED_SHARE + (1.0 - _PRACTISED_SHARE) * practice


class SimulatedOperator:
    """A simulated participant: a :class:`sasc.operators.base.CoreOperator`.

    Args:
        params: The participant's traits.
        state: A learning state from :meth:`get_state` (None: a naive operator).
    """

    def __init__(self, params: OperatorParams, state: dict[str, Any] | None = None) -> None:
        self.params = params
        if state is None:
            self.skill = SkillState.naive(
                TRUE_A_MAIN * params.a_main_belief,
                TRUE_B_SIDE * params.b_side_belief,
                params.prior_weight_s,
            )
        else:
            self.skill = SkillState.from_dict(state)
        self._delay_steps = max(0, int(round(params.delay_s / DT)))
        self._route: Route | None = None
        self._rng = random.Random(params.seed)
        self._buf: deque[Sequence[float]] = deque(maxlen=self._delay_steps + 1)
        self._tick = params.tick_steps
        self._period = params.tick_steps * DT
        self._tilt_max = math.radians(params.max_tilt_deg)
        self._dash_tilt = math.radians(params.dash_tilt_deg)
        self._drift_keep = math.exp(-self._period / _DRIFT_TAU_S)
        self._drift = 0.0  # the height misjudgement, in units of its sd
        self._step = 0
        self._cmd = (-1.0, 0.0)
        self._lapse_left = 0.0
        self._lapse_stuck = False
        # (target y or nan = stay, until t, hold its x)
        self._dodge: tuple[float, float, bool] | None = None
        self._static: list[tuple[float, float, float]] = []
        self._best_x = 0.0  # furthest x of the trial so far (m)
        self._stalled = 0.0  # flight time since it last gained a metre (s)

    # ---------------------------------------------------------------- interface
    def reset(self, episode_info: dict[str, Any]) -> None:
        """Plan this trial's route from the scene and clear the per-trial memory."""
        p = self.params
        self._rng = random.Random(p.seed * 1_000_003 + self.skill.trials)
        ctx = episode_info.get("safety_context") or {}
        self._ground = float(ctx.get("ground_y", 0.0))
        bounds = ctx.get("bounds", (0.0, 40.0, 0.0, 20.0))
        self._ceiling = float(bounds[3])
        self._floor_x = float(bounds[0])
        self._finish = float(episode_info.get("finish_x", bounds[1] - 6.0))
        obstacles = episode_info.get("obstacles")
        obs = [] if obstacles is None else np.asarray(obstacles, dtype=float).tolist()
        static = [(o[0], o[1], o[2]) for o in obs if o[3] == 0.0 and o[4] == 0.0]
        self._n_static = len(static)
        # The dash starts only once every static obstacle is behind the lander.
        clear_x = max((o[0] + o[2] for o in static), default=-math.inf)
        self._dash_x = max(self._finish - p.dash_dist, clear_x) if p.dash_dist > 0 else math.inf
        # Where it threads the gap(s): from _TIGHT_LEAD_M before the first static obstacle
        # to past the last (the presets have one passage).
        open_x = min((o[0] - o[2] for o in static), default=math.inf)
        self._tight = (open_x - _TIGHT_LEAD_M, clear_x)
        x0 = float(episode_info.get("start_x", bounds[0] + 6.0))
        self._x0 = min(x0, self._finish - 1.0)
        self._static = static
        self._route = self._plan()
        self._best_x = x0
        self._stalled = 0.0
        self._buf = deque(maxlen=self._delay_steps + 1)
        # Engine powers of its last commands, one per env step since the view it acts
        # on (engines off before the trial): the internal model's inputs.
        self._model = p.internal_model
        self._powers = deque([(0.0, 0.0)] * self._delay_steps, maxlen=max(1, self._delay_steps))
        self._step = 0
        self._cmd = (-1.0, 0.0)
        self._power = engine_power(*self._cmd)
        self._lapse_left = 0.0
        self._dodge = None
        self._waits = self._rng.random() < p.wait_prob
        self._up = self._rng.random() < p.dodge_up
        # The height misjudgement starts from its stationary distribution (unit sd;
        # scaled by the trait and practice where it is used). Drawn only when the
        # trait is on, so pilots without it keep their random numbers.
        self._drift = self._rng.gauss(0.0, 1.0) if p.height_drift > 0.0 else 0.0

    def _plan(self) -> Route:
        """The route from the start, with a fresh aiming error through the gaps."""
        p = self.params
        return plan_route(
            self._x0,
            self._finish,
            self._ground,
            self._ceiling,
            p.cruise_height,
            self._static,
            p.margin,
            # Aim through gaps sharpens with practice (to _PRACTISED_SHARE of the naive error).
            aim_offset=self._rng.gauss(0.0, p.aim_sd)
            * _precision_left(practice_factor(self._practice_s(), p.practice_tau_s)),
        )

    def _practice_s(self) -> float:
        """Practice so far (s) on the participant's clock (``practice_per_trial_s``)."""
        per_trial = self.params.practice_per_trial_s
        return self.skill.trials * per_trial if per_trial > 0.0 else self.skill.flight_time

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """Stick command for this step (held between control ticks)."""
        s = [float(v) for v in obs]
        t = float(info.get("time", self._step * DT))
        return np.array(self.command(s, info.get("obstacles"), t))

    def command(self, s: Sequence[float], obstacles: Any, t: float) -> tuple[float, float]:
        """The fast form of :meth:`act` (``CoreOperator``; the study loop calls it every step).

        Args:
            s: The current state ``[x, y, theta, vx, vy, omega]`` (floats).
            obstacles: The obstacles on screen, array ``(k, 5)`` or None.
            t: Episode time (s).

        Returns:
            ``(main, side)`` in ``[-1, 1]``.
        """
        if self._route is None:
            raise InvalidArgumentError("call reset(episode_info) before command/act")
        buf = self._buf
        buf.append(s)
        if self._step % self._tick == 0:
            self._cmd = self._decide(buf[0], obstacles, t)
            if self._model:
                self._power = engine_power(*self._cmd)
        self._step += 1
        if self._model:
            self._powers.append(self._power)
        return self._cmd

    def next_decides(self) -> bool:
        """Whether the next :meth:`command` call makes a correction (reads the scene)."""
        return self._step % self._tick == 0

    def observe(self, transition: Transition) -> None:
        """Learn from one flown step."""
        self.skill.learn(transition)

    def step_learner(self) -> StepLearner:
        """The fast form of :meth:`observe` (``CoreOperator``): the skill's own update."""
        return self.skill.learn_raw

    def end_trial(self, outcome: str | None) -> None:
        """Count the trial; the route is planned afresh next time."""
        self.skill.trials += 1
        if outcome == "success":
            self.skill.successes += 1
        elif outcome is not None:
            self.skill.crashes += 1
        self._route = None

    def get_state(self) -> dict[str, Any]:
        """The JSON-able learning state."""
        return self.skill.to_dict()

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a learning state."""
        self.skill = SkillState.from_dict(state)

    # ---------------------------------------------------------------- pilot
    def _decide(self, s: Sequence[float], obstacles: Any, t: float) -> tuple[float, float]:
        # The hot path of the study (once per control tick): locals instead of
        # attribute lookups and conditionals instead of min/max calls, with every
        # floating-point operation as in the plain cascade (bit-identical results;
        # ``x if x > lo else lo`` is ``max(lo, x)`` for every float including NaN).
        p, rng = self.params, self._rng
        skill = self.skill
        period = self._period
        practice = practice_factor(self._practice_s(), p.practice_tau_s)

        # Lapses: a moment of no input, or a hand frozen on the sticks.
        if self._lapse_left > 0.0:
            self._lapse_left -= period
            return self._cmd if self._lapse_stuck else (-1.0, 0.0)
        ground = self._ground
        airborne = s[1] - ground > 0.8
        if airborne and rng.random() < p.lapse_rate * practice * period:
            self._lapse_left = rng.expovariate(1.0 / p.lapse_s)
            self._lapse_stuck = rng.random() < p.stuck_prob
            return self._cmd if self._lapse_stuck else (-1.0, 0.0)

        x, y, th, vx, vy, om = s
        # Held back (no metre of progress for reaim_s): aim afresh through the gaps.
        if x > self._best_x + 1.0:
            self._best_x = x
            self._stalled = 0.0
        elif self._static:
            self._stalled += period
            if self._stalled > p.reaim_s:
                self._route = self._plan()
                self._best_x = x
                self._stalled = 0.0
        # Anticipation: bring the delayed view forward over (part of) the delay. Naive
        # operators act on what they see; practice teaches them to lead.
        lead = p.delay_s * (1.0 - (1.0 - p.anticipation) * practice)
        am, bs = skill.a_main, skill.b_side
        a_main, b_side = am.num / am.den, bs.num / bs.den
        if self._model:
            # The commands it gave since, through the engines as it believes them.
            for pm, ps in islice(self._powers, int(round(lead / DT))):
                om += b_side * ps * DT
                th += om * DT
                a = a_main * pm
                vx += -a * math.sin(th) * DT
                vy += (a * math.cos(th) - GRAVITY) * DT
                x += vx * DT
                y += vy * DT
        else:
            x += vx * lead
            y += vy * lead
            th += om * lead
        drift = p.height_drift
        if drift > 0.0:
            # Where it thinks it is: the misjudgement wanders (Ornstein-Uhlenbeck).
            keep = self._drift_keep
            self._drift = keep * self._drift + math.sqrt(1.0 - keep * keep) * rng.gauss(0.0, 1.0)
            y += drift * _precision_left(practice) * self._drift
        route = self._route
        assert route is not None  # command() refuses to run before reset() planned one
        y_ref, slope = route.height(x)
        # Impatience: cruise speed, and a sprint that grows towards the finish line.
        x0, finish = self._x0, self._finish
        progress = (x - x0) / (finish - x0)
        progress = progress if progress > 0.0 else 0.0
        progress = progress if progress < 1.0 else 1.0
        vx_ref = p.cruise_speed * (1.0 + p.sprint * progress * progress)
        ramp = (y - ground - 0.8) / 2.0
        ramp = ramp if ramp > 0.0 else 0.0
        vx_ref *= ramp if ramp < 1.0 else 1.0
        tilt_max = self._tilt_max
        if x > finish + 2.0 or t < p.hesitate_s * practice:
            vx_ref = 0.0
        elif x > self._dash_x:
            vx_ref, tilt_max = _DASH_SPEED, self._dash_tilt
        # Moving obstacles: climb over, duck under or wait.
        if obstacles is not None and len(obstacles) > self._n_static:
            y_ref, vx_ref = self._dodge_moving(x, y, vx_ref, y_ref, obstacles, t)

        k_y, k_vy = _K_Y, _K_V
        if self._tight[0] < x < self._tight[1]:
            # Over-control threading a gap: the whole height loop stiffer (fades).
            tg = 1.0 + (p.tight_gain - 1.0) * practice
            k_y *= tg
            k_vy *= tg
        vy_ref = k_y * (y_ref - y) + slope * vx
        vy_ref = vy_ref if vy_ref > -_VY_MAX else -_VY_MAX
        vy_ref = vy_ref if vy_ref < _VY_MAX else _VY_MAX
        ax = _K_V * (vx_ref - vx)
        ay = k_vy * (vy_ref - vy) + GRAVITY
        if ay < 0.5:
            ay = 0.5
        th_ref = math.atan2(-ax, ay)
        th_ref = th_ref if th_ref > -tilt_max else -tilt_max
        th_ref = th_ref if th_ref < tilt_max else tilt_max

        c = math.cos(th)
        power = math.hypot(ax, ay) / (a_main * (0.4 if c < 0.4 else c))
        if c < 0.2:
            power = 0.0  # upside down: thrust would drive it into the ground
        main = 2.0 * power - 1.0 if power > 0.25 else -1.0
        # The dive to the line: full throttle at its dash tilt, height let go, until
        # the ground is within _DASH_FLOOR_M plus _DASH_FLOOR_S of its descent.
        if (
            vx_ref == _DASH_SPEED
            and self._dodge is None
            and y - ground > _DASH_FLOOR_M - _DASH_FLOOR_S * (vy if vy < 0.0 else 0.0)
        ):
            th_ref = -tilt_max
            main = 1.0 if c > 0.2 else -1.0

        over = 1.0 + (p.overgain - 1.0) * practice
        alpha = _K_OM * over * (_K_TH * over * (th_ref - th) - om)
        side = alpha / b_side
        # A push too small to light a side engine (the core's rule) becomes a tap just
        # past its dead zone.
        tap = p.tap_threshold
        if tap > 0.0 and tap < abs(side) and engine_power(0.0, side)[1] == 0.0:
            side = _TAP_STICK if side > 0 else -_TAP_STICK

        noise = p.motor_noise
        if noise > 0.0:
            gauss = rng.gauss
            main += gauss(0.0, noise)
            side += gauss(0.0, noise)
        if rng.random() < p.bang_bang:
            main = 1.0 if main > 0.0 else -1.0
            side = (1.0 if side > 0 else -1.0) if abs(side) > 0.3 else 0.0
        main = main if main > -1.0 else -1.0
        main = main if main < 1.0 else 1.0
        side = side if side > -1.0 else -1.0
        side = side if side < 1.0 else 1.0
        return (main, side)

    def _dodge_moving(
        self,
        x: float,
        y: float,
        vx_ref: float,
        y_ref: float,
        obstacles: Any,
        t: float,
    ) -> tuple[float, float]:
        p = self.params
        if self._dodge is not None and t > self._dodge[1]:
            self._dodge = None
        for o in obstacles.tolist() if hasattr(obstacles, "tolist") else obstacles:
            cx, cy, r, ovx, ovy = o
            if ovx == 0.0 and ovy == 0.0:
                continue
            # Closest approach over the horizon, lander moving at its wanted speed.
            rx, ry = cx - x, cy - y
            wx, wy = ovx - vx_ref, ovy
            w2 = wx * wx + wy * wy
            tc = 0.0 if w2 < 1e-9 else min(_DODGE_HORIZON_S, max(0.0, -(rx * wx + ry * wy) / w2))
            dx, dy = rx + wx * tc, ry + wy * tc
            if math.hypot(dx, dy) < r + p.margin + 1.0:
                up = cy + r + p.margin + 1.0
                down = cy - r - p.margin - 1.0
                ok_down = down > self._ground + 1.2
                ok_up = up < self._ceiling - 1.0
                target = up if (self._up and ok_up) or not ok_down else down
                if self._waits and not p.wait_aside:
                    self._dodge = (math.nan, t + tc + 0.5, True)
                elif self._waits:
                    # Held still, it waits until the obstacle has gone past it.
                    still = 0.0 if abs(ovx) < 1e-9 else max(0.0, rx / -ovx)
                    gone = (2.0 * r + p.margin) / max(abs(ovx), 0.5)
                    self._dodge = (target, t + min(still, _DODGE_HORIZON_S) + gone, True)
                else:
                    self._dodge = (target, t + tc + (2.0 * r + p.margin) / max(abs(wx), 0.5), False)
                break
        if self._dodge is None:
            return y_ref, vx_ref
        target, _, hold = self._dodge
        return (y_ref if math.isnan(target) else target), (0.0 if hold else vx_ref * p.dodge_speed)


__all__ = ["TRUE_A_MAIN", "TRUE_B_SIDE", "OperatorParams", "SimulatedOperator"]
