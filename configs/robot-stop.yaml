# Stop further in than the simulator's defaults: with noisy depth and drifting odometry some
# default stops land just outside the 1 m success distance. In the simulator with Kinect-like
# noise this raised SR by 3 to 3.5 points at about the same SPL (docs/quality-log.md,
# "Stopping further in"); not the default, as it lengthens every approach with exact sensors.
#   effinav live --robot go2 ... --config configs/robot-stop.yaml
agent:
  reach_distance: 0.6
  stop_distance_max: 0.75
