# Paper case 1 with a consumer GNSS receiver (metre-level wandering error, 5 Hz, outages), a
# compass (1 deg) and a MEMS gyro, each controller with its EKF (beyond the paper; docs/sensing.md).
base: circle_parallel.yaml
name: circle_parallel_standalone
sensors: standalone
controller: {estimator: ekf}
