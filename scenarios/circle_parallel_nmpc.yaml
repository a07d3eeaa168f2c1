# The paper's case with the nmpc baseline law (docs/comparison.md), its gains tuned by
# scripts/compare.sh --trials 10 --tune-runs 4 --runs 4 --duration 80 (10 Optuna trials of 4 runs, 80 s each,
# the same budget as every law's); scripts/compare.sh uses them when it does not tune.
base: circle_parallel.yaml
name: circle_parallel_nmpc
controller:
  law: nmpc
  nmpc: {period: 0.1, horizon: 20, q_pos: 1.0, q_vel: 0.17026918768674879, q_r: 0.5073432032394334, r_rate: 0.0011385953381489414,
    r_effort: 0.007126995609048582, hold_s: 0.5, max_iter: 50}
