"""A small scripted episode logged through the real EpisodeLogger, for the app tests.

The built-in agents ask no VLM, so the reader, inspect and compare tests need a recording that
holds exchanges, rejected answers and events at known steps. Images are tiny so the tests are
fast; everything else goes through the same logger and sinks as ``effinav run``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.blueprint import episode_blueprint
from app.logger import EpisodeLogger
from app.sinks import SinkOptions, open_recording
from effinav.grid import GridSpec
from effinav.trace import Detection, MapLayers, NotOffered, StepTrace
from effinav.types import Action, CameraIntrinsics, Observation, Pose
from effinav.vlm.base import VQAExchange

STEPS = 6
DECISION_STEP = 2
"""Module a chooses area 1 (or ``choice``), module b rejects it, the frontier takes over
(the first exploration choice, a fallback); region 2 is not offered (explored)."""
LEFT_OUT_STEP = 3
"""Its only region, region 1, is not offered: no reachable cell."""
RETRY_STEP = 4
"""Module a's first summary is unparseable; the retry reads area 2, the second choice."""
COLLISION_STEP = 3
WIDTH, HEIGHT = 64, 48


def observation(step: int) -> Observation:
    rgb = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    rgb[:, :, 0] = np.linspace(0, 255, WIDTH, dtype=np.uint8)
    rgb[:, :, 1] = 20 * step
    depth = np.tile(np.linspace(0.5, 6.0, WIDTH, dtype=np.float32), (HEIGHT, 1))
    return Observation(rgb=rgb, depth=depth, pose=Pose(0.25 * step, 0.0, 0.0),
                       intrinsics=CameraIntrinsics.from_hfov(WIDTH, HEIGHT, 90.0),
                       timestamp=0.5 * step, collided=step == COLLISION_STEP)


def numbered_image(step: int) -> np.ndarray:
    """Stands in for module a's numbered RGB: distinct from the camera frame."""
    image = observation(step).rgb.copy()
    image[10:20, 10:20] = (255, 255, 255)
    return image


def trace_for(step: int, choice: int, left_out: bool = True) -> tuple[Action, StepTrace]:
    trace = StepTrace(mode="spin" if step < DECISION_STEP else "explore",
                      reason=f"scripted step {step}")
    spec = GridSpec(-1.0, -1.0, 0.1, 20, 30)
    explored = np.zeros((20, 30), bool)
    explored[:, : 5 + 3 * step] = True
    trace.map = MapLayers(spec, np.zeros((20, 30), bool), explored.copy(), explored)
    trace.frontiers = np.array([[1.0, 0.5], [1.5, -0.5]])
    trace.path = np.array([[0.25 * step, 0.0], [1.0, 0.5]])
    trace.destination = (1.0, 0.5)
    if step == DECISION_STEP:
        trace.candidates = np.zeros((HEIGHT, WIDTH), np.int32)
        trace.candidates[:, 40:] = 1
        trace.candidates[:, :10] = 2
        trace.candidate_ids, trace.candidate_centres = [1], [(52.0, 24.0)]
        trace.not_offered = [NotOffered(2, "explored", (5.0, 24.0), "ahead"),
                             NotOffered(3, "no map cell", (20.0, 8.0), "to the left")]
        trace.exchanges = [
            VQAExchange("ego", "To find the bed, which area?", [numbered_image(step)],
                        raw_answer=f"Area {choice}.", parsed=choice, accepted=True,
                        latency_s=0.5),
            VQAExchange("check", "Is the coloured area a good option?",
                        [np.full((30, 20, 3), 90, np.uint8)], raw_answer="No.", parsed=False,
                        accepted=True, latency_s=0.25, candidate=choice),
        ]
        trace.event("all_rejected", "every candidate was rejected by the global check")
        trace.event("frontier_fallback", "driving to the nearest frontier", "INFO")
        trace.chose_target = trace.fallback = True
    if step == LEFT_OUT_STEP:
        trace.candidates = np.zeros((HEIGHT, WIDTH), np.int32)
        trace.candidates[:, 40:] = 1
        if left_out:
            trace.not_offered = [NotOffered(1, "unreachable", (52.0, 24.0), "ahead")]
    if step == RETRY_STEP:
        trace.exchanges = [VQAExchange(
            "ego", "To find the bed, which area?", [numbered_image(step)], raw_answer="Two.",
            parsed=2, accepted=True, retries=1, latency_s=1.0,
            anomalies=["attempt 1: summary 'maybe' is not an area number in 1..2"])]
        trace.chose_target = True
        trace.event("replan", "new obstacle cuts the path", "INFO")
        trace.detections = [Detection((5.0, 5.0, 30.0, 40.0), "bed", 0.9)]
        trace.goal_mask = np.zeros((HEIGHT, WIDTH), bool)
        trace.goal_mask[5:40, 5:30] = True
        trace.goal_xy = (1.2, 0.4)
    action = Action.TURN_LEFT if step < DECISION_STEP else Action.MOVE_FORWARD
    return action, trace


def scripted_recording(path: Path, choice: int = 1, stop_reason: str = "agent_stop",
                       goal: str = "bed", left_out: bool = True, astray: bool = False,
                       robot: bool = False) -> Path:
    """Log the scripted episode to ``path``; ``choice`` is module a's pick at DECISION_STEP,
    ``left_out=False`` keeps LEFT_OUT_STEP's region 1, ``astray`` makes RETRY_STEP's pick
    lead away from the goal (the run is otherwise the same), and ``robot`` logs no distance
    to the goal, as on a real robot. Each step drives 0.25 m."""
    stream = open_recording(f"scripted/choice{choice}/0", SinkOptions(out=path),
                            blueprint=episode_blueprint())
    logger = EpisodeLogger(stream)
    logger.log_static("# scripted episode", observation(0), {"goal": goal})
    for step in range(STEPS):
        action, trace = trace_for(step, choice, left_out)
        logger.log_step(step, observation(step), action, trace, metrics=None if robot else
                        {"distance_to_goal": distance_to_goal(step, astray)})
    logger.log_outcome({"success": stop_reason == "agent_stop", "spl": 0.5, "steps": STEPS,
                        "path_length": 1.0, "stop_reason": stop_reason})
    logger.close()
    return path


def distance_to_goal(step: int, astray: bool = False) -> float:
    """0.25 m nearer at every step, or, ``astray``, farther again after RETRY_STEP."""
    if astray and step > RETRY_STEP:
        return 3.0 - 0.25 * (2 * RETRY_STEP - step)
    return 3.0 - 0.25 * step
