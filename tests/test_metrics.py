"""SR, SPL and EoS against values worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from effinav.eval.metrics import aggregate, episode_metrics, spl_of, summarize

BED = np.array([[4.0, 0.0], [6.0, 0.0], [6.0, 2.0], [4.0, 2.0]])  # footprint x 4..6, y 0..2
CHAIR = np.array([[0.0, 5.0], [0.5, 5.0], [0.5, 5.5], [0.0, 5.5]])


def run(scene, episode_id, path, shortest, **kw):
    return episode_metrics(episode_id, scene, path, [BED, CHAIR], shortest, **kw)


def test_success_is_within_one_metre_of_any_footprint():
    stop_at = {(3.0, 1.0): True, (2.99, 1.0): False, (6.5, 2.5): True, (0.25, 4.1): True,
               (5.0, 1.0): True, (3.2, 3.2): False}
    for xy, expected in stop_at.items():
        m = run("s", "e", [(0.0, 0.0), xy], 3.0)
        assert m.success is expected, xy
    corner = math.hypot(0.75, 0.75)  # (6.75, 2.75) is 1.06 m from the bed's corner
    assert not run("s", "e", [(6.75, 2.75)], 3.0).success and corner > 1.0
    assert run("s", "e", [(3.5, 1.0)], 3.0, success_distance=0.5).success
    assert not run("s", "e", [(3.0, 1.0)], 3.0, success_distance=0.5).success


def test_path_length_and_spl():
    # Driven: 3 m along x then 1 m along y = 4 m; L* = 3 m -> SPL = 3 / 4.
    m = run("s", "e", [(0, 0), (3, 0), (3, 1)], 3.0)
    assert m.path_length == pytest.approx(4.0)
    assert m.success and m.spl == pytest.approx(0.75) and m.eos == pytest.approx(0.75)
    assert m.distance_to_goal == 0.0 and not m.distance_is_geodesic
    # Shorter than L* (the success region is reached early): SPL is capped at 1.
    assert run("s", "e", [(0, 0), (3, 0)], 3.5).spl == pytest.approx(1.0)
    # A failure scores 0 and has no EoS; its distance is to the 1 m success region.
    miss = run("s", "e", [(0, 0), (1, 0)], 3.0)
    assert not miss.success and miss.spl == 0.0 and miss.eos is None
    assert miss.distance_to_goal == pytest.approx(2.0)
    assert run("s", "e", [(0, 0), (1, 0)], 3.0, geodesic_to_goal=2.4).distance_to_goal == 2.4
    # Start already in the success region and no move: L = L* = 0 counts as fully efficient.
    assert run("s", "e", [(3.5, 1.0)], 0.0).spl == 1.0
    assert spl_of(True, 4.0, 3.0) == 0.75 and spl_of(False, 1.0, 3.0) == 0.0


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="trajectory"):
        episode_metrics("e7", "s", np.zeros((0, 2)), [BED], 1.0)
    with pytest.raises(ValueError, match="goal_footprints"):
        episode_metrics("e7", "s", [(0, 0)], [], 1.0)
    with pytest.raises(ValueError, match="zero episodes"):
        summarize([])


def test_aggregate_per_scene_and_overall():
    results = [
        # scene A: SPL 0.75 and 0.5 (both succeed) -> SR 1, SPL 0.625, EoS 0.625
        run("A", "1", [(0, 0), (3, 0), (3, 1)], 3.0),
        run("A", "2", [(0, 0), (3, 0), (3, 1.5), (3, 0)], 3.0),  # 6 m driven
        # scene B: one success with SPL 1, one failure -> SR 0.5, SPL 0.5, EoS 1
        run("B", "3", [(0, 0), (3, 0)], 3.0),
        run("B", "4", [(0, 0), (1, 0)], 3.0),
        # scene C: nothing found -> SR 0, EoS undefined
        run("C", "5", [(0, 0), (1, 0)], 3.0),
    ]
    report = aggregate(results)
    a, b, c = (report.per_scene[s] for s in "ABC")
    assert (a.episodes, a.sr, a.spl, a.eos) == (2, 1.0, pytest.approx(0.625), pytest.approx(0.625))
    assert (b.sr, b.spl, b.eos) == (0.5, pytest.approx(0.5), pytest.approx(1.0))
    assert (c.sr, c.spl, c.eos) == (0.0, 0.0, None)
    assert report.scenes_without_eos == ["C"]
    overall = report.overall
    assert overall.episodes == 5 and overall.sr == pytest.approx(3 / 5)
    assert overall.spl == pytest.approx((0.75 + 0.5 + 1.0) / 5)
    assert overall.eos == pytest.approx(2.25 / 3)
    # Across scenes, C left out: EoS values 0.625 and 1.0.
    assert report.eos_median == pytest.approx(0.8125) and report.eos_mean == pytest.approx(0.8125)
    assert report.eos_cv == pytest.approx(0.1875 / 0.8125)  # population std of two values


def test_sr_zero_everywhere():
    results = [run("A", "1", [(0, 0)], 3.0), run("B", "2", [(0, 0), (1, 0)], 3.0)]
    report = aggregate(results)
    assert report.overall.sr == 0.0 and report.overall.spl == 0.0 and report.overall.eos is None
    assert all(s.eos is None for s in report.per_scene.values())
    assert report.scenes_without_eos == ["A", "B"]
    assert (report.eos_median, report.eos_mean, report.eos_cv) == (None, None, None)


def test_one_scene_has_zero_spread():
    report = aggregate([run("A", "1", [(0, 0), (3, 0), (3, 1)], 3.0)])
    assert report.eos_median == report.eos_mean == pytest.approx(0.75)
    assert report.eos_cv == 0.0
