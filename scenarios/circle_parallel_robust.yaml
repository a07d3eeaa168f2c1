# Paper case 1 (circle_parallel.yaml: its path, vessels, limits and disturbance) with the robust
# configuration of the same law (docs/robust.md): the gains found by scripts/tune.sh, the
# leader's k1, k2, lambda2, lambda3 and C its own (it follows the path, not a slot), the
# followers' the same for both; T1, lambda1, eps1, eps2 are the paper's; and the followers'
# formation frame from the leader's heading through a 1 s tracking filter (formation.py).
# Tuned on the exact state with +-20 % plant error, from this file as it was at commit b0b1993,
# 77 trials x 12 runs, the best trial rounded:
#   scripts/tune.sh scenarios/circle_parallel_robust.yaml --objective effort \
#       --space scenarios/spaces/robust_roles.yaml --runs 12 --trials 77 --final-runs 100
# (with the effort objective as it was then: robust plus the yaw moment's variation over the
# file's, without today's penalty above it).
# With RTK sensing see circle_parallel_robust_rtk.yaml.  scripts/levers.sh measures each change
# against the paper's.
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
             leader_heading_filter_s: 1.04}
vessels:
  - name: leader
    role: leader
    initial: {x: -5.0, y: -25.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 4.89, k2: 2.36, T1: 0.1, T2: 0.0977, lambda1: 0.0001, lambda2: 13.3, lambda3: 2.09,
            eta1: 0.537, eta2: 0.349, eps1: 0.010, eps2: 0.010, C: 2.44}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
  - name: follower_1
    role: follower
    offset: {L: 5.0, theta: pi/2}
    initial: {x: -6.0, y: -22.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 2.54, k2: 2.77, T1: 0.1, T2: 0.0977, lambda1: 0.0001, lambda2: 10.4, lambda3: 2.29,
            eta1: 0.537, eta2: 0.349, eps1: 0.010, eps2: 0.010, C: 1.61}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 300.0, dtau_r_max: 200.0}
  - name: follower_2
    role: follower
    offset: {L: 5.0, theta: -pi/2}
    initial: {x: -6.0, y: -32.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 2.54, k2: 2.77, T1: 0.1, T2: 0.0977, lambda1: 0.0001, lambda2: 10.4, lambda3: 2.29,
            eta1: 0.537, eta2: 0.349, eps1: 0.016, eps2: 0.016, C: 1.61}
    limits: {tau_u_max: 30.0, tau_r_max: 15.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
