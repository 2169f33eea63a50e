"""Settings are checked once resolved: every numeric setting of every section has bounds, and a
value outside them (from a YAML file or ``--set``) is one ConfigError naming the dotted key."""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from pathlib import Path

import pytest

from effinav.config import Bound, ConfigError, check_settings, describe, resolve
from effinav.mapping.config import MapConfig
from effinav.settings import RunConfig, require_matching_body


def numeric_settings(config, prefix=""):
    """(dotted key, section class, field name, type hint) of every int / float / tuple setting."""
    hints = typing.get_type_hints(type(config))
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            yield from numeric_settings(value, f"{prefix}{f.name}.")
        elif hints[f.name] in (int, float) or isinstance(value, tuple):
            yield f"{prefix}{f.name}", type(config), f.name, hints[f.name]


SETTINGS = list(numeric_settings(RunConfig()))


def outside(bound: Bound) -> float:
    """A value just outside ``bound`` (below its low end)."""
    return bound.low if bound.low_open else bound.low - 1


def test_the_defaults_pass_their_own_checks():
    check_settings(RunConfig())


def test_every_numeric_setting_declares_its_bounds():
    """A new setting without bounds would let a nonsense value through to a crash mid-run."""
    unbounded = [key for key, cls, name, _ in SETTINGS
                 if name not in getattr(cls, "BOUNDS", {}) and not name.endswith("seed")]
    assert not unbounded, f"settings without BOUNDS: {unbounded}"


@pytest.mark.parametrize("key, cls, name, hint",
                         [s for s in SETTINGS if s[2] in getattr(s[1], "BOUNDS", {})],
                         ids=lambda s: s if isinstance(s, str) else "")
def test_a_value_below_a_bound_is_refused_naming_the_key(key, cls, name, hint):
    bound = cls.BOUNDS[name]
    value = outside(bound)
    text = f"[{value}]" if hint not in (int, float) else str(value)
    with pytest.raises(ConfigError, match=rf"^config key '{key}' must be"):
        resolve(RunConfig(), None, [f"{key}={text}"])
    if bound.high != math.inf:  # and above the top, where there is one
        with pytest.raises(ConfigError, match=rf"^config key '{key}' must be in"):
            resolve(RunConfig(), None, [f"{key}={bound.high + 1}"])


def test_nan_is_outside_every_bound():
    with pytest.raises(ConfigError, match="'agent.reach_distance' must be > 0, got nan"):
        resolve(RunConfig(), None, ["agent.reach_distance=.nan"])


@pytest.mark.parametrize("overrides, message", [
    (["sim.depth_min=6"], "'sim.depth_min' must be below depth_max = 5, got 6"),
    (["agent.map.obstacle_min_height=1.5"],
     "'agent.map.obstacle_min_height' must be below obstacle_max_height = 1.5, got 1.5"),
    (["agent.map.wall_min_height=1.5"],
     "'agent.map.wall_min_height' must be below obstacle_max_height = 1.5, got 1.5"),
    (["agent.map.wall_foot_height=1.3"],
     "'agent.map.wall_foot_height' must lie above obstacle_min_height = 0.1 and at most "
     "wall_min_height = 1.2, got 1.3"),
    (["go2.max_linear_speed=0.04"],
     "'go2.min_linear_speed' must be at most max_linear_speed = 0.04, got 0.05"),
    (["agent.turn_deg=15"],  # the default 12 turns would spin half a circle
     "'agent.spin_turns' = 12 turns of agent.turn_deg = 15 make 180 degrees, not a full look "
     "around; set agent.spin_turns=24 (or 0 for no spin) and agent.max_idle_decisions=24"),
    (["agent.turn_deg=15", "agent.spin_turns=0"],  # the last look before giving up, too
     "'agent.max_idle_decisions' = 12 turns of agent.turn_deg = 15 make 180 degrees, not a "
     "full last look around; set agent.max_idle_decisions=24"),
])
def test_rules_between_settings_name_the_key(overrides, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        resolve(RunConfig(), None, overrides)


@pytest.mark.parametrize("overrides", [
    ["agent.turn_deg=15", "agent.spin_turns=24", "agent.max_idle_decisions=24"],
    ["agent.turn_deg=15", "agent.spin_turns=0", "agent.max_idle_decisions=30"],
    ["agent.turn_deg=7", "agent.spin_turns=52", "agent.max_idle_decisions=52"],  # 364 degrees
    ["agent.turn_deg=45"],  # 12 turns of 45 degrees: more than a circle is fine
])
def test_a_spin_of_at_least_a_full_circle_or_none_is_accepted(overrides):
    config = resolve(RunConfig(), None, overrides)
    assert config.agent.spin_turns * config.agent.turn_deg in (0, 360, 364, 540)
    assert config.agent.max_idle_decisions * config.agent.turn_deg >= 360


def test_a_yaml_file_is_checked_too(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("agent:\n  map:\n    pixel_stride: 0\n")
    with pytest.raises(ConfigError, match="'agent.map.pixel_stride' must be >= 1, got 0"):
        resolve(RunConfig(), path)


def test_a_section_built_in_code_is_checked_on_construction():
    with pytest.raises(ValueError, match="'map.resolution' must be > 0"):
        MapConfig(resolution=0.0)


def test_effinav_config_lists_each_settings_bounds():
    rows = {key: doc for key, _, doc in describe(RunConfig())}
    assert rows["agent.turn_deg"].endswith("(must be in (0, 180])")
    assert rows["go2.watchdog_s"].endswith("(must be > 0)")
    assert "must be" not in rows["sim.seed"]


@pytest.mark.parametrize("content, message", [
    (b"just a sentence\n", "config file {path} must be a mapping of sections"),
    (b"sim: 3\n", "config section 'sim' must be a mapping of keys to values, got int 3"),
    (b"\xff\xfe\x00binary", "config file {path} is not valid YAML"),
    (b"agent:\n  turn_deg: 30\n   bad: 1\n",  # PyYAML's own text ran over four lines
     "config file {path} is not valid YAML: mapping values are not allowed here (line 3, "
     "column 7)"),
])
def test_a_config_file_of_the_wrong_shape_is_named(tmp_path, content, message):
    path = tmp_path / "c.yaml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=re.escape(message.format(path=path))):
        resolve(RunConfig(), path)


@pytest.mark.parametrize("body, overrides, message", [
    ("sim", ["sim.turn_deg=15"],
     "'sim.turn_deg' = 15 does not match 'agent.turn_deg' = 30: the agent must plan with the "
     "turn the body makes"),
    ("sim", ["sim.forward_step=0.1"], "'sim.forward_step' = 0.1 does not match"),
    ("go2", ["go2.forward_distance=0.3"], "'go2.forward_distance' = 0.3 does not match"),
    ("go2", ["go2.turn_angle_deg=20"], "'go2.turn_angle_deg' = 20 does not match"),
])
def test_the_agent_must_plan_with_the_bodys_turn_and_step(body, overrides, message):
    config = resolve(RunConfig(), None, overrides)
    with pytest.raises(ConfigError, match=re.escape(message)):
        require_matching_body(config, body)
    other = "go2" if body == "sim" else "sim"
    require_matching_body(config, other)  # the other body is not this run's
    agent_side = [o.replace(f"{body}.", "agent.").replace("turn_angle_deg", "turn_deg")
                  .replace("forward_distance", "forward_step") for o in overrides]
    turns = [float(o.split("=")[1]) for o in agent_side if o.startswith("agent.turn_deg=")]
    spin = [f"agent.{key}={math.ceil(360 / t)}" for t in turns  # still full circles
            for key in ("spin_turns", "max_idle_decisions")]
    require_matching_body(resolve(RunConfig(), None, overrides + agent_side + spin), body)


SHIPPED = Path(__file__).resolve().parents[1] / "configs"


@pytest.mark.parametrize("name", sorted(p.name for p in SHIPPED.glob("*.yaml")))
def test_every_shipped_config_file_resolves(name):
    """A file in configs/ whose key was renamed fails here, not in a user's run."""
    resolve(RunConfig(), SHIPPED / name)


def test_the_noise_file_is_the_readme_tables_flags():
    readme = (SHIPPED.parent / "README.md").read_text(encoding="utf-8")
    table = readme[readme.index("**With Kinect-like sensor noise.**"):]
    flags = re.findall(r"--set\s+(sim\.[a-z_]+=[0-9.a-z]+)", table[:table.index("|")])
    assert len(flags) == 4
    from_flags = resolve(RunConfig(), overrides=flags)
    from_file = resolve(RunConfig(), SHIPPED / "kinect-like-noise.yaml")
    assert from_file == from_flags != RunConfig()
