"""What two runs were set up with: the one rule behind ``eval --resume`` and ``--compare``."""

from __future__ import annotations

import json

from effinav.config import to_dict
from effinav.eval.run_setup import setup_differences
from effinav.settings import RunConfig


def run_info(**changes) -> dict:
    info = {"agent": "effinav", "vlm": "oracle", "vlm_model": None, "seed": 0,
            "detector": "auto", "segmenter": None, "episodes_file": "/e.json.gz",
            "config": json.loads(json.dumps(to_dict(RunConfig())))}
    info.update(changes)
    return info


def test_alike_runs_differ_in_nothing():
    assert setup_differences(run_info(), run_info()) == []


def test_each_difference_is_named_with_both_values():
    later = run_info(vlm="oracle:0.2", detector="none")
    later["config"]["episode"]["max_steps"] = 300
    assert setup_differences(run_info(), later) == [
        ("vlm", "oracle", "oracle:0.2"), ("detector", "auto", "none"),
        ("config episode.max_steps", 500, 300)]


def test_what_an_older_run_file_lacks_counts_as_its_default():
    older = run_info()
    del older["detector"], older["segmenter"], older["config"]["go2"]
    del older["config"]["agent"]["stop_in_sight"]
    assert setup_differences(older, run_info()) == []
    moved = run_info()
    moved["config"]["agent"]["stop_in_sight"] = True
    assert setup_differences(older, moved) == [("config agent.stop_in_sight", False, True)]


def test_a_run_file_without_config_differs_as_a_whole():
    (difference,) = setup_differences(run_info(config=None), run_info())
    assert difference[0] == "config (all)" and difference[1] is None
