"""The study's participants: a seeded, heterogeneous population of simulated operators.

Each trait is drawn from a distribution described by :class:`PopulationConfig`
(documented in ``docs/operators.md``). Participant ``i`` of a population with seed ``s``
depends only on ``(s, i)``, so ``make_population(20, s)[i] == make_participant(i, s)``.
The defaults of the calibrated knobs come from :mod:`sasc.operators.calibration`,
fitted only to the paper's user-only first-block figures (docs/operators.md).
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.operators.simulated import OperatorParams, known_fields

# Config fields drawn into an OperatorParams probability or share, so at most 1
# (bang_bang_max is capped at 1 when drawn, so it may exceed it).
_SHARE_FIELDS = (
    "wait_prob_range",
    "anticipation_range",
    "tap_threshold",
    "dodge_speed_range",
    "flaw_correlation",
)
#: The OperatorParams traits ``PopulationConfig.flaw_correlation`` ties to one skill
#: factor (drawn with ``flaw=True`` in :func:`make_participant`).
FLAW_TRAITS = (
    "delay_s",
    "motor_noise",
    "overgain",
    "bang_bang",
    "lapse_rate",
    "tight_gain",
    "height_drift",
)
#: Fields added after calibration caches were first written, with the value at which
#: every participant is drawn as before the field existed. A cache key leaves a field
#: out at that value (:meth:`PopulationConfig.key_dict`), so older caches still match.
NEUTRAL_FIELDS: dict[str, Any] = {"dodge_speed_range": [1.0, 1.0], "flaw_correlation": 0.0}
#: The third entropy word of a participant's skill-factor stream (its traits use
#: ``(seed, index)``), so the factor moves none of the traits' own random numbers.
_FACTOR_STREAM = 1
_NORMAL = NormalDist()


@dataclass(frozen=True)
class PopulationConfig:
    """Distributions of the participants' traits.

    Log-normal traits are given by their median and log-sd; uniform ones by a range.

    Attributes:
        overgain_median: Median of ``overgain - 1`` (naive attitude over-steering).
        overgain_logsd: Log-sd of ``overgain - 1``.
        lapse_median: Median naive lapse rate (1/s).
        lapse_logsd: Log-sd of the lapse rate.
        noise_median: Median motor-noise std (stick units).
        noise_logsd: Log-sd of the motor noise.
        speed_median: Median cruise speed (m/s): impatience.
        speed_logsd: Log-sd of the cruise speed.
        side_belief_median: Median prior belief of side-engine strength (ratio of truth;
            below 1 over-steers).
        side_belief_logsd: Log-sd of that belief.
        main_belief_median: Median prior belief of main-engine strength (ratio of truth).
        bang_bang_max: Upper end of the uniform bang-bang probability.
        delay_range: Reaction delay range (s).
        tilt_range: Accepted tilt range (deg).
        height_range: Preferred cruise height range (m above ground).
        margin_range: Obstacle clearance range (m).
        aim_sd_range: Gap aiming-error std range (m).
        prior_weight_range: Seconds of flight the prior beliefs are worth.
        practice_tau_range: Practice (s, on the participant's clock) over which naive
            flaws fade.
        anticipation_range: Naive share of the delay its anticipation leads over.
        sprint_range: Extra speed at the finish line (multiple of the cruise speed).
        dash_dist_range: Distance before the line at which it races flat out (m).
        dash_tilt_range: Tilt it accepts in that dash (deg).
        hesitate_range: Naive hold at the start of a trial before setting off (s).
        tight_gain_median: Median of ``tight_gain - 1`` (naive over-control of height
            while threading a gap).
        tight_gain_logsd: Log-sd of ``tight_gain - 1``.
        height_drift_range: Range of the naive sd of the drifting height misjudgement
            (m, ``OperatorParams.height_drift``; (0, 0): none, as in
            ``POPULATIONS["view-extrapolation"]``).
        wait_prob_range: Range of the probability it waits for a moving obstacle rather
            than dodging it on the move (``OperatorParams.wait_prob``).
        dodge_speed_range: Range of the share of its forward speed it keeps while it
            dodges a moving obstacle (``OperatorParams.dodge_speed``; (1, 1): no easing
            off).
        flaw_correlation: Share ``rho`` of each flaw trait's variance that comes from
            one skill factor per participant (delay, motor noise, over-gain, bang-bang,
            lapse rate, height drift, over-control in a gap: a participant bad at one
            tends to be bad at the others). Each flaw's standard-normal number ``z``
            becomes ``sqrt(1 - rho) z + sqrt(rho) f``, through the normal's quantiles for
            a uniform trait; 0: independent flaws, every trait as before.
        wait_aside: Every participant's ``OperatorParams.wait_aside`` (a waiting pilot
            steps out of the obstacle's way; off in the calibrated population, whose fits
            with it on were not adopted: docs/operators.md, fits 5 and 6).
        internal_model: Every participant anticipates with an internal model of its own
            commands (``OperatorParams.internal_model``; on in the calibrated population,
            off in ``POPULATIONS["view-extrapolation"]``).
        tap_threshold: Every participant's ``OperatorParams.tap_threshold`` (0: no
            side taps).
        practice_per_trial_s: Every participant's practice clock
            (``OperatorParams.practice_per_trial_s``; 0: airborne flight time).
    """

    overgain_median: float = 0.1
    overgain_logsd: float = 0.5
    lapse_median: float = 0.124114
    lapse_logsd: float = 0.5
    noise_median: float = 0.15
    noise_logsd: float = 0.4
    speed_median: float = 1.109552
    speed_logsd: float = 0.3
    side_belief_median: float = 0.8
    side_belief_logsd: float = 0.25
    main_belief_median: float = 0.85
    bang_bang_max: float = 0.4
    delay_range: tuple[float, float] = (0.15, 0.35)
    tilt_range: tuple[float, float] = (20.0, 40.0)
    height_range: tuple[float, float] = (6.158226, 11.158226)
    margin_range: tuple[float, float] = (0.4, 1.2)
    aim_sd_range: tuple[float, float] = (1.977847, 2.977847)
    prior_weight_range: tuple[float, float] = (30.0, 120.0)
    practice_tau_range: tuple[float, float] = (300.0, 900.0)
    anticipation_range: tuple[float, float] = (0.0, 0.6)
    sprint_range: tuple[float, float] = (0.0, 1.5)
    dash_dist_range: tuple[float, float] = (9.433021, 25.433021)
    dash_tilt_range: tuple[float, float] = (41.623169, 81.623169)
    hesitate_range: tuple[float, float] = (0.0, 3.187236)
    tight_gain_median: float = 10.598308
    tight_gain_logsd: float = 0.5
    height_drift_range: tuple[float, float] = (0.172838, 0.672838)
    wait_prob_range: tuple[float, float] = (0.0, 0.4)
    dodge_speed_range: tuple[float, float] = (1.0, 1.0)
    flaw_correlation: float = 0.0
    wait_aside: bool = False
    internal_model: bool = True
    tap_threshold: float = 0.15
    practice_per_trial_s: float = 13.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if not all(isinstance(x, numbers.Real) for x in vals):
                raise InvalidArgumentError(
                    f"PopulationConfig.{f.name} must be a number or a (low, high) pair, got {v!r}"
                )
            if not all(math.isfinite(x) and x >= 0.0 for x in vals):
                raise InvalidArgumentError(f"PopulationConfig.{f.name} must be finite and >= 0")
            if isinstance(v, tuple) and (len(v) != 2 or v[0] > v[1]):
                raise InvalidArgumentError(f"PopulationConfig.{f.name} must be (low, high)")
            if f.name in _SHARE_FIELDS and not all(x <= 1.0 for x in vals):
                # Drawn straight into a probability or share of OperatorParams.
                raise InvalidArgumentError(
                    f"PopulationConfig.{f.name} must lie in [0, 1], got {v!r}"
                )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def key_dict(self) -> dict[str, Any]:
        """:meth:`to_dict` without the :data:`NEUTRAL_FIELDS` at their neutral values: what
        identifies the draws (a calibration cache's key)."""
        d = self.to_dict()
        return {k: v for k, v in d.items() if NEUTRAL_FIELDS.get(k, object()) != v}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PopulationConfig:
        """Inverse of :meth:`to_dict`; missing keys keep their defaults."""
        values: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in known_fields(cls, d).items()
        }
        return replace(cls(), **values)


#: Named populations, for ``--population NAME`` and ``--option population=NAME``:
#: ``default`` is the calibrated :class:`PopulationConfig`; ``view-extrapolation`` is
#: the one whose pilots extrapolate what they see instead of running an internal model,
#: without side taps, on the flight-time practice clock and without the height drift,
#: fitted by the same calibration on the same development draws (docs/operators.md,
#: "Other populations").
POPULATIONS: dict[str, PopulationConfig] = {
    "default": PopulationConfig(),
    "view-extrapolation": PopulationConfig(
        lapse_median=0.095013,
        speed_median=1.807766,
        height_range=(6.153942, 11.153942),
        aim_sd_range=(1.237941, 2.237941),
        dash_dist_range=(9.961108, 25.961108),
        dash_tilt_range=(42.270646, 82.270646),
        hesitate_range=(0.0, 3.127238),
        tight_gain_median=5.14101,
        height_drift_range=(0.0, 0.0),
        internal_model=False,
        tap_threshold=0.0,
        practice_per_trial_s=0.0,
    ),
}


def named_population(name: str, what: str) -> PopulationConfig:
    """The population of :data:`POPULATIONS` called ``name``; ``what`` names the option."""
    if name not in POPULATIONS:
        raise InvalidArgumentError(
            f"{what}: unknown population {name!r}; expected one of {sorted(POPULATIONS)} or "
            "a JSON object of PopulationConfig fields"
        )
    return POPULATIONS[name]


def make_participant(
    index: int, seed: int, config: PopulationConfig | None = None
) -> OperatorParams:
    """Draw participant ``index`` of the population seeded ``seed``.

    Args:
        index: Participant index (>= 0).
        seed: Population seed (>= 0).
        config: Trait distributions (default: the calibrated :class:`PopulationConfig`).

    Returns:
        The participant's traits.
    """
    if index < 0 or seed < 0:
        raise InvalidArgumentError(f"index and seed must be >= 0, got {index}, {seed}")
    c = config or PopulationConfig()
    rng = np.random.default_rng(np.random.SeedSequence((int(seed), int(index))))

    rho = c.flaw_correlation
    factor = 0.0
    if rho > 0.0:
        factor = np.random.default_rng(
            np.random.SeedSequence((int(seed), int(index), _FACTOR_STREAM))
        ).standard_normal()
    keep, share = math.sqrt(1.0 - rho), math.sqrt(rho)

    def logn(median: float, logsd: float, flaw: bool = False) -> float:
        z = rng.standard_normal()
        if flaw and rho > 0.0:
            z = keep * z + share * factor
        return float(median * math.exp(logsd * z))

    def uni(r: tuple[float, float], flaw: bool = False) -> float:
        if flaw and rho > 0.0:
            u = max(rng.uniform(0.0, 1.0), 1e-12)  # the same one double as below
            u = _NORMAL.cdf(keep * _NORMAL.inv_cdf(u) + share * factor)
            return float(r[0] + (r[1] - r[0]) * u)
        return float(rng.uniform(r[0], r[1]))

    return OperatorParams(
        participant=int(index),
        seed=int(rng.integers(0, 2**31 - 1)),
        delay_s=uni(c.delay_range, flaw=True),
        tick_steps=2,
        motor_noise=logn(c.noise_median, c.noise_logsd, flaw=True),
        overgain=1.0 + logn(c.overgain_median, c.overgain_logsd, flaw=True),
        bang_bang=uni((0.0, min(1.0, c.bang_bang_max)), flaw=True),
        lapse_rate=logn(c.lapse_median, c.lapse_logsd, flaw=True),
        lapse_s=uni((0.3, 0.9)),
        stuck_prob=uni((0.2, 0.8)),
        cruise_speed=logn(c.speed_median, c.speed_logsd),
        max_tilt_deg=uni(c.tilt_range),
        cruise_height=uni(c.height_range),
        margin=uni(c.margin_range),
        aim_sd=uni(c.aim_sd_range),
        a_main_belief=logn(c.main_belief_median, 0.2),
        b_side_belief=logn(c.side_belief_median, c.side_belief_logsd),
        prior_weight_s=uni(c.prior_weight_range),
        practice_tau_s=uni(c.practice_tau_range),
        dodge_up=uni((0.4, 1.0)),
        wait_prob=uni(c.wait_prob_range),
        anticipation=uni(c.anticipation_range),
        sprint=uni(c.sprint_range),
        # New traits are drawn last, so the earlier traits keep their random numbers.
        dash_dist=uni(c.dash_dist_range),
        dash_tilt_deg=min(90.0, uni(c.dash_tilt_range)),
        hesitate_s=uni(c.hesitate_range),
        tight_gain=1.0 + logn(c.tight_gain_median, c.tight_gain_logsd, flaw=True),
        height_drift=uni(c.height_drift_range, flaw=True),
        dodge_speed=uni(c.dodge_speed_range),
        # Not drawn: the same for every participant.
        wait_aside=bool(c.wait_aside),
        internal_model=bool(c.internal_model),
        tap_threshold=c.tap_threshold,
        practice_per_trial_s=c.practice_per_trial_s,
    )


def make_population(
    n: int, seed: int, config: PopulationConfig | None = None
) -> list[OperatorParams]:
    """Draw ``n`` seeded, heterogeneous participants.

    Args:
        n: Number of participants (>= 1).
        seed: Population seed (>= 0).
        config: Trait distributions (default: the calibrated :class:`PopulationConfig`).

    Returns:
        The participants' traits, index ``0..n-1``.
    """
    if n < 1:
        raise InvalidArgumentError(f"n must be >= 1, got {n}")
    return [make_participant(i, seed, config) for i in range(n)]


def population_arg(text: str) -> PopulationConfig:
    """A :class:`PopulationConfig` from a name of :data:`POPULATIONS`, a JSON object or
    the path of a file holding one.

    The commands' ``--population`` (calibration, ``sasc bench safety``): missing fields
    keep their defaults, unknown ones are an error.
    """
    if text in POPULATIONS:
        return POPULATIONS[text]
    source = text
    if not text.lstrip().startswith(("{", "[", '"')):
        try:
            source = Path(text).read_text()
        except OSError as e:
            raise InvalidArgumentError(f"--population: cannot read {text!r} ({e})") from e
    try:
        values = json.loads(source)
    except json.JSONDecodeError as e:
        raise InvalidArgumentError(f"--population: not a JSON object ({e})") from e
    if not isinstance(values, dict):
        raise InvalidArgumentError("--population: expected a JSON object of config fields")
    return PopulationConfig.from_dict(values)


def participant_params(participant: int, config: Mapping[str, Any] | None) -> OperatorParams:
    """The traits of a study participant: from ``config["participants"]`` or drawn.

    Args:
        participant: Participant index.
        config: May hold ``participants`` (list of :class:`OperatorParams` dicts),
            ``population_seed`` (int, default 0) and ``population`` (a
            :class:`PopulationConfig` dict, or a name of :data:`POPULATIONS`).

    Returns:
        The participant's traits.
    """
    config = config or {}
    listed = config.get("participants")
    if listed is not None:
        if isinstance(listed, str) or not isinstance(listed, Sequence):
            raise InvalidArgumentError(
                f"config['participants'] must be a list of OperatorParams objects, got "
                f"{type(listed).__name__}"
            )
        if not 0 <= participant < len(listed):
            raise InvalidArgumentError(
                f"participant {participant} not in config['participants'] (len {len(listed)})"
            )
        p = listed[participant]
        if isinstance(p, OperatorParams):
            return p
        if not isinstance(p, Mapping):
            raise InvalidArgumentError(
                f"config['participants'][{participant}] must be an object of OperatorParams "
                f"fields, got {type(p).__name__}"
            )
        return OperatorParams.from_dict(dict(p))
    pop = config.get("population")
    if pop is not None and not isinstance(pop, (str, Mapping)):
        raise InvalidArgumentError(
            "config['population'] must be a JSON object of PopulationConfig fields or a "
            f"name of {sorted(POPULATIONS)}, got {type(pop).__name__} {pop!r} (command "
            "line: --option population='{...}')"
        )
    seed = config.get("population_seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise InvalidArgumentError(
            f"config['population_seed'] must be a non-negative integer, got {seed!r}"
        )
    pcfg: PopulationConfig | None = None
    if isinstance(pop, str):
        pcfg = named_population(pop, "config['population']")
    elif pop is not None:
        pcfg = PopulationConfig.from_dict(dict(pop))
    return make_participant(participant, int(seed), pcfg)


__all__ = [
    "FLAW_TRAITS",
    "NEUTRAL_FIELDS",
    "POPULATIONS",
    "PopulationConfig",
    "make_participant",
    "make_population",
    "named_population",
    "participant_params",
    "population_arg",
]
