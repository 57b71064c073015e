"""A study session with one person: the paper's protocol, their trials, stored.

:func:`human_study_config` is the study config of a human-subject study (the same
protocol as the simulated study, ``options.operator = "human"``). :func:`run_session`
runs the next trials of one participant in that protocol: group A flies every env under
user-only control first, group B under shared control first, in the participant's
counterbalanced env order, with the protocol's seeds. Before the first trial an optional
training block (user-only, Environment 1, its own seeds, stored under ``training/``);
between blocks a break screen. Every flown trial, aborted ones included, is stored with
the storage's writers (``trials.csv`` row, ``trajectories/<trial_id>.npz``,
``operators/<pNN>.json``) plus ``trajectories/<trial_id>.events.json`` (input events,
frame times, device, software, wall-clock times). Running it again resumes at the
participant's next unstored trial.
"""

from __future__ import annotations

import platform
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sasc.errors import InvalidArgumentError
from sasc.human.events import ABORT_INTERRUPT
from sasc.human.flight import (
    FPS,
    SCREEN_GUARD_S,
    TrialIO,
    TrialView,
    fly_trial,
    now_iso,
    wait_for_input,
)
from sasc.human.screens import OUTCOME_TEXT, PARADIGM_NAMES
from sasc.operators.episode import check_time_limit
from sasc.operators.human import ABORT_WINDOW
from sasc.operators.trial_env import WORLD_OPTIONS, check_world, make_env
from sasc.study.outcomes import ABORTED
from sasc.study.protocol import ENVS, ParticipantPlan, TrialSpec, participant_label
from sasc.study.runner import (
    OPERATOR_HUMAN,
    TrialFunctionError,
    operator_kind,
    protocol_from_config,
    study_config,
)
from sasc.study.storage import (
    atomic_save_npz,
    atomic_write_json,
    init_run,
    load_config,
    repair_run,
    store_trial,
    trajectory_path,
    trial_metrics,
)

#: The ``trial_fn`` of a human study's config: refuses to run without a person.
HUMAN_TRIAL_FN = "sasc.human.session:batch_trial"
#: Default trial time limit (s), as the simulated study.
DEFAULT_MAX_TIME_S = 60.0
#: Subdirectory of the training trials (not part of the protocol or the statistics).
TRAINING_DIR = "training"
#: Env and paradigm of the training block: the easiest env, no partner.
TRAINING_ENV, TRAINING_PARADIGM = "open", "user"
#: Aborts after which the session ends at once, without the result screen.
CLOSE_NOW = frozenset({ABORT_WINDOW, ABORT_INTERRUPT})
_PARTICIPANT_RE = re.compile(r"^[Pp]?(\d{1,4})$")


def batch_trial(spec: Any, operator_state: Any, config: Any) -> Any:
    """The trial function named in a human study's config: a person must fly it."""
    raise TrialFunctionError(
        "this run directory holds a human-subject study; run each person's session with "
        "`sasc study run --operator human --participant PNN --out DIR`"
    )


def parse_participant(text: str | int) -> int:
    """Participant index of an id such as ``"P03"``, ``"p03"`` or ``"3"``."""
    if isinstance(text, int) and not isinstance(text, bool) and text >= 0:
        return text
    m = _PARTICIPANT_RE.match(str(text).strip())
    if m is None:
        raise InvalidArgumentError(
            f"participant must look like P03 (a P and the 0-based participant number), got {text!r}"
        )
    return int(m.group(1))


def human_study_config(
    n_participants: int = 20,
    trials_per_cell: int = 10,
    envs=ENVS,
    seed: int = 0,
    max_time_s: float = DEFAULT_MAX_TIME_S,
    mode_indicator: bool = True,
    training_trials: int = 0,
    options: Mapping[str, Any] | None = None,
) -> dict:
    """The config of a human-subject study (stored in ``config.json``).

    Args:
        n_participants: Even number of participants (groups A/B are balanced).
        trials_per_cell: Trials per env per paradigm (the paper: 10).
        envs: Env keys.
        seed: Study seed (groups, env orders, trial seeds).
        max_time_s: Trial time limit (s).
        mode_indicator: Show the partner's interventions (off for blinded studies).
        training_trials: Training trials before a participant's first trial.
        options: The world and partner (``sasc.operators.trial_env.WORLD_OPTIONS``:
            ``env_kwargs``, ``shared_kwargs``, ``preset``; ``--option KEY=VALUE``), as a
            simulated study takes them, so people and simulated participants can fly
            the same world. Any other key is refused: a person's traits are their own.
    """
    check_time_limit(max_time_s)
    if isinstance(training_trials, bool) or not isinstance(training_trials, int):
        raise InvalidArgumentError(f"training_trials must be an int, got {training_trials!r}")
    if training_trials < 0:
        raise InvalidArgumentError(f"training_trials must be >= 0, got {training_trials}")
    world = dict(options or {})
    unknown = sorted(set(world) - set(WORLD_OPTIONS))
    if unknown:
        raise InvalidArgumentError(
            f"options: a human study takes only {list(WORLD_OPTIONS)}, got {unknown}"
        )
    check_world(world, build=bool(world))  # refused now, before a window opens
    options = {
        **world,
        "operator": OPERATOR_HUMAN,
        "max_time_s": float(max_time_s),
        "mode_indicator": bool(mode_indicator),
        "training_trials": training_trials,
    }
    return study_config(n_participants, trials_per_cell, envs, seed, HUMAN_TRIAL_FN, options)


def env_display_name(env_key: str) -> str:
    """What participants are told: ``"Environment 2"`` (the paper's numbering)."""
    return f"Environment {ENVS.index(env_key) + 1}"


def events_path(run_dir: str | Path, trial_id: str) -> Path:
    """``trajectories/<trial_id>.events.json``: the trial's input log and timings."""
    return trajectory_path(run_dir, trial_id).with_suffix(".events.json")


def software_versions() -> dict[str, str]:
    """Versions stored with every trial."""
    import pygame

    from sasc import __version__

    return {
        "sasc": __version__,
        "pygame": pygame.version.ver,
        "sdl": ".".join(map(str, pygame.get_sdl_version())),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


@dataclass(frozen=True)
class SessionResult:
    """What :func:`run_session` did.

    Attributes:
        participant_id: ``"P03"``.
        group: ``"A"`` or ``"B"``.
        n_total: the participant's trials in the protocol.
        n_before: stored before this session.
        n_run: stored by this session (aborted ones included).
        stopped: why the session stopped early (``None``: all trials done).
        next_trial: id of the next trial to fly on resume (``None``: all done).
    """

    participant_id: str
    group: str
    n_total: int
    n_before: int
    n_run: int
    stopped: str | None
    next_trial: str | None


def _done_count(plan: ParticipantPlan, done: set[str]) -> int:
    m = 0
    while m < len(plan.trials) and plan.trials[m].trial_id in done:
        m += 1
    if any(t.trial_id in done for t in plan.trials[m:]):
        raise InvalidArgumentError(
            f"{plan.key}: stored trials are not a prefix of the protocol sequence"
        )
    return m


class _Session:
    def __init__(self, run_dir: Path, config: dict, plan: ParticipantPlan, io: TrialIO):
        self.run_dir, self.config, self.plan, self.io = run_dir, config, plan, io
        opts = config["options"]
        self.max_time_s = float(opts["max_time_s"])
        self.show_mode = bool(opts["mode_indicator"])
        self.pid = participant_label(plan.participant)
        self.n = len(plan.trials)
        self.controls = controls_lines(io.operator)

    def title(self, what: str) -> str:
        return f"sasc study {self.run_dir.name} | {self.pid} | {what}"

    def fly(self, env_key: str, paradigm: str, seed: int, label: str):
        opts = self.config["options"]
        world = {k: opts[k] for k in WORLD_OPTIONS if k in opts}
        world["env_kwargs"] = {**(world.get("env_kwargs") or {}), "render_mode": "rgb_array"}
        env = make_env(env_key, paradigm, world)
        view = TrialView(env_display_name(env_key), paradigm, label, self.controls, self.show_mode)
        try:
            return fly_trial(env, self.io, seed, self.max_time_s, view)
        finally:
            env.close()

    def save_events(self, path: Path, trial_id: str, result, seed: int) -> None:
        atomic_write_json(
            path,
            {
                "trial_id": trial_id,
                "participant_id": self.pid,
                "seed": seed,
                "outcome": result.outcome,
                "abort_reason": result.abort_reason,
                "device": self.io.operator.describe_device(),
                "software": software_versions(),
                "wall_clock": {**result.wall_clock, "stored": now_iso()},
                "fps_target": FPS,
                "mode_indicator": self.show_mode,
                "max_time_s": self.max_time_s,
                "frame_times_ms": [round(float(f), 3) for f in result.frame_times_ms],
                "steps_per_frame": result.steps_per_frame,
                "events": self.io.log.events,
            },
            durable=False,
        )

    def result_screen(self, result, label: str) -> str | None:
        if result.abort_reason in CLOSE_NOW:
            return result.abort_reason  # they asked for the window to go: no screen
        traj = result.trajectory
        t = float(traj["t"][-1]) if traj is not None else 0.0
        lines = [f"Flight time: {t:.1f} s"]
        if result.abort_reason:
            lines.append(f"Reason: {result.abort_reason}")
        if result.outcome == ABORTED:
            lines += ["", "The session stops here; it resumes at the next trial."]
        return wait_for_input(
            self.io,
            "result",
            lambda: self.io.screen.draw_panel(
                label,
                [OUTCOME_TEXT.get(result.outcome, result.outcome), *lines],
                footer="Press any key / button to continue",
            ),
            ignore_s=SCREEN_GUARD_S,
        )

    def training(self, n_train: int) -> str | None:
        tdir = self.run_dir / TRAINING_DIR
        tdir.mkdir(exist_ok=True)
        for i in range(n_train):
            tid = f"{self.plan.key}-training-{i:02d}"
            if (tdir / f"{tid}.npz").exists():
                continue
            ss = np.random.SeedSequence(
                entropy=self.config["seed"], spawn_key=(self.plan.participant, 0x7A, i)
            )
            seed = int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
            label = f"Training {i + 1} of {n_train}"
            self.io.screen.set_title(self.title(label))
            self.io.log = type(self.io.log)()
            result = self.fly(TRAINING_ENV, TRAINING_PARADIGM, seed, label)
            if result.outcome is None:
                return result.abort_reason
            traj = dict(result.trajectory)
            traj.pop("clearance")
            self.save_events(tdir / f"{tid}.events.json", tid, result, seed)
            atomic_save_npz(tdir / f"{tid}.npz", traj)
            stop = self.result_screen(result, label)
            if result.outcome == ABORTED:
                return result.abort_reason
            if stop is not None:
                return stop
        return None

    def trial(self, spec: TrialSpec) -> tuple[bool, str | None]:
        """Fly and store one trial: (stored?, reason to stop or None)."""
        label = f"Trial {spec.position + 1} of {self.n}"
        self.io.screen.set_title(self.title(f"{label} ({spec.trial_id})"))
        self.io.log = type(self.io.log)()
        result = self.fly(spec.env, spec.paradigm, spec.seed, label)
        if result.outcome is None:
            return False, result.abort_reason
        traj = dict(result.trajectory)
        clearance = traj.pop("clearance")
        record = trial_metrics(traj, result.outcome, clearance=clearance)
        self.save_events(events_path(self.run_dir, spec.trial_id), spec.trial_id, result, spec.seed)
        state = {"operator": OPERATOR_HUMAN, "participant_id": self.pid}
        store_trial(self.run_dir, {**spec.to_dict(), **record}, traj, state)
        stop = self.result_screen(result, label)
        if result.outcome == ABORTED:
            return True, result.abort_reason
        return True, stop

    def break_screen(self, done: TrialSpec, nxt: TrialSpec) -> str | None:
        n_blocks = self.plan.trials[-1].block + 1
        self.io.screen.set_title(self.title("break"))
        lines = [
            f"Block {done.block + 1} of {n_blocks} is done. Take a break.",
            "",
            f"Next: {env_display_name(nxt.env)}"
            + (f", {PARADIGM_NAMES[nxt.paradigm]}" if self.show_mode else ""),
        ]
        return wait_for_input(
            self.io,
            "break",
            lambda: self.io.screen.draw_panel(
                "Break", lines, footer="Press any key / button when you are ready"
            ),
            ignore_s=SCREEN_GUARD_S,
        )


def controls_lines(operator) -> list[str]:
    from sasc.human.devices import key_map_lines

    if operator.device == "keyboard":
        return key_map_lines()
    m = operator.axis_map
    return [
        f"Main engine: axis {m.main_axis} (push {'forward' if m.main_sign < 0 else 'back'})",
        f"Side engines: axis {m.side_axis} (lean left / right)",
        f"Abort: button {m.abort_button} (or Escape)",
    ]


def load_human_config(run_dir: str | Path) -> dict:
    """The stored config of a human study in ``run_dir``.

    Raises:
        InvalidArgumentError: if ``run_dir`` holds a simulated study.
    """
    config = load_config(run_dir)
    if operator_kind(config) != OPERATOR_HUMAN:
        raise InvalidArgumentError(
            f"{run_dir} holds a study of simulated participants; use another --out for people"
        )
    return {k: v for k, v in config.items() if k != "created_with"}


def run_session(run_dir: str | Path, config: dict, participant: int, io: TrialIO) -> SessionResult:
    """Run (or resume) one participant's session.

    Args:
        run_dir: The study's run directory (created if missing).
        config: From :func:`human_study_config` (checked against a stored one).
        participant: 0-based participant index (``parse_participant("P03")``).
        io: Window, input, clock, Ctrl-C flag and operator.

    Returns:
        A :class:`SessionResult`.
    """
    run_dir = Path(run_dir)
    if operator_kind(config) != OPERATOR_HUMAN:
        raise InvalidArgumentError("config must come from human_study_config (operator 'human')")
    protocol = protocol_from_config(config)
    if not 0 <= participant < protocol.n_participants:
        raise InvalidArgumentError(
            f"participant {participant_label(participant)} is not in this study "
            f"(P00 .. {participant_label(protocol.n_participants - 1)})"
        )
    init_run(run_dir, config)
    plan = protocol.participants[participant]
    done = {r["trial_id"] for r in repair_run(run_dir)}
    m0 = _done_count(plan, done)
    s = _Session(run_dir, config, plan, io)
    io.operator.open_device()
    stopped = None
    n_run = 0
    with io.interrupt:
        n_train = int(config["options"].get("training_trials", 0))
        if m0 == 0 and n_train:
            stopped = s.training(n_train)
        m = m0
        while stopped is None and m < len(plan.trials):
            spec = plan.trials[m]
            if m > m0 and spec.block != plan.trials[m - 1].block:
                stopped = s.break_screen(plan.trials[m - 1], spec)
                if stopped is not None:
                    break
            stored, stopped = s.trial(spec)
            if stored:
                n_run += 1
                m += 1
    nxt = plan.trials[m].trial_id if m < len(plan.trials) else None
    return SessionResult(s.pid, plan.group, len(plan.trials), m0, n_run, stopped, nxt)


__all__ = [
    "DEFAULT_MAX_TIME_S",
    "HUMAN_TRIAL_FN",
    "SessionResult",
    "batch_trial",
    "controls_lines",
    "events_path",
    "human_study_config",
    "load_human_config",
    "parse_participant",
    "participant_label",
    "run_session",
]
