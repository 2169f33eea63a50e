"""The map the agent would hold with exact odometry: ground truth for the oracle stand-in.

Under odometry drift a wall seen again from a drifted pose lands beside the cells that earlier
frames mapped it on, and those earlier frames saw through the new place, so it does not count
as an obstacle there. The oracle's wall rule (a region that ends on a wall the map already
holds opens onto no new space) then takes a bare wall the robot has looked at before for open
space, a mistake no VLM looking at the picture makes. So the agent keeps, for stand-ins only,
this second map: the same frames with the same depth, each integrated at its true pose. The
agent never reads it; the oracle asks it what the pixels show (``OracleContext.true_map``).
What the top-down check image shows (explored space, the green projection) stays the agent's
own drifted map, as a VLM would see it.
"""

from __future__ import annotations

import copy
import dataclasses

from effinav.mapping.config import MapConfig
from effinav.mapping.topdown import TopDownMap
from effinav.trace import MapLayers
from effinav.types import Observation


class TrueFrameMap:
    """Built lazily: while every frame's odometry is exact the agent's own map is the truth,
    so nothing is kept (runs with exact sensors pay nothing and answer as before); at the
    first frame whose ``pose`` differs from its ``true_pose`` the agent's map so far is copied
    and from then on each frame is integrated at its true pose. Collision marks made after
    that go only to the agent's map: they are not something a camera shows."""

    def __init__(self) -> None:
        self._map: TopDownMap | None = None

    def see(self, observation: Observation, agent_map: TopDownMap | None,
            config: MapConfig | None = None) -> None:
        """Take in one frame, before the agent integrates it into ``agent_map`` (built with
        ``config``, used when there is no agent map to start from)."""
        true_pose = observation.true_pose
        if true_pose is None:
            return
        if self._map is None:
            if true_pose == observation.pose:
                return
            self._map = copy.deepcopy(agent_map) if agent_map is not None else TopDownMap(config)
        self._map.update(dataclasses.replace(observation, pose=true_pose))

    def layers(self) -> MapLayers | None:
        """The map's layers, in the true frame; None while the odometry has been exact."""
        return None if self._map is None else self._map.layers()
