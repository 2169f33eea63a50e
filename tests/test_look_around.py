"""Look-around decisions: module a over the four views of a spin, and spins away from home.

Real rendered frames, map, planner and the oracle stand-in; the house is small enough to
know which way the only way on lies.
"""

from __future__ import annotations

import numpy as np

from effinav.agents.effinav_agent import EffiNavAgent, EffiNavConfig
from effinav.envs.sim_env import SimEnv
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.sim.config import SimConfig
from effinav.types import Pose
from effinav.vlm.oracle import OracleVLM, house_room_lookup
from tests.sim_fixtures import two_room_house


def first_decision(effinav: EffiNavConfig):
    """Start in the bedroom of the two-room house facing its west wall (the doorway to the
    kitchen is behind); step the agent until it first decides where to explore."""
    house = two_room_house()
    env = SimEnv(house, SimConfig(width=160, height=120))
    oracle = OracleVLM(room_lookup=house_room_lookup(house))
    agent = EffiNavAgent(oracle, GroundTruthDetector(), effinav=effinav)
    agent.reset("refrigerator")
    observation = env.reset_to(Pose(1.0, 2.0, np.pi))
    for _ in range(20):
        action, trace = agent.act(observation)
        if trace.mode == "explore":
            return agent, trace
        observation = env.step(action)
    raise AssertionError("the agent never decided where to explore")


def test_the_decision_after_the_spin_sees_the_doorway_behind_the_robot():
    agent, trace = first_decision(EffiNavConfig())
    ego = [x for x in trace.exchanges if x.module == "ego"]
    assert ego, trace.reason
    assert "over 4 views" in trace.reason
    assert "behind" in ego[0].prompt
    assert len(ego[0].images) >= 1
    assert ego[0].candidate not in trace.candidate_ids  # not a region of the current view
    assert trace.destination_cells is not None and np.mean(trace.destination_cells[:, 0]) > 4.0
    assert "kitchen" in ego[0].raw_answer


def test_without_the_views_the_wall_ahead_leaves_only_the_frontier():
    _, trace = first_decision(EffiNavConfig(use_look_around_views=False))
    assert not any(x.module == "ego" for x in trace.exchanges)
    assert trace.reason.startswith("fallback")


def test_spins_again_only_away_from_earlier_spins():
    from tests.test_agents import generated_episode, oracle_for, run

    house, episode = generated_episode(6)
    for spacing in (2.0, 0.0):
        traces = []
        agent = EffiNavAgent(oracle_for(house), GroundTruthDetector(),
                             effinav=EffiNavConfig(look_around_spacing=spacing))
        run(agent, house, episode, max_steps=150, traces=traces)
        spots = agent.spin_spots
        looks = [t for t in traces if t.reason.startswith("looking around")]
        if spacing == 0.0:
            assert len(spots) == 1 and not looks
            continue
        assert len(spots) >= 2
        cut_short = 12 * (len(spots) - 1) - len(looks)
        assert 0 <= cut_short < 12  # 12 turns a spin; only the last may stop early ...
        if cut_short:  # ... when it sees the goal: the step after its last turn approaches
            last_turn = max(i for i, t in enumerate(traces) if t.mode == "spin")
            assert traces[last_turn + 1].mode == "approach"
        for i, spot in enumerate(spots[1:], start=1):
            assert min(np.hypot(*(spot - earlier)) for earlier in spots[:i]) >= spacing


def test_the_frontier_agent_looks_around_only_when_asked():
    from effinav.agents.frontier import FrontierAgent
    from tests.test_agents import generated_episode, run

    house, episode = generated_episode(6)
    counts = {}
    for spacing in (0.0, 2.0):
        agent = FrontierAgent(GroundTruthDetector())
        agent.config.look_around_spacing = spacing
        run(agent, house, episode, max_steps=150)
        counts[spacing] = len(agent.spin_spots)
    assert counts[0.0] == 1 and counts[2.0] >= 2
