"""``effinav live``: the agent on the real robot, through the same runner and logger as the sim.

Without ``--allow-motion`` it is a dry run: Kinect frames (and Go2 odometry, when a robot is
attached) go through perception, mapping and the decisions, every chosen action is logged,
and the base gets no velocity command. With it, each action is driven closed-loop on
odometry with speed limits and a watchdog, and the robot is stopped at the end of the run, on
Ctrl-C and on any error (effinav.robots.go2). ``--recording FILE.mkv`` stands in for the
live Kinect, so the whole path runs without a camera attached.
"""

from __future__ import annotations

import json
import sys

from app.agent_setup import add_agent_args, build_agent, check_agent_args
from app.commands.common import (
    DEFAULT_CAMERA_HEIGHT,
    DEFAULT_GOAL,
    add_config_args,
    add_parser,
    add_run_output_args,
    int_from_to,
    positive_float,
    recording_text,
    resolve_run_config,
)
from app.commands.run import exit_code, run_recorded
from app.real_setup import RealSetup, real_episode, real_goal
from app.rerun_command import run_provenance
from app.sinks import SinkOptions, add_sink_args, check_sink_args
from effinav.robots.go2_control import Go2ControlConfig
from effinav.settings import require_matching_body

DEFAULT_INTERFACE = "eth0"


def register(sub) -> None:
    parser = add_parser(
        sub, "live", "Run the agent on the Go2 + Azure Kinect (a dry run unless --allow-motion).",
        'effinav live --robot go2 --camera kinect --goal "teddy bear" --agent effinav '
        "--vlm openai --vlm-url http://127.0.0.1:8000/v1 --serve",
    )
    parser.add_argument("--robot", default="go2", choices=("go2", "none"),
                        help="go2: odometry (and, with --allow-motion, motion) from a Unitree "
                             "Go2 over DDS; none: camera only (default go2)")
    parser.add_argument("--camera", default="kinect", choices=("kinect",),
                        help="the RGB-D camera (default kinect)")
    parser.add_argument("--recording", metavar="FILE.mkv",
                        help="play this Kinect recording instead of the live camera")
    parser.add_argument("--goal", help=f"what to find, free text (default {DEFAULT_GOAL})")
    parser.add_argument("--allow-motion", action="store_true",
                        help="let the robot move (default: a dry run that only perceives and "
                             "decides)")
    parser.add_argument("--network-interface", default=None,
                        help="the interface wired to the Go2 (192.168.123.x; default "
                             f"{DEFAULT_INTERFACE})")
    parser.add_argument("--dds-domain", type=int_from_to(0, 232), default=None,
                        help="DDS domain id of the Go2, 0-232 (default 0)")
    parser.add_argument("--camera-height", type=positive_float, default=DEFAULT_CAMERA_HEIGHT,
                        help=f"camera height above the floor, metres (default "
                             f"{DEFAULT_CAMERA_HEIGHT})")
    add_run_output_args(parser)
    add_agent_args(parser, default="effinav")
    add_sink_args(parser)
    add_config_args(parser)
    parser.set_defaults(handler=main)


def main(args) -> int:
    config = resolve_run_config(args)
    check_sink_args(args)  # before the camera and the robot are opened
    if args.robot == "none":
        given = [flag for flag, value in (("--allow-motion", args.allow_motion or None),
                                          ("--network-interface", args.network_interface),
                                          ("--dds-domain", args.dds_domain))
                 if value is not None]
        if given:
            raise ValueError(f"{' and '.join(given)} {'needs' if len(given) == 1 else 'need'} "
                             "--robot go2 (--robot none drives no robot)")
    if args.robot == "go2":
        require_matching_body(config, "go2")
    check_agent_args(args, has_ground_truth=False)
    agent = build_agent(args, config, has_ground_truth=False)
    setup = build_live_setup(args, config.go2)
    sinks = SinkOptions.from_args(args, default_name=f"live-{args.agent}-"
                                                     f"{setup.recording_name}")
    try:
        outcome = run_recorded(setup, agent, config, f"live-{args.agent}",
                               sinks if sinks.any else None,
                               about=run_provenance(args, config, has_ground_truth=False,
                                                    rerunnable=False))
    finally:
        setup.env.close()  # stops the robot, whatever happened
    env = setup.env
    outcome.extra.update({
        "motion": bool(args.allow_motion),
        "actions": [a.name.lower() for a in env.actions],
        "action_outcomes": list(env.outcomes),
    })
    if args.json:
        print(json.dumps(outcome.as_json()))
    else:
        print(f"{outcome.stop_reason}: {outcome.steps} steps "
              f"({'moved' if args.allow_motion else 'dry run, no motion'}), "
              f"{recording_text(outcome.recording)}")
    if outcome.stop_reason == "interrupted":
        print("interrupted: the robot was stopped", file=sys.stderr)
    return exit_code(outcome)


def build_live_setup(args, control: Go2ControlConfig) -> RealSetup:
    """The goal, then the camera (a missing recording or SDK fails before the robot is
    touched), then the robot, driven with ``control`` (the run config's ``go2`` section); the
    camera is closed again if the robot cannot connect."""
    from effinav.envs.robot_env import RobotEnv
    from effinav.robots.kinect_bridge import open_kinect

    goal = real_goal(args.goal)  # an empty one fails before any device is opened
    camera = open_kinect(args.recording)
    robot = None
    try:
        if args.robot == "go2":
            from effinav.robots.go2 import DdsTransport, Go2Robot

            transport = DdsTransport(args.network_interface or DEFAULT_INTERFACE,
                                     args.dds_domain or 0)
            robot = Go2Robot(transport, control)
            robot.connect()
    except BaseException:
        camera.close()
        raise
    env = RobotEnv(camera, robot, allow_motion=args.allow_motion,
                   camera_height=args.camera_height)
    source = (f"Kinect recording `{args.recording}`" if args.recording else "live Kinect")
    source += f", {'Go2 odometry' if robot else 'no robot'}"
    source += ", **motion allowed**" if args.allow_motion else ", dry run (no motion)"
    scene = "live/go2" if robot else "live/camera"
    return RealSetup(episode=real_episode(scene, goal), env=env, source=source)
