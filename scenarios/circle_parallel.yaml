# Paper case 1: circular parallel formation (Section 4.1, Tables 1 and 2).
# Leader path eq. (45): x_d = 20 sin(0.05 t), y_d = -20 cos(0.05 t).
# Followers abreast, 5 m to port and to starboard (theta from the leader's stern,
# L_x = -L cos(theta), L_y = L sin(theta); docs/method.md).
name: circle_parallel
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
controller: {observer_bandwidth: [10.0, 10.0, 10.0], lvtd_rr: 30.0, alpha_u_min: 0.1, anti_windup: false}
vessels:
  - name: leader
    role: leader
    initial: {x: -5.0, y: -25.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 4.0, k2: 4.0, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 25.0, lambda3: 0.550,
            eta1: 0.10, eta2: 0.10, eps1: 0.010, eps2: 0.010, C: 10.0}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
  - name: follower_1
    role: follower
    offset: {L: 5.0, theta: pi/2}
    initial: {x: -6.0, y: -22.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 4.1, k2: 4.1, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 30.0, lambda3: 0.055,
            eta1: 0.10, eta2: 0.10, eps1: 0.010, eps2: 0.010, C: 10.0}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 300.0, dtau_r_max: 200.0}
  - name: follower_2
    role: follower
    offset: {L: 5.0, theta: -pi/2}
    initial: {x: -6.0, y: -32.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 5.0, k2: 5.0, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 28.0, lambda3: 0.018,
            eta1: 0.14, eta2: 0.14, eps1: 0.016, eps2: 0.016, C: 10.0}
    limits: {tau_u_max: 30.0, tau_r_max: 15.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
