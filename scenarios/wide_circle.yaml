# Beyond the paper: case 1 on a circle wide and slow enough for large formations.
# Radius 100 m at 0.005 rad/s (0.5 m/s on the path). A follower L_y metres abeam
# flies a circle of radius 100 + L_y, so at most (100 + L_y) 0.005 m/s; with the
# hull's top speed near 1.65 m/s (tau_u_max = 30 N: (12 + 2.5 u) u = 30) slots up
# to about 200 m abeam are feasible.  (On the paper's 20 m circle at 0.05 rad/s,
# a slot 15 m abeam already needs 1.75 m/s.)
# The follower takes case 2's follower_1 gains and limits, and followers do not feed
# the leader's yaw acceleration forward (controller.leader_yaw_accel_feedforward):
# in a 20-follower V that term, times a slot up to 42 m from the leader, is what
# keeps the far followers from converging (docs/robustness.md).
base: circle_parallel.yaml
name: wide_circle
duration: 300.0
reference: {type: circle, radius: 100.0, omega: 0.005, center: [0.0, 0.0]}
controller: {leader_yaw_accel_feedforward: false}
vessels:
  - name: leader
    role: leader
    initial: {x: -5.0, y: -105.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 4.0, k2: 4.0, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 25.0, lambda3: 0.550,
            eta1: 0.10, eta2: 0.10, eps1: 0.010, eps2: 0.010, C: 10.0}
    limits: {tau_u_max: 30.0, tau_r_max: 20.0, dtau_u_max: 150.0, dtau_r_max: 100.0}
  - name: follower_1
    role: follower
    offset: {L: 5.0, theta: pi/2}
    initial: {x: -6.0, y: -102.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
    gains: {k1: 6.0, k2: 12.0, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 30.0, lambda3: 20.0,
            eta1: 0.10, eta2: 0.10, eps1: 0.010, eps2: 0.010, C: 10.0}
    limits: {tau_u_max: 40.0, tau_r_max: 20.0, dtau_u_max: 350.0, dtau_r_max: 180.0}
