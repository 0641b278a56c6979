"""The Ray backend gives the local backend's rows (apart from wall_* timings) and a clear error without Ray."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from usan_gym.experiments.evaluate import evaluate
from usan_gym.experiments.jobs import Job
from usan_gym.experiments.ray_backend import INSTALL_HINT, RayUnavailableError, run_ray

# Random-agent Hallway episodes 8 and 9 are short (about 60 and 50 steps).
ENV, AGENT, SEED, EPISODES = "usan/Hallway-v0", "random", 8, 2


def _without_wall(summary: dict) -> dict:
    rows = [{k: v for k, v in row.items() if not k.startswith("wall_")} for row in summary["rows"]]
    config = {k: v for k, v in summary["config"].items() if k not in ("backend",) and not k.startswith("wall_")}
    return {"rows": rows, "config": config}


@pytest.mark.slow
def test_ray_backend_matches_local_backend() -> None:
    pytest.importorskip("ray")
    ray_result = evaluate([ENV], [AGENT], EPISODES, SEED, None, workers=2, backend="ray", show_progress=False)
    local_result = evaluate([ENV], [AGENT], EPISODES, SEED, None, workers=1, backend="local", show_progress=False)
    assert [r.seed for r in ray_result.records] == [SEED, SEED + 1]
    for a, b in zip(ray_result.records, local_result.records, strict=True):
        assert a.to_json() == b.to_json()
        assert (a.steps, a.total_reward, a.outcome) == (b.steps, b.total_reward, b.outcome)
        np.testing.assert_array_equal(a.path, b.path)
        assert a.steps > 0 and a.outcome in ("success", "collision_human", "collision_obstacle", "timeout")
    assert ray_result.records[0].final_view is not None  # keep_view of the first episode travelled back
    assert _without_wall(ray_result.summary) == _without_wall(local_result.summary)
    assert ray_result.summary["config"]["backend"] == "ray"


def test_without_ray_the_error_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` raise ImportError
    with pytest.raises(RayUnavailableError, match="pip install") as info:
        run_ray([Job(ENV, AGENT, SEED)], workers=2)
    assert INSTALL_HINT in str(info.value) and isinstance(info.value, ImportError)


def test_bad_worker_count() -> None:
    with pytest.raises(ValueError, match="workers"):
        run_ray([Job(ENV, AGENT, SEED)], workers=0)
