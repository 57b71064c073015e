"""``sasc bench safety``: the safety benchmark's command (a plugin of ``sasc.cli``)."""

from __future__ import annotations

import argparse
import sys
import time


def _cmd_safety(args) -> int:
    from sasc.bench import safety  # noqa: PLC0415 - lazy: fast --help
    from sasc.bench.matrix import DEFAULT_CONFIGS, OPERATORS, WORLDS  # noqa: PLC0415
    from sasc.cli import run_options  # noqa: PLC0415
    from sasc.operators.population import population_arg  # noqa: PLC0415
    from sasc.seeds import is_reporting  # noqa: PLC0415

    quick = args.quick
    worlds = args.worlds or list(safety.QUICK_WORLDS if quick else WORLDS)
    operators = args.operators or list(safety.QUICK_OPERATORS if quick else OPERATORS)
    configs = args.configs or list(DEFAULT_CONFIGS)
    episodes = args.episodes or (safety.QUICK_EPISODES if quick else safety.DEFAULT_EPISODES)
    for name, seed in (("seed", args.seed), ("layout seed", args.layout_seed)):
        if is_reporting(seed):
            print(
                f"sasc bench safety: {name} {seed} is a reporting seed: report its figures, "
                "choose nothing on them (docs/evaluation.md)",
                file=sys.stderr,
            )
    population = None if args.population is None else population_arg(args.population)
    cells = safety.matrix(
        worlds,
        operators,
        configs,
        episodes,
        args.seed,
        args.il_policy,
        args.layout_seed,
        population,
    )
    _check_matrix(args, worlds, operators, cells)
    t0 = time.perf_counter()
    data = safety.run_bench(args.out, cells, **run_options(args))
    unavailable = sum("unavailable" in c for c in data["cells"])
    print(
        f"{len(cells)} cells ({unavailable} unavailable) in {time.perf_counter() - t0:.0f} s: "
        f"{args.out}/results.json, table.md, heatmap.png"
    )
    return 0


def _check_matrix(args, worlds: list[str], operators: list[str], cells: list) -> None:
    """Refuse a matrix that drops an option the user gave, or flies nothing.

    ``safety.matrix`` skips pi_il without a policy and the finish-line operators in
    worlds without one; that is how the full default matrix adapts, but an option no
    cell reads (or a run of 0 cells) was reported as success.
    """
    from sasc.bench.matrix import FINISH_ONLY  # noqa: PLC0415
    from sasc.errors import InvalidArgumentError  # noqa: PLC0415

    if args.operators and "pi_il" in args.operators and args.il_policy is None:
        raise InvalidArgumentError("--operators pi_il needs --il-policy (the policy file)")
    flown = {c.operator for c in cells}
    for option, value, operator in (
        ("--il-policy", args.il_policy, "pi_il"),
        ("--population", args.population, "population"),
    ):
        if value is None or operator in flown:
            continue
        if operator not in operators:
            where = "--operators" if args.operators else "--quick's operators"
            why = f"{where} ({' '.join(operators)}) leave out {operator}"
        else:
            why = f"{operator} flies only in worlds with a finish line, none of {' '.join(worlds)}"
        raise InvalidArgumentError(
            f"{option} is used by no cell of this matrix: {why}; add {operator} to "
            f"--operators or drop {option}"
        )
    if not cells:
        raise InvalidArgumentError(
            f"the matrix has no cells: no operator of --operators ({' '.join(operators)}) "
            f"flies in --worlds ({' '.join(worlds)}); {', '.join(sorted(FINISH_ONLY))} fly "
            "only in worlds with a finish line (docs/benchmark.md)"
        )


def _cmd_summary(args) -> int:
    from sasc.bench.summary import write_summary  # noqa: PLC0415

    print(f"summary: {write_summary(args.runs, args.out)}")
    return 0


def _cmd_counterfactual(args) -> int:
    import json  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    from sasc.bench import counterfactual as cf  # noqa: PLC0415
    from sasc.bench import safety  # noqa: PLC0415
    from sasc.bench.matrix import ALONE, columns  # noqa: PLC0415
    from sasc.operators.population import population_arg  # noqa: PLC0415
    from sasc.seeds import is_reporting  # noqa: PLC0415

    if is_reporting(args.seed):
        print(
            f"sasc bench counterfactual: seed {args.seed} is a reporting seed: report its "
            "figures, choose nothing on them (docs/evaluation.md)",
            file=sys.stderr,
        )
    from sasc.errors import InvalidArgumentError  # noqa: PLC0415

    # As in sasc bench safety: an option the flown operator does not read is refused.
    for option, value, operator in (
        ("--il-policy", args.il_policy, "pi_il"),
        ("--population", args.population, "population"),
    ):
        if value is not None and args.operator != operator:
            raise InvalidArgumentError(
                f"{option} is for --operator {operator}, got --operator {args.operator}"
            )
    population = None if args.population is None else population_arg(args.population)
    configs = [] if args.config == ALONE else [args.config]
    column = columns(configs)[-1]
    cells = safety.matrix(
        [args.world],
        [args.operator],
        configs,
        1,
        args.seed,
        args.il_policy,
        args.layout_seed,
        population,
    )
    cell = next((c for c in cells if c.column == column), None)
    if cell is None:
        print(
            f"sasc bench counterfactual: the benchmark has no {args.operator} x {column} cell "
            f"in {args.world} (docs/benchmark.md: which operators fly where; pi_il needs "
            "--il-policy)",
            file=sys.stderr,
        )
        return 2
    out = Path(args.out) if args.out else None
    if out is not None:  # before the flights: a bad --out failed only once they were done
        if out.is_dir():
            raise InvalidArgumentError(f"--out {args.out!r}: expected a file, got a directory")
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InvalidArgumentError(
                f"--out {args.out!r}: cannot create its directory: {e}"
            ) from e
    safety.check_il_policies([cell])
    result = cf.counterfactual(cell, args.episode, args.at, args.horizon)
    print(cf.markdown(result))
    if out is not None:
        out.write_text(json.dumps(result, indent=1))
        print(f"written: {args.out}")
    return 0


def _positive_int(text: str) -> int:
    from sasc.cli import _positive_int as check  # noqa: PLC0415 - the CLI's one check

    return check(text)


def register(subparsers) -> None:
    """Adds ``sasc bench safety`` to the ``sasc`` command."""
    from sasc.bench.counterfactual import HORIZON_S  # noqa: PLC0415
    from sasc.bench.matrix import ALONE, CONFIGS, OPERATORS, WORLDS  # noqa: PLC0415
    from sasc.cli import add_command_group  # noqa: PLC0415

    sub = add_command_group(
        subparsers,
        "bench",
        "benchmarks (safety across worlds and operators)",
        "{safety,counterfactual,summary}",
    )
    p = sub.add_parser(
        "safety",
        help="fly world x operator cells alone and under shared control",
        description="Success, crash, timeout, intervention and crash attribution per "
        "world x operator, alone and under each shared-control configuration "
        "(docs/benchmark.md). Rerunning with the same --out resumes.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--out", required=True, help="output directory (created or resumed)")
    p.add_argument("--seed", type=int, default=0, help="benchmark seed (development: < 100)")
    p.add_argument(
        "--layout-seed",
        type=int,
        default=0,
        help="generator seed of the random-* worlds' layouts",
    )
    p.add_argument("--executor", choices=("local", "ray"), default="local")
    p.add_argument("--workers", type=_positive_int, default=None, help="local processes (cores)")
    p.add_argument("--address", default=None, help="Ray cluster address (--executor ray)")
    p.add_argument("--quick", action="store_true", help="a small matrix, 3 episodes per cell")
    p.add_argument("--episodes", type=_positive_int, help="episodes per cell (10; quick 3)")
    p.add_argument("--worlds", nargs="+", choices=list(WORLDS), help="worlds (all)")
    p.add_argument("--operators", nargs="+", choices=list(OPERATORS), help="operators (all)")
    p.add_argument(
        "--configs", nargs="+", choices=list(CONFIGS), help="configurations (sasc paper)"
    )
    p.add_argument("--il-policy", default=None, help="a pi_il policy file: adds the pi_il row")
    p.add_argument(
        "--population",
        default=None,
        help="the population operator's PopulationConfig: a name of "
        "sasc.operators.POPULATIONS (default, view-extrapolation), a JSON object of its "
        "fields or a file holding one (missing fields keep the calibrated defaults)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_safety)
    cf = sub.add_parser(
        "counterfactual",
        help="could a benchmark episode's crash have been avoided, and from when",
        description="Flies one benchmark episode again, then from each branch time replays "
        "it alone to that state and flies a few fixed manoeuvres (brake, retreat, climb) "
        "on the real physics (docs/benchmark.md, 'Counterfactual rescues').",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    cf.add_argument("--world", required=True, choices=list(WORLDS))
    cf.add_argument("--seed", type=int, default=0, help="benchmark seed (development: < 100)")
    cf.add_argument("--episode", type=int, default=0, help="episode of the cell")
    cf.add_argument("--operator", default="population", choices=list(OPERATORS))
    cf.add_argument("--config", default="sasc", choices=[ALONE, *CONFIGS], help="column flown")
    cf.add_argument("--layout-seed", type=int, default=0, help="random-* layouts' seed")
    cf.add_argument("--population", default=None, help="as for sasc bench safety")
    cf.add_argument("--il-policy", default=None, help="the pi_il operator's policy file")
    cf.add_argument(
        "--at",
        type=float,
        nargs="+",
        default=None,
        help="branch times (s); default: 1 s before the layer took over for good, and then",
    )
    cf.add_argument("--horizon", type=float, default=HORIZON_S, help="seconds each manoeuvre flies")
    cf.add_argument("--out", default=None, help="also write the result as JSON here")
    cf.set_defaults(func=_cmd_counterfactual)
    summary = sub.add_parser(
        "summary",
        help="benchmark outputs of several seeds by world and operator group",
        description="Crashes and successes per world group x operator group x column, "
        "mean +- sd over the given `sasc bench safety` outputs (docs/benchmark.md).",
    )
    summary.add_argument("runs", nargs="+", metavar="DIR", help="sasc bench safety outputs")
    summary.add_argument("--out", required=True, help="where summary.md and summary.json go")
    summary.set_defaults(func=_cmd_summary)
