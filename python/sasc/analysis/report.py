"""``write_report(run_dirs)``: the study's results beside the paper's, as Markdown + PNGs.

One run directory or several pooled (people's sessions, simulated runs): each kind of
participant is analysed with the same tables and tests, side by side with the paper.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

from sasc.analysis import figures
from sasc.analysis.paper import PAPER_ENV, paper_success_overall, paper_table1, paper_table2
from sasc.analysis.pool import ALL_OPERATORS, Pool, load_pool, participant_summary
from sasc.analysis.stats import stars
from sasc.analysis.tables import (
    TABLE1_METRICS,
    fig4,
    left_out_of_tests,
    mode_fractions,
    outcome_counts,
    table1,
    table2,
)
from sasc.errors import InvalidArgumentError
from sasc.study.outcomes import ABORTED, analysed_rows
from sasc.study.protocol import GROUP_PARADIGMS
from sasc.study.runner import OPERATOR_HUMAN, OPERATOR_SIMULATED
from sasc.study.storage import atomic_write_bytes

NA = "n/a"
#: How a report names the participants of each operator kind.
KIND_LABELS = {OPERATOR_HUMAN: "people", OPERATOR_SIMULATED: "simulated"}
ENV_NAMES = {"open": "Env 1 (open)", "moving": "Env 2 (moving)", "passage": "Env 3 (passage)"}


def _pct(v) -> str:
    return NA if v is None else f"{100 * v:.1f}%"


def _p(test: dict) -> str:
    if test["pvalue"] is None:
        return f"{NA} ({test['note']})" if test.get("note") else NA
    s = f"p = {test['pvalue']:.3g} {stars(test['pvalue'])}".rstrip()
    return s + (f" ({test['note']})" if test.get("note") else "")


def _ms(cell: dict) -> str:
    if cell["mean"] is None:
        return f"{NA} (no successful trials)"
    sd = f"{cell['sd']:.1f}" if cell["sd"] is not None else NA
    return f"{cell['mean']:.1f} ± {sd} (n={cell['n']})"


def _paper_ms(v) -> str:
    return NA if v is None else f"{v[0]:.1f} ± {v[1]:.1f}"


def _diff(v) -> str:
    return NA if v is None else f"{100 * v:+.1f} pts"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


#: A report's column per operator kind: ``(kind label, that kind's data)``.
Columns = list[tuple[str, dict]]


def _section_fig4(cols: Columns, envs, pngs: list[str]) -> str:
    paper = paper_success_overall()
    header = ["Environment"]
    for par in ("User", "Shared"):
        header += [f"{par} ({k})" for k, _ in cols] + [f"{par} (paper)"]
    header += [f"Wilcoxon ({k})" for k, _ in cols] + ["Paper"]
    scopes = [
        ("All", "all", f"{100 * paper['user']:.1f}%", f"{100 * paper['shared']:.1f}%",
         f"p {paper['wilcoxon_p']}"),
        *[(ENV_NAMES.get(e, e), e, "not given", "not given", "p < 0.005") for e in envs],
    ]  # fmt: skip
    rows = []
    for label, scope, pu, ps, pp in scopes:
        cells = [d["all"] if scope == "all" else d["per_env"][scope] for _, d in cols]
        row = [label]
        for par, pv in (("user", pu), ("shared", ps)):
            row += [f"{_pct(c[par])} (n={c[f'n_{par}']})" for c in cells] + [pv]
        rows.append(row + [_p(c["wilcoxon"]) for c in cells] + [pp])
    figs = "\n\n".join(f"![success bars{'' if len(pngs) == 1 else f' {k}'}]({png})"
                        for (k, _), png in zip(cols, pngs, strict=True))  # fmt: skip
    return (
        "## Fig. 4: fraction of successful trials\n\n"
        "Pooled fraction of trials; Wilcoxon signed-rank test (two-sided, paired over "
        "participants' success rates, shared vs user; participants without both "
        "paradigms are left out, see below).\n\n"
        f"{_table(header, rows)}\n\n{figs}\n"
    )


def _section_table1(cols: Columns, envs) -> str:
    rows = []
    for m, name in TABLE1_METRICS.items():
        for par in ("user", "shared"):
            row = [name if par == "user" else "", par.capitalize()]
            for e in envs:
                row += [_ms(d[m][e][par]) for _, d in cols]
                row.append(_paper_ms(paper_table1(m, e, par)))
            rows.append(row)
    header = ["Metric", "Control"]
    for e in envs:
        header += [f"{ENV_NAMES.get(e, e)} {k}" for k, _ in cols] + ["paper"]
    return (
        "## Table 1: trajectory metrics of successful trials\n\n"
        "Mean ± sample sd (ddof=1) over successful trials.\n\n" + _table(header, rows) + "\n"
    )


def _section_table2(cols: Columns, envs) -> str:
    rows = []
    for e in [*envs, "all"]:
        cells = [d[e] for _, d in cols]
        paper = paper_table2(e) or {}
        row = ["All" if e == "all" else ENV_NAMES.get(e, e)]
        for side in ("first", "second"):
            row += [f"{_pct(c[side])} (n={c[f'n_{side}']})" for c in cells]
            row.append(NA if paper.get(side) is None else f"{100 * paper[side]:.0f}%")
        row += [_diff(c["difference"]) for c in cells]
        row += [_p(c["mann_whitney"]) for c in cells]
        rows.append(row + [f"p {paper['mann_whitney_p']}" if paper else NA])
    header = ["Environment"]
    for side in ("First", "Second"):
        header += [f"{side} ({k})" for k, _ in cols] + [f"{side} (paper)"]
    header += [f"Difference ({k})" for k, _ in cols]
    header += [f"Mann-Whitney ({k})" for k, _ in cols] + ["Paper"]
    return (
        "## Table 2: user-only success, user-only first (group A) vs second (group B)\n\n"
        "Mean over participants of their user-only success rate; two-sided Mann-Whitney U "
        "over those rates.\n\n" + _table(header, rows) + "\n"
    )


def _section_modes(cols: Columns, envs) -> str:
    rows = [
        [ENV_NAMES.get(e, e), k, str(d[e]["n"])]
        + [_pct(d[e][m]) for m in ("accepted", "blocked", "replaced")]
        for e in envs
        for k, d in cols
    ]
    return (
        "## Shared control: how the allocator treated the operator's input\n\n"
        "Mean over shared trials of the fraction of steps (not reported in the paper).\n\n"
        + _table(
            ["Environment", "Operator", "Shared trials", "Accepted", "Blocked", "Replaced"],
            rows,
        )
        + "\n"
    )


#: Display names of the participant-level tests (:data:`sasc.analysis.tables.TEST_NEEDS`).
TEST_NAMES = {"wilcoxon": "Fig. 4 Wilcoxon", "mann_whitney": "Table 2 Mann-Whitney"}


def _section_left_out(cols: Columns, envs) -> str:
    rows = []
    for k, left in cols:
        for test, scopes in left.items():
            for scope, who in scopes.items():
                by_reason: dict[str, list[str]] = {}
                for p, reason in who.items():
                    by_reason.setdefault(reason, []).append(str(p))
                where = "All" if scope == "all" else ENV_NAMES.get(scope, scope)
                rows += [[k, f"{TEST_NAMES[test]}, {where}", ", ".join(ps), reason]
                         for reason, ps in by_reason.items()]  # fmt: skip
    if not rows:
        return "## Participants left out of tests\n\nNone: every participant enters every test.\n"
    return (
        "## Participants left out of tests\n\n"
        "The Wilcoxon test pairs a participant's shared and user-only success rates, so "
        "it needs analysed trials of both; the Mann-Whitney test needs user-only trials. "
        "Aborted trials are not analysed (neither success nor failure).\n\n"
        + _table(["Operator", "Test", "Left out", "Why"], rows)
        + "\n"
    )


def _section_participants(pool: Pool, f4: dict[str, dict], label) -> str:
    summary = participant_summary(pool)
    n_rows = []
    for kind in pool.kinds:
        mine = [e for e in summary if e["operator"] == kind]
        n_rows.append(
            [
                label(kind),
                str(len(pool.sources_of(kind))),
                str(len(mine)),
                *[str(sum(e["group"] == g for e in mine)) for g in GROUP_PARADIGMS],
                str(sum(e["complete"] for e in mine)),
                str(sum(not e["complete"] for e in mine)),
                str(sum(e["stored"] for e in mine)),
                str(sum(e["aborted"] for e in mine)),
            ]
        )
    text = (
        "## Participants\n\n"
        + _table(
            [
                "Operator",
                "Run directories",
                "N",
                *[f"Group {g}" for g in GROUP_PARADIGMS],
                "Complete",
                "Incomplete",
                "Trials stored",
                f"Of them {ABORTED}",
            ],
            n_rows,
        )  # fmt: skip
        + "\n"
    )

    def trials(e: dict) -> str:
        return f"{e['stored']} of {e['expected']}" + (
            f" ({e['aborted']} {ABORTED})" if e["aborted"] else ""
        )

    incomplete = [e for e in summary if not e["complete"]]
    if incomplete:
        text += (
            "\nIncomplete sessions (analysed with the trials they have; see the tests they "
            "are left out of below):\n\n"
            + "\n".join(
                f"- {e['participant']} ({label(e['operator'])}, group {e['group']}, "
                f"`{e['run_dir']}`): {trials(e)} trials stored; analysed "
                + ", ".join(f"{n} {par}" for par, n in e["by_paradigm"].items())
                for e in incomplete
            )
            + "\n"
        )
    pp_rows = []
    for e in summary:
        cell = f4.get(e["operator"], {}).get("all", {})
        pp_rows.append(
            [e["participant"], label(e["operator"]), e["group"], trials(e)]
            + [
                _pct(cell.get(f"{par}_by_participant", {}).get(e["participant"]))
                for par in ("user", "shared")
            ]  # fmt: skip
        )
    return text + (
        "\n<details><summary>Per participant: trials and success rates (all "
        "environments)</summary>\n\n"
        + _table(["Participant", "Operator", "Group", "Trials", "User", "Shared"], pp_rows)
        + "\n\n</details>\n"
    )


# --- Imitation learning hook -------------------------------------------------------------
# The IL room writes run_dir/il/summary.json as
#   {"per_env": {env: {"pi_il": {metric: value}, "pi_il_sc": {metric: value}}},
#    "settings": {...}, "policies": {env: {...}}, "notes": "..."}
# plus one PNG per env in run_dir/il/ (``sasc il eval``; ``sasc study run --with-il``).
IL_POLICIES = {"pi_il": "pi_il (alone)", "pi_il_sc": "pi_il_sc (under shared control)"}
IL_SHARES = ("success", "crash_ground", "crash_obstacle", "out_of_bounds", "timeout")
IL_PAPER = (
    "Paper (Section 5.4, Figs. 6-7): all shown pi_il-sc reproductions (10 per env, Envs 2 "
    "and 3) avoid every obstacle; pi_il alone fails to avoid the obstacles of Env 3."
)


def _m(v, unit: str = " m") -> str:
    return NA if v is None or (isinstance(v, float) and v != v) else f"{v:.2f}{unit}"


def _section_il(run_dir: Path, report_dir: Path) -> str:
    il_dir = run_dir / "il"
    summary = il_dir / "summary.json"
    if not summary.exists():
        return ""
    data = json.loads(summary.read_text())
    per_env = data.get("per_env", {})
    rows = []
    for env, pols in per_env.items():
        for pol, name in IL_POLICIES.items():
            v = pols.get(pol)
            if v is None:
                continue
            shares = [_pct(v.get(k)) for k in IL_SHARES]
            sc = pol == "pi_il_sc"
            rows.append(
                [ENV_NAMES.get(env, env), name, str(v.get("n", NA)), *shares]
                + [_m(v.get("min_clearance")), _m(v.get("min_clearance_worst"))]
                + [_m(v.get("path_deviation_m"))]
                + [_pct(v.get("frac_blocked")) if sc else "-"]
                + [_pct(v.get("frac_replaced")) if sc else "-"]
                + [str(v.get("allocator_violations", NA)) if sc else "-"]
            )
    header = ["Environment", "Policy", "n", "Success", "Crash (ground)", "Crash (obstacle)",
              "Out of bounds", "Timeout", "Min clearance (mean)", "Min clearance (worst)",
              "Path deviation", "Blocked", "Replaced", "Allocator violations"]  # fmt: skip
    text = "## Imitation learning (paper Section 5.4, Figs. 6-7)\n\n"
    text += f"Run directory: `{run_dir}`.\n\n"
    settings = data.get("settings", {})
    if settings:
        text += (
            f"pi_il behaviour-cloned from the successful shared-control demonstrations "
            f"(label u_h), one policy per environment unless pooled; "
            f"{settings.get('episodes', '?')} episodes per environment and policy from "
            f"{settings.get('starts', '?')} start states, flown on the "
            f"{settings.get('backend', '?')} loop. Min clearance: hull to obstacle surface "
            "(n/a without obstacles); path deviation: mean distance to the nearest "
            "demonstrated path.\n\n"
        )
    text += _table(header, rows) + "\n\n" + IL_PAPER + "\n"
    pols = data.get("policies", {})
    if pols:
        prow = []
        for env, p in pols.items():
            acc = p.get("val_accuracy") or {}
            prow.append(
                [
                    ENV_NAMES.get(env, env),
                    f"`{p.get('policy', '?')}`",
                    str(p.get("n_demonstrations", NA)),
                    str(p.get("n_train_steps", NA)),
                    f"{p.get('best_epoch', NA)} / {p.get('epochs_run', NA)}",
                    _pct(acc.get("main")),
                    _pct(acc.get("side")),
                ]
            )
        text += "\n" + _table(
            ["Environment", "Policy file", "Demonstrations", "Training steps",
             "Best / run epochs", "Val. acc. main", "Val. acc. side"], prow)  # fmt: skip
        text += "\n"
    if data.get("notes"):
        text += f"\n<details><summary>Notes</summary>\n\n{data['notes']}\n\n</details>\n"
    for env in per_env:
        png = il_dir / f"{env}.png"
        if png.exists():
            rel = Path(os.path.relpath(png, report_dir))  # the report may live elsewhere
            text += f"\n### {ENV_NAMES.get(env, env)}\n\n![imitation {env}]({rel.as_posix()})\n"
    return text


def _config_text(config: dict) -> str:
    keys = ("n_participants", "trials_per_cell", "envs", "seed", "trial_fn")
    return ", ".join(f"{k} = `{config[k]}`" for k in keys if k in config)


def _section_sources(pool: Pool, label) -> str:
    lines = ["Run directories:\n"]
    for s in pool.sources:
        n, expected = len(s.rows), s.n_expected
        who = len({r["participant"] for r in s.rows})
        lines.append(
            f"- `{s.run_dir}` ({label(s.operator)}): Trials stored: {n} of {expected}, "
            f"from {who} of {s.config['n_participants']} participants"
            + (" (incomplete run: figures use the stored trials)" if n < expected else "")
            + f"; configuration: {_config_text(s.config)}."
        )
    lines += [f"- `{d}` ({label(k)}): not analysed (operator = `{pool.operator}`)."
              for d, k in pool.left_out]  # fmt: skip
    lines.append(
        "\nEnvironments map to the paper's as "
        + ", ".join(f"{e} = {PAPER_ENV.get(e, '?')}" for e in pool.envs)
        + ".\n"
    )
    return "\n".join(lines)


def _section_outcomes(pool: Pool, label) -> str:
    rows = pool.rows
    outcomes = sorted({r["outcome"] for r in rows})
    table = []
    for kind in pool.kinds:
        counts = outcome_counts(pool.rows_of(kind))
        table += [[label(kind), p, *[str(counts.get(p, {}).get(o, 0)) for o in outcomes]]
                  for p in ("user", "shared")]  # fmt: skip
    return "### Outcomes\n\n" + _table(["Operator", "Paradigm", *outcomes], table) + "\n"


def write_report(
    run_dirs: str | os.PathLike | Sequence[str | os.PathLike],
    out: str | os.PathLike | None = None,
    operator: str = ALL_OPERATORS,
) -> Path:
    """Build ``report.md`` and its PNG figures from the stored results of run directories.

    One run directory, or several pooled (:func:`sasc.analysis.pool.load_pool`: e.g. each
    person's session directory plus a simulated run). Each operator kind (people,
    simulated participants) is analysed on its own with the same tables and tests; with
    both present the report puts their figures side by side with the paper's.

    Args:
        run_dirs: a study run directory, or several.
        out: directory of the report (default ``<run_dir>/report`` for one run directory;
            required for several).
        operator: ``"human"``, ``"simulated"`` or ``"all"`` (default): whom to analyse.

    Returns:
        Path of ``report.md``.

    Raises:
        InvalidArgumentError: as :func:`~sasc.analysis.pool.load_pool`, or several run
            directories without ``out``.
    """
    given = [run_dirs] if isinstance(run_dirs, (str, os.PathLike)) else list(run_dirs)
    if out is None and len(given) != 1:
        raise InvalidArgumentError(
            f"out: a report of {len(given)} run directories needs an output directory "
            "(--out DIR); only a single run directory's report defaults to DIR/report"
        )
    pool = load_pool(given, operator)
    out = Path(given[0]) / "report" if out is None else Path(out)
    out.mkdir(parents=True, exist_ok=True)
    envs, kinds = pool.envs, pool.kinds
    one_kind = len(kinds) == 1

    def label(kind: str) -> str:
        return KIND_LABELS[kind]

    def suffix(kind: str) -> str:  # file names: unchanged when one kind is analysed
        return "" if one_kind else f"_{kind}"

    parts = ["# sasc study report\n", _section_sources(pool, label)]
    analysed = {k: analysed_rows(pool.rows_of(k)) for k in kinds}  # aborted: counted only
    f4 = {k: fig4(analysed[k], envs) for k in kinds}
    if pool.rows:
        parts.append(_section_participants(pool, f4, label))
        parts.append(_section_outcomes(pool, label))
    for k in kinds:
        n_aborted = len(pool.rows_of(k)) - len(analysed[k])
        if n_aborted:
            parts.append(
                f"{n_aborted} {ABORTED} trial(s) are left out of the statistics ({label(k)}).\n"
            )
    if not pool.rows:
        parts.append("No trials are stored yet; nothing to analyse.\n")
    elif not any(analysed.values()):
        parts.append(f"Every stored trial is {ABORTED}; nothing to analyse.\n")
    else:
        cols = [(label(k), f4[k]) for k in kinds]
        pngs = []
        for k in kinds:
            name = f"success_rates{suffix(k)}.png"
            title = None if one_kind else f"Operator: {label(k)}"
            figures.success_bars(f4[k], envs, out / name, title=title)
            pngs.append(name)
        parts.append(_section_fig4(cols, envs, pngs))
        parts.append(_section_table1([(label(k), table1(analysed[k], envs)) for k in kinds], envs))
        parts.append(_section_table2([(label(k), table2(analysed[k], envs)) for k in kinds], envs))
        left = [(label(k), left_out_of_tests(pool.rows_of(k), envs)) for k in kinds]
        parts.append(_section_left_out(left, envs))
        parts.append(
            _section_modes([(label(k), mode_fractions(analysed[k], envs)) for k in kinds], envs)
        )
        traj = ["## Trajectories (paper Figs. 5-6 style)\n"]
        for e in envs:
            for k in kinds:
                dirs = [s.run_dir for s in pool.sources_of(k)]
                png = figures.trajectory_plot(dirs, e, out / f"trajectories_{e}{suffix(k)}.png")
                if png is not None:
                    head = ENV_NAMES.get(e, e) + ("" if one_kind else f", {label(k)}")
                    traj.append(f"### {head}\n\n![trajectories {e}]({png.name})\n")
        parts.append("\n".join(traj))
    for s in pool.sources:
        il = _section_il(s.run_dir, out)
        if il:
            parts.append(il)
    path = out / "report.md"
    atomic_write_bytes(path, "\n".join(parts).encode())
    return path


__all__ = ["KIND_LABELS", "write_report"]
