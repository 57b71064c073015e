"""The study protocol of the paper (Section 4.3), as an explicit trial sequence.

Design (documented in ``docs/study.md``):

* Participants ``0 .. n-1`` are split at random into two groups of equal size:
  group ``"A"`` does every environment under user-only control first, group ``"B"``
  under shared control first.
* Each participant gets one environment order, used for both paradigms. Orders are
  counterbalanced within each group: the permutations of the environments are
  partitioned into Latin squares (cyclic rotations of a base order), the squares and
  their rows are shuffled by the study seed and dealt out in turn, so every prefix of
  ``k`` participants of a group (``k`` = number of environments) sees each
  environment in each position exactly once.
* A participant does all trials of their first paradigm (each environment in their
  order, ``trials_per_cell`` trials each) and then all trials of the second paradigm
  in the same environment order. A *block* is one (paradigm, environment) cell.
* Every trial has a seed derived from the study seed and the trial's identity
  (participant, environment, paradigm, trial index) only, so a trial's seed does not
  depend on the order, on the worker count or on which other environments are run.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass, field

import numpy as np

from sasc.envs.layout import PRESETS
from sasc.errors import InvalidArgumentError

#: Environment keys of the paper, in paper order (Env 1, 2, 3): the layout presets.
ENVS: tuple[str, ...] = PRESETS
#: Control paradigms: user-only control and safety-aware shared control.
PARADIGMS: tuple[str, ...] = ("user", "shared")
#: Paradigm order of each group.
GROUP_PARADIGMS: dict[str, tuple[str, str]] = {"A": ("user", "shared"), "B": ("shared", "user")}

_MAX_ENVS_FOR_PERMUTATIONS = 6


def trial_id(participant: int, env: str, paradigm: str, trial: int) -> str:
    """The trial identifier of CONTRACTS.md: ``p{participant:02d}-{env}-{paradigm}-{trial:02d}``.

    Args:
        participant: 0-based participant index.
        env: environment key (``"open"``, ``"moving"``, ``"passage"``).
        paradigm: ``"user"`` or ``"shared"``.
        trial: 0-based trial index within the (env, paradigm) cell.

    Returns:
        The identifier, e.g. ``"p03-moving-shared-07"``.
    """
    return f"p{participant:02d}-{env}-{paradigm}-{trial:02d}"


def participant_key(participant: int) -> str:
    """File stem of a participant (``operators/<key>.json``), e.g. ``"p03"``."""
    return f"p{participant:02d}"


def participant_label(participant: int) -> str:
    """The id a person is known by (screens, events files, reports): ``"P03"``."""
    return participant_key(participant).upper()


def trial_seed(study_seed: int, participant: int, env: str, paradigm: str, trial: int) -> int:
    """Seed of one trial, derived from the study seed and the trial identity only.

    Args:
        study_seed: the study seed (non-negative int).
        participant: 0-based participant index.
        env: environment key (one of :data:`ENVS`).
        paradigm: ``"user"`` or ``"shared"``.
        trial: 0-based trial index within the cell.

    Returns:
        A non-negative integer below ``2**63`` (fits ``u64`` and ``int64``).
    """
    key = (participant, ENVS.index(env), PARADIGMS.index(paradigm), trial)
    ss = np.random.SeedSequence(entropy=study_seed, spawn_key=key)
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


@dataclass(frozen=True)
class TrialSpec:
    """One trial of the protocol.

    Attributes:
        trial_id: ``p{participant:02d}-{env}-{paradigm}-{trial:02d}``.
        participant: 0-based participant index.
        group: ``"A"`` (user-only first) or ``"B"`` (shared first).
        env: environment key.
        paradigm: ``"user"`` or ``"shared"``.
        block: 0-based index of the (paradigm, env) cell in the participant's sequence.
        trial: 0-based trial index within the cell.
        position: 0-based position of the trial in the participant's sequence.
        seed: the trial's seed (see :func:`trial_seed`).
    """

    trial_id: str
    participant: int
    group: str
    env: str
    paradigm: str
    block: int
    trial: int
    position: int
    seed: int

    def to_dict(self) -> dict:
        """The spec as a plain dict (the first columns of ``trials.csv``)."""
        return asdict(self)


@dataclass(frozen=True)
class ParticipantPlan:
    """One participant's group, environment order and ordered trials."""

    participant: int
    group: str
    env_order: tuple[str, ...]
    trials: tuple[TrialSpec, ...] = field(repr=False)

    @property
    def key(self) -> str:
        """File stem of the participant, e.g. ``"p03"``."""
        return participant_key(self.participant)

    @property
    def paradigm_order(self) -> tuple[str, str]:
        """The two paradigms in the order this participant does them."""
        return GROUP_PARADIGMS[self.group]


@dataclass(frozen=True)
class Protocol:
    """The whole study: its parameters and every participant's plan."""

    n_participants: int
    trials_per_cell: int
    envs: tuple[str, ...]
    seed: int
    participants: tuple[ParticipantPlan, ...] = field(repr=False)

    def trials(self) -> list[TrialSpec]:
        """Every trial, participant by participant, each in sequence order."""
        return [t for p in self.participants for t in p.trials]

    def __len__(self) -> int:
        return self.n_participants * len(self.envs) * len(PARADIGMS) * self.trials_per_cell

    def group(self, name: str) -> list[int]:
        """Participant indices of group ``name`` (``"A"`` or ``"B"``)."""
        return [p.participant for p in self.participants if p.group == name]

    def to_config(self) -> dict:
        """The parameters that define this protocol (stored in ``config.json``)."""
        return {
            "n_participants": self.n_participants,
            "trials_per_cell": self.trials_per_cell,
            "envs": list(self.envs),
            "seed": self.seed,
        }


def _check_int(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidArgumentError(f"{name} must be an int, got {type(value).__name__}")
    if value < minimum:
        raise InvalidArgumentError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def validate_envs(envs) -> tuple[str, ...]:
    """Check an environment list: non-empty, unique, each one of :data:`ENVS`.

    Args:
        envs: iterable of environment keys.

    Returns:
        The keys as a tuple, in the given order.
    """
    if isinstance(envs, str):
        raise InvalidArgumentError(f"envs must be a sequence of env keys, got the string {envs!r}")
    envs = tuple(envs)
    if not envs:
        raise InvalidArgumentError("envs must name at least one environment")
    unknown = [e for e in envs if e not in ENVS]
    if unknown:
        raise InvalidArgumentError(
            f"envs: unknown environment(s) {unknown}; expected keys of {ENVS}"
        )
    if len(set(envs)) != len(envs):
        raise InvalidArgumentError(f"envs must not repeat an environment, got {list(envs)}")
    return envs


def counterbalanced_orders(envs: tuple[str, ...], rng: np.random.Generator) -> list[tuple]:
    """All orders of ``envs``, arranged as a shuffled sequence of Latin squares.

    Every permutation appears once; each consecutive run of ``len(envs)`` orders
    (aligned at multiples of ``len(envs)``) places each env at each position once.

    Args:
        envs: the environment keys.
        rng: random generator that shuffles squares and rows.

    Returns:
        ``len(envs)!`` orders (tuples).
    """
    k = len(envs)
    first, rest = envs[0], envs[1:]
    squares = []
    for tail in itertools.permutations(rest):
        base = (first, *tail)
        squares.append([base[i:] + base[:i] for i in range(k)])
    orders: list[tuple[str, ...]] = []
    for si in rng.permutation(len(squares)):
        rows = squares[int(si)]
        orders.extend(rows[int(ri)] for ri in rng.permutation(k))
    return orders


def build_protocol(
    n_participants: int = 20,
    trials_per_cell: int = 10,
    envs=ENVS,
    seed: int = 0,
) -> Protocol:
    """Build the study protocol (group assignment, env orders, trial sequence).

    Args:
        n_participants: number of participants; even and >= 2 (balanced groups A and B).
        trials_per_cell: trials per environment per paradigm (the paper: 10).
        envs: environment keys to run, a non-empty subset of :data:`ENVS`.
        seed: study seed (non-negative int); the same seed gives the same protocol.

    Returns:
        The :class:`Protocol`.

    Raises:
        InvalidArgumentError: (a ``ValueError``) for any bad argument.
    """
    n_participants = _check_int("n_participants", n_participants, 2)
    if n_participants % 2:
        raise InvalidArgumentError(
            f"n_participants must be even for balanced groups A and B, got {n_participants}"
        )
    trials_per_cell = _check_int("trials_per_cell", trials_per_cell, 1)
    seed = _check_int("seed", seed, 0)
    envs = validate_envs(envs)
    if len(envs) > _MAX_ENVS_FOR_PERMUTATIONS:
        raise InvalidArgumentError(f"envs: at most {_MAX_ENVS_FOR_PERMUTATIONS} environments")

    rng = np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(0x5A5C,)))
    shuffled = rng.permutation(n_participants)
    half = n_participants // 2
    group_of = {int(p): ("A" if i < half else "B") for i, p in enumerate(shuffled)}

    order_of: dict[int, tuple[str, ...]] = {}
    for g in ("A", "B"):
        orders = counterbalanced_orders(envs, rng)
        members = [int(p) for p in shuffled if group_of[int(p)] == g]
        members.sort()
        for i, p in enumerate(members):
            order_of[p] = orders[i % len(orders)]

    plans = []
    for p in range(n_participants):
        group = group_of[p]
        specs = []
        position = 0
        for pi, paradigm in enumerate(GROUP_PARADIGMS[group]):
            for ei, env in enumerate(order_of[p]):
                block = pi * len(envs) + ei
                for t in range(trials_per_cell):
                    specs.append(
                        TrialSpec(
                            trial_id=trial_id(p, env, paradigm, t),
                            participant=p,
                            group=group,
                            env=env,
                            paradigm=paradigm,
                            block=block,
                            trial=t,
                            position=position,
                            seed=trial_seed(seed, p, env, paradigm, t),
                        )
                    )
                    position += 1
        plans.append(ParticipantPlan(p, group, order_of[p], tuple(specs)))
    return Protocol(n_participants, trials_per_cell, envs, seed, tuple(plans))


__all__ = [
    "ENVS",
    "GROUP_PARADIGMS",
    "PARADIGMS",
    "ParticipantPlan",
    "Protocol",
    "TrialSpec",
    "build_protocol",
    "counterbalanced_orders",
    "participant_key",
    "participant_label",
    "trial_id",
    "trial_seed",
    "validate_envs",
]
