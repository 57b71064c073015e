"""``run_sweep``: the study protocol once per population seed, figures as mean +- sd.

One study per seed is a single draw of participants and episodes; a figure from it can
flatter (or wrong) the method by luck. The sweep runs the full protocol for every seed
(one resumable run directory ``DIR/seed_<S>`` each), then summarises every report
figure (Fig. 4, Table 1, Table 2) as mean +- sd over seeds beside the paper's numbers,
and counts on how many seeds each of the paper's qualitative findings holds. Writes
``DIR/sweep.json`` and ``DIR/sweep.md``. Headline figures use the reporting seeds
(:data:`sasc.seeds.REPORTING_SEEDS`, docs/evaluation.md).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path

from sasc.analysis.paper import paper_success_overall, paper_table1, paper_table2
from sasc.analysis.report import ENV_NAMES
from sasc.analysis.stats import mean_sd
from sasc.analysis.tables import TABLE1_METRICS, fig4, table1, table2
from sasc.errors import InvalidArgumentError
from sasc.study.files import read_json
from sasc.study.runner import DEFAULT_TRIAL_FN, run_study, study_config
from sasc.study.storage import atomic_write_bytes, load_config, load_trials

#: Paper's significance threshold for the Fig. 4 comparisons (p < 0.005).
PAPER_ALPHA = 0.005
#: Conventional threshold for "significant" in Table 2 (the paper's p > 0.05 verdicts).
TRAINING_ALPHA = 0.05
#: Outcome shares of pi_il / pi_il-sc (``il/summary.json``) summarised over seeds.
IL_METRICS = ("success", "crash_obstacle", "crash_ground", "timeout")


def seed_dir(out_dir: str | os.PathLike, seed: int) -> Path:
    """Run directory of population seed ``seed`` inside a sweep directory."""
    return Path(out_dir) / f"seed_{int(seed)}"


def _p(test: dict) -> float | None:
    return test["pvalue"]


def seed_summary(rows: list[dict], envs: Sequence[str]) -> dict:
    """The report's figures of one study as plain numbers (None where undefined).

    Returns:
        ``{"fig4": {"all"|env: {"user", "shared", "p"}}, "table2": {env|"all":
        {"first", "second", "p"}}, "table1": {metric: {env: {paradigm: mean}}}}``.
    """
    envs = tuple(envs)
    f4 = fig4(rows, envs)
    cells = {"all": f4["all"], **f4["per_env"]}
    t2 = table2(rows, envs)
    t1 = table1(rows, envs)
    return {
        "fig4": {
            k: {"user": c["user"], "shared": c["shared"], "p": _p(c["wilcoxon"])}
            for k, c in cells.items()
        },
        "table2": {
            k: {"first": c["first"], "second": c["second"], "p": _p(c["mann_whitney"])}
            for k, c in t2.items()
        },
        "table1": {
            m: {e: {par: t1[m][e][par]["mean"] for par in ("user", "shared")} for e in envs}
            for m in TABLE1_METRICS
        },
    }


def il_seed_summary(run_dir: str | os.PathLike) -> dict | None:
    """The imitation figures of one seed's run (``il/summary.json``), or None if absent.

    Returns:
        ``{env: {policy: {metric: share}}}`` for :data:`IL_METRICS`.
    """
    path = Path(run_dir) / "il" / "summary.json"
    if not path.exists():
        return None
    per_env = read_json(path, "imitation summary").get("per_env", {})
    return {
        env: {pol: {m: cell[m] for m in IL_METRICS} for pol, cell in pols.items()}
        for env, pols in per_env.items()  # the evaluation's order: the study's envs
    }


def _aggregate(values: list) -> dict:
    """mean/sd/n over the seeds where the figure is defined (None dropped)."""
    return mean_sd(v for v in values if v is not None)


def _tree_aggregate(trees: list) -> dict:
    if isinstance(trees[0], dict):
        return {k: _tree_aggregate([t[k] for t in trees]) for k in trees[0]}
    return _aggregate(trees)


def _lt(p: float | None, alpha: float) -> bool | None:
    return None if p is None else p < alpha


def _gt(a: float | None, b: float | None) -> bool | None:
    return None if a is None or b is None else a > b


def _fig4_shared_gt_user(s: dict, k: str) -> bool | None:
    gt = _gt(s["fig4"][k]["shared"], s["fig4"][k]["user"])
    return None if gt is None else bool(gt and _lt(s["fig4"][k]["p"], PAPER_ALPHA))


def _table2_second_gt_first(s: dict, k: str) -> bool | None:
    return _gt(s["table2"][k]["second"], s["table2"][k]["first"])


def _table2_verdict(s: dict, k: str, sig: bool) -> bool | None:
    p = s["table2"][k]["p"]
    return None if p is None else (p < TRAINING_ALPHA) == sig


def _table1_gt(s: dict, metric: str, e: str, first: str, second: str) -> bool | None:
    per = s["table1"][metric][e]
    return _gt(per[first], per[second])


def findings(envs: Sequence[str]) -> dict[str, tuple[str, Callable[[dict], bool | None]]]:
    """The paper's qualitative findings as tests of one seed's summary.

    Returns:
        ``{key: (statement, test)}``; ``test(summary)`` is True/False, or None when the
        figure is undefined on that seed (e.g. no successful trials).
    """
    out: dict[str, tuple[str, Callable[[dict], bool | None]]] = {}
    for k in ("all", *envs):
        name = "all envs" if k == "all" else ENV_NAMES.get(k, k)
        out[f"fig4_shared_gt_user_{k}"] = (
            f"Fig. 4, {name}: shared > user-only, Wilcoxon p < {PAPER_ALPHA}",
            partial(_fig4_shared_gt_user, k=k),
        )
    for k in (*envs, "all"):
        paper = paper_table2(k)
        if not paper:
            continue
        significant = paper["mann_whitney_p"].startswith("<")  # "< 0.005" vs "> 0.05"
        name = "all envs" if k == "all" else ENV_NAMES.get(k, k)
        out[f"table2_second_gt_first_{k}"] = (
            f"Table 2, {name}: user-only second > first",
            partial(_table2_second_gt_first, k=k),
        )
        verdict = "significant" if significant else "not significant"
        out[f"table2_verdict_{k}"] = (
            f"Table 2, {name}: training effect {verdict} at p < {TRAINING_ALPHA} "
            f"(paper: p {paper['mann_whitney_p']})",
            partial(_table2_verdict, k=k, sig=significant),
        )
    for e in envs:
        name = ENV_NAMES.get(e, e)
        out[f"table1_shared_slower_{e}"] = (
            f"Table 1, {name}: shared trials take longer than user-only",
            partial(_table1_gt, metric="trial_time", e=e, first="shared", second="user"),
        )
        out[f"table1_shared_lands_slower_{e}"] = (
            f"Table 1, {name}: shared final speed < user-only",
            partial(_table1_gt, metric="final_speed", e=e, first="user", second="shared"),
        )
    return out


def summarise(
    per_seed: dict[int, dict], envs: Sequence[str], il_per_seed: dict[int, dict] | None = None
) -> dict:
    """Aggregate per-seed summaries: every figure's mean/sd/n and findings' counts.

    ``il_per_seed`` (seed -> :func:`il_seed_summary`) adds ``"imitation"``: the same
    aggregate over the seeds, when every seed has imitation figures for the same envs.
    """
    if not per_seed:
        raise InvalidArgumentError("summarise needs at least one seed's summary")
    seeds = sorted(per_seed)
    agg = _tree_aggregate([per_seed[s] for s in seeds])
    held = {}
    for key, (text, test) in findings(envs).items():
        verdicts = {s: test(per_seed[s]) for s in seeds}
        defined = [v for v in verdicts.values() if v is not None]
        held[key] = {
            "statement": text,
            "holds": sum(defined),
            "of": len(defined),
            "per_seed": {str(s): v for s, v in verdicts.items()},
        }
    out = {"seeds": seeds, "envs": list(envs), "figures": agg, "findings": held}
    il = [(il_per_seed or {}).get(s) for s in seeds]
    if il and all(t is not None and _same_keys(t, il[0]) for t in il):
        out["imitation"] = _tree_aggregate(il)
    return out


def _same_keys(a, b) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_keys(a[k], b[k]) for k in a)
    return not isinstance(a, dict) and not isinstance(b, dict)


def _ms(cell: dict, scale: float = 1.0, digits: int = 1) -> str:
    if cell["mean"] is None:
        return "n/a"
    sd = "n/a" if cell["sd"] is None else f"{scale * cell['sd']:.{digits}f}"
    return f"{scale * cell['mean']:.{digits}f} ± {sd}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def _section(title: str, header: list[str], rows: list[list[str]], note: str = "") -> str:
    return f"## {title}\n\n{note}{_table(header, rows)}\n"


def _pct(v: float | None) -> str:
    return "n/a" if v is None else f"{100 * v:.0f}%"


def _imitation_section(il: dict, n_seeds: int) -> str:
    rows = []
    for env, pols in il.items():
        for pol, cells in pols.items():
            name = ENV_NAMES.get(env, env) if pol == "pi_il" else ""
            shares = [_ms(cells[m], 100) for m in IL_METRICS]
            rows.append([name, pol.replace("_sc", "-sc"), *shares])
    note = (
        f"Per seed: pi_il trained on that study's successful shared-control demonstrations, "
        f"evaluated on fresh starts drawn from the population seed; shares in %, mean ± sd "
        f"over {n_seeds} seeds. Paper: pi_il-sc avoids every obstacle.\n\n"
    )
    head = ["Env", "Policy", *(m.replace("_", " ") for m in IL_METRICS)]
    return _section("Imitation: pi_il vs pi_il-sc", head, rows, note)


def render_markdown(summary: dict, config: dict) -> str:
    """``sweep.md``: every figure as mean ± sd over seeds beside the paper."""
    envs = summary["envs"]
    fig = summary["figures"]
    n = len(summary["seeds"])
    seeds = " ".join(str(s) for s in summary["seeds"])
    parts = [
        "# sasc study sweep\n",
        f"Population seeds: {seeds} ({n}). Per seed: {config['n_participants']} participants"
        f" x {len(envs)} envs x 2 paradigms x {config['trials_per_cell']} trials, "
        f"trial_fn `{config['trial_fn']}`, options `{json.dumps(config.get('options', {}))}`. "
        "Every figure is the mean ± sd over seeds of the per-seed figure "
        "(success in %, p-values as they are).\n",
    ]
    paper = paper_success_overall()
    rows = []
    for k in ("all", *envs):
        c = fig["fig4"][k]
        pu = _pct(paper["user"]) if k == "all" else "not given"
        ps = _pct(paper["shared"]) if k == "all" else "not given"
        rows.append(
            [
                "All" if k == "all" else ENV_NAMES.get(k, k),
                _ms(c["user"], 100),
                pu,
                _ms(c["shared"], 100),
                ps,
                _ms(c["p"], digits=3),
                f"p {paper['wilcoxon_p']}",
            ]
        )
    head = ["Env", "User (ours)", "paper", "Shared (ours)", "paper", "Wilcoxon p", "paper"]
    parts.append(_section("Fig. 4: success per paradigm (Wilcoxon, shared vs user)", head, rows))
    rows = []
    for k in (*envs, "all"):
        c = fig["table2"][k]
        p2 = paper_table2(k) or {}
        rows.append(
            [
                "All" if k == "all" else ENV_NAMES.get(k, k),
                _ms(c["first"], 100),
                _pct(p2.get("first")),
                _ms(c["second"], 100),
                _pct(p2.get("second")),
                _ms(c["p"], digits=3),
                f"p {p2['mann_whitney_p']}" if p2 else "n/a",
            ]
        )
    head = ["Env", "First (ours)", "paper", "Second (ours)", "paper", "Mann-Whitney p", "paper"]
    title = "Table 2: user-only success, first (group A) vs second (group B), Mann-Whitney U"
    parts.append(_section(title, head, rows))
    rows = []
    for m, name in TABLE1_METRICS.items():
        for par in ("user", "shared"):
            row = [name if par == "user" else "", par]
            for e in envs:
                pv = paper_table1(m, e, par)
                paper_cell = "n/a" if pv is None else f"{pv[0]:.1f} ± {pv[1]:.1f}"
                row += [_ms(fig["table1"][m][e][par]), paper_cell]
            rows.append(row)
    header = ["Metric", "Control"]
    for e in envs:
        header += [f"{ENV_NAMES.get(e, e)} ours", "paper"]
    title = "Table 1: means over successful trials"
    note = "Ours: mean ± sd over seeds of the per-seed mean; paper: mean ± sd over its trials.\n\n"
    parts.append(_section(title, header, rows, note))
    if "imitation" in summary:
        parts.append(_imitation_section(summary["imitation"], n))
    rows = [[f["statement"], f"{f['holds']} / {f['of']}"] for f in summary["findings"].values()]
    title = "The paper's findings: on how many seeds they hold"
    note = "Seeds where a figure is undefined (no successful trials) are not counted.\n\n"
    parts.append(_section(title, ["Finding", "Seeds"], rows, note))
    return "\n".join(parts)


def run_sweep(
    out_dir: str | os.PathLike,
    seeds: Sequence[int],
    *,
    n_participants: int = 20,
    trials_per_cell: int = 10,
    envs: Sequence[str] | None = None,
    trial_fn: str = DEFAULT_TRIAL_FN,
    options: dict | None = None,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    after_seed: Callable[[Path, int], object] | None = None,
) -> dict:
    """Run (or resume) one study per population seed, then write the sweep's summary.

    Args:
        out_dir: sweep directory; seed ``S`` runs in ``out_dir/seed_S``.
        seeds: population seeds (distinct, >= 0); headline sweeps use
            :data:`sasc.seeds.REPORTING_SEEDS`.
        n_participants, trials_per_cell, envs, trial_fn, options: the protocol of every
            seed (:func:`sasc.study.runner.study_config`).
        executor, workers, address, progress: as :func:`sasc.study.runner.run_study`.
        after_seed: called as ``after_seed(run_dir, seed)`` after each seed's study (the
            CLI's ``--with-il`` trains and evaluates pi_il there); the seed's
            ``il/summary.json``, if any, joins the summary.

    Returns:
        The summary written to ``out_dir/sweep.json`` (also ``sweep.md``).

    Raises:
        InvalidArgumentError: for no seeds, repeated or negative seeds, or a
            ``population_seed`` option.
        ConfigMismatchError: if a seed's directory holds a study with another protocol.
    """
    from sasc.study.protocol import ENVS  # noqa: PLC0415

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise InvalidArgumentError("seeds must name at least one population seed")
    if len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise InvalidArgumentError(f"seeds must be distinct non-negative integers, got {seeds}")
    if "population_seed" in (options or {}):
        raise InvalidArgumentError(
            "options: population_seed would give every seed the same participants; the "
            "sweep's seeds are the population seeds"
        )
    envs = tuple(ENVS if envs is None else envs)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    per_seed = {}
    il_per_seed: dict[int, dict] = {}
    config: dict = {}  # every seed's protocol (seeds is not empty: set in the loop)
    for i, s in enumerate(seeds):
        config = study_config(
            n_participants=n_participants,
            trials_per_cell=trials_per_cell,
            envs=envs,
            seed=s,
            trial_fn=trial_fn,
            options=dict(options or {}),
        )
        if progress:
            print(f"sweep: seed {s} ({i + 1}/{len(seeds)})", flush=True)
        run = run_study(
            seed_dir(out_dir, s),
            config,
            executor=executor,
            workers=workers,
            address=address,
            progress=progress,
        )
        per_seed[s] = seed_summary(load_trials(run.run_dir), envs)
        if after_seed is not None:
            after_seed(run.run_dir, s)
        il = il_seed_summary(run.run_dir)
        if il is not None:
            il_per_seed[s] = il
    stored = load_config(seed_dir(out_dir, seeds[-1]))
    summary = summarise(per_seed, envs, il_per_seed)
    summary["config"] = {k: v for k, v in config.items() if k != "seed"}
    summary["per_seed"] = {str(s): per_seed[s] for s in seeds}
    atomic_write_bytes(out_dir / "sweep.json", json.dumps(summary, indent=1).encode())
    atomic_write_bytes(out_dir / "sweep.md", render_markdown(summary, stored).encode())
    return summary


__all__ = [
    "IL_METRICS",
    "PAPER_ALPHA",
    "TRAINING_ALPHA",
    "findings",
    "il_seed_summary",
    "render_markdown",
    "run_sweep",
    "seed_dir",
    "seed_summary",
    "summarise",
]
