# Case 1's robust configuration on the exact state, with the leader's gains on their own
# (docs/robust.md):
#   scripts/tune.sh scenarios/circle_parallel_robust.yaml --objective effort \
#       --effort-of scenarios/circle_parallel.yaml --space scenarios/spaces/robust_roles.yaml \
#       --runs 12 --trials N
# The study's first trial is the file as given.  Every vessel's position-loop gains (eq. 18),
# sway/yaw surface (eq. 25, 33), switching gains, p filter (eq. 29) and smoothing constant C;
# the leader's own k1, k2, lambda2, lambda3 and C (they override the followers' on the
# leader); the followers' filter of the leader's heading (formation.py).
gains.k1: {low: 1.0, high: 10.0}
gains.k2: {low: 1.0, high: 10.0}
gains.C: {low: 0.5, high: 50.0, log: true}
gains.lambda2: {low: 3.0, high: 40.0, log: true}
gains.lambda3: {low: 0.1, high: 10.0, log: true}
gains.eta1: {low: 0.02, high: 1.0, log: true}
gains.eta2: {low: 0.02, high: 1.0, log: true}
gains.T2: {low: 0.02, high: 0.5, log: true}
vessels.leader.gains.k1: {low: 1.0, high: 10.0}
vessels.leader.gains.k2: {low: 1.0, high: 10.0}
vessels.leader.gains.lambda2: {low: 3.0, high: 40.0, log: true}
vessels.leader.gains.lambda3: {low: 0.1, high: 10.0, log: true}
vessels.leader.gains.C: {low: 0.5, high: 50.0, log: true}
controller.leader_heading_filter_s: {low: 0.5, high: 5.0}
