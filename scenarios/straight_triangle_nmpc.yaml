# placeholder
base: straight_triangle.yaml
name: straight_triangle_nmpc
controller:
  law: nmpc
  nmpc: {period: 0.1, horizon: 20, q_pos: 1.0, q_vel: 0.5, r_rate: 0.1, r_effort: 0.01,
    hold_s: 0.5, max_iter: 50}
