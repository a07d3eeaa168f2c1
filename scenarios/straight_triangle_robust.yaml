# Paper case 2 (straight_triangle.yaml: its path, vessels, limits, gains and disturbance) with the
# robust configuration of the same law (docs/robust.md): a faster LVTD, lvtd_rr 90 instead of 30
# (less lag inside eq. (34)'s loop; lvtd_rr * control_period must stay below 1), and the
# followers' formation frame from the leader's heading through a 2 s tracking filter and the
# leader's velocity through a 2 s complementary filter (formation.py).  For the exact state; with RTK sensing see straight_triangle_robust_rtk.yaml.
# scripts/levers.sh measures each change against the paper's configuration.
# forward_only: alpha_u floored at +alpha_u_min after eq. (18), so that no vessel backs onto
# its slot and then sails astern with its heading flipped (docs/robust.md counts the runs
# that do without it).
name: straight_triangle_robust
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
controller: {observer_bandwidth: [10.0, 10.0, 10.0], lvtd_rr: 90.0, alpha_u_min: 0.1, anti_windup: false,
             leader_heading_filter_s: 2.0, leader_velocity_filter_s: 2.0, forward_only: true}
vessels:
  - name: leader
    role: leader
    initial: {x: 0.0, y: -4.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 4.0, k2: 10.0, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 22.0, lambda3: 18.0,
            eta1: 0.1, eta2: 0.10, eps1: 0.20, eps2: 0.20, C: 10.0}
    limits: {tau_u_max: 30.0, tau_r_max: 10.0, dtau_u_max: 350.0, dtau_r_max: 120.0}
  - name: follower_1
    role: follower
    offset: {L: 5.0, theta: 5*pi/12}
    initial: {x: -3.0, y: -9.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 6.0, k2: 12.0, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 30.0, lambda3: 20.0,
            eta1: 0.1, eta2: 0.02, eps1: 0.21, eps2: 0.21, C: 10.0}
    limits: {tau_u_max: 40.0, tau_r_max: 20.0, dtau_u_max: 350.0, dtau_r_max: 180.0}
  - name: follower_2
    role: follower
    offset: {L: 5.0, theta: -5*pi/12}
    initial: {x: 6.0, y: -8.0, psi: pi/2, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 6.0, k2: 12.0, T1: 0.00001, T2: 0.00001, lambda1: 0.0001, lambda2: 15.0, lambda3: 15.0,
            eta1: 0.1, eta2: 0.02, eps1: 0.22, eps2: 0.22, C: 10.0}
    limits: {tau_u_max: 40.0, tau_r_max: 15.0, dtau_u_max: 320.0, dtau_r_max: 180.0}
