"""A fake Unitree Go2 on a DDS domain, for tests: run as a script, never imported by pytest.

It publishes rt/sportmodestate at 50 Hz from a point-mass robot that integrates the last
SportClient Move (a command older than 0.5 s counts as zero, as on the robot) and records
every sport request (api id 1008 = Move, 1003 = StopMove) as a JSON line in --log, with the
arrival time, so a test can see which commands arrived and when.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--interface", default="lo")
    parser.add_argument("--log", required=True)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--start", default="1.0,2.0,0.5", help="x,y,yaw in the odometry frame")
    args = parser.parse_args()
    from unitree_sdk2py.core.channel import (
        ChannelFactoryInitialize,
        ChannelPublisher,
        ChannelSubscriber,
    )
    from unitree_sdk2py.idl.default import unitree_go_msg_dds__SportModeState_
    from unitree_sdk2py.idl.unitree_api.msg.dds_ import Request_
    from unitree_sdk2py.idl.unitree_go.msg.dds_ import SportModeState_

    ChannelFactoryInitialize(args.domain, args.interface)
    x, y, yaw = (float(v) for v in args.start.split(","))
    command = {"vx": 0.0, "vy": 0.0, "vyaw": 0.0, "t": 0.0}
    lock = threading.Lock()
    log = open(args.log, "a", buffering=1)

    def on_request(request) -> None:
        api, parameter = int(request.header.identity.api_id), request.parameter
        now = time.time()
        log.write(json.dumps({"api_id": api, "parameter": parameter, "t": now}) + "\n")
        with lock:
            if api == 1008:
                p = json.loads(parameter)
                command.update(vx=p["x"], vy=p["y"], vyaw=p["z"], t=now)
            elif api == 1003:
                command.update(vx=0.0, vy=0.0, vyaw=0.0, t=now)

    requests = ChannelSubscriber("rt/api/sport/request", Request_)
    requests.Init(on_request, 10)
    state = ChannelPublisher("rt/sportmodestate", SportModeState_)
    state.Init()
    print("ready", flush=True)
    end, last = time.time() + args.duration, time.time()
    while time.time() < end:
        now = time.time()
        dt, last = now - last, now
        with lock:
            fresh = now - command["t"] < 0.5
            vx, vy, vyaw = (command[k] if fresh else 0.0 for k in ("vx", "vy", "vyaw"))
        x += (vx * math.cos(yaw) - vy * math.sin(yaw)) * dt
        y += (vx * math.sin(yaw) + vy * math.cos(yaw)) * dt
        yaw = math.atan2(math.sin(yaw + vyaw * dt), math.cos(yaw + vyaw * dt))
        sample = unitree_go_msg_dds__SportModeState_()
        sample.position = [x, y, 0.3]
        sample.imu_state.rpy = [0.0, 0.0, yaw]
        state.Write(sample)
        time.sleep(0.02)
    return 0


if __name__ == "__main__":
    sys.exit(main())
