# Paper case 2 as RTK sensors see it, each controller with its EKF (beyond the paper; docs/sensing.md):
# GNSS 1 cm + a wandering 1 cm bias at 10 Hz, dual-antenna heading 0.3 deg, a MEMS gyro at 100 Hz.
base: straight_triangle.yaml
name: straight_triangle_rtk
sensors: rtk
controller: {estimator: ekf}
