"""The SPL gain of one run over another, with a paired bootstrap interval, in --compare."""

import pytest

from effinav.eval.compare import compare_runs
from effinav.eval.paired import paired_ratio


def test_a_constant_gain_has_no_spread():
    a = [0.2, 0.5, 0.9, 0.4]
    result = paired_ratio(a, [1.25 * x for x in a])
    assert result.gain == pytest.approx(0.25)
    assert result.low == pytest.approx(0.25) and result.high == pytest.approx(0.25)


def test_a_gain_that_rests_on_one_episode_has_an_interval_reaching_zero():
    a = [0.5] * 10
    b = [0.5] * 9 + [1.0]
    result = paired_ratio(a, b)
    assert result.gain == pytest.approx(0.1)
    # a third of the resamples miss the one better episode: no gain at all there
    assert result.low == 0.0 and result.high > 0.1
    assert "+10.0%" in result.text() and "paired bootstrap" in result.text()


def test_the_interval_is_the_same_every_time():
    a, b = [0.1, 0.7, 0.3, 0.0, 0.9], [0.4, 0.6, 0.8, 0.2, 0.9]
    assert paired_ratio(a, b) == paired_ratio(a, b)


def test_compare_does_not_depend_on_the_order_results_arrived_in():
    a = [line(i, 0.1 * i) for i in range(8)]
    b = [line(i, 0.1 * i + (0.3 if i % 3 == 0 else 0.0), calls=4) for i in range(8)]
    gain = [r for r in compare_runs("a", a, "b", b).splitlines() if r.startswith("SPL, B")]
    shuffled = [r for r in compare_runs("a", a[::-1], "b", b[3:] + b[:3]).splitlines()
                if r.startswith("SPL, B")]
    assert gain == shuffled and "paired bootstrap" in gain[0]


def test_no_ratio_when_the_baseline_scores_nothing():
    result = paired_ratio([0.0, 0.0], [0.3, 0.1])
    assert result.gain is None and "B/A" not in result.text()


def test_lists_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match="equally long"):
        paired_ratio([0.1, 0.2], [0.3])


def line(episode: int, spl: float, calls: int | None = None, steps: int = 30) -> dict:
    return {"scene_id": "house/0", "episode_id": str(episode), "goal": "bed",
            "success": spl > 0, "spl": spl, "steps": steps, "path_length": 3.0,
            "geodesic_distance": 2.5, "distance_to_goal": 0.5, "vlm_calls": calls}


def test_compare_splits_the_gain_by_vlm_decisions_and_lists_what_moved():
    frontier = [line(0, 0.8), line(1, 0.8), line(2, 0.4), line(3, 0.5), line(4, 0.2)]
    effinav = [line(0, 0.8, 0), line(1, 0.8, 0), line(2, 0.6, 8, steps=20),
               line(3, 0.3, 4, steps=50), line(4, 0.2, 12)]
    text = compare_runs("frontier", frontier, "effinav", effinav)
    assert "SPL, B against A: 5 episodes: A 0.540, B 0.540, B/A +0.0%" in text
    assert "where B asked the VLM at least once: 3 episodes: A 0.367, B 0.367" in text
    assert "where B asked no VLM (both usually drive the same path): 2 episodes" in text
    assert "Episodes whose SPL differs: 2" in text
    rows = [r for r in text.splitlines() if r.startswith("| `house/0` |")]
    assert rows[-2].startswith("| `house/0` | 2 | bed | 2.5 | 0.40 | 0.60 | +0.20 | 30 | 20 | 8 |")
    assert rows[-1].startswith("| `house/0` | 3 | bed | 2.5 | 0.50 | 0.30 | -0.20 | 30 | 50 | 4 |")


def test_compare_of_runs_without_vlm_gives_no_split():
    runs = [line(0, 0.5), line(1, 0.7)]
    text = compare_runs("a", runs, "b", [line(0, 0.5), line(1, 0.7)])
    assert "asked the VLM" not in text and "Episodes whose SPL differs: 0" in text
