# The built-in simulator with an Azure Kinect's depth limits and noise and a robot's drifting
# odometry: the sensor model of the README's "With Kinect-like sensor noise" table.
#   effinav eval --episodes far-all.json.gz --config configs/kinect-like-noise.yaml ...
sim:
  depth_clip: true           # depth kept within sim.depth_min..depth_max (0.5 to 5 m)
  depth_noise_std: 0.01      # 1 % of the depth, per pixel
  depth_dropout: 0.05        # 5 % of the pixels return nothing
  odometry_noise_std: 0.01   # 1 cm of drift per step on x and y, 0.01 rad per turn
