"""``effinav eval --ray ADDRESS`` against a local Ray instance this test starts and stops."""

from __future__ import annotations

import json

import pytest

from effinav.episodes import write_episodes
from effinav.eval.results import result_key
from tests.test_eval import HABITAT_SCENE, effinav, make_episodes

ray = pytest.importorskip("ray", reason="the optional 'ray' extra is not installed")


@pytest.fixture
def ray_address():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


@pytest.mark.slow
def test_eval_on_a_ray_cluster_writes_the_same_result_lines(ray_address, tmp_path):
    episodes = make_episodes()
    path = tmp_path / "eps.json.gz"
    write_episodes(path, [episodes[0], episodes[4]])
    out = tmp_path / "ray"
    result = effinav("eval", "--episodes", str(path), "--agent", "frontier", "--max-steps", "20",
                     "--ray", ray_address, "--out", str(out))
    assert result.returncode == 0, result.stderr
    lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert {result_key(x) for x in lines} == {(e.scene_id, e.episode_id)
                                              for e in (episodes[0], episodes[4])}
    by_scene = {x["scene_id"]: x for x in lines}
    assert by_scene[HABITAT_SCENE]["error"] and by_scene[episodes[0].scene_id]["steps"] > 0
    assert json.loads((out / "summary.json").read_text())["episodes"] == 2


def test_missing_ray_is_a_one_line_error(monkeypatch):
    import sys

    from app.eval_ray import MissingExtraError, run_ray

    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(MissingExtraError, match="pip install 'effinav\\[ray\\]'"):
        next(run_ray([], None, "auto"))
