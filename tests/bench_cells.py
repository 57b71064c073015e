"""Flying one benchmark cell for a test (the closed-loop safety tests share it)."""

from __future__ import annotations

from sasc.bench import safety


def cell_crashes(world: str, operator: str, column: str, episodes: int, seed: int) -> int:
    """Episodes of the cell that end in contact (hull or leg, as the world counts it)."""
    cell = safety.Cell(world, operator, column, episodes, seed)
    return sum(e["outcome"].startswith("crash") for e in safety.run_cell(cell)["episodes"])


def crashes_with_and_without(
    world: str, operator: str, without: str, seeds: tuple[int, ...], episodes: int = 10
) -> tuple[int, int]:
    """Crashes of the cell under the defaults (``shared:sasc``) and under the
    configuration ``without`` (a key of ``sasc.bench.CONFIGS``), summed over ``seeds``."""
    return (
        sum(cell_crashes(world, operator, "shared:sasc", episodes, s) for s in seeds),
        sum(cell_crashes(world, operator, f"shared:{without}", episodes, s) for s in seeds),
    )
