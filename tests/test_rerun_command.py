"""Every recording keeps the ``effinav run`` command that runs its episode again: run, that
command gives the same run, for an episode of ``effinav run`` and for one an evaluation ran.

Real parts: the CLI in-process and in worker processes, the built-in simulator, recordings
read back with Rerun's reader, ``effinav compare``.
"""

from __future__ import annotations

import argparse
import shlex

from app.cli import main
from app.commands.compare import compare
from app.recording_reader import Recording, episode_info, exchanges
from app.rerun_command import rerun_command, run_provenance, setting_flags
from effinav.config import resolve, to_dict
from effinav.episodes import write_episodes
from effinav.settings import RunConfig
from tests.test_eval import lines_of, make_episodes


def command_of(path) -> list[str]:
    return episode_info(Recording(path))["command"]


def assert_same_run(a, b):
    summary = compare(Recording(a), Recording(b))
    assert summary["first_divergence"] is None
    assert summary["a"]["steps"] == summary["b"]["steps"]
    assert summary["a"]["spl"] == summary["b"]["spl"]


def test_settings_travel_as_set_flags_that_read_back_the_same():
    config = RunConfig()
    config.episode.max_steps = 123
    config.agent.stop_in_sight = True
    config.sim.depth_noise_std = 0.015
    config.effinav.fallback_thresholds = [4.0, 2.5]
    flags = setting_flags(config)
    assert flags.count("--set") == 4 and "episode.max_steps=123" in flags
    overrides = [flag for flag in flags if flag != "--set"]
    assert to_dict(resolve(RunConfig(), None, overrides)) == to_dict(config)
    assert setting_flags(RunConfig()) == []


def test_a_runs_command_runs_it_again(tmp_path, monkeypatch, capsys):
    """Relative files become absolute (the command works from anywhere), the settings of a
    --config file travel as --set flags, and inspect prints the command."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tuned.yaml").write_text("agent:\n  redecide_every: 15\n")
    assert main(["run", "--env", "sim", "--agent", "effinav", "--vlm", "oracle:0.3", "--goal",
                 "bed", "--seed", "5", "--config", "tuned.yaml", "--max-steps", "200",
                 "--out", "first.rrd"]) == 0
    command = command_of(tmp_path / "first.rrd")
    assert command[:2] == ["effinav", "run"] and "--config" not in command
    assert "agent.redecide_every=15" in command and "episode.max_steps=200" in command
    assert main(["inspect", "first.rrd"]) == 0
    assert f"run again: {shlex.join(command)}\n" in capsys.readouterr().out
    (tmp_path / "tuned.yaml").unlink()  # not needed any more
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main([*command[1:], "--out", "again.rrd"]) == 0
    assert_same_run(tmp_path / "first.rrd", elsewhere / "again.rrd")
    assert compare(Recording(tmp_path / "first.rrd"),
                   Recording(elsewhere / "again.rrd"))["set_up"] == []
    # compare says what a run was changed in, here a setting nobody meant to change.
    assert main([*command[1:], "--set", "episode.max_steps=150", "--out", "short.rrd"]) == 0
    assert main(["compare", str(tmp_path / "first.rrd"), "short.rrd"]) == 0
    assert ("Set up differently (a -> b): config episode.max_steps 200 -> 150."
            in capsys.readouterr().out)


def test_an_evaluated_episodes_command_runs_it_alone(tmp_path):
    """Both houses number their episodes "0" and "1": the command names the scene too, and
    the random agent's seed (drawn per episode from the evaluation's) travels with it."""
    episodes = tmp_path / "two.json.gz"
    write_episodes(episodes, make_episodes()[:4])
    out = tmp_path / "random"
    assert main(["eval", "--episodes", str(episodes), "--agent", "random", "--seed", "4",
                 "--workers", "2", "--max-steps", "25", "--record", "all",
                 "--out", str(out)]) == 0
    line = next(x for x in lines_of(out) if x["scene_id"] == "generated/2")
    command = command_of(line["recording"])
    assert command[command.index("--scene-id") + 1] == "generated/2"
    assert "--seed" in command and "--vlm" not in command  # the random agent asks no VLM
    again = tmp_path / "again.rrd"
    assert main([*command[1:], "--out", str(again)]) == 0
    assert_same_run(line["recording"], again)


def test_an_evaluated_effinav_episode_keeps_its_vlm_and_settings(tmp_path):
    episodes = tmp_path / "one.json.gz"
    write_episodes(episodes, make_episodes()[2:3])  # a long one: it decides
    out = tmp_path / "effinav"
    assert main(["eval", "--episodes", str(episodes), "--agent", "effinav", "--vlm",
                 "oracle:0.3", "--workers", "1", "--max-steps", "60", "--set",
                 "agent.redecide_every=10", "--record", "all", "--out", str(out)]) == 0
    (line,) = lines_of(out)
    assert exchanges(Recording(line["recording"]))  # the stand-in was asked
    command = command_of(line["recording"])
    assert "--seed" not in command  # refused with --episodes for this agent
    assert command[command.index("--vlm") + 1] == "oracle:0.3"
    assert "agent.redecide_every=10" in command
    again = tmp_path / "again.rrd"
    assert main([*command[1:], "--out", str(again)]) == 0
    assert_same_run(line["recording"], again)


def test_a_live_run_keeps_no_command_and_a_frontier_run_no_vlm_flags():
    args = argparse.Namespace(agent="frontier", vlm="oracle", vlm_url="http://x",
                              detector="auto", env="sim", seed=3)
    assert run_provenance(args, RunConfig(), rerunnable=False) == {"vlm": None,
                                                                   "command": None}
    assert rerun_command(args, RunConfig(), asks_vlm=False) == [
        "effinav", "run", "--env", "sim", "--seed", "3", "--agent", "frontier"]


def test_a_local_models_folder_is_named_by_absolute_path_and_a_model_name_as_given(
        tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tiny-qwen").mkdir()
    args = argparse.Namespace(agent="effinav", vlm="transformers", vlm_model="tiny-qwen")
    command = rerun_command(args, RunConfig(), asks_vlm=True)
    assert command[command.index("--vlm-model") + 1] == str(tmp_path / "tiny-qwen")
    args.vlm, args.vlm_model = "openai", "Qwen/Qwen2.5-VL-7B-Instruct"
    command = rerun_command(args, RunConfig(), asks_vlm=True)
    assert command[command.index("--vlm-model") + 1] == "Qwen/Qwen2.5-VL-7B-Instruct"
