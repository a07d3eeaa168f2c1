# Paper case 2 (straight_triangle.yaml: its path, vessels, limits and disturbance) on RTK
# sensing through the EKF, with the robust configuration of the same law tuned for it
# (docs/robust.md):
#   scripts/tune.sh scenarios/straight_triangle_robust.yaml --condition rtk \
#       --space scenarios/spaces/robust_rtk_line.yaml --trials 53 --runs 12 --final-runs 100
# run as two tuners on one study (so a rerun samples other trials), its best trial rounded:
# softer position gains than the paper's (a larger C), real low-pass filters (T1, T2 instead
# of Table 4's 1e-5 s and 0.1 s), a slower LVTD, and the followers' filters of the leader's
# heading and velocity (formation.py).  scripts/levers.sh --robust _robust_rtk --condition rtk
# measures each change against the paper's configuration.
# forward_only: alpha_u floored at +alpha_u_min after eq. (18), so that no vessel backs onto
# its slot and then sails astern with its heading flipped (docs/robust.md counts the runs
# that do without it).
# observer_bandwidth[2] = 40 1/s: the observer's (eq. 9) yaw channel four times the paper's 10 1/s, which
# lags the 0.5 rad/s yaw disturbance by about 5 % of it; that lag swings the leader's heading,
# and each slot 5 m away with it (set by hand from Monte Carlo probes; docs/robust.md).
# Also set by hand from Monte Carlo probes (docs/robust.md, "A complementary heading filter"):
# the heading filter in its complementary form (the leader's yaw rate carries its first turn,
# which the tracker form overshoots); eq. (25)'s lambda2 30 and lambda3 6.6 (the sway
# integral's slow root near lambda3/lambda2 = 0.22 1/s instead of the tuner's 0.11); the
# followers' surge reaching gain eta1 at 8 1/s and their C at 90 m^2 (the tuner's 0.418 and
# 103); the leader's acceleration unfiltered (the tuner had 0.98 s).
# Last, as in case 1's file, the EKF's sway disturbance as a slow random walk
# (estimator_disturbance_rate[1] = 0.1 N/sqrt(s) instead of 1), and the followers' lambda2 at
# 15 (the paper's follower 2's; the leader keeps 30): their sway integral's slow root near
# 0.45 1/s, so the last decimetres of a follower's approach close twice as fast (docs/robust.md).
name: straight_triangle_robust_rtk
duration: 200.0            # [s]
control_period: 0.01       # [s] (not given in the paper)
plant_substeps: 1
seed: 0
lvtd: true
band_m: 0.2
reference: {type: line, velocity: [0.5, 0.25], start: [0.0, 0.0]}
disturbance:
  surge: {bias: 1.0, terms: [{amplitude: 4.0, omega: 0.5}]}
  sway:  {bias: 0.0, terms: [{amplitude: 0.8, omega: 0.01}]}
  yaw:   {bias: 1.0, terms: [{amplitude: 4.0, omega: 0.5}]}
model: {m11: 25.8, m22: 33.8, m33: 2.76, d11: 12.0, d11_abs: 2.5, d22: 17.0, d22_abs: 4.5, d33: 0.5, d33_abs: 0.1}
sensors: rtk
controller: {observer_bandwidth: [10.0, 10.0, 40.0], lvtd_rr: 13.1, alpha_u_min: 0.1, anti_windup: false,
             estimator: ekf, estimator_disturbance_rate: [3.0, 0.1, 3.0], leader_heading_filter_s: 3.81, leader_heading_filter_form: complementary,
             leader_velocity_filter_s: 0.131, forward_only: true}
vessels:
  - name: leader
    role: leader
    initial: {x: 0.0, y: -4.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 3.61, k2: 4.51, T1: 0.386, T2: 0.462, lambda1: 0.0001, lambda2: 30.0, lambda3: 6.6,
            eta1: 0.418, eta2: 0.162, eps1: 0.265, eps2: 0.0587, C: 189.0}
    limits: {tau_u_max: 30.0, tau_r_max: 10.0, dtau_u_max: 350.0, dtau_r_max: 120.0}
  - name: follower_1
    role: follower
    offset: {L: 5.0, theta: 5*pi/12}
    initial: {x: -3.0, y: -9.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 3.61, k2: 4.51, T1: 0.386, T2: 0.462, lambda1: 0.0001, lambda2: 15.0, lambda3: 6.6,
            eta1: 8.0, eta2: 0.162, eps1: 0.265, eps2: 0.0587, C: 90.0}
    limits: {tau_u_max: 40.0, tau_r_max: 20.0, dtau_u_max: 350.0, dtau_r_max: 180.0}
  - name: follower_2
    role: follower
    offset: {L: 5.0, theta: -5*pi/12}
    initial: {x: 6.0, y: -8.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 3.61, k2: 4.51, T1: 0.386, T2: 0.462, lambda1: 0.0001, lambda2: 15.0, lambda3: 6.6,
            eta1: 8.0, eta2: 0.162, eps1: 0.265, eps2: 0.0587, C: 90.0}
    limits: {tau_u_max: 40.0, tau_r_max: 15.0, dtau_u_max: 320.0, dtau_r_max: 180.0}
