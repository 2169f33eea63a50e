"""``effinav eval`` end to end: real worker processes, real files, a resumed run, a torn
line, an episode that raises, recordings of failures only, and --compare."""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import shlex
import shutil
import struct
import subprocess
import sys
import threading
import time

import pytest

from app.cli import main as cli_main
from app.eval_pool import run_local
from app.eval_worker import EvalOptions
from effinav.episodes import make_episodes_for_generated, write_episodes
from effinav.eval.failures import FAILURE_CAUSES, OTHERS
from effinav.eval.results import load_results, result_key
from effinav.settings import RunConfig
from tests.conftest import PROJECT_ROOT

MAX_STEPS = "40"
HABITAT_SCENE = "hm3d_v0.2/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"
SUMMARY_KEYS = {"SR", "SPL", "EoS", "episodes", "errors", "per_scene", "eos_across_scenes",
                "per_category", "failures", "failures_by_category", "vlm_calls_per_episode",
                "path_split", "choice_totals", "costliest_decisions", "agent", "vlm", "config",
                "max_steps"}


def effinav(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=PROJECT_ROOT,
                          capture_output=True, text=True, timeout=timeout)


def make_episodes():
    """Two short episodes and two long ones in two houses that both use ids "0" and "1" (so
    results must be keyed by scene too), and one in a Habitat scene the simulator cannot
    build (it must become an error line)."""
    easy = make_episodes_for_generated([1], per_house=2, seed=0, num_rooms=2,
                                       geodesic_band=(1.0, 3.0))
    hard = make_episodes_for_generated([2], per_house=2, seed=0, num_rooms=4,
                                       geodesic_band=(6.0, 30.0))
    return [*easy, *hard, dataclasses.replace(easy[0], scene_id=HABITAT_SCENE)]


@pytest.fixture(scope="module")
def episodes_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("eval") / "eps.json.gz"
    write_episodes(path, make_episodes())
    return path


@pytest.fixture(scope="module")
def first_run(episodes_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "frontier"
    result = effinav("eval", "--episodes", str(episodes_file), "--agent", "frontier",
                     "--workers", "2", "--max-steps", MAX_STEPS, "--out", str(out),
                     "--record", "failures")
    assert result.returncode == 0, result.stderr
    return out, result


def lines_of(out) -> list[dict]:
    return [json.loads(raw) for raw in (out / "results.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_results_have_one_line_per_episode_keyed_by_scene(first_run):
    out, result = first_run
    lines = lines_of(out)
    assert len(lines) == 5
    assert len({result_key(line) for line in lines}) == 5
    assert {line["episode_id"] for line in lines} == {"0", "1"}
    for line in lines:
        assert {"scene_id", "goal", "success", "spl", "steps", "path_length",
                "geodesic_distance", "collisions", "distance_to_goal", "stop_reason",
                "failure", "vlm_calls", "recording", "error"} <= set(line)
        assert (line["failure"] is None) == bool(line["success"])
        assert line["failure"] is None or line["failure"] in FAILURE_CAUSES
        assert 0 <= line["steps"] <= int(MAX_STEPS)
        command = line["command"]  # runs the episode alone (tests/test_rerun_command.py)
        assert command[command.index("--scene-id") + 1] == line["scene_id"]
        assert command[command.index("--episode-id") + 1] == line["episode_id"]
    assert "5 episodes (1 errors)" in result.stdout
    assert "eval" in result.stderr and "SR" in result.stderr  # the progress bar


@pytest.mark.slow
def test_an_episode_that_raises_is_an_error_line_and_the_run_goes_on(first_run):
    lines = lines_of(first_run[0])
    errors = [line for line in lines if line["error"]]
    assert [line["scene_id"] for line in errors] == [HABITAT_SCENE]
    assert errors[0]["failure"] == OTHERS and "Habitat" in errors[0]["error"]
    assert all(line["steps"] > 0 for line in lines if not line["error"])


@pytest.mark.slow
def test_summary_agrees_with_the_lines(first_run):
    out, _ = first_run
    lines, summary = lines_of(out), json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    n = len(lines)
    assert summary["episodes"] == n and summary["errors"] == 1
    assert summary["SR"] == pytest.approx(sum(bool(x["success"]) for x in lines) / n)
    assert summary["SPL"] == pytest.approx(sum(x["spl"] for x in lines) / n)
    if summary["SR"] > 0:
        assert summary["EoS"] == pytest.approx(summary["SPL"] / summary["SR"])
    assert set(summary["per_scene"]) == {x["scene_id"] for x in lines}
    assert sum(s["episodes"] for s in summary["per_scene"].values()) == n
    assert sum(summary["failures"].values()) == sum(not x["success"] for x in lines)
    assert summary["failures"][OTHERS] >= 1
    assert summary["agent"] == "frontier" and summary["vlm"] is None
    assert summary["config"]["episode"]["max_steps"] == int(MAX_STEPS)
    assert summary["vlm_calls_per_episode"] is None


@pytest.mark.slow
def test_each_success_splits_its_path_into_searching_and_approaching(first_run):
    from effinav.eval.path_split import PathSplit, path_split

    out, _ = first_run
    lines, summary = lines_of(out), json.loads((out / "summary.json").read_text())
    successes = [x for x in lines if x["success"]]
    assert successes, "the easy episodes should succeed within the step limit"
    for x in successes:
        ev = x["evidence"]
        assert ev["search_path_length"] + ev["approach_path_length"] == pytest.approx(
            x["path_length"])
        assert ev["search_progress"] + ev["approach_progress"] == pytest.approx(
            x["geodesic_distance"])  # from the start to the success region
        assert ev["fallbacks"] == 0 and ev["fallback_path_length"] == 0.0  # no decision loop
    split = PathSplit.from_json(summary["path_split"])
    assert split == path_split(lines) and split.episodes == len(successes)
    assert split.fallback_driven == 0.0
    assert split.search_excess + split.approach_excess == pytest.approx(
        sum(x["path_length"] - x["geodesic_distance"] for x in successes))
    assert "## Where the path went" in (out / "report.md").read_text()


@pytest.mark.slow
def test_every_search_metre_belongs_to_a_choice_and_the_costliest_are_listed(first_run):
    from effinav.eval.decisions import costliest_decisions

    out, _ = first_run
    lines, summary = lines_of(out), json.loads((out / "summary.json").read_text())
    for x in lines:
        if x["error"]:
            continue
        decisions = x["evidence"]["decisions"]
        assert all(d["choice"].startswith("nearest frontier") for d in decisions)
        assert sum(d["driven_m"] for d in decisions) == pytest.approx(
            x["evidence"]["search_path_length"], abs=1e-2)
    listed = summary["costliest_decisions"]
    assert listed and listed == [d.as_json() for d in costliest_decisions(lines)]
    assert listed[0]["excess_m"] == max(d["excess_m"] for d in listed)
    assert f"| {listed[0]['episode_id']} | `{listed[0]['scene_id']}` |" in (
        out / "report.md").read_text()


@pytest.mark.slow
def test_report_has_the_papers_tables(first_run):
    out, _ = first_run
    report = (out / "report.md").read_text()
    assert "| Method | episodes | SR↑ | SPL↑ | EoS↑ |" in report
    assert "| scene | episodes | SR↑ | SPL↑ | EoS↑ |" in report
    for scene in {x["scene_id"] for x in lines_of(out)}:
        assert f"| `{scene}` |" in report
    assert "| **Avg** |" in report and "| cause | episodes | % of failures |" in report


@pytest.mark.slow
def test_the_report_lists_each_failure_with_the_command_that_runs_it_alone(first_run):
    out, _ = first_run
    lines, summary = lines_of(out), json.loads((out / "summary.json").read_text())
    failed = [x for x in lines if not x["success"]]
    assert len(summary["failed_episodes"]) == len(failed) >= 2  # the error line, a timeout
    report = (out / "report.md").read_text()
    for episode in summary["failed_episodes"]:
        assert f"| {episode['episode_id']} | `{episode['scene_id']}` | {episode['goal']} | " \
               f"{episode['failure']} |" in report
        assert shlex.join(episode["command"]) + "\n" in report


@pytest.mark.slow
def test_plots_are_valid_pngs(first_run):
    for name in ("per_scene.png", "eos.png", "failures.png"):
        data = (first_run[0] / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
        width, height = struct.unpack(">II", data[16:24])
        assert width >= 300 and height >= 200


@pytest.mark.slow
def test_record_failures_keeps_only_the_recordings_of_failures(first_run):
    out, _ = first_run
    lines = lines_of(out)
    kept = sorted(p.name for p in (out / "recordings").iterdir())
    assert all(not name.startswith(".") for name in kept), "temporary recordings left behind"
    ran_and_failed = [x for x in lines if not x["success"] and not x["error"]]
    assert len(kept) == len(ran_and_failed) >= 1
    for line in lines:
        if line["success"] or line["error"]:
            assert line["recording"] is None
        else:
            assert (out / "recordings" / line["recording"].split("/")[-1]).stat().st_size > 1000


@pytest.mark.slow
def test_inspect_lists_a_recorded_episodes_choices_as_its_result_line_does(first_run, capsys):
    from app.cli import main

    out, _ = first_run
    recorded = [x for x in lines_of(out) if x["recording"]]
    assert recorded
    for line in recorded:
        assert main(["inspect", str(out / "recordings" / line["recording"].split("/")[-1]),
                     "--json"]) == 0
        listed = json.loads(capsys.readouterr().out)["choices"]
        decisions = line["evidence"]["decisions"]
        assert [c["step"] for c in listed] == [d["step"] for d in decisions] and decisions
        for c, d in zip(listed, decisions, strict=True):
            assert (c["choice"], c["fallback"]) == (d["choice"], d["fallback"])
            assert c["driven_m"] == pytest.approx(d["driven_m"], abs=2e-3)
            assert c["progress_m"] == pytest.approx(d["progress_m"], abs=2e-3)


@pytest.mark.slow
def test_resume_reruns_exactly_the_missing_episodes_and_repairs_a_torn_line(
        first_run, episodes_file, tmp_path):
    out = tmp_path / "resumed"
    shutil.copytree(first_run[0], out)
    raw = (out / "results.jsonl").read_text().splitlines(keepends=True)
    lines = [json.loads(x) for x in raw]
    error = next(i for i, x in enumerate(lines) if x["error"])
    shortest = min((i for i, x in enumerate(lines) if not x["error"]),
                   key=lambda i: lines[i]["steps"])
    kept = [x for i, x in enumerate(raw) if i not in (error, shortest)]
    torn = raw[shortest][: len(raw[shortest]) // 2]
    (out / "results.jsonl").write_text("".join(kept) + torn)
    result = effinav("eval", "--episodes", str(episodes_file), "--agent", "frontier",
                     "--workers", "1", "--max-steps", MAX_STEPS, "--out", str(out),
                     "--record", "failures", "--resume")
    assert result.returncode == 0, result.stderr
    after = lines_of(out)
    assert len(after) == 5 and len({result_key(x) for x in after}) == 5
    rerun = {result_key(x) for x in after[len(kept):]}
    assert rerun == {result_key(lines[error]), result_key(lines[shortest])}
    assert load_results(out / "results.jsonl") == after


@pytest.mark.slow
def test_a_new_or_a_different_run_refuses_a_folder_with_results(first_run, episodes_file,
                                                                capsys):
    code = cli_main(["eval", "--episodes", str(episodes_file), "--agent", "frontier",
                     "--out", str(first_run[0])])
    assert code == 2 and "--resume" in capsys.readouterr().err
    code = cli_main(["eval", "--episodes", str(episodes_file), "--agent", "random",
                     "--max-steps", MAX_STEPS, "--out", str(first_run[0]), "--resume"])
    assert code == 2 and "different run (changed: agent)" in capsys.readouterr().err
    code = cli_main(["eval", "--episodes", str(episodes_file), "--agent", "random", "--seed",
                     "3", "--max-steps", MAX_STEPS, "--out", str(first_run[0]), "--resume"])
    assert code == 2 and "changed: agent, seed" in capsys.readouterr().err  # it reaches the run


@pytest.mark.slow
def test_a_run_from_before_a_setting_existed_resumes_unless_that_setting_changed(
        first_run, episodes_file, tmp_path, capsys):
    out = tmp_path / "older"
    shutil.copytree(first_run[0], out)
    info = json.loads((out / "run.json").read_text())
    del info["config"]["go2"], info["config"]["agent"]["stop_detour"]  # added since, say
    del info["detector"], info["segmenter"]  # run.json has named them since session 39
    (out / "run.json").write_text(json.dumps(info))
    args = ["eval", "--episodes", str(episodes_file), "--agent", "frontier",
            "--max-steps", MAX_STEPS, "--out", str(out), "--resume"]
    assert cli_main(args) == 0  # every episode is done: nothing reruns
    assert cli_main([*args, "--set", "go2.watchdog_s=1"]) == 2
    assert "different run (changed: config go2.watchdog_s)" in capsys.readouterr().err
    assert cli_main([*args, "--detector", "none"]) == 2
    assert "different run (changed: detector)" in capsys.readouterr().err


@pytest.mark.slow
def test_the_detector_reaches_every_episode(tmp_path):
    """``--detector none`` was dropped on the way to the workers, so each episode detected
    with ground truth and the run scored as if the flag were not there."""
    episodes = tmp_path / "easy.json.gz"
    write_episodes(episodes, make_episodes()[:2])  # short ones
    runs = {}
    for detector in ("auto", "none"):
        out = tmp_path / detector
        assert cli_main(["eval", "--episodes", str(episodes), "--detector", detector,
                         "--workers", "1", "--max-steps", MAX_STEPS, "--out", str(out)]) == 0
        runs[detector] = lines_of(out)
        assert json.loads((out / "run.json").read_text())["detector"] == detector
    assert any(line["success"] for line in runs["auto"])
    assert not any(line["success"] for line in runs["none"])  # it never sees the goal
    assert "goal detector: none" in (tmp_path / "none" / "report.md").read_text()
    assert "goal detector" not in (tmp_path / "auto" / "report.md").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("text, words", [
    ("{\"agent\": ", "run.json is not valid JSON"),  # was json's bare "Expecting value"
    ("[1]", "run.json is not a run description: expected a JSON object"),
])
def test_a_damaged_run_file_is_named_by_resume_and_compare(first_run, episodes_file, tmp_path,
                                                           capsys, text, words):
    out = tmp_path / "damaged"
    shutil.copytree(first_run[0], out)
    (out / "run.json").write_text(text)
    resume = ["eval", "--episodes", str(episodes_file), "--agent", "frontier",
              "--max-steps", MAX_STEPS, "--out", str(out), "--resume"]
    for args in (resume, ["eval", "--compare", str(first_run[0]), str(out)]):
        assert cli_main(args) == 2
        err = capsys.readouterr().err
        assert f"{out / 'run.json'}" in err and words in err and "Traceback" not in err
    assert (out / "run.json").read_text() == text, "a refused resume rewrites nothing"


@pytest.mark.slow
def test_compare_prints_both_runs_and_writes_nothing(first_run, tmp_path, capsys):
    a = first_run[0]
    b = tmp_path / "b"
    b.mkdir()
    lines = lines_of(a)
    flipped = next(x for x in lines if not x["error"])
    flipped.update(success=not flipped["success"], spl=0.5 if not flipped["success"] else 0.0)
    (b / "results.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines[:-1]))
    before = {p: p.stat().st_mtime_ns for d in (a, b) for p in d.rglob("*")}
    assert cli_main(["eval", "--compare", str(a), str(b)]) == 0
    text = capsys.readouterr().out
    assert "episodes in common: 4 (only in A: 1, only in B: 0)" in text
    assert "| run | episodes | SR↑ | SPL↑ | EoS↑ |" in text and "ΔSPL" in text
    assert "Episodes where success differs: 1" in text
    assert f"| `{flipped['scene_id']}` | {flipped['episode_id']} |" in text
    from effinav.eval.decisions import choice_totals, costliest_decisions

    (top,) = costliest_decisions([flipped], count=1)  # its path is the same in both runs
    mark = f"{top.step}: {round(top.excess_m, 1) + 0.0:.1f}"
    assert f"| {mark} | {mark} |" in text.split("the largest changes each way")[1]
    common = choice_totals(lines[:-1])
    assert common.choices > 0
    for run in "AB":  # the flip changed a success, not the path
        assert (f"| {run} | {common.episodes} | {common.choices} | 0 | {common.driven_m:.1f} | "
                f"{common.excess_m:.1f} |") in text
    assert {p: p.stat().st_mtime_ns for d in (a, b) for p in d.rglob("*")} == before
    assert "set up: unknown (a run folder has no run.json)" in text
    # The moved episode, recorded as each run ran it (tests/test_rerun_command.py runs them).
    name = f"{flipped['scene_id']}-{flipped['episode_id']}".replace("/", "_")
    assert (shlex.join([*flipped["command"], "--out", f"A-{name}.rrd"]) + "\n") in text
    assert f"effinav compare A-{name}.rrd B-{name}.rrd\n" in text


@pytest.mark.slow
def test_compare_says_what_was_set_up_differently(first_run, tmp_path, capsys):
    a, b = first_run[0], tmp_path / "b"
    shutil.copytree(a, b)
    assert cli_main(["eval", "--compare", str(a), str(b)]) == 0
    assert "set up alike: the same agent, VLM, seed, detector, episode file and settings" \
        in capsys.readouterr().out
    info = json.loads((b / "run.json").read_text())
    info["detector"] = "none"
    info["config"]["agent"]["stop_in_sight"] = True
    info["config"]["episode"]["max_steps"] = 300
    (b / "run.json").write_text(json.dumps(info))
    assert cli_main(["eval", "--compare", str(a), str(b)]) == 0
    assert ('set up differently (A -> B): detector "auto" -> "none"; config '
            f"agent.stop_in_sight false -> true; config episode.max_steps {MAX_STEPS} -> 300"
            ) in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.parametrize("flags, words", [
    ([], "needs the ProcTHOR houses file 'houses-train.jsonl.gz' and the asset database: pass "
         "--houses FILE (or a folder holding it) and --assets asset-database.json"),
    (["--houses", "houses-val.jsonl.gz", "--assets", "assets.json"],
     "comes from houses file 'houses-train.jsonl.gz', but 'houses-val.jsonl.gz' was given"),
    (["--houses", "{tmp}/houses", "--assets", "{tmp}/missing.json"],
     "houses file '{tmp}/houses/houses-train.jsonl.gz' does not exist"),
    (["--houses", "{tmp}", "--assets", "{tmp}/missing.json"],
     "asset database '{tmp}/missing.json' does not exist"),
    (["--houses", "{tmp}/procthor.json.gz", "--assets", "{tmp}/missing.json"],
     "comes from houses file 'houses-train.jsonl.gz', but '{tmp}/procthor.json.gz' was given"),
])
def test_procthor_files_that_cannot_work_are_refused_before_the_run(tmp_path, flags, words):
    """Each was an error line for every episode of the run."""
    episodes = [dataclasses.replace(e, scene_id="procthor/houses-train.jsonl.gz/0")
                for e in make_episodes_for_generated([1], per_house=2, seed=0, num_rooms=2)]
    path = tmp_path / "procthor.json.gz"
    write_episodes(path, episodes)
    (tmp_path / "houses").mkdir()
    (tmp_path / "houses-train.jsonl.gz").write_bytes(b"")  # found by name; never read
    out = tmp_path / "run"
    result = effinav("eval", "--episodes", str(path), "--out", str(out),
                     *[f.format(tmp=tmp_path) for f in flags])
    assert result.returncode == 2, result.stdout + result.stderr
    assert words.format(tmp=tmp_path) in result.stderr and "Traceback" not in result.stderr
    assert not out.exists()


def test_a_worker_that_dies_costs_only_its_episode(tmp_path):
    """Kill the worker mid-episode: that episode becomes an error line, a fresh worker runs
    the next one."""
    episodes = make_episodes()
    config = RunConfig()
    options = EvalOptions(agent="frontier", vlm="oracle", vlm_url=None, vlm_model=None,
                          vlm_timeout=None, seed=0, config=config, episodes_file="/data/e.json")

    def kill_soon():
        time.sleep(2.0)
        for child in multiprocessing.active_children():
            child.kill()

    killer = threading.Thread(target=kill_soon)
    killer.start()
    lines = list(run_local([episodes[2], episodes[4]], options, workers=1))
    killer.join()
    assert [x["scene_id"] for x in lines] == [episodes[2].scene_id, HABITAT_SCENE]
    assert "worker process died" in lines[0]["error"] and lines[0]["failure"] == OTHERS
    assert "Habitat" in lines[1]["error"]
    for line in lines:  # the command that runs it alone, to see it fail again
        assert line["command"][2:4] == ["--episodes", "/data/e.json"]
        assert line["command"][line["command"].index("--scene-id") + 1] == line["scene_id"]


# -- the files, without running episodes ------------------------------------------------------
def result(scene: str, episode: str, success: bool, spl: float = 0.0, **extra) -> dict:
    return {"scene_id": scene, "episode_id": episode, "goal": "bed", "success": success,
            "spl": spl, "path_length": 3.0, "geodesic_distance": 2.0, "steps": 10,
            "failure": None if success else "Timeout", "error": None, **extra}


def test_a_torn_last_line_is_cut_off_and_a_lost_newline_restored(tmp_path):
    path = tmp_path / "results.jsonl"
    whole = [json.dumps(result("s", str(i), True, 0.5)) + "\n" for i in range(3)]
    path.write_text("".join(whole[:2]) + whole[2][:20])
    assert [x["episode_id"] for x in load_results(path)] == ["0", "1"]
    assert path.read_text().endswith(whole[2][:20]), "no repair without repair=True"
    assert len(load_results(path, repair=True)) == 2
    assert path.read_text() == "".join(whole[:2])
    path.write_text("".join(whole)[:-1])
    assert len(load_results(path, repair=True)) == 3
    assert path.read_text() == "".join(whole)


def test_damage_before_the_last_line_and_repeated_episodes_are_refused(tmp_path):
    path = tmp_path / "results.jsonl"
    line = json.dumps(result("s", "0", True)) + "\n"
    path.write_text(line + "{not json\n" + line.replace('"0"', '"1"'))
    with pytest.raises(ValueError, match="line 2 is not a result line .*delete that line"):
        load_results(path)
    path.write_text(line + '{"episode_id": "1"}\n' + line.replace('"0"', '"2"'))
    with pytest.raises(ValueError, match=r"line 2 is not a result line \(no 'scene_id'\)"):
        load_results(path)
    path.write_text(line + line)
    with pytest.raises(ValueError, match="appears twice"):
        load_results(path)


def test_summary_counts_errors_as_failures_and_leaves_eos_undefined_at_sr_zero():
    from effinav.eval.summary import summarize_run

    lines = [result("a", "0", True, 0.8), result("a", "1", False),
             result("b", "0", False, failure=OTHERS, error="SceneUnavailableError: x"),
             result("b", "1", False, evidence={"vlm_errors": 2})]
    summary = summarize_run(lines, {"agent": "frontier"})
    assert summary["SR"] == 0.25 and summary["SPL"] == pytest.approx(0.2)
    assert summary["EoS"] == pytest.approx(0.8)
    assert summary["per_scene"]["b"]["EoS"] is None
    assert summary["eos_across_scenes"]["scenes_without_eos"] == ["b"]
    assert summary["failures"] == {"Constraint Map": 0, "Semantic Understanding": 0,
                                   "Category Mismatch": 0, "Timeout": 2, OTHERS: 1}
    assert summary["errors"] == 1 and summary["episodes_with_vlm_errors"] == 1
    assert summary["agent"] == "frontier"


def test_eval_has_help_with_an_example(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["eval", "--help"])
    assert exit_info.value.code == 0
    assert "example:" in capsys.readouterr().out


@pytest.mark.parametrize("success", [True, False])
def test_report_and_plots_cope_with_all_successes_or_none(success, tmp_path):
    from effinav.eval.plots import write_plots
    from effinav.eval.report import render_report
    from effinav.eval.summary import summarize_run

    summary = summarize_run([result("a", "0", success, 0.7 if success else 0.0)],
                            {"agent": "random", "vlm": None})
    assert "| **Avg** |" in render_report(summary)
    for path in write_plots(summary, tmp_path):
        assert path.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_a_replay_hands_over_in_every_episode(tmp_path):
    """--vlm-then reaches the workers: an empty replay handed over to the stand-in is the
    stand-in's run (without it every question would fail and the agent fall back)."""
    episodes = tmp_path / "far.json.gz"
    write_episodes(episodes, make_episodes()[2:3])  # far: the agent must decide
    empty = tmp_path / "none.jsonl"
    empty.write_text("")
    runs = {}
    for name, flags in (("oracle", ["--vlm", "oracle"]),
                        ("handed", ["--vlm", f"replay:{empty}", "--vlm-then", "oracle"])):
        out = tmp_path / name
        assert cli_main(["eval", "--episodes", str(episodes), "--agent", "effinav", *flags,
                         "--workers", "1", "--max-steps", "150", "--out", str(out)]) == 0
        runs[name] = lines_of(out)[0]
    handed = json.loads((tmp_path / "handed" / "run.json").read_text())
    assert handed["vlm_then"] == "oracle" and handed["vlm_stand_in"] is True
    assert runs["oracle"]["vlm_calls"] > 0
    for key in ("spl", "steps", "vlm_calls", "path_length"):
        assert runs["handed"][key] == runs["oracle"][key], key
