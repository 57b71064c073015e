"""``write_report(run_dir)``: the study's results beside the paper's, as Markdown + PNGs."""

from __future__ import annotations

import json
from pathlib import Path

from sasc.analysis import figures
from sasc.analysis.paper import PAPER_ENV, paper_success_overall, paper_table1, paper_table2
from sasc.analysis.stats import stars
from sasc.analysis.tables import (
    TABLE1_METRICS,
    fig4,
    mode_fractions,
    outcome_counts,
    table1,
    table2,
)
from sasc.study.outcomes import ABORTED, analysed_rows
from sasc.study.storage import atomic_write_bytes, load_config, load_trials

NA = "n/a"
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


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _section_fig4(data: dict, envs, png: str) -> str:
    paper = paper_success_overall()
    rows = []
    for label, cell, pu, ps, pp in [
        (
            "All",
            data["all"],
            f"{100 * paper['user']:.1f}%",
            f"{100 * paper['shared']:.1f}%",
            f"p {paper['wilcoxon_p']}",
        ),
        *[
            (ENV_NAMES.get(e, e), data["per_env"][e], "not given", "not given", "p < 0.005")
            for e in envs
        ],
    ]:
        rows.append(
            [
                label,
                f"{_pct(cell['user'])} (n={cell['n_user']})",
                pu,
                f"{_pct(cell['shared'])} (n={cell['n_shared']})",
                ps,
                _p(cell["wilcoxon"]),
                pp,
            ]
        )
    t = _table(
        [
            "Environment",
            "User (ours)",
            "User (paper)",
            "Shared (ours)",
            "Shared (paper)",
            "Wilcoxon (ours)",
            "Paper",
        ],
        rows,
    )
    per_p = data["all"]
    pp_rows = [
        [
            f"p{p:02d}",
            _pct(per_p["user_by_participant"].get(p)),
            _pct(per_p["shared_by_participant"].get(p)),
        ]
        for p in sorted(set(per_p["user_by_participant"]) | set(per_p["shared_by_participant"]))
    ]
    return (
        "## Fig. 4: fraction of successful trials\n\n"
        "Pooled fraction of trials; Wilcoxon signed-rank test (two-sided, paired over "
        "participants' success rates, shared vs user).\n\n"
        f"{t}\n\n![success bars]({png})\n\n"
        "<details><summary>Per-participant success rates (all environments)</summary>\n\n"
        f"{_table(['Participant', 'User', 'Shared'], pp_rows)}\n\n</details>\n"
    )


def _section_table1(data: dict, envs) -> str:
    rows = []
    for m, name in TABLE1_METRICS.items():
        for par in ("user", "shared"):
            row = [name if par == "user" else "", par.capitalize()]
            for e in envs:
                row.append(_ms(data[m][e][par]))
                row.append(_paper_ms(paper_table1(m, e, par)))
            rows.append(row)
    header = ["Metric", "Control"]
    for e in envs:
        header += [f"{ENV_NAMES.get(e, e)} ours", "paper"]
    return (
        "## Table 1: trajectory metrics of successful trials\n\n"
        "Mean ± sample sd (ddof=1) over successful trials.\n\n" + _table(header, rows) + "\n"
    )


def _section_table2(data: dict, envs) -> str:
    rows = []
    for e in [*envs, "all"]:
        c = data[e]
        paper = paper_table2(e) or {}
        diff = NA if c["difference"] is None else f"{100 * c['difference']:+.1f} pts"
        pf = paper.get("first")
        ps = paper.get("second")
        rows.append(
            [
                "All" if e == "all" else ENV_NAMES.get(e, e),
                f"{_pct(c['first'])} (n={c['n_first']})",
                NA if pf is None else f"{100 * pf:.0f}%",
                f"{_pct(c['second'])} (n={c['n_second']})",
                NA if ps is None else f"{100 * ps:.0f}%",
                diff,
                _p(c["mann_whitney"]),
                f"p {paper['mann_whitney_p']}" if paper else NA,
            ]
        )
    return (
        "## Table 2: user-only success, user-only first (group A) vs second (group B)\n\n"
        "Mean over participants of their user-only success rate; two-sided Mann-Whitney U "
        "over those rates.\n\n"
        + _table(
            [
                "Environment",
                "First (ours)",
                "First (paper)",
                "Second (ours)",
                "Second (paper)",
                "Difference",
                "Mann-Whitney (ours)",
                "Paper",
            ],
            rows,
        )
        + "\n"
    )


def _section_modes(data: dict, envs) -> str:
    rows = [
        [ENV_NAMES.get(e, e), str(data[e]["n"])]
        + [_pct(data[e][k]) for k in ("accepted", "blocked", "replaced")]
        for e in envs
    ]
    return (
        "## Shared control: how the allocator treated the operator's input\n\n"
        "Mean over shared trials of the fraction of steps (not reported in the paper).\n\n"
        + _table(["Environment", "Shared trials", "Accepted", "Blocked", "Replaced"], rows)
        + "\n"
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
            rel = Path("..") / "il" / png.name
            text += f"\n### {ENV_NAMES.get(env, env)}\n\n![imitation {env}]({rel.as_posix()})\n"
    return text


def write_report(run_dir: str | Path) -> Path:
    """Build ``run_dir/report/report.md`` and its PNG figures from stored results.

    Args:
        run_dir: a study run directory.

    Returns:
        Path of ``report.md``.
    """
    run_dir = Path(run_dir)
    config = load_config(run_dir)
    envs = tuple(config["envs"])
    rows = load_trials(run_dir)
    out = run_dir / "report"
    out.mkdir(exist_ok=True)
    expected = config["n_participants"] * len(envs) * 2 * config["trials_per_cell"]

    parts = [
        "# sasc study report\n",
        f"Run directory: `{run_dir}`. Trials stored: {len(rows)} of {expected}"
        + (" (incomplete run: figures use the stored trials)" if len(rows) < expected else "")
        + ".\n",
        "Configuration: "
        + ", ".join(
            f"{k} = `{config[k]}`"
            for k in ("n_participants", "trials_per_cell", "envs", "seed", "trial_fn")
            if k in config
        )
        + ". Environments map to the paper's as "
        + ", ".join(f"{e} = {PAPER_ENV.get(e, '?')}" for e in envs)
        + ".\n",
    ]
    counts = outcome_counts(rows)
    if counts:
        outcomes = sorted({o for d in counts.values() for o in d})
        parts.append(
            "### Outcomes\n\n"
            + _table(
                ["Paradigm", *outcomes],
                [
                    [p, *[str(counts.get(p, {}).get(o, 0)) for o in outcomes]]
                    for p in ("user", "shared")
                ],
            )
            + "\n"
        )
    kept = analysed_rows(rows)  # aborted trials are counted above, not analysed
    n_aborted, rows = len(rows) - len(kept), kept
    if n_aborted:
        parts.append(f"{n_aborted} {ABORTED} trial(s) are left out of the statistics.\n")
    if not rows:
        parts.append("No trials are stored yet; nothing to analyse.\n")
    else:
        f4 = fig4(rows, envs)
        figures.success_bars(f4, envs, out / "success_rates.png")
        parts.append(_section_fig4(f4, envs, "success_rates.png"))
        parts.append(_section_table1(table1(rows, envs), envs))
        parts.append(_section_table2(table2(rows, envs), envs))
        parts.append(_section_modes(mode_fractions(rows, envs), envs))
        traj = ["## Trajectories (paper Figs. 5-6 style)\n"]
        for e in envs:
            png = figures.trajectory_plot(run_dir, e, out / f"trajectories_{e}.png")
            if png is not None:
                traj.append(f"### {ENV_NAMES.get(e, e)}\n\n![trajectories {e}]({png.name})\n")
        parts.append("\n".join(traj))
    il = _section_il(run_dir, out)
    if il:
        parts.append(il)
    path = out / "report.md"
    atomic_write_bytes(path, "\n".join(parts).encode())
    return path


__all__ = ["write_report"]
