# Paper case 1 (circle_parallel.yaml: its path, vessels, limits and disturbance) on RTK sensing
# through the EKF, with the robust configuration of the same law tuned for it (docs/robust.md):
# the observer's sway estimate in v'_f through a slow sway channel of the observer
# (observer_bandwidth[1]: a current or wind turning with the vessel is slow, the sensors'
# noise is not), the leader with gains of its own (a guidance constant C of 206
# against the followers' 29), and the followers' formation frame from the leader's heading
# through a filter (formation.py; the tuner's was a 0.78 s tracker).  Tuned from this file as it was at commit
# b0b1993 with those two options set (observer_bandwidth[1] = 0.1), 111 trials x 12 runs, the
# best trial rounded:
#   scripts/tune.sh scenarios/circle_parallel_robust_rtk.yaml --condition rtk \
#       --space scenarios/spaces/robust_rtk_roles.yaml --runs 12 --trials 111 --final-runs 100
# Then, set by hand from Monte Carlo probes, the EKF's sway disturbance as a slow random walk
# (estimator_disturbance_rate[1] = 0.1 N/sqrt(s) instead of 1; its row in docs/robust.md), and
# with it the observer's sway channel at 0.15 1/s instead of the tuner's 0.047 (docs/robust.md).
# Then the leader's integral of its path error (leader_position_integral, within 0.3 m of its
# path): a current on the circle leaves the leader no steady offset (docs/robust.md); 0.045
# 1/s^2 since the stiffer surge loop below (was 0.03).
# scripts/levers.sh --robust _robust_rtk --condition rtk measures each change against the paper's.
# The leader's integral in its reference form (position_integral_form: reference: a
# correction of the reference's velocity and acceleration, docs/method.md), which the
# sea wants (docs/robust.md).
# forward_only: alpha_u floored at +alpha_u_min after eq. (18), so that no vessel backs onto
# its slot and then sails astern with its heading flipped (docs/robust.md counts the runs
# that do without it).
# observer_bandwidth[2] = 40 1/s: the observer's (eq. 9) yaw channel four times the paper's 10 1/s,
# which lags the 0.5 rad/s yaw disturbance by about 5 % of it; that lag swings the leader's
# heading, and each slot 5 m away with it (set by hand from Monte Carlo probes; docs/robust.md).
# soft_start_s: k1, k2 of eq. (18) rise from 0 over the first seconds, so the start 2 m off
# does not kick the yaw moment to its limit and back; and eta1 = 2.0 1/s (the tuner's 0.304
# was inside its range, 0.02-1): the surge loop's error decays 6.6 times faster, so a follower
# outside the circle catches up with its slot sooner, and in the sea the errors are lower
# too (both set by hand from Monte Carlo probes; docs/robust.md, "A soft start and a
# stiffer surge loop").
# The heading filter in its complementary form over 3.0 s (the leader's yaw rate carries its
# turns and its yaw swing, where the 0.78 s tracker overshot them), and with it the soft
# start over 12 s instead of 8 (set by hand from Monte Carlo probes; docs/robust.md, "A
# complementary heading filter (case 1)").
name: circle_parallel_robust_rtk
duration: 200.0            # [s]
control_period: 0.01       # [s] (not given in the paper)
plant_substeps: 1
seed: 0
lvtd: true
band_m: 0.2
reference: {type: circle, radius: 20.0, omega: 0.05, center: [0.0, 0.0]}
# d = [1 + 4 sin(0.5 t), 0.8 sin(0.01 t), 1 + 4 sin(0.5 t)]  [N, N, N m]
disturbance:
  surge: {bias: 1.0, terms: [{amplitude: 4.0, omega: 0.5}]}
  sway:  {bias: 0.0, terms: [{amplitude: 0.8, omega: 0.01}]}
  yaw:   {bias: 1.0, terms: [{amplitude: 4.0, omega: 0.5}]}
model: {m11: 25.8, m22: 33.8, m33: 2.76, d11: 12.0, d11_abs: 2.5, d22: 17.0, d22_abs: 4.5, d33: 0.5, d33_abs: 0.1}
sensors: rtk
controller: {observer_bandwidth: [10.0, 0.15, 40.0], lvtd_rr: 30.0, alpha_u_min: 0.1, anti_windup: false,
             estimator: ekf, estimator_disturbance_rate: [3.0, 0.1, 3.0], leader_heading_filter_s: 3.0, leader_heading_filter_form: complementary,
             sway_estimate_in_vdot: true, soft_start_s: 12.0, forward_only: true,
             leader_position_integral: 0.045, position_integral_form: reference}
vessels:
  - name: leader
    role: leader
    initial: {x: -5.0, y: -25.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 6.76, k2: 4.97, T1: 0.1, T2: 0.406, lambda1: 0.0001, lambda2: 30.1, lambda3: 0.345,
            eta1: 2.0, eta2: 0.339, eps1: 0.010, eps2: 0.010, C: 206.0}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
  - name: follower_1
    role: follower
    offset: {L: 5.0, theta: pi/2}
    initial: {x: -6.0, y: -22.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 7.20, k2: 8.43, T1: 0.1, T2: 0.438, lambda1: 0.0001, lambda2: 27.5, lambda3: 0.712,
            eta1: 2.0, eta2: 0.339, eps1: 0.010, eps2: 0.010, C: 29.2}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 300.0, dtau_r_max: 200.0}
  - name: follower_2
    role: follower
    offset: {L: 5.0, theta: -pi/2}
    initial: {x: -6.0, y: -32.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 7.20, k2: 8.43, T1: 0.1, T2: 0.438, lambda1: 0.0001, lambda2: 27.5, lambda3: 0.712,
            eta1: 2.0, eta2: 0.339, eps1: 0.016, eps2: 0.016, C: 29.2}
    limits: {tau_u_max: 30.0, tau_r_max: 15.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
