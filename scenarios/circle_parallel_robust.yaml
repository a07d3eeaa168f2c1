# Paper case 1 (circle_parallel.yaml: its path, vessels, limits and disturbance) with the robust
# configuration of the same law (docs/robust.md): gains found by scripts/tune.sh, the leader's
# k1, k2, lambda2, lambda3 its own (it follows the path, not a slot), the followers' the same
# for both; T1, lambda1, eps1, eps2 are the paper's; and the followers' formation frame from the
# leader's heading through a 1.2 s tracking filter and its acceleration through a 2 s filter
# (formation.py).
# Tuned on the exact state with +-20 % plant error, from this file as it was at commit c3d0f8f,
# with the yaw moment's variation scored against the paper configuration's:
#   scripts/tune.sh scenarios/circle_parallel_robust.yaml --objective effort \
#       --effort-of scenarios/circle_parallel.yaml --space scenarios/spaces/robust_roles.yaml \
#       --runs 12 --trials 60 --final-runs 100
# the best trial (43) rounded, and every vessel's C then raised to 2.6 by hand (from 2.41 and
# the leader's 1.77): the tuner scores the variation's median over Monte Carlo runs, the target
# is the one run without noise (levers.sh's column), where the trial was just above the paper's.
# The acceleration filter then switched on (docs/robust.md: less yaw-moment variation, the
# same errors).
# With RTK sensing see circle_parallel_robust_rtk.yaml.  scripts/levers.sh measures each change
# against the paper's.
# forward_only: alpha_u floored at +alpha_u_min after eq. (18), so that no vessel backs onto
# its slot and then sails astern with its heading flipped (docs/robust.md counts the runs
# that do without it).
name: circle_parallel_robust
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
controller: {observer_bandwidth: [10.0, 10.0, 10.0], lvtd_rr: 30.0, alpha_u_min: 0.1, anti_windup: false,
             leader_heading_filter_s: 1.19, leader_accel_filter_s: 2.0, forward_only: true}
vessels:
  - name: leader
    role: leader
    initial: {x: -5.0, y: -25.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 2.02, k2: 1.67, T1: 0.1, T2: 0.0694, lambda1: 0.0001, lambda2: 22.0, lambda3: 4.14,
            eta1: 0.797, eta2: 0.0428, eps1: 0.010, eps2: 0.010, C: 2.6}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
  - name: follower_1
    role: follower
    offset: {L: 5.0, theta: pi/2}
    initial: {x: -6.0, y: -22.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 2.33, k2: 1.45, T1: 0.1, T2: 0.0694, lambda1: 0.0001, lambda2: 8.98, lambda3: 1.99,
            eta1: 0.797, eta2: 0.0428, eps1: 0.010, eps2: 0.010, C: 2.6}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 300.0, dtau_r_max: 200.0}
  - name: follower_2
    role: follower
    offset: {L: 5.0, theta: -pi/2}
    initial: {x: -6.0, y: -32.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 2.33, k2: 1.45, T1: 0.1, T2: 0.0694, lambda1: 0.0001, lambda2: 8.98, lambda3: 1.99,
            eta1: 0.797, eta2: 0.0428, eps1: 0.016, eps2: 0.016, C: 2.6}
    limits: {tau_u_max: 30.0, tau_r_max: 15.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
