from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from usan_gym.experiments.jobs import Job
from usan_gym.experiments.report import (
    _batches,
    build_report,
    missing_jobs,
    read_episodes,
    run_study,
    summary_section,
    write_episodes,
)
from usan_gym.experiments.runner import EpisodeRecord

ENV = "usan/Hallway-v0"


def _record(agent: str, seed: int, outcome: str, personal: float) -> EpisodeRecord:
    return EpisodeRecord(ENV, agent, seed, 10, 1.0 / 3.0, outcome,
                         {"personal_space_time": personal, "success": float(outcome == "success")}, wall_s=0.1)


def test_episodes_csv_round_trips_at_full_precision(tmp_path: Path) -> None:
    records = [_record("dwa", 0, "success", 0.1 + 0.2), _record("usan", 0, "timeout", math.pi)]
    records[1].metrics.pop("success")
    path = write_episodes(records, tmp_path / "episodes.csv")
    back = read_episodes(path)
    assert [(r.agent, r.outcome, r.metrics, r.total_reward) for r in back] == \
           [(r.agent, r.outcome, r.metrics, r.total_reward) for r in records]
    assert not (tmp_path / "episodes.csv.tmp").exists()


def test_a_malformed_episodes_csv_is_named(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    path.write_text("env,agent\nx,y\n")
    with pytest.raises(ValueError, match="episodes.csv.*missing columns"):
        read_episodes(path)
    write_episodes([_record("dwa", 0, "success", 1.0)], path)
    path.write_text(path.read_text().replace(",0,success,10,", ",zero,success,10,"))
    with pytest.raises(ValueError, match="line 2: malformed"):
        read_episodes(path)


def test_missing_jobs_skips_what_is_done() -> None:
    done = [_record("dwa", 1, "success", 0.0)]
    jobs = missing_jobs([ENV], ["dwa", "usan"], [0, 1], done)
    assert [(j.agent, j.seed) for j in jobs] == [("dwa", 0), ("usan", 0), ("usan", 1)]


def test_report_pairs_the_reference_with_each_agent_on_shared_seeds() -> None:
    usan = [_record("usan", s, "success", 0.0) for s in range(12)]
    dwa = [_record("dwa", s, "success" if s % 2 else "collision_human", 1.0 + s) for s in range(12)]
    report = build_report(usan + dwa, {"reference": "usan", "seed": 0, "episodes": 12, "agents": ["usan", "dwa"]})
    entry = report["envs"][ENV]
    assert entry["agents"]["usan"]["rates"]["success"]["mean"] == 1.0
    assert entry["agents"]["dwa"]["rates"]["collision"]["mean"] == 0.5
    assert 0.0 < entry["agents"]["dwa"]["rates"]["collision"]["low"] < 0.5
    paired = entry["paired"]["dwa"]
    assert paired["personal_space_time"]["mean_difference"] == pytest.approx(-6.5)
    assert paired["personal_space_time"]["p_value"] < 0.01 and paired["personal_space_time"]["pairs"] == 12
    assert paired["success"]["mean_difference"] == pytest.approx(0.5)


def test_an_agents_intervals_do_not_depend_on_the_other_agents_in_the_report() -> None:
    usan = [_record("usan", s, "success", 0.5 * s) for s in range(12)]
    dwa = [_record("dwa", s, "success", 1.0 + (s % 5)) for s in range(12)]
    config = {"reference": "usan", "seed": 0, "episodes": 12}
    both = build_report(usan + dwa, config)["envs"][ENV]["agents"]["dwa"]["metrics"]["personal_space_time"]
    alone = build_report(dwa, config)["envs"][ENV]["agents"]["dwa"]["metrics"]["personal_space_time"]
    assert both == alone
    assert both["low"] < both["mean"] < both["high"]


def test_a_resumed_reports_order_is_the_configs_not_the_csvs() -> None:
    """A resume appends re-run agents' rows at the end of episodes.csv; the report keeps the asked order."""
    usan = [_record("usan", s, "success", 0.0) for s in range(3)]
    dwa = [_record("dwa", s, "success", 1.0) for s in range(3)]
    other_env = [EpisodeRecord("usan/Other-v0", "usan", 0, 10, 0.0, "success", {"success": 1.0}, wall_s=0.1)]
    config = {"reference": "usan", "envs": ["usan/Other-v0", ENV], "agents": ["usan", "dwa"]}
    report = build_report(dwa + usan + other_env, config)
    assert list(report["envs"]) == ["usan/Other-v0", ENV]
    assert list(report["envs"][ENV]["agents"]) == ["usan", "dwa"]
    table = "\n".join(summary_section(report))
    assert table.index("| usan |") < table.index("| dwa |")
    # Without a preferred order: as the rows appear.
    assert list(build_report(dwa + usan, {"reference": "usan"})["envs"][ENV]["agents"]) == ["dwa", "usan"]


@pytest.mark.slow
def test_study_runs_resumes_and_reports(tmp_path: Path) -> None:
    out = tmp_path / "study"
    first = run_study([ENV], ["dwa", "random"], 2, 40, out, workers=1, show_progress=False, reference="dwa")
    assert first.ran == 4 and len(first.records) == 4
    again = run_study([ENV], ["dwa", "random"], 2, 40, out, workers=1, show_progress=False, reference="dwa")
    assert again.ran == 0 and again.report == first.report
    more = run_study([ENV], ["dwa", "random"], 3, 40, out, workers=1, show_progress=False, reference="dwa")
    assert more.ran == 2 and more.report["envs"][ENV]["agents"]["dwa"]["episodes"] == 3
    md = (out / "report.md").read_text()
    assert "| dwa | 3 |" in md and "Paired with `dwa`" in md and "| random |" in md
    assert json.loads((out / "report.json").read_text())["config"]["episodes"] == 3
    for png in ("outcomes.png", "violations.png"):
        assert (out / png).stat().st_size > 5000


def test_the_summary_tables_count_successes_and_give_each_agent_a_claim_verdict() -> None:
    def episode(agent: str, seed: int, success: bool, right: float) -> EpisodeRecord:
        metrics = {"right_side_ratio": right, "collision_human": float(not success)}
        return EpisodeRecord(ENV, agent, seed, 10, 1.0, "success" if success else "collision_human", metrics)

    usan = [episode("usan", s, True, 0.9) for s in range(10)]
    dwa = [episode("dwa", s, s < 7, 0.1 + 0.02 * s) for s in range(10)]
    oracle = [episode("oracle", s, True, 0.9) for s in range(10)]
    report = build_report(usan + dwa + oracle, {"reference": "usan", "seed": 0, "episodes": 10,
                                                "agents": ["usan", "dwa", "oracle"]})
    text = "\n".join(summary_section(report))
    assert "| usan | 10 [0.72, 1.00] |" in text
    assert "| dwa | 7 [0.40, 0.89] (3 coll.) |" in text
    assert "| Hallway | right_side_ratio | 0.90 [0.90, 0.90] | 0.19 (p 0.002, better) | 0.90 (p 1.000, tie) |" in text


def test_batches_come_in_job_order_a_chunk_at_a_time_and_refuse_an_unknown_backend() -> None:
    jobs = [Job(ENV, "random", seed) for seed in range(50, 55)]
    batches = list(_batches(jobs, 1, "local", chunk=2))
    assert [len(b) for b in batches] == [2, 2, 1]
    assert [r.seed for b in batches for r in b] == [j.seed for j in jobs]
    with pytest.raises(ValueError, match="unknown backend"):
        list(_batches(jobs, 1, "slurm", chunk=2))


def test_report_cli_refuses_an_unknown_agent(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "usan_gym.cli", "report", "--agents", "nobody", "--out",
                           str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2 and "unknown agent" in proc.stderr


def test_the_claim_table_gives_each_context_a_verdict_from_its_own_measure() -> None:
    from usan_gym.experiments.report import claim_rows, claim_verdict, report_markdown

    def record(env: str, agent: str, seed: int, metrics: dict[str, float]) -> EpisodeRecord:
        return EpisodeRecord(env, agent, seed, 10, 0.0, "success", {"success": 1.0, **metrics})

    seeds = range(10)
    records = (
        # Hallway: right side is higher-better; USAN keeps right, the fixed set does not.
        [record(ENV, "usan", s, {"right_side_ratio": 1.0}) for s in seeds]
        + [record(ENV, "usan_fixed_context", s, {"right_side_ratio": 0.1 * s}) for s in seeds]
        # Gallery: USAN stands in the activity zone longer than all objectives -> "worse".
        + [record("usan/ArtGallery-v0", "usan", s, {"activity_zone_time": 2.0 + s}) for s in seeds]
        + [record("usan/ArtGallery-v0", "usan_all_objectives", s, {"activity_zone_time": 0.0}) for s in seeds]
        # Vending: equal -> no difference shown.
        + [record("usan/VendingMachine-v0", a, s, {"activity_zone_time": 1.0}) for a in ("usan", "dwa") for s in seeds]
    )
    report = build_report(records, {"reference": "usan", "seed": 0, "episodes": 10, "agents": ["usan"]})
    verdicts = {(r["env"], r["agent"]): r["verdict"] for r in claim_rows(report)}
    assert verdicts == {(ENV, "usan_fixed_context"): "better", ("usan/ArtGallery-v0", "usan_all_objectives"): "worse",
                        ("usan/VendingMachine-v0", "dwa"): "no difference shown"}
    assert {r["success_verdict"] for r in claim_rows(report)} == {"no difference shown"}  # every run succeeded
    assert "## The claim, per context" in report_markdown(report)
    assert claim_verdict(None, True) == "no difference shown"
    assert claim_verdict({"mean_difference": 1.0, "p_value": 0.2, "pairs": 3}, True) == "no difference shown"


VISITS = {"people": {"visit_time": [0.5, 1.0]}}


def test_a_scene_variant_runs_with_its_overrides_and_guards_its_folder(tmp_path: Path) -> None:
    out = tmp_path / "variant"
    result = run_study(["usan/ArtGallery-v0"], ["random"], 1, 40, out, workers=1, show_progress=False,
                       reference="random", scenario_overrides=VISITS)
    assert result.ran == 1
    assert json.loads((out / "scenario_overrides.json").read_text()) == VISITS
    assert result.report["config"]["scenario_overrides"] == VISITS
    md = (out / "report.md").read_text()
    assert 'Scene variant: scenario overrides `{"people": {"visit_time": [0.5, 1.0]}}`' in md
    again = run_study(["usan/ArtGallery-v0"], ["random"], 1, 40, out, workers=1, show_progress=False,
                      reference="random", scenario_overrides=VISITS)
    assert again.ran == 0  # the same variant resumes
    from usan_gym.experiments.jobs import _CACHE, overrides_key

    assert ("usan/ArtGallery-v0", "random", overrides_key(VISITS)) in _CACHE  # the episode ran in the variant
    for other in (None, {"people": {"visit_time": [2.0, 3.0]}}):  # the registered scenes or another variant: refused
        with pytest.raises(ValueError, match="holds episodes run with scenario overrides"):
            run_study(["usan/ArtGallery-v0"], ["random"], 1, 40, out, workers=1, show_progress=False,
                      reference="random", scenario_overrides=other)


def test_scene_variants_are_checked_before_anything_runs(tmp_path: Path) -> None:
    out = tmp_path / "never"
    with pytest.raises(ValueError, match=r"people.visit_time.*inverted"):
        run_study([ENV], ["random"], 1, 40, out, workers=1, show_progress=False,
                  scenario_overrides={"people": {"visit_time": [3.0, 1.0]}})
    with pytest.raises(ValueError, match=r"hallway.yaml.*'people.visit_time'.*inverted"):  # its first scenario
        run_study(["usan/MixedContext-v0"], ["random"], 1, 40, out, workers=1, show_progress=False,
                  scenario_overrides={"people": {"visit_time": [3.0, 1.0]}})
    assert not out.exists()
    from usan_gym.experiments.jobs import check_overrides

    check_overrides(["usan/MixedContext-v0"], VISITS)  # valid for all six of its scenarios
    with pytest.raises(ValueError, match="no scenario known"):
        check_overrides(["usan/Nowhere-v0"], VISITS)
    check_overrides(["usan/Nowhere-v0"], {"people": {}})  # an empty override changes nothing: nothing to check


def test_jobs_carry_their_overrides_to_the_env_they_run_in() -> None:
    from usan_gym.experiments.jobs import _env_and_agent, overrides_key

    key = overrides_key(VISITS)
    assert key == overrides_key({"people": {"visit_time": [0.5, 1.0]}, "layout": {}}) and overrides_key(None) == ""
    assert overrides_key({"people": {"reactions": {}}}) == ""
    assert all(job.scenario_overrides == key for job in missing_jobs([ENV], ["random"], [1, 2], [], key))
    variant, _ = _env_and_agent(ENV, "random", key)
    plain, _ = _env_and_agent(ENV, "random")
    assert variant is not plain
    assert variant.unwrapped.scenario.people.visit_time.hi == 1.0
    assert plain.unwrapped.scenario.people.visit_time is None


def test_an_evaluation_folder_records_its_variant_for_a_study_resumed_there(tmp_path: Path) -> None:
    from usan_gym.experiments.evaluate import evaluate

    evaluate(["usan/ArtGallery-v0"], ["random"], 1, 40, tmp_path, show_progress=False, scenario_overrides=VISITS)
    assert json.loads((tmp_path / "scenario_overrides.json").read_text()) == VISITS
    with pytest.raises(ValueError, match="holds episodes run with scenario overrides"):
        run_study(["usan/ArtGallery-v0"], ["random"], 1, 40, tmp_path, workers=1, show_progress=False,
                  reference="random")
    evaluate(["usan/ArtGallery-v0"], ["random"], 1, 40, tmp_path, show_progress=False)  # the registered scenes
    assert not (tmp_path / "scenario_overrides.json").exists()
