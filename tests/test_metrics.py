"""SR, SPL and EoS against values worked out by hand."""

from __future__ import annotations

import pytest

from effinav.eval.metrics import EpisodeMetrics, aggregate, spl_of, summarize


def run(scene, episode_id, success, driven, shortest):
    """One episode's metrics, its SPL from the one formula."""
    return EpisodeMetrics(episode_id, scene, success, driven, shortest,
                          spl_of(success, driven, shortest))


def test_spl():
    # Driven 4 m, L* = 3 m -> SPL = 3 / 4; a success's EoS is its SPL.
    m = run("s", "e", True, 4.0, 3.0)
    assert m.spl == pytest.approx(0.75) and m.eos == pytest.approx(0.75)
    # Shorter than L* (the success region is reached early): SPL is capped at 1.
    assert spl_of(True, 3.0, 3.5) == pytest.approx(1.0)
    # A failure scores 0 and has no EoS.
    miss = run("s", "e", False, 1.0, 3.0)
    assert miss.spl == 0.0 and miss.eos is None
    # Start already in the success region and no move: L = L* = 0 counts as fully efficient.
    assert spl_of(True, 0.0, 0.0) == 1.0


def test_no_episodes_is_refused():
    with pytest.raises(ValueError, match="zero episodes"):
        summarize([])


def test_aggregate_per_scene_and_overall():
    results = [
        # scene A: SPL 0.75 and 0.5 (both succeed) -> SR 1, SPL 0.625, EoS 0.625
        run("A", "1", True, 4.0, 3.0),
        run("A", "2", True, 6.0, 3.0),  # 6 m driven
        # scene B: one success with SPL 1, one failure -> SR 0.5, SPL 0.5, EoS 1
        run("B", "3", True, 3.0, 3.0),
        run("B", "4", False, 1.0, 3.0),
        # scene C: nothing found -> SR 0, EoS undefined
        run("C", "5", False, 1.0, 3.0),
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
    results = [run("A", "1", False, 0.0, 3.0), run("B", "2", False, 1.0, 3.0)]
    report = aggregate(results)
    assert report.overall.sr == 0.0 and report.overall.spl == 0.0 and report.overall.eos is None
    assert all(s.eos is None for s in report.per_scene.values())
    assert report.scenes_without_eos == ["A", "B"]
    assert (report.eos_median, report.eos_mean, report.eos_cv) == (None, None, None)


def test_one_scene_has_zero_spread():
    report = aggregate([run("A", "1", True, 4.0, 3.0)])
    assert report.eos_median == report.eos_mean == pytest.approx(0.75)
    assert report.eos_cv == 0.0
