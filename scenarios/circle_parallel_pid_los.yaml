# The paper's case with the pid_los baseline law (docs/comparison.md), its gains tuned by
# scripts/compare.sh --trials 10 --tune-runs 4 --runs 4 --duration 80 (10 Optuna trials of 4 runs, 80 s each,
# the same budget as every law's); scripts/compare.sh uses them when it does not tune.
base: circle_parallel.yaml
name: circle_parallel_pid_los
controller:
  law: pid_los
  pid_los: {U_a: 0.8575739632010918, delta: 2.7448563592482205, kff_u: 0.37579600872710284, kp_u: 48.80441634946437,
    ki_u: 12.806210097387424, kp_psi: 34.2687283942393, ki_psi: 33.90113510789916, kd_psi: 11.550761125091178}
