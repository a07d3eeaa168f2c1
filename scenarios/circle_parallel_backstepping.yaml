# placeholder
base: circle_parallel.yaml
name: circle_parallel_backstepping
controller:
  law: backstepping
  backstepping: {k_p: 1.0, C: 4.0, k_u: 2.0, k_psi: 2.0, k_r: 4.0, T_f: 0.2}
