# Paper case 1 (circle_parallel.yaml) on standalone receivers, the followers' on a moving-base
# RTK to the leader's (docs/sensing.md), through the EKF: circle_parallel_robust_rtk.yaml with
# the leader's position gains k1, k2 down to 1.0, and every EKF assuming
# 0.9 m of noise in a fix (estimator_gnss_std; the fixes' is 0.3 m), and without the RTK file's
# leader integral of its path error: the leader's estimate follows its own receiver's wander,
# and integrating that chases it (docs/robust.md).
# Every fix carries the leader's wandering receiver error, so the leader steers along its
# path only as well as its receiver knows it; a leader that chases that wander quickly
# makes manoeuvres its followers must copy, and estimates that follow each fix make the
# followers' slots jump with them.  A softer leader and smoother estimates leave them a
# smooth leader (set by hand from Monte Carlo probes; docs/robust.md has the measurements):
#   scripts/levers.sh --robust _robust_mb --condition moving_base --band 1.0 --shipped-only
# Without the RTK file's forward_only: a follower whose slot jumps with the leader's fixes
# may back onto it (on a moving base the _rtk file and this one hold their followers within
# 1 m after 60 s in 100 of 100 runs with the floor and without it; docs/robust.md).
# With the RTK file's yaw channel of the observer at 40 1/s, its soft start, its eta1 and its
# complementary heading filter.
name: circle_parallel_robust_mb
duration: 200.0            # [s]
control_period: 0.01       # [s] (not given in the paper)
plant_substeps: 1
seed: 0
lvtd: true
band_m: 1.0              # [m] the standalone target's band
reference: {type: circle, radius: 20.0, omega: 0.05, center: [0.0, 0.0]}
# d = [1 + 4 sin(0.5 t), 0.8 sin(0.01 t), 1 + 4 sin(0.5 t)]  [N, N, N m]
disturbance:
  surge: {bias: 1.0, terms: [{amplitude: 4.0, omega: 0.5}]}
  sway:  {bias: 0.0, terms: [{amplitude: 0.8, omega: 0.01}]}
  yaw:   {bias: 1.0, terms: [{amplitude: 4.0, omega: 0.5}]}
model: {m11: 25.8, m22: 33.8, m33: 2.76, d11: 12.0, d11_abs: 2.5, d22: 17.0, d22_abs: 4.5, d33: 0.5, d33_abs: 0.1}
sensors: {preset: standalone, gnss: {moving_base: true}}
controller: {observer_bandwidth: [10.0, 0.15, 40.0], lvtd_rr: 30.0, alpha_u_min: 0.1, anti_windup: false,
             estimator: ekf, estimator_disturbance_rate: [3.0, 0.1, 3.0], estimator_gnss_std: 0.9,
             leader_heading_filter_s: 3.0, leader_heading_filter_form: complementary, sway_estimate_in_vdot: true, soft_start_s: 12.0}
vessels:
  - name: leader
    role: leader
    initial: {x: -5.0, y: -25.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 1.0, k2: 1.0, T1: 0.1, T2: 0.406, lambda1: 0.0001, lambda2: 30.1, lambda3: 0.345,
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
