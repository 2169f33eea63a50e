"""Drives the fake Go2 over DDS, for tests: a turn, then a long step a test interrupts.

Prints ``pose x y yaw`` after the turn and ``driving`` when the long step starts; on SIGINT
the KeyboardInterrupt unwinds through Go2Robot, which must send the stop on its way out.
"""

from __future__ import annotations

import sys

from effinav.robots.go2 import DdsTransport, Go2Robot
from effinav.robots.go2_control import Go2ControlConfig
from effinav.types import Action


def main() -> int:
    domain = int(sys.argv[1])
    config = Go2ControlConfig(action_timeout_s=60.0)
    # A generous RPC timeout: on a loaded test machine the fake's StopMove reply can take
    # longer than the robot's 0.5 s, and the SDK then prints its own complaint on stdout.
    with Go2Robot(DdsTransport("lo", domain, rpc_timeout_s=5.0), config) as robot:
        reason = robot.execute(Action.TURN_LEFT)
        pose = robot.pose()
        print(f"pose {pose.x:.4f} {pose.y:.4f} {pose.yaw:.4f} {reason}", flush=True)
        robot.config.forward_distance = 50.0  # long enough to be interrupted mid-way
        print("driving", flush=True)
        robot.execute(Action.MOVE_FORWARD)
    return 0


if __name__ == "__main__":
    sys.exit(main())
