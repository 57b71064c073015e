"""The pooled report: two people's session directories (groups A and B, one session
incomplete, one trial aborted) plus a tiny simulated run, analysed as one report with
each kind of participant side by side; no display (SDL dummy driver, scripted input)."""

from __future__ import annotations

import shutil

import pygame
import pytest
from sasc.analysis.pool import ParticipantCollisionError, load_pool, participant_summary
from sasc.analysis.report import write_report
from sasc.analysis.tables import fig4, left_out_of_tests
from sasc.cli import main
from sasc.errors import InvalidArgumentError
from sasc.human.session import human_study_config, run_session
from sasc.study.outcomes import ABORTED, analysed_rows
from sasc.study.protocol import GROUP_PARADIGMS, build_protocol
from sasc.study.runner import OPERATOR_HUMAN, OPERATOR_SIMULATED, run_study, study_config
from test_human_session import key, make_io

ENVS = ("passage",)
# 2 people x 1 env x 2 paradigms x 2 trials; 0.6 s trials keep the sessions fast.
HUMAN = human_study_config(2, 2, ENVS, seed=0, max_time_s=0.6)
PLANS = build_protocol(2, 2, ENVS, 0).participants


def session_script(abort_flight=None, stop_at_break=False):
    """Press a key on every waiting screen and hold Up in flight; press Escape in the
    ``abort_flight``-th flight (0-based) or on the first break screen."""
    flights = [-1]

    def script(phase, n):
        if phase == "flight" and n == 0:
            flights[0] += 1
        if phase == "break" and stop_at_break:
            return [key(pygame.K_ESCAPE)]
        if phase in ("ready", "result", "break") and n >= 1:
            return [key(pygame.K_SPACE)]
        if phase == "flight":
            if flights[0] == abort_flight and n == 5:
                return [key(pygame.K_ESCAPE)]
            return [key(pygame.K_UP)] if n == 0 else []
        return []

    return script


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """P00 (complete; its first trial aborted, then resumed), P01 (stopped at the first
    break: only its first paradigm's block), and a simulated run of 2 participants."""
    root = tmp_path_factory.mktemp("pool")
    p00, p01, sim = root / "session_p00", root / "session_p01", root / "sim"
    r = run_session(p00, HUMAN, 0, make_io(session_script(abort_flight=0)))
    assert (r.n_run, r.stopped) == (1, "escape key")
    assert run_session(p00, HUMAN, 0, make_io(session_script())).next_trial is None
    r = run_session(p01, HUMAN, 1, make_io(session_script(stop_at_break=True)))
    assert r.n_run == 2 and r.next_trial is not None
    run_study(sim, study_config(2, 1, ENVS, seed=0), executor="serial", progress=False)
    return p00, p01, sim


def test_pool_keeps_sources_and_distinct_ids(runs):
    p00, p01, sim = runs
    pool = load_pool([p00, p01, sim])
    assert pool.kinds == (OPERATOR_SIMULATED, OPERATOR_HUMAN) and pool.envs == ENVS
    assert len(pool.rows) == 4 + 2 + 4
    by_id = {(r["participant"], r["operator"], r["run_dir"]) for r in pool.rows}
    assert by_id == {
        ("P00", OPERATOR_HUMAN, str(p00)),
        ("P01", OPERATOR_HUMAN, str(p01)),
        ("p00", OPERATOR_SIMULATED, str(sim)),
        ("p01", OPERATOR_SIMULATED, str(sim)),
    }
    summary = {e["participant"]: e for e in participant_summary(pool)}
    assert (summary["P00"]["stored"], summary["P00"]["aborted"], summary["P00"]["complete"]) == (
        4,
        1,
        True,
    )
    first = GROUP_PARADIGMS[PLANS[1].group][0]
    assert summary["P01"]["stored"] == 2 and not summary["P01"]["complete"]
    assert summary["P01"]["by_paradigm"][first] == 2
    assert {summary[p]["group"] for p in ("P00", "P01")} == {"A", "B"}

    only_people = load_pool([p00, p01, sim], operator=OPERATOR_HUMAN)
    assert {r["operator"] for r in only_people.rows} == {OPERATOR_HUMAN}
    assert only_people.left_out == ((sim, OPERATOR_SIMULATED),)


def test_two_simulated_runs_are_namespaced(runs, tmp_path):
    sim = runs[2]
    other = tmp_path / "sim_b"
    shutil.copytree(sim, other)
    ids = {r["participant"] for r in load_pool([sim, other]).rows}
    assert ids == {"sim/p00", "sim/p01", "sim_b/p00", "sim_b/p01"}


def test_a_person_in_two_directories_is_refused(runs, tmp_path):
    p00 = runs[0]
    copy = tmp_path / "again"
    shutil.copytree(p00, copy)
    with pytest.raises(ParticipantCollisionError, match=f"P00 has trials in both {p00} and {copy}"):
        load_pool([p00, copy])
    with pytest.raises(InvalidArgumentError, match="given twice"):
        load_pool([p00, p00])
    with pytest.raises(InvalidArgumentError, match="none of the run directories holds simulated"):
        load_pool([p00], operator=OPERATOR_SIMULATED)
    with pytest.raises(InvalidArgumentError, match="operator: expected one of"):
        load_pool([p00], operator="robots")


def test_aborted_trials_are_not_failures_and_exclusions_are_named(runs):
    pool = load_pool(runs[:2])
    rows = pool.rows_of(OPERATOR_HUMAN)
    kept = analysed_rows(rows)
    assert len(kept) == 5 and all(r["outcome"] != ABORTED for r in kept)
    f4 = fig4(kept, ENVS)["all"]
    assert f4["n_user"] + f4["n_shared"] == 5  # the aborted trial is in neither count
    # Only P00 has both paradigms: P01 stopped before its second paradigm.
    assert f4["wilcoxon"]["n"] == 1
    second = GROUP_PARADIGMS[PLANS[1].group][1]
    left = left_out_of_tests(rows, ENVS)
    assert left["wilcoxon"]["all"] == {"P01": f"no {second} trials stored yet"}
    assert left["wilcoxon"]["passage"] == left["wilcoxon"]["all"]
    assert left["mann_whitney"]["all"] == (
        {"P01": "no user trials stored yet"} if second == "user" else {}
    )
    # P00's aborted trial was one of two of its paradigm, so P00 still enters the test.
    only_aborted = [r for r in rows if r["participant"] == "P00" and r["paradigm"] == "user"]
    only_aborted[1] = {**only_aborted[1], "outcome": ABORTED}
    reason = left_out_of_tests(only_aborted, ENVS)["mann_whitney"]["all"]["P00"]
    assert reason == f"every user trial was {ABORTED}"


def test_pooled_report_puts_people_and_simulated_side_by_side(runs, tmp_path):
    p00, p01, sim = runs
    text = write_report([p00, p01, sim], out=tmp_path).read_text()
    # N per kind: run dirs, N, group A, group B, complete, incomplete, stored, aborted.
    assert "| simulated | 1 | 2 | 1 | 1 | 2 | 0 | 4 | 0 |" in text
    assert "| people | 2 | 2 | 1 | 1 | 1 | 1 | 6 | 1 |" in text
    assert f"- P01 (people, group {PLANS[1].group}, `{p01}`): 2 of 4 trials stored" in text
    header = next(line for line in text.splitlines() if line.startswith("| Environment | User"))
    assert header.startswith("| Environment | User (simulated) | User (people) | User (paper) |")
    assert "Wilcoxon (simulated) | Wilcoxon (people) | Paper |" in header
    assert "First (simulated) | First (people) | First (paper)" in text
    assert "Env 3 (passage) simulated | Env 3 (passage) people | paper" in text
    second = GROUP_PARADIGMS[PLANS[1].group][1]
    assert f"| people | Fig. 4 Wilcoxon, All | P01 | no {second} trials stored yet |" in text
    assert "1 aborted trial(s) are left out of the statistics (people)" in text
    # The outcome table counts the aborted trial; it is no crash.
    outcomes = text.split("### Outcomes")[1].split("\n\n")[1].splitlines()
    cols = [c.strip() for c in outcomes[0].strip("|").split("|")]
    first_par = GROUP_PARADIGMS[PLANS[0].group][0]
    row = next(r for r in outcomes if r.startswith(f"| people | {first_par} |"))
    assert row.strip("|").split("|")[cols.index(ABORTED)].strip() == "1"
    for png in ("success_rates_human.png", "success_rates_simulated.png"):
        assert (tmp_path / png).stat().st_size > 1000 and png in text
    assert (tmp_path / "trajectories_passage_human.png").exists()

    only = write_report([p00, p01, sim], out=tmp_path / "people", operator="human").read_text()
    assert "(simulated)" not in only.split("## Fig. 4")[1]
    assert f"`{sim}` (simulated): not analysed (operator = `human`)" in only
    assert (tmp_path / "people" / "success_rates.png").exists()


def test_cli_reports_several_directories(runs, tmp_path, capsys):
    p00, p01, sim = map(str, runs)
    out = tmp_path / "pooled"
    assert main(["study", "report", p00, p01, sim, "--out", str(out)]) == 0
    assert (out / "report.md").exists() and str(out) in capsys.readouterr().out
    assert main(["study", "report", p00, p01]) == 2
    assert "needs an output directory (--out DIR)" in capsys.readouterr().err
    assert main(["study", "report", p00, p00, "--out", str(out)]) == 2
    assert "given twice" in capsys.readouterr().err
