# The paper's case with the backstepping baseline law (docs/comparison.md), its gains tuned by
# scripts/compare.sh --trials 10 --tune-runs 4 --runs 4 --duration 80 (10 Optuna trials of 4 runs, 80 s each,
# the same budget as every law's); scripts/compare.sh uses them when it does not tune.
base: straight_triangle.yaml
name: straight_triangle_backstepping
controller:
  law: backstepping
  backstepping: {k_p: 1.889193991919488, C: 0.6598131209211098, k_u: 3.1083227977436483, k_psi: 3.150804174114663,
    k_r: 1.0864643696586336, T_f: 0.03311859529358962}
