# Beyond the paper: the paper's case with the observer's sway estimate d_hat_v fed into
# v'_f (eq. 3, row 5) inside the yaw law.  The paper leaves sway uncompensated; this
# variant shows what that costs (docs/reproduction.md).
base: straight_triangle.yaml
name: straight_triangle_sway_ff
controller: {sway_estimate_in_vdot: true}
