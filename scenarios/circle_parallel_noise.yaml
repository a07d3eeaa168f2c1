# Paper case with Gaussian sensor noise on every measured state (beyond the paper):
# the setting in which the LVTD earns its place (docs/reproduction.md).
# Standard deviations [m, rad, m/s, m/s, rad/s]; docs/reproduction.md shows how the result
# changes with the noise level.
base: circle_parallel.yaml
name: circle_parallel_noise
seed: 1
noise: {position: 0.01, heading: 0.0025, surge: 0.005, sway: 0.005, yaw_rate: 0.0025}
