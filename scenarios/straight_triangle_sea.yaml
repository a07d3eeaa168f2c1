# Paper case 2 in a moderate sea, with RTK sensors and the EKF (beyond the paper; docs/sensing.md).
# The sea of a 1.26 m model, Froude-scaled 1:70 from full scale (speeds by sqrt(70), lengths
# by 70, times by sqrt(70)): a 1-knot current (0.5 m/s -> 0.06 m/s), a Beaufort 5 wind
# (10 m/s -> 1.2 m/s, gusts 0.25 m/s), sea state 4 waves (H_s 2.1 m, T_p 8.4 s -> 0.03 m, 1.0 s).
# The paper's sinusoidal disturbance stays on top.
base: straight_triangle.yaml
name: straight_triangle_sea
sensors: rtk
controller: {estimator: ekf}
environment:
  current: {speed: 0.06, direction: pi/4}                 # [m/s], towards north-east
  wind: {speed: 1.2, direction: pi/2, gust_std: 0.25, gust_time_constant: 5.0}
  waves: {significant_height: 0.03, peak_period: 1.0, direction: pi/3}
