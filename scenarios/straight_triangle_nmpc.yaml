# The paper's case with the nmpc baseline law (docs/comparison.md), its gains tuned by
# scripts/compare.sh --trials 10 --tune-runs 4 --runs 4 --duration 80 (10 Optuna trials of 4 runs, 80 s each,
# the same budget as every law's); scripts/compare.sh uses them when it does not tune.
base: straight_triangle.yaml
name: straight_triangle_nmpc
controller:
  law: nmpc
  nmpc: {period: 0.1, horizon: 20, q_pos: 1.0, q_vel: 0.2561255872776275, q_r: 0.17538232373118048, r_rate: 0.006218230782016854,
    r_effort: 0.02102330874348013, hold_s: 0.5, max_iter: 50}
