"""The nearest-frontier agent: the paper's real-world baseline.

Spin, then drive to the frontier nearest by path, again and again, until the goal is detected
and reached. It is the ExploringAgent with its default exploration rule and nothing else.
"""

from __future__ import annotations

from effinav.agents.exploring import ExploringAgent


class FrontierAgent(ExploringAgent):
    name = "frontier"
