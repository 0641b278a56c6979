from __future__ import annotations

import csv
import json
from pathlib import Path

from usan_gym.experiments.evaluate import evaluate
from usan_gym.experiments.jobs import Job, run_local
from usan_gym.experiments.runner import applies


def test_evaluate_one_short_episode_writes_its_files(tmp_path: Path) -> None:
    result = evaluate(["usan/Hallway-v0", "usan/JoinGroup-v0"], ["dwa", "random"], episodes=1, seed=5,
                      out=tmp_path, workers=1, show_progress=False, trace_env="usan/JoinGroup-v0")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert {(r["env"], r["agent"]) for r in summary["rows"]} == {
        ("usan/Hallway-v0", "dwa"), ("usan/Hallway-v0", "random"),
        ("usan/JoinGroup-v0", "dwa"), ("usan/JoinGroup-v0", "random")}
    for row in summary["rows"]:
        assert row["episodes"] == 1 and 0.0 <= row["success_rate"] <= 1.0
        assert "path_length" in row["metrics"]
    rows = list(csv.DictReader((tmp_path / "episodes.csv").open()))
    assert len(rows) == 4 and {r["seed"] for r in rows} == {"5"}
    hallway = [r for r in rows if r["env"] == "usan/Hallway-v0"][0]
    assert hallway["right_side_ratio"] != "" and hallway["join_slot_error"] == ""  # absent where it does not apply
    assert (tmp_path / "trajectories_Hallway-v0.png").stat().st_size > 1000
    assert (tmp_path / "table.md").read_text().startswith("| env | agent |")
    assert result.summary["config"]["seed"] == 5


def test_results_do_not_depend_on_the_number_of_workers() -> None:
    # usan runs its CNN with torch's default threads in this process, with one thread per worker in the pool
    jobs = [*(Job("usan/Hallway-v0", "random", s) for s in (1, 2)), Job("usan/Hallway-v0", "usan", 1)]
    one = run_local(jobs, workers=1)
    two = run_local(jobs, workers=2)
    assert [r.metrics for r in one] == [r.metrics for r in two]
    assert [r.outcome for r in one] == [r.outcome for r in two]
    assert [r.total_reward for r in one] == [r.total_reward for r in two]


def _torch_threads(_: int) -> int:
    import torch

    return torch.get_num_threads()


def test_pool_workers_run_torch_on_one_thread() -> None:
    import multiprocessing as mp

    from usan_gym.experiments.jobs import _one_thread_per_worker

    with mp.get_context("spawn").Pool(2, initializer=_one_thread_per_worker) as pool:
        assert pool.map(_torch_threads, range(2)) == [1, 1]


def test_rl_rows_only_where_the_policy_was_trained() -> None:
    assert applies("sac", "usan/Hallway-v0") and not applies("sac", "usan/JoinGroup-v0")
    assert applies("ppo", "usan/JoinGroup-v0")  # the mixed-context policy covers every context
    assert applies("ppo_social_goal", "usan/JoinQueue-v0") and not applies("ppo_social_goal", "usan/Hallway-v0")
    assert applies("usan", "usan/Other-v0") and applies("dwa", "usan/MultiContext-v0")
