# The search space of case 1's robust configuration under RTK sensing (docs/robust.md):
#   scripts/tune.sh scenarios/circle_parallel_robust.yaml --condition rtk --space scenarios/spaces/robust_rtk.yaml ...
# Every vessel's position-loop gains (eq. 18), the sway/yaw surface (eq. 25, 33) and the
# p filter (eq. 29); the leader's own smoothing constant C last (it overrides the leader's);
# the LVTD; the followers' filters of the leader's heading and acceleration (formation.py).
gains.k1: {low: 1.0, high: 10.0}
gains.k2: {low: 1.0, high: 10.0}
gains.C: {low: 1.0, high: 300.0, log: true}
gains.lambda2: {low: 3.0, high: 40.0, log: true}
gains.lambda3: {low: 0.1, high: 5.0, log: true}
gains.eta1: {low: 0.02, high: 1.0, log: true}
gains.eta2: {low: 0.02, high: 1.0, log: true}
gains.T2: {low: 0.05, high: 1.0, log: true}
vessels.leader.gains.C: {low: 1.0, high: 300.0, log: true}
controller.lvtd_rr: {low: 10.0, high: 95.0, log: true}
controller.leader_heading_filter_s: {low: 0.5, high: 8.0}
controller.leader_accel_filter_s: {low: 0.1, high: 8.0, log: true}
