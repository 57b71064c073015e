"""``sasc bench safety``: world x operator cells, alone and under shared control.

A *cell* is one world, one operator and one column (alone, or ``shared:<config>``),
flown for ``episodes`` episodes whose seeds derive from the benchmark seed, the world
and the episode index only, so the alone and shared columns of a row fly the same
starts and the same operators. Cells run on an executor (``sasc.study.executors``),
each stored under ``DIR/cells/`` as it finishes (a rerun skips stored cells with the
same settings); then ``results.json``, ``table.md`` and ``heatmap.png``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import zlib
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sasc.bench.episode import ATTRIBUTIONS, CRASHES, OUTCOMES, fly_episode
from sasc.bench.matrix import (
    ALONE,
    CONFIGS,
    FINISH_ONLY,
    NEEDS_OPTION,
    OPERATORS,
    SHARED_ONLY,
    WORLDS,
    columns,
)
from sasc.errors import InvalidArgumentError, SascError
from sasc.operators.population import PopulationConfig

#: The default benchmark seed (a development seed, docs/evaluation.md).
DEFAULT_SEED = 0
#: Episodes per cell of the default matrix and of ``--quick``.
DEFAULT_EPISODES = 10
QUICK_EPISODES = 3
#: The ``--quick`` matrix: one world per kind, the key operators.
QUICK_WORLDS = ("moving", "random-0", "box2d-gap", "gym-lander", "pymunk-moving")
QUICK_OPERATORS = ("pilot", "noisy", "adversarial", "autonomy")


class CellError(SascError, RuntimeError):
    """A benchmark cell raised while it was flown (the cells done before it are stored)."""


@dataclass(frozen=True)
class Cell:
    """One cell of the matrix (what a worker needs to fly it)."""

    world: str
    operator: str
    column: str
    episodes: int
    seed: int
    il_policy: str | None = None
    #: Generator seed of the random layouts (``sasc.envs.random_layouts``).
    layout_seed: int = 0
    #: The ``population`` operator's :class:`~sasc.operators.PopulationConfig` as JSON
    #: (``to_dict``, sorted keys); None: the calibrated default population.
    population: str | None = None

    @property
    def key(self) -> str:
        return f"{self.world}__{self.operator}__{self.column.replace(':', '-')}"


def episode_seed(seed: int, world: str, episode: int) -> int:
    """The seed of episode ``episode`` of ``world`` (shared by every operator and column)."""
    return (int(seed) * 1_000_003 + zlib.crc32(world.encode()) * 7 + episode) % (2**31)


def available(world: str) -> str | None:
    """None if the world's dependencies are installed, else what is missing."""
    missing = [m for m in WORLDS[world].needs if importlib.util.find_spec(m) is None]
    return f"needs {', '.join(missing)}" if missing else None


def _shared_env(env: Any, config: str) -> Any:
    from sasc.control import SharedControl

    return SharedControl(env, **CONFIGS[config])


def run_cell(cell: Cell) -> dict[str, Any]:
    """Fly one cell (the executor's task; top-level so worker processes can import it).

    Returns:
        The cell summary (:func:`summarise`) with its spec and per-episode records;
        ``unavailable`` holds the reason when the cell cannot be flown here.
    """
    world = WORLDS[cell.world]
    base = {"cell": asdict(cell), "key": cell.key}
    missing = available(cell.world)
    if missing:
        return {**base, "unavailable": missing}
    env = _world_env(cell)
    if cell.column != ALONE:
        config = cell.column.split(":", 1)[1]
        try:
            env = _shared_env(env, config)
        except (TypeError, ValueError) as e:
            if not CONFIGS[config]:
                raise
            # An option this SharedControl does not take (yet): say so, fly the rest.
            return {**base, "unavailable": f"SharedControl(**{CONFIGS[config]}): {e}"}
    pilot = world.pilot(env)
    episodes = [
        fly_episode(env, cell_operator(cell, env, pilot, i), *_episode_args(cell, i))
        for i in range(cell.episodes)
    ]
    env.close()
    return {**base, **summarise(episodes), "episodes": episodes}


def cell_env(cell: Cell) -> Any:
    """The cell's world env, under its column's shared control (alone: unwrapped)."""
    env = _world_env(cell)
    return env if cell.column == ALONE else _shared_env(env, cell.column.split(":", 1)[1])


def _world_env(cell: Cell) -> Any:
    world = WORLDS[cell.world]
    env = world.make(cell.layout_seed) if world.seeded else world.make()
    if world.model_key is not None:
        inner: Any = env.unwrapped  # any world's env; SharedControl reads layout_name
        inner.layout_name = world.model_key
    return env


def cell_operator(cell: Cell, env: Any, pilot: Any, episode: int) -> Any:
    """Who flies episode ``episode`` of ``cell`` in ``env`` (:func:`cell_env`'s)."""
    options = {"il_policy": cell.il_policy, "population": cell.population}
    controller = getattr(env, "controller", None) if cell.column != ALONE else None
    return OPERATORS[cell.operator](
        WORLDS[cell.world], pilot, cell.seed, episode, controller, options
    )


def _episode_args(cell: Cell, episode: int) -> tuple[int, float]:
    return episode_seed(cell.seed, cell.world, episode), WORLDS[cell.world].max_time_s


def summarise(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Shares of each outcome, crashes, mean intervention and the crash attribution."""
    n = len(episodes)
    counts = Counter(e["outcome"] for e in episodes)
    attribution = Counter(e["attribution"] for e in episodes if e["attribution"])
    return {
        "n": n,
        **{o: counts.get(o, 0) / n for o in OUTCOMES},
        "crash": sum(counts.get(o, 0) for o in CRASHES) / n,
        "intervention": sum(e["intervention"] for e in episodes) / n,
        "attribution": {a: attribution.get(a, 0) for a in ATTRIBUTIONS},
    }


def matrix(
    worlds: tuple[str, ...] | list[str],
    operators: tuple[str, ...] | list[str],
    configs: tuple[str, ...] | list[str],
    episodes: int,
    seed: int,
    il_policy: str | None = None,
    layout_seed: int = 0,
    population: PopulationConfig | None = None,
) -> list[Cell]:
    """The cells of a benchmark: every world x operator x column that applies.

    ``layout_seed`` is the generator seed of the ``random-*`` worlds' layouts;
    ``population`` the trait distributions the ``population`` operator draws from
    (None: the calibrated default).
    """
    for name, given, known in (
        ("worlds", worlds, WORLDS),
        ("operators", operators, OPERATORS),
        ("configs", configs, CONFIGS),
    ):
        bad = [g for g in given if g not in known]
        if bad:
            raise InvalidArgumentError(f"{name}: unknown {bad}; expected some of {list(known)}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise InvalidArgumentError(f"episodes must be a positive integer, got {episodes!r}")
    for name, v in (("seed", seed), ("layout_seed", layout_seed)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise InvalidArgumentError(f"{name} must be a non-negative integer, got {v!r}")
    if population is not None and not isinstance(population, PopulationConfig):
        raise InvalidArgumentError(
            f"population must be a PopulationConfig or None, got {type(population).__name__}"
        )
    # The default config is stored as None, so its cells are the default run's cells.
    pop = None
    if population is not None and population != PopulationConfig():
        pop = json.dumps(population.to_dict(), sort_keys=True)
    options = {"il_policy": il_policy}
    cells = []
    for w in worlds:
        for op in operators:
            if op in NEEDS_OPTION and not options[NEEDS_OPTION[op]]:
                continue
            if op in FINISH_ONLY and not WORLDS[w].finish_task:
                continue
            for col in columns(configs):
                if col == ALONE and op in SHARED_ONLY:
                    continue
                # An option only in the cells of the operator that reads it, so a rerun
                # with another --il-policy or --population re-flies only those cells.
                policy = il_policy if op == "pi_il" else None
                mine = pop if op == "population" else None
                cells.append(Cell(w, op, col, episodes, seed, policy, layout_seed, mine))
    return cells


def _atomic_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def _stored(path: Path, cell: Cell) -> dict[str, Any] | None:
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError:
        return None  # a torn file from an interrupted run: fly it again
    # A cell stored before cells had a population flew the default one.
    stored = {"population": None, **data.get("cell", {})}
    return data if stored == asdict(cell) else None


def check_il_policies(cells: list[Cell]) -> None:
    """Load each pi_il cell's policy once here, so a bad file stops the run before
    any cell is flown (in a worker it failed only when its cell came up)."""
    paths = sorted({c.il_policy for c in cells if c.operator == "pi_il" and c.il_policy})
    if not paths:
        return
    from sasc.imitation.policy import ILPolicy

    for path in paths:
        try:
            ILPolicy.load(path)
        except (OSError, SascError) as e:
            raise InvalidArgumentError(
                f"il_policy (--il-policy {path!r}): expected a pi_il policy file "
                f"(.pt with its .json): {e}"
            ) from e


def run_bench(
    out: str | Path,
    cells: list[Cell],
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Fly the cells not stored yet under ``out`` and write the results.

    Args:
        out: Output directory (created; rerunning resumes).
        cells: From :func:`matrix`.
        executor: ``"local"`` (worker processes), ``"serial"`` or ``"ray"``.
        workers: Worker processes (default: the cores).
        address: Ray cluster address.
        progress: Show a progress bar.

    Returns:
        The results dict written to ``results.json``.

    Raises:
        InvalidArgumentError: bad executor options, an unloadable pi_il policy or an
            ``out`` that cannot be a directory (checked before any cell is flown).
        CellError: a cell raised; it names the cell and the error.
    """
    from tqdm import tqdm

    from sasc.bench.report import write_outputs
    from sasc.study.executors import TaskError, check_executor, make_executor

    # Before the output directory exists: a refused run leaves nothing behind.
    check_executor(executor, workers, address)
    check_il_policies(cells)
    out = Path(out)
    try:
        (out / "cells").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InvalidArgumentError(f"out ({str(out)!r}): expected a directory: {e}") from e
    results: dict[str, dict[str, Any]] = {}
    todo = []
    for cell in cells:
        stored = _stored(out / "cells" / f"{cell.key}.json", cell)
        if stored is None:
            todo.append(cell)
        else:
            results[cell.key] = stored
    bar = tqdm(total=len(cells), initial=len(results), disable=not progress, desc="cells")
    if todo:
        with make_executor(executor, workers=workers, address=address) as ex:
            for cell in todo:
                ex.submit(cell.key, run_cell, cell)
            while ex.pending():
                try:
                    key, result = ex.next_done()
                except TaskError as e:
                    # A SascError, so the CLI prints it instead of a traceback.
                    bar.close()
                    raise CellError(
                        f"cell {e.tag} failed: {e} (the cells flown so far are stored "
                        f"under {out / 'cells'}; rerunning resumes)"
                    ) from e.error
                _atomic_json(out / "cells" / f"{key}.json", result)
                results[key] = result
                bar.update(1)
    bar.close()
    ordered = [results[c.key] for c in cells]
    data: dict[str, Any] = {
        "cells": [{k: v for k, v in r.items() if k != "episodes"} for r in ordered]
    }
    data["settings"] = {
        "seed": cells[0].seed if cells else None,
        "episodes": cells[0].episodes if cells else None,
        "layout_seed": cells[0].layout_seed if cells else None,
        "population": next((json.loads(c.population) for c in cells if c.population), None),
        "n_cells": len(cells),
    }
    _atomic_json(out / "results.json", data)
    write_outputs(out, data)
    return data


__all__ = [
    "DEFAULT_EPISODES",
    "DEFAULT_SEED",
    "QUICK_EPISODES",
    "QUICK_OPERATORS",
    "QUICK_WORLDS",
    "Cell",
    "CellError",
    "available",
    "check_il_policies",
    "episode_seed",
    "matrix",
    "run_bench",
    "run_cell",
    "summarise",
]
