# Paper case 2 (straight_triangle.yaml) on standalone receivers, the followers' on a moving-base
# RTK to the leader's (docs/sensing.md), through the EKF: straight_triangle_robust_rtk.yaml with
# the leader's position gains k1, k2 down to 1.0 and the followers' k1 up to 6.0, and every EKF assuming
# 0.9 m of noise in a fix (estimator_gnss_std; the fixes' is 0.3 m).
# Every fix carries the leader's wandering receiver error, so the leader steers along its
# path only as well as its receiver knows it; a leader that chases that wander quickly
# makes manoeuvres its followers must copy, and estimates that follow each fix make the
# followers' slots jump with them.  A softer leader and smoother estimates leave them a
# smooth leader (set by hand from Monte Carlo probes; docs/robust.md has the measurements):
#   scripts/levers.sh --robust _robust_mb --condition moving_base --band 1.0 --shipped-only
# With the RTK file's yaw channel of the observer at 40 1/s (docs/robust.md measures it here too),
# its EKF's slow sway disturbance, its complementary heading filter, its lambda2 (the followers'
# 15, the leader's 30), lambda3, its followers' eta1 and C, the leader's acceleration
# unfiltered, and its forward_only: without it follower 2 sails astern, heading flipped, in
# most runs (docs/robust.md counts them).
name: straight_triangle_robust_mb
duration: 200.0            # [s]
control_period: 0.01       # [s] (not given in the paper)
plant_substeps: 1
seed: 0
lvtd: true
band_m: 1.0              # [m] the standalone target's band
reference: {type: line, velocity: [0.5, 0.25], start: [0.0, 0.0]}
disturbance:
  surge: {bias: 1.0, terms: [{amplitude: 4.0, omega: 0.5}]}
  sway:  {bias: 0.0, terms: [{amplitude: 0.8, omega: 0.01}]}
  yaw:   {bias: 1.0, terms: [{amplitude: 4.0, omega: 0.5}]}
model: {m11: 25.8, m22: 33.8, m33: 2.76, d11: 12.0, d11_abs: 2.5, d22: 17.0, d22_abs: 4.5, d33: 0.5, d33_abs: 0.1}
sensors: {preset: standalone, gnss: {moving_base: true}}
controller: {observer_bandwidth: [10.0, 10.0, 40.0], lvtd_rr: 13.1, alpha_u_min: 0.1, anti_windup: false,
             estimator: ekf, estimator_disturbance_rate: [3.0, 0.1, 3.0], estimator_gnss_std: 0.9, leader_heading_filter_s: 3.81, leader_heading_filter_form: complementary,
             leader_velocity_filter_s: 0.131,
             forward_only: true}
vessels:
  - name: leader
    role: leader
    initial: {x: 0.0, y: -4.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 1.0, k2: 1.0, T1: 0.386, T2: 0.462, lambda1: 0.0001, lambda2: 30.0, lambda3: 6.6,
            eta1: 0.418, eta2: 0.162, eps1: 0.265, eps2: 0.0587, C: 189.0}
    limits: {tau_u_max: 30.0, tau_r_max: 10.0, dtau_u_max: 350.0, dtau_r_max: 120.0}
  - name: follower_1
    role: follower
    offset: {L: 5.0, theta: 5*pi/12}
    initial: {x: -3.0, y: -9.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 6.0, k2: 4.51, T1: 0.386, T2: 0.462, lambda1: 0.0001, lambda2: 15.0, lambda3: 6.6,
            eta1: 8.0, eta2: 0.162, eps1: 0.265, eps2: 0.0587, C: 90.0}
    limits: {tau_u_max: 40.0, tau_r_max: 20.0, dtau_u_max: 350.0, dtau_r_max: 180.0}
  - name: follower_2
    role: follower
    offset: {L: 5.0, theta: -5*pi/12}
    initial: {x: 6.0, y: -8.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 6.0, k2: 4.51, T1: 0.386, T2: 0.462, lambda1: 0.0001, lambda2: 15.0, lambda3: 6.6,
            eta1: 8.0, eta2: 0.162, eps1: 0.265, eps2: 0.0587, C: 90.0}
    limits: {tau_u_max: 40.0, tau_r_max: 15.0, dtau_u_max: 320.0, dtau_r_max: 180.0}
