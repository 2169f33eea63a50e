"""The effinav command end to end: real subprocesses, real files, real recordings."""

from __future__ import annotations

import json
import os
import socket
import statistics
import subprocess
import sys

import pytest

from tests.conftest import PROJECT_ROOT, shared_path

SUMMARY_KEYS = {"success", "spl", "steps", "path_length", "geodesic_distance", "collisions",
                "recording"}


def effinav(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=PROJECT_ROOT,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("command", ["demo", "run", "episodes", "bench", "config"])
def test_every_subcommand_has_help_with_an_example(command):
    result = effinav(command, "--help")
    assert result.returncode == 0, result.stderr
    assert "example:" in result.stdout and "effinav" in result.stdout


def test_the_demo_runs_a_whole_effinav_episode_and_says_how_to_read_it(tmp_path):
    """The quick start's first command (``./quickstart.sh demo`` runs ``effinav demo``)."""
    from app.commands.inspect import summarise
    from app.recording_reader import Recording

    out = tmp_path / "demo.rrd"
    result = effinav("demo", "--out", str(out))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[0].startswith("demo: the effinav agent (VLM: the offline oracle stand-in) found")
    assert lines[1] == f"open it with: rerun {out}   (or: effinav replay {out} --serve)"
    assert lines[2] == f"where its choices lost most: effinav inspect {out} --costliest 3"
    report = summarise(Recording(out), costliest=3)
    assert report["outcome"]["success"] and report["exchanges"]  # the stand-in was asked
    assert 1 <= len(report["choices"]) <= 3
    assert {e["step"] for e in report["exchanges"]} <= {c["step"] for c in report["choices"]}


def test_run_frontier_prints_one_line_json_summary(tmp_path):
    out = tmp_path / "run.rrd"
    result = effinav("run", "--env", "sim", "--agent", "frontier", "--goal", "bed", "--seed", "7",
                     "--max-steps", "200", "--json", "--out", str(out))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1
    summary = json.loads(lines[0])
    assert SUMMARY_KEYS <= set(summary)
    assert summary["recording"] == str(out) and out.stat().st_size > 10_000
    assert 0 < summary["steps"] <= 200
    assert summary["geodesic_distance"] > 0
    assert summary["success"] is True and 0 < summary["spl"] <= 1


def test_run_without_json_ends_with_one_readable_line():
    result = effinav("run", "--env", "sim", "--agent", "frontier", "--goal", "bed", "--seed", "7",
                     "--max-steps", "3", "--no-save")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == (
        "failure: 3 steps, SPL 0.000, no recording file")


def test_run_effinav_multi_goal_adds_subtasks():
    result = effinav("run", "--env", "sim", "--agent", "effinav", "--vlm", "oracle",
                     "--goals", "bed,toilet,bed", "--seed", "2", "--json", "--no-save")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["recording"] is None
    subtasks = summary["subtasks"]
    assert [t["goal"] for t in subtasks] == ["bed", "toilet", "bed"]
    assert set(subtasks[0]) == {"goal", "success", "spl", "from_memory"}
    assert subtasks[2]["from_memory"] is True and subtasks[2]["spl"] >= 0.8


def test_run_procthor_house(tmp_path):
    houses = shared_path("procthor", "houses-train.jsonl.gz")
    assets = shared_path("procthor", "asset-database.json")
    result = effinav("run", "--env", "procthor", "--houses", str(houses), "--assets", str(assets),
                     "--house-index", "0", "--agent", "frontier", "--goal", "bed",
                     "--max-steps", "30", "--json", "--out", str(tmp_path / "p.rrd"))
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["scene_id"] == "procthor/houses-train.jsonl.gz/0"
    assert summary["steps"] <= 30


def test_houses_alone_mean_a_procthor_house(tmp_path):
    """Without --env procthor, --houses and --house-index were ignored: a generated house ran."""
    houses = shared_path("procthor", "houses-train.jsonl.gz")
    assets = shared_path("procthor", "asset-database.json")
    result = effinav("run", "--houses", str(houses), "--assets", str(assets), "--house-index",
                     "3", "--max-steps", "2", "--json", "--no-save")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["scene_id"] == "procthor/houses-train.jsonl.gz/3"


def test_episodes_make_info_and_run_stored_episode(tmp_path):
    path = tmp_path / "eps.json.gz"
    made = effinav("episodes", "make", "--generated", "2", "--per-house", "2", "--seed", "5",
                   "--out", str(path))
    assert made.returncode == 0, made.stderr
    info = json.loads(effinav("episodes", "info", str(path), "--json").stdout)
    assert info["episodes"] == 4 and sum(info["scenes"].values()) == 4
    assert sum(info["categories"].values()) == 4
    result = effinav("run", "--episodes", str(path), "--episode-id", "1", "--agent", "random",
                     "--seed", "7", "--max-steps", "5", "--json", "--out", str(tmp_path / "e.rrd"))
    assert result.returncode == 0, result.stderr  # the seed seeds the random agent
    assert json.loads(result.stdout)["episode_id"] == "1"
    frontier = effinav("run", "--episodes", str(path), "--episode-id", "1", "--seed", "7",
                       "--max-steps", "5", "--no-save")
    assert frontier.returncode == 2 and "--seed draws a house and its start, and --episodes " \
        "gives them" in frontier.stderr  # the stored episode ran, the seed was ignored


def test_an_episode_id_two_scenes_share_needs_the_scene(tmp_path):
    """HM3D's val_mini numbers the episodes of both its scenes alike, and ``--episode-id``
    used to run the first scene's without a word; now the id is refused as ambiguous, and
    ``--scene-id`` (the scene id, or the scene file's name) says which."""
    from effinav.episodes import write_episodes
    from tests.test_eval import make_episodes

    path = tmp_path / "two.json.gz"
    episodes = make_episodes()[:4]  # houses 1 and 2, both with episodes "0" and "1"
    write_episodes(path, episodes)
    ambiguous = effinav("run", "--episodes", str(path), "--episode-id", "1", "--no-save")
    assert ambiguous.returncode == 2
    assert ("episode id '1' is in 2 scenes of" in ambiguous.stderr
            and "(generated/1, generated/2): add --scene-id" in ambiguous.stderr)
    result = effinav("run", "--episodes", str(path), "--scene-id", "generated/2",
                     "--episode-id", "1", "--max-steps", "3", "--no-save", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["scene_id"] == "generated/2"
    unknown = effinav("run", "--episodes", str(path), "--scene-id", "generated/9", "--no-save")
    assert unknown.returncode == 2
    assert "--scene-id generated/9: no episode of" in unknown.stderr
    real = "../shared/data/habitat/objectnav_hm3d_v2_val_mini/val_mini.json.gz"
    result = effinav("run", "--env", "habitat", "--episodes", real, "--scenes-dir",
                     str(tmp_path), "--episode-id", "3", "--no-save")
    assert result.returncode == 2 and "(TEEsavR23oF, wcojb4TFT35)" in result.stderr
    result = effinav("run", "--env", "habitat", "--episodes", real, "--scenes-dir",
                     str(tmp_path), "--scene-id", "wcojb4TFT35", "--episode-id", "3",
                     "--no-save")
    assert result.returncode == 2 and "00802-wcojb4TFT35" in result.stderr  # chosen; no scene


def test_episodes_make_hidden_start_marks_every_episode(tmp_path):
    """The flag reaches the maker from the command line and survives the Habitat file."""
    from effinav.episodes import read_episodes

    path = tmp_path / "hidden.json.gz"
    made = effinav("episodes", "make", "--generated", "2", "--per-house", "2", "--seed", "5",
                   "--hidden-start", "--out", str(path))
    assert made.returncode == 0, made.stderr
    episodes = read_episodes(path)
    assert episodes and all(e.info["goal_hidden_from_start"] is True for e in episodes)


def test_episodes_make_min_path_ratio_reaches_the_maker_and_info_shows_it(tmp_path):
    from effinav.episodes import read_episodes

    path = tmp_path / "habitat-like.json.gz"
    made = effinav("episodes", "make", "--generated", "2", "--per-house", "3", "--seed", "5",
                   "--min-path-ratio", "1.05", "--out", str(path))
    assert made.returncode == 0, made.stderr
    ratios = [e.info["geodesic_to_euclid_ratio"] for e in read_episodes(path)]
    assert ratios and sum(r < 1.05 for r in ratios) <= 1
    shown = effinav("episodes", "info", str(path))
    assert f"geodesic_to_euclid_ratio: median {statistics.median(ratios):.2f}" in shown.stdout


def test_habitat_info_reads_real_val_mini():
    """Habitat's own ratio (info geodesic over Euclidean distance to the object's centre):
    HM3D's generator rejected near-straight-line episodes, and it shows."""
    split = shared_path("habitat", "objectnav_hm3d_v2_val_mini", "val_mini.json.gz")
    info = json.loads(effinav("episodes", "info", str(split), "--json").stdout)
    assert info["episodes"] == 30 and len(info["scenes"]) == 2
    assert 1.02 < info["geodesic_to_euclid_ratio"]["min"] < 1.04
    assert 1.0 <= info["geodesic_distance"]["min"] < info["geodesic_distance"]["median"]


def test_running_a_habitat_episode_says_the_mesh_is_missing(tmp_path):
    split = shared_path("habitat", "objectnav_hm3d_v2_val_mini", "val_mini.json.gz")
    result = effinav("run", "--episodes", str(split), "--max-steps", "5",
                     "--out", str(tmp_path / "h.rrd"))
    assert result.returncode == 2
    assert "mesh is not" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize("args, words", [
    (["run", "--goal", "unicorn"], "unknown category"),
    (["run", "--goal", ""], "--goal is empty; name a category"),  # was a silent "bed"
    (["run", "--goals", "bed,,sofa"], "--goals 'bed,,sofa' has an empty name (item 2)"),
    (["run", "--goals", ""], "--goals '' has an empty name (item 1)"),
    (["run", "--env", "kinect-playback", "--recording", "clip.mkv", "--goal", " "],
     "--goal is empty"),
    (["live", "--robot", "none", "--agent", "frontier", "--goal", ""],  # before the camera
     "--goal is empty"),
    (["run", "--set", "sim.nope=1"], "unknown config key 'sim.nope'"),
    (["run", "--set", "sim.width=0", "--max-steps", "2"], "width"),
    (["run", "--set", "agent.turn_deg=0", "--max-steps", "2"],  # was a ZeroDivisionError
     "config key 'agent.turn_deg' must be in (0, 180], got 0.0"),
    (["episodes", "info", "/nonexistent.json.gz"], "error: no file at /nonexistent.json.gz"),
    (["episodes", "make", "--houses", "/nonexistent.jsonl.gz", "--assets",
      str(shared_path("procthor", "asset-database.json")), "--out", "x.json.gz"],
     "error: no file at /nonexistent.jsonl.gz"),  # was "[Errno 2] No such file or ..."
    (["episodes", "make", "--generated", "1", "--min-path-ratio", "0.9", "--out", "x.json.gz"],
     "argument --min-path-ratio: must be at least 1, got 0.9"),
    (["episodes", "make", "--generated", "1", "--min-distance", "-1", "--out", "x.json.gz"],
     "argument --min-distance: must be at least 0, got -1"),
    (["episodes", "make", "--generated", "1", "--min-distance", "40", "--out", "x.json.gz"],
     "--min-distance 40 is above --max-distance 30: no episode could be drawn"),
    (["episodes", "merge", "only.json.gz", "--out", "m.json.gz"], "needs two or more files"),
    (["episodes", "make", "--generated", "1", "--categories", "bed,,sofa", "--out", "x.json.gz"],
     "--categories 'bed,,sofa' has an empty name (item 2)"),  # was "unknown category ''"
    (["episodes", "make", "--generated", "1", "--assets", "a.json", "--out", "x.json.gz"],
     "--assets goes with --houses"),  # was ignored
    (["episodes", "make", "--generated", "1", "--out", "/proc/x.json.gz"],  # before the draw
     "--out /proc/x.json.gz: cannot write there"),
    (["run", "--seed", "-1"], "argument --seed: must be at least 0, got -1"),
    (["run", "--rooms", "0"], "argument --rooms: must be from 1 to 10, got 0"),  # num_rooms
    (["run", "--scenes-dir", "/tmp", "--max-steps", "2"],  # these three were ignored
     "--scenes-dir is where --env habitat finds its scenes; this run's env is sim"),
    (["run", "--episode-id", "3", "--max-steps", "2"],
     "--episode-id picks an episode of --episodes file, which is not given"),
    (["run", "--scene-id", "x", "--max-steps", "2"],
     "--scene-id picks a scene of --episodes file, which is not given"),
    (["run", "--assets", "a.json", "--max-steps", "2"], "--assets goes with --houses"),
    (["run", "--no-save", "--max-steps", "2"],  # with the --out every run line here gets
     "--no-save writes no recording file and --out"),
    (["run", "--bind", "0.0.0.0", "--max-steps", "2"],  # served nobody
     "--bind says how --serve serves: add --serve, or leave it out"),
    (["replay", "x.rrd", "--grpc-port", "9000", "--web-port", "9001"],
     "--grpc-port and --web-port say how --serve serves"),
    (["live", "--robot", "none", "--agent", "frontier", "--server-memory-limit", "1GiB"],
     "--server-memory-limit says how --serve serves"),  # before the camera is opened
    (["run", "--segmenter", "mobilesam", "--max-steps", "2"],  # the gt detector cuts no masks
     "--segmenter mobilesam is never used: it cuts the masks of --detector vlm, and this run's "
     "detector is gt"),
    (["run", "--segmenter", "sam2", "--max-steps", "2"],
     "unknown segmenter 'sam2'; expected one of depth, mobilesam[:path]"),
    (["run", "--env", "sim", "--camera-height", "0.5", "--max-steps", "2"],  # was ignored
     "--camera-height is for real frames (--env kinect-playback)"),
    (["run", "--houses", str(shared_path("procthor", "houses-train.jsonl.gz")), "--assets",
      str(shared_path("procthor", "asset-database.json")), "--rooms", "3", "--max-steps", "2"],
     "--rooms sizes the generated house of --env sim"),  # was ignored
    (["live", "--robot", "none", "--network-interface", "eth9", "--agent", "frontier"],
     "--network-interface needs --robot go2"),  # was ignored
    (["live", "--dds-domain", "300"], "argument --dds-domain: must be from 0 to 232, got 300"),
    (["live", "--camera-height", "-1"], "argument --camera-height: must be above 0, got -1"),
    (["run", "--record", "all", "--max-steps", "2"],  # eval's flag, once read as --recording
     "unrecognized arguments: --record all"),
    (["run", "--set", "sim.turn_deg=15", "--max-steps", "2"],  # the agent would plan 30
     "'sim.turn_deg' = 15 does not match 'agent.turn_deg' = 30"),
    (["eval", "--compare", "a", "b", "--episodes", "e.json.gz", "--limit", "5", "--set",
      "agent.turn_deg=30"],  # the three were ignored
     "--compare prints two finished runs and runs nothing, so --episodes, --limit, --set would "
     "be ignored: leave them out"),
    (["eval", "--compare", "a", "b", "--agent", "effinav", "--detector", "vlm"],
     "so --agent, --detector would be ignored"),
    (["eval", "--episodes", str(shared_path("habitat", "objectnav_hm3d_v2_val_mini",
                                            "val_mini.json.gz")), "--agent", "effinav",
      "--detector", "vlm", "--out", "o"],  # was an error line in every episode
     "the oracle stand-in cannot detect objects"),
    (["eval", "--episodes", str(shared_path("habitat", "objectnav_hm3d_v2_val_mini",
                                            "val_mini.json.gz")), "--seed", "3", "--out", "o"],
     "--seed seeds the random agent; the frontier agent draws nothing"),  # was ignored
    (["eval", "--episodes", "e.json.gz", "--out", "o", "--workers", "0"],
     "argument --workers: must be at least 1, got 0"),
    (["episodes", "make", "--generated", "0", "--out", "x.json.gz"],
     "argument --generated: must be at least 1, got 0"),
    (["run", "--agent", "effinav", "--vlm-timeout", "-1", "--max-steps", "2"],
     "argument --vlm-timeout: must be above 0, got -1"),
    (["run", "--vlm-timeout", "nan", "--max-steps", "2"],
     "argument --vlm-timeout: must be above 0"),
    (["run", "--agent", "effinav", "--vlm", "replay:nothere.jsonl", "--max-steps", "2"],
     "--vlm replay:nothere.jsonl: no answers file there"),
    (["eval", "--episodes", str(shared_path("habitat", "objectnav_hm3d_v2_val_mini",
                                             "val_mini.json.gz")), "--out", "README.md"],
     "--out readme.md: cannot make that folder (file exists)"),
    (["run", "--env", "habitat", "--episodes", str(shared_path(
        "habitat", "objectnav_hm3d_v2_val_mini", "val_mini.json.gz")), "--scenes-dir", ".",
      "--set", "episode.success_in_room=true"],
     "episode.success_in_room is the built-in simulator's rule"),
    (["run", "--env", "sim", "--houses", "h.jsonl.gz", "--max-steps", "2"],
     "--houses loads a procthor house, which --env sim does not"),
    (["run", "--env", "sim", "--recording", "clip.mkv", "--max-steps", "2"],
     "--recording plays a kinect clip, which --env sim does not"),
    (["run", "--recording", "clip.mkv", "--seed", "3"],  # was ignored
     "--seed draws a house and its start, and the kinect clip gives them"),
    (["run", "--house-index", "3", "--max-steps", "2"],
     "--house-index picks a house of --houses: it needs --env procthor"),
    (["run", "--vlm", "openai", "--max-steps", "2"],  # the frontier agent asks no VLM
     "--vlm openai is never asked: the frontier agent makes no vlm decisions"),
    (["run", "--agent", "effinav", "--vlm-url", "http://127.0.0.1:1/v1", "--max-steps", "2"],
     "--vlm-url: --vlm oracle does not read it; it is for --vlm openai"),  # ran the oracle
    (["run", "--agent", "effinav", "--vlm", "oracle", "--vlm-model", "qwen", "--max-steps", "2"],
     "--vlm-model: --vlm oracle does not read it; it is for --vlm openai or --vlm transformers"),
    (["run", "--agent", "effinav", "--vlm-then", "oracle", "--max-steps", "2"],
     "--vlm-then oracle takes over from --vlm replay:file when the file runs out; --vlm oracle "
     "never runs out"),
    (["run", "--agent", "effinav", "--vlm", "replay:README.md", "--vlm-then", "replay:x",
      "--max-steps", "2"],
     "--vlm-then: a replay cannot hand over to another replay"),
    (["run", "--vlm-then", "oracle", "--max-steps", "2"],  # the frontier agent asks no VLM
     "--vlm-then is never asked: the frontier agent makes no vlm decisions"),
    (["run", "--agent", "effinav", "--vlm", "oracle:0.2:x", "--max-steps", "2"],
     "--vlm oracle:0.2:x: the text after the second colon is the seed of the errors"),
    (["run", "--agent", "effinav", "--vlm", "oracle:0:3", "--max-steps", "2"],  # draws nothing
     "--vlm oracle:0:3: a seed draws the errors, and an error rate of 0 makes none"),
    (["run", "--vlm-timeout", "5", "--max-steps", "2"],  # the frontier agent asks no VLM
     "--vlm-timeout is never asked: the frontier agent makes no vlm decisions"),
    (["eval", "--episodes", str(shared_path("habitat", "objectnav_hm3d_v2_val_mini",
                                            "val_mini.json.gz")),
      "--agent", "effinav", "--vlm", "replay:a.jsonl", "--vlm-timeout", "5", "--out", "o"],
     "--vlm-timeout: --vlm replay does not read it"),  # in eval's main process
    (["run", "--agent", "effinav", "--vlm", "openai", "--vlm-url", "http://[::1",
      "--max-steps", "2"], "--vlm-url 'http://[::1' is not an address (invalid ipv6 url)"),
    (["run", "--agent", "effinav", "--vlm", "openai", "--vlm-url", "http://127.0.0.1:1/v1",
      "--max-steps", "2"], "no openai-compatible vlm server answers at http://127.0.0.1:1/v1"),
    (["eval", "--episodes", str(shared_path("habitat", "objectnav_hm3d_v2_val_mini",
                                             "val_mini.json.gz")),
      "--out", "o", "--agent", "effinav", "--vlm", "openai", "--vlm-url",
      "http://127.0.0.1:1/v1"], "no openai-compatible vlm server answers"),
])
def test_bad_input_is_one_clear_line(args, words, tmp_path):
    result = effinav(*args, "--out", str(tmp_path / "x.rrd")) if args[0] == "run" \
        else effinav(*args)
    assert result.returncode == 2, result.stdout + result.stderr
    assert words in result.stderr.lower() or words in result.stderr
    assert "Traceback" not in result.stderr


def test_a_malformed_episode_file_is_one_line_naming_it(tmp_path):
    path = tmp_path / "e.json"
    path.write_text(json.dumps({"episodes": [{"episode_id": "4", "scene_id": "a",
                                              "object_category": "bed", "info": 5}]}))
    for args in (["episodes", "info", str(path)],
                 ["eval", "--episodes", str(path), "--out", str(tmp_path / "run")]):
        result = effinav(*args)
        assert result.returncode == 2, result.stdout + result.stderr
        assert f"{path}: episode '4': a field has the wrong kind of value" in result.stderr
        assert "Traceback" not in result.stderr
    assert not (tmp_path / "run").exists()


def test_episodes_make_writes_no_empty_file(tmp_path):
    out = tmp_path / "none.json.gz"
    result = effinav("episodes", "make", "--generated", "1", "--min-distance", "29",
                     "--out", str(out))
    assert result.returncode == 2, result.stdout + result.stderr
    assert "no episode could be drawn with a goal 29 to 30 m away by path" in result.stderr
    assert not out.exists()


def test_episodes_merge_pools_two_files_under_new_ids(tmp_path):
    split = shared_path("habitat", "objectnav_hm3d_v2_val_mini", "val_mini.json.gz")
    out = tmp_path / "both.json.gz"
    result = effinav("episodes", "merge", str(split), str(split), "--out", str(out))
    assert result.returncode == 0, result.stderr
    one = json.loads(effinav("episodes", "info", str(split), "--json").stdout)
    both = json.loads(effinav("episodes", "info", str(out), "--json").stdout)
    assert both["episodes"] == 2 * one["episodes"] > 0
    assert both["categories"] == {k: 2 * v for k, v in one["categories"].items()}
    refused = effinav("episodes", "merge", str(out), str(split), "--out", str(out))
    assert refused.returncode == 2 and "one of the files to merge" in refused.stderr


def test_an_out_path_that_cannot_be_written_is_named_before_the_run(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    for out, words in ((blocker / "x.rrd", "cannot write there"),
                       (tmp_path, "is a folder; give the name of a file in it")):
        result = effinav("run", "--max-steps", "2", "--out", str(out))
        assert result.returncode == 2 and words in result.stderr, result.stderr
        assert "Traceback" not in result.stderr and "steps" not in result.stdout


def test_a_serve_port_in_use_is_named_before_the_run():
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        result = effinav("run", "--max-steps", "2", "--no-save", "--serve",
                         "--grpc-port", str(port), "--web-port", str(port + 1))
    assert result.returncode == 2, result.stderr
    assert f"--grpc-port {port} on 127.0.0.1 is not free" in result.stderr
    assert "Traceback" not in result.stderr


SERVER_FLAG_ERRORS = [
    (["--grpc-port", "70000"], "argument --grpc-port: must be a port number from 1 to 65535"),
    (["--web-port", "0"], "argument --web-port: must be a port number from 1 to 65535, got 0"),
    (["--grpc-port", "9300", "--web-port", "9300"],
     "--grpc-port and --web-port are both 9300; the gRPC server and the web viewer need"),
    (["--bind", "999.1.1.1"], "--bind 999.1.1.1 is not an address"),
    (["--bind", "192.0.2.7"], "--bind 192.0.2.7 is not an address of this machine"),
    (["--server-memory-limit", "10KB"],  # Rerun says kB; replay died after printing its URL
     "argument --server-memory-limit: must be a size such as 512MiB"),
    (["--server-memory-limit", "150%"], "argument --server-memory-limit: must be from 0 to 100 %"),
]
"""--serve's flags that cannot work, each a traceback or a Rerun thread's log line before;
``effinav replay --serve`` is checked with the same list (tests/test_app_viewer.py)."""


@pytest.mark.parametrize("flags, words", SERVER_FLAG_ERRORS)
def test_serve_flags_that_cannot_work_are_named_before_the_run(flags, words):
    result = effinav("run", "--max-steps", "2", "--no-save", "--serve", *flags)
    assert result.returncode == 2, result.stderr
    assert words in result.stderr and "Traceback" not in result.stderr


def test_config_set_and_file_resolve(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("sim:\n  hfov_deg: 79\nepisode:\n  max_steps: 42\n")
    result = effinav("config", "--config", str(cfg), "--set", "sim.width=320", "--json")
    data = json.loads(result.stdout)
    assert data["sim"]["hfov_deg"] == 79 and data["sim"]["width"] == 320
    assert data["episode"]["max_steps"] == 42


def test_a_reader_that_stops_early_gets_no_traceback():
    """``effinav episodes info F | head -1``: the reader has gone before the output is written."""
    split = shared_path("habitat", "objectnav_hm3d_v2_val_mini", "val_mini.json.gz")
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        writer = subprocess.run(
            [sys.executable, "-m", "app.cli", "episodes", "info", str(split)], cwd=PROJECT_ROOT,
            stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write_end)
    assert writer.returncode == 1
    assert "Traceback" not in writer.stderr and "Error" not in writer.stderr, writer.stderr


def test_a_run_asks_the_vlm_server_once_before_it_starts():
    from tests.test_vlm_openai import FakeServer

    server = FakeServer()
    server.replies = [(200, json.dumps({"data": [{"id": "served-model"}]}).encode(), 0.0)]
    try:
        result = effinav("run", "--agent", "effinav", "--vlm", "openai", "--vlm-url", server.url,
                         "--max-steps", "2", "--no-save", "--json")
    finally:
        server.close()
    assert result.returncode == 0, result.stderr
    assert [r["path"] for r in server.requests] == ["/v1/models"]  # two steps of the spin


def test_memory_limits_are_those_rerun_takes():
    """Checked by hand against Rerun 0.41's viewer: it takes each of the first list and
    refuses each of the second ("Bad --server-memory-limit")."""
    import argparse

    from app.sinks import memory_limit_text

    for text in ("512MiB", "2GiB", "1.5GB", "10kB", "100B", "1 GB", "0", "50%", "0.5%", "100%"):
        assert memory_limit_text(text) == text
    for text in ("10KB", "100", "abc", "512mib", "1G", "1PB", "150%", "-1GB", "infGB"):
        with pytest.raises(argparse.ArgumentTypeError):
            memory_limit_text(text)
