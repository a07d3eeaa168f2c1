# placeholder
base: circle_parallel.yaml
name: circle_parallel_pid_los
controller:
  law: pid_los
  pid_los: {U_a: 1.0, delta: 2.0, kff_u: 12.0, kp_u: 50.0, ki_u: 20.0, kp_psi: 40.0,
    ki_psi: 5.0, kd_psi: 10.0}
