"""A detector that never fires: for mapping real frames when no VLM is there to ground goals.

The frontier agent needs *some* detector. In the simulator the ground truth serves; on real
frames only a real VLM can detect, and without one (``--vlm oracle``, the offline default)
the honest answer is "nothing seen", so the agent maps and explores and never claims a find.
"""

from __future__ import annotations

from effinav.trace import Detection
from effinav.types import Observation


class NoDetector:
    """``detect`` always returns no detection."""

    def __repr__(self) -> str:
        return "NoDetector()"

    def detect(self, observation: Observation, goal: str) -> list[Detection]:
        return []
