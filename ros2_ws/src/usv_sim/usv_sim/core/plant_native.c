/* The plant step of plant.py in C: eq. (1)-(3) of the paper, RK4, disturbances, limits.
 *
 * A twin of the Python reference (model.py dynamics/body_acceleration/rk4_step,
 * disturbance.py FleetDisturbance.value, actuator.py limit_command, plant.py
 * FleetPlant.apply_limits/_check).  Every expression keeps the Python one's
 * operations and their order, so results are equal bit for bit (tests/test_native.py).
 * Loaded by native.py; compiled with -ffp-contract=off and without -ffast-math.
 *
 * Layouts (row-major, n vessels, K sinusoids per axis):
 *   x      n*6   x y psi u v r                      [m, m, rad, m/s, m/s, rad/s]
 *   tau    n*2   tau_u tau_r                        [N, N m]
 *   params n*9   m11 m22 m33 d11 d11_abs d22 d22_abs d33 d33_abs
 *   limits n*4   tau_u_max tau_r_max dtau_u_max dtau_r_max
 *   bias   n*3,  amp/omega/phase n*3*K              d_axis(t) = bias + sum a sin(w t + phi)
 */
#include <math.h>
#include <string.h>

/* disturbance.py FleetDisturbance.value, the d of eq. (2): bias + sum_k a_k sin(w_k t + phi_k).
 * numpy sums the terms of the last axis in order (below 8 terms; its pairwise sum
 * regroups longer sums), so do the same. */
void usv_disturbance(int n, int K, double t, const double *bias, const double *amp,
                     const double *omega, const double *phase, double *d)
{
    for (int i = 0; i < 3 * n; i++) {
        const double *a = amp + (long)i * K, *w = omega + (long)i * K, *ph = phase + (long)i * K;
        double s = a[0] * sin(w[0] * t + ph[0]);
        for (int m = 1; m < K; m++)
            s += a[m] * sin(w[m] * t + ph[m]);
        d[i] = bias[i] + s;
    }
}

/* model.py dynamics for one vessel: eq. (1)/(3) rows 1-3, body_acceleration rows 4-6. */
static void dynamics(const double *x, const double *tau, const double *d, const double *p, double *out)
{
    double psi = x[2], u = x[3], v = x[4], r = x[5];
    double c = cos(psi), s = sin(psi);
    out[0] = u * c - v * s;
    out[1] = u * s + v * c;
    out[2] = r;
    double d1 = p[3] + p[4] * fabs(u), d2 = p[5] + p[6] * fabs(v), d3 = p[7] + p[8] * fabs(r);
    out[3] = (p[1] * v * r - d1 * u + tau[0] + d[0]) / p[0];        /* eq. (3), row 4 */
    out[4] = (-p[0] * u * r - d2 * v + d[1]) / p[1];                /* eq. (3), row 5 */
    out[5] = ((p[0] - p[1]) * u * v - d3 * r + tau[1] + d[2]) / p[2]; /* eq. (3), row 6 */
}

static void fleet_f(int n, int K, double t, const double *x, const double *tau, const double *params,
                    const double *bias, const double *amp, const double *omega, const double *phase,
                    double *d, double *out)
{
    usv_disturbance(n, K, t, bias, amp, omega, phase, d);
    for (int i = 0; i < n; i++)
        dynamics(x + 6 * i, tau + 2 * i, d + 3 * i, params + 9 * i, out + 6 * i);
}

/* numpy's clip(a, lo, hi) for finite a */
static double clip(double a, double lo, double hi)
{
    a = a < lo ? lo : a;
    return a > hi ? hi : a;
}

/* plant.py apply_limits with actuator.py limit_command: rate limit, then saturation;
 * a non-finite command gives zero thrust on that axis at once. */
void usv_apply_limits(int n, double dt, const double *cmd, const double *prev, const double *limits,
                      double *out)
{
    for (int i = 0; i < n; i++) {
        const double *lim = limits + 4 * i;
        for (int a = 0; a < 2; a++) {
            double c = cmd[2 * i + a];
            if (!isfinite(c)) {
                out[2 * i + a] = 0.0;
                continue;
            }
            double p = prev[2 * i + a], rate = dt * lim[2 + a];
            out[2 * i + a] = clip(clip(c, p - rate, p + rate), -lim[a], lim[a]);
        }
    }
}

/* plant.py FleetPlant.step after the limits: `substeps` RK4 steps of h = dt / substeps
 * from x_in at t0 with tau held (zero-order hold), into x_out.  Then the check of
 * plant.py _check: returns -1, or 6 i + j of the first bad entry, vessel by vessel,
 * velocities (3, 4, 5) before positions and heading (0, 1, 2); heading counts only
 * when non-finite, as it is not wrapped. */
int usv_plant_step(int n, int K, int substeps, double t0, double dt, const double *x_in,
                   const double *tau, const double *params, const double *bias, const double *amp,
                   const double *omega, const double *phase, const double *bounds, double *work,
                   double *x_out)
{
    /* work: 33 n doubles of scratch (k1..k4, the stage state, the disturbance) */
    double *k1 = work, *k2 = k1 + 6 * n, *k3 = k2 + 6 * n, *k4 = k3 + 6 * n, *xs = k4 + 6 * n;
    double *d = xs + 6 * n;
    int m = 6 * n;
    double h = dt / substeps, t = t0;
    memcpy(x_out, x_in, sizeof(double) * m);
    for (int step = 0; step < substeps; step++) {
        double *x = x_out;
        /* model.py rk4_step */
        fleet_f(n, K, t, x, tau, params, bias, amp, omega, phase, d, k1);
        for (int j = 0; j < m; j++) xs[j] = x[j] + 0.5 * h * k1[j];
        fleet_f(n, K, t + 0.5 * h, xs, tau, params, bias, amp, omega, phase, d, k2);
        for (int j = 0; j < m; j++) xs[j] = x[j] + 0.5 * h * k2[j];
        fleet_f(n, K, t + 0.5 * h, xs, tau, params, bias, amp, omega, phase, d, k3);
        for (int j = 0; j < m; j++) xs[j] = x[j] + h * k3[j];
        fleet_f(n, K, t + h, xs, tau, params, bias, amp, omega, phase, d, k4);
        for (int j = 0; j < m; j++)
            x[j] = x[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        t += h;
    }
    static const int order[6] = {3, 4, 5, 0, 1, 2};
    for (int i = 0; i < n; i++) {
        for (int jj = 0; jj < 6; jj++) {
            int j = order[jj];
            double v = x_out[6 * i + j];
            int bad = !isfinite(v) || (j != 2 && fabs(v) > bounds[j]);
            if (bad)
                return 6 * i + j;
        }
    }
    return -1;
}
