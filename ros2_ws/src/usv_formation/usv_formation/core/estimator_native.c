/* The EKF of estimator.py, one whole step (its re-filtering of late samples included) for
 * n vessels at once: usv_ekf_step; and the prediction alone, usv_ekf_predict.
 *
 * Twin of estimator.EKF._f, _F, _predict, _h, _update and step: the same model and the
 * same formulas.  Matrix products run in plain loops here and through numpy's matmul
 * there, so the two agree to rounding (about 1e-15 relative per step), not bit for
 * bit; tests/test_sensing.py compares them.  State layout (NZ = 13):
 *   x y psi u v r  d_u d_v d_r  b_x b_y b_psi b_r
 * params: m11 m22 m33 d11 d11_abs d22 d22_abs d33 d33_abs.
 */
#include <math.h>
#include <string.h>

#define NZ 13
enum { X, Y, PSI, U, V, R, DU, DV, DR, BX, BY, BPSI, BR };

/* out = F P F^T for a sparse F (the model's Jacobian: about 30 of its 169 entries are not
 * zero): the zero entries are skipped. */
static void sandwich(const double *F, const double *P, double *out) {
    double FP[NZ * NZ];
    memset(FP, 0, sizeof FP);
    for (int i = 0; i < NZ; i++)
        for (int k = 0; k < NZ; k++) {
            double f = F[i * NZ + k];
            if (f == 0.0) continue;
            for (int j = 0; j < NZ; j++) FP[i * NZ + j] += f * P[k * NZ + j];
        }
    memset(out, 0, NZ * NZ * sizeof(double));
    for (int j = 0; j < NZ; j++)
        for (int k = 0; k < NZ; k++) {
            double f = F[j * NZ + k];
            if (f == 0.0) continue;
            for (int i = 0; i < NZ; i++) out[i * NZ + j] += FP[i * NZ + k] * f;
        }
}

static void symmetrize(double *P) {
    for (int i = 0; i < NZ; i++)
        for (int j = i + 1; j < NZ; j++) {
            double m = 0.5 * (P[i * NZ + j] + P[j * NZ + i]);
            P[i * NZ + j] = P[j * NZ + i] = m;
        }
}

/* One prediction: z_out = z + h f(z, tau), P_out = F P F^T + Q, F = I + h df/dz at z
 * (written to F, n x NZ x NZ). */
void usv_ekf_predict(int n, double h, const double *prm, double a_gnss, const double *Q, const double *F0,
                     const double *tau, const double *z, const double *P, double *F,
                     double *z_out, double *P_out) {
    double m11 = prm[0], m22 = prm[1], m33 = prm[2];
    for (int i = 0; i < n; i++) {
        const double *zi = z + i * NZ;
        double *Fi = F + i * NZ * NZ, *zo = z_out + i * NZ;
        double psi = zi[PSI], u = zi[U], v = zi[V], r = zi[R];
        double c = cos(psi), s = sin(psi);
        double d1 = prm[3] + prm[4] * fabs(u), d2 = prm[5] + prm[6] * fabs(v), d3 = prm[7] + prm[8] * fabs(r);
        memcpy(zo, zi, NZ * sizeof(double));
        zo[X] += h * (u * c - v * s);
        zo[Y] += h * (u * s + v * c);
        zo[PSI] += h * r;
        /* a non-finite command is zero thrust, as the actuators make it */
        double tu = isfinite(tau[2 * i]) ? tau[2 * i] : 0.0, tr = isfinite(tau[2 * i + 1]) ? tau[2 * i + 1] : 0.0;
        zo[U] += h * (m22 * v * r - d1 * u + tu + zi[DU]) / m11;                 /* eq. (3), row 4 */
        zo[V] += h * (-m11 * u * r - d2 * v + zi[DV]) / m22;                     /* eq. (3), row 5 */
        zo[R] += h * ((m11 - m22) * u * v - d3 * r + tr + zi[DR]) / m33;         /* row 6 */
        zo[BX] *= a_gnss;
        zo[BY] *= a_gnss;
        {
            memcpy(Fi, F0, NZ * NZ * sizeof(double));
            Fi[X * NZ + PSI] += h * (-u * s - v * c);
            Fi[X * NZ + U] += h * c;
            Fi[X * NZ + V] += h * (-s);
            Fi[Y * NZ + PSI] += h * (u * c - v * s);
            Fi[Y * NZ + U] += h * s;
            Fi[Y * NZ + V] += h * c;
            Fi[U * NZ + U] += h * (-(prm[3] + 2.0 * prm[4] * fabs(u)) / m11);
            Fi[U * NZ + V] += h * (m22 * r / m11);
            Fi[U * NZ + R] += h * (m22 * v / m11);
            Fi[V * NZ + U] += h * (-m11 * r / m22);
            Fi[V * NZ + V] += h * (-(prm[5] + 2.0 * prm[6] * fabs(v)) / m22);
            Fi[V * NZ + R] += h * (-m11 * u / m22);
            Fi[R * NZ + U] += h * ((m11 - m22) * v / m33);
            Fi[R * NZ + V] += h * ((m11 - m22) * u / m33);
            Fi[R * NZ + R] += h * (-(prm[7] + 2.0 * prm[8] * fabs(r)) / m33);
        }
        double *Po = P_out + i * NZ * NZ;
        sandwich(Fi, P + i * NZ * NZ, Po);
        for (int k = 0; k < NZ * NZ; k++) Po[k] += Q[k];
        symmetrize(Po);
    }
}

/* One update of one vessel with a measurement of m = 1 or 2 components: H (m x NZ),
 * innovation nu (m, already wrapped where it must be), noise variances Rd (m); an
 * innovation that fails the gate (nu^2 > gate S, per component) leaves z and P as they
 * are.  The Joseph form (I - K H) P (I - K H)^T + K R K^T, expanded with HP = H P (m x NZ):
 *     P - K HP - HP^T K^T + K S K^T,   S = HP H^T + R
 * (the same matrix, in O(m NZ^2) instead of O(NZ^3)). */
static void update_one(int m, const double *Hi, const double *nu, const double *Rd, double gate,
                       double *zi, double *Pi) {
    double HP[2 * NZ], K[NZ * 2], KS[NZ * 2];
    for (int a = 0; a < m; a++)
        for (int j = 0; j < NZ; j++) {
            double s = 0.0;
            for (int k = 0; k < NZ; k++) {
                double h = Hi[a * NZ + k];
                if (h != 0.0) s += h * Pi[k * NZ + j];
            }
            HP[a * NZ + j] = s;
        }
    double S[4] = {0.0, 0.0, 0.0, 0.0}, Si[4];
    for (int a = 0; a < m; a++)
        for (int b = 0; b < m; b++) {
            double s = 0.0;
            for (int k = 0; k < NZ; k++) s += HP[a * NZ + k] * Hi[b * NZ + k];
            S[a * m + b] = s + (a == b ? Rd[a] : 0.0);
        }
    for (int a = 0; a < m; a++)                             /* the gate */
        if (!(fabs(nu[a]) <= sqrt(gate) * sqrt(S[a * m + a]))) return;
    if (m == 1) {
        Si[0] = 1.0 / S[0];
    } else {
        double det = S[0] * S[3] - S[1] * S[2];
        Si[0] = S[3] / det; Si[1] = -S[1] / det; Si[2] = -S[2] / det; Si[3] = S[0] / det;
    }
    for (int a = 0; a < NZ; a++)                            /* K = (HP)^T S^-1 (P symmetric) */
        for (int b = 0; b < m; b++) {
            double s = 0.0;
            for (int k = 0; k < m; k++) s += HP[k * NZ + a] * Si[k * m + b];
            K[a * m + b] = s;
        }
    for (int a = 0; a < NZ; a++) {
        double s = 0.0;
        for (int k = 0; k < m; k++) s += K[a * m + k] * nu[k];
        zi[a] += s;
    }
    for (int a = 0; a < NZ; a++)                            /* K S */
        for (int b = 0; b < m; b++) {
            double s = 0.0;
            for (int k = 0; k < m; k++) s += K[a * m + k] * S[k * m + b];
            KS[a * m + b] = s;
        }
    for (int a = 0; a < NZ; a++)
        for (int b = 0; b < NZ; b++) {
            double s = 0.0;
            for (int k = 0; k < m; k++)
                s += -K[a * m + k] * HP[k * NZ + b] - HP[k * NZ + a] * K[b * m + k] + KS[a * m + k] * K[b * m + k];
            Pi[a * NZ + b] += s;
        }
    symmetrize(Pi);
}

/* numpy's float remainder (the sign of the divisor), then the angle in [-pi, pi): wrap() */
static double wrap(double a) {
    const double pi = 3.141592653589793, two_pi = 2.0 * pi;       /* numpy.pi */
    double x = a + pi, mod = fmod(x, two_pi);
    if (mod != 0.0) {
        if (mod < 0.0) mod += two_pi;
    } else {
        mod = copysign(0.0, two_pi);
    }
    return mod - pi;
}

enum { GNSS, HEADING, GYRO, VELOCITY };        /* estimator.KIND_CODES */

/* One sample of `kind` for one vessel: the predicted measurement, H and the innovation
 * (estimator.EKF._h), then update_one.  velocity_world: the velocity sample is R(psi) (u, v). */
static void apply_sample(int kind, int velocity_world, const double *value, const double *Rd, double gate,
                         double *zi, double *Pi) {
    double H[2 * NZ], nu[2];
    int m = (kind == GNSS || kind == VELOCITY) ? 2 : 1;
    memset(H, 0, sizeof H);
    if (kind == GNSS) {
        H[X] = H[BX] = 1.0;
        H[NZ + Y] = H[NZ + BY] = 1.0;
        nu[0] = value[0] - (zi[X] + zi[BX]);
        nu[1] = value[1] - (zi[Y] + zi[BY]);
    } else if (kind == HEADING) {
        H[PSI] = H[BPSI] = 1.0;
        nu[0] = wrap(value[0] - (zi[PSI] + zi[BPSI]));
    } else if (kind == GYRO) {
        H[R] = H[BR] = 1.0;
        nu[0] = value[0] - (zi[R] + zi[BR]);
    } else if (!velocity_world) {
        H[U] = 1.0;
        H[NZ + V] = 1.0;
        nu[0] = value[0] - zi[U];
        nu[1] = value[1] - zi[V];
    } else {
        double psi = zi[PSI], u = zi[U], v = zi[V], c = cos(psi), s = sin(psi);
        H[PSI] = -u * s - v * c; H[U] = c; H[V] = -s;
        H[NZ + PSI] = u * c - v * s; H[NZ + U] = s; H[NZ + V] = c;
        nu[0] = value[0] - (u * c - v * s);
        nu[1] = value[1] - (u * s + v * c);
    }
    update_one(m, H, nu, Rd, gate, zi, Pi);
}

/* A vessel lost (estimator.EKF._repair): a covariance not finite or without a positive
 * diagonal, or a state beyond its bounds. */
static int lost(const double *zi, const double *Pi, const double *bounds) {
    double sum = 0.0, dmin = Pi[0];
    for (int k = 0; k < NZ * NZ; k++) sum += Pi[k];
    for (int k = 0; k < NZ; k++) {
        if (!(fabs(zi[k]) <= bounds[k])) return 1;
        if (Pi[k * NZ + k] < dmin) dmin = Pi[k * NZ + k];
    }
    return !isfinite(sum) || !(dmin > 0.0);
}

/* One filter: its constants and its ring of the last L steps (slot i % L), the arrays of
 * estimator.EKF (its _Filter, field by field).  hist_z (L x n x NZ) and hist_P
 * (L x n x NZ x NZ) the priors, hist_tau (L x n x 2) the commands, and the samples:
 * count (L) of them, kind (L x 4) in the order they came, mask (L x 4 x n) and value
 * (L x 4 x n x 2); z, P the posterior of the step before; F, z_out, P_out work space. */
typedef struct {
    int n, L, velocity_world;
    double h, a_gnss, gate;
    const double *prm, *Q, *F0, *Rd, *bounds;
    double *hist_z, *hist_P, *hist_tau;
    const int *count, *kind;
    const unsigned char *mask;
    const double *value, *z, *P;
    double *F, *z_out, *P_out;
} filter;

/* One step of estimator.EKF.step, its re-filtering included, for n vessels: first the
 * priors of k_from + 1 .. i0 (no samples there), predicted from the posterior z, P at
 * k_from; then from i0 to k each step's samples and a prediction to the next.  The
 * posterior at k goes to z_out, P_out; returns how many vessels are lost there (the caller
 * repairs them). */
int usv_ekf_step(const filter *f, int k_from, int i0, int k) {
    const int n = f->n, L = f->L, SZ = n * NZ, SP = n * NZ * NZ;
    double *hz = f->hist_z, *hP = f->hist_P;
    for (int i = k_from + 1; i <= i0 && k_from >= 0; i++) {
        const double *zs = i == k_from + 1 ? f->z : hz + ((i - 1) % L) * SZ;
        const double *Ps = i == k_from + 1 ? f->P : hP + ((i - 1) % L) * SP;
        usv_ekf_predict(n, f->h, f->prm, f->a_gnss, f->Q, f->F0, f->hist_tau + ((i - 1) % L) * n * 2, zs, Ps, f->F,
                        hz + (i % L) * SZ, hP + (i % L) * SP);
    }
    memcpy(f->z_out, hz + (i0 % L) * SZ, SZ * sizeof(double));
    memcpy(f->P_out, hP + (i0 % L) * SP, SP * sizeof(double));
    for (int i = i0; i <= k; i++) {
        int s = i % L;
        if (i > i0) {
            usv_ekf_predict(n, f->h, f->prm, f->a_gnss, f->Q, f->F0, f->hist_tau + ((i - 1) % L) * n * 2, f->z_out,
                            f->P_out, f->F, hz + s * SZ, hP + s * SP);
            memcpy(f->z_out, hz + s * SZ, SZ * sizeof(double));
            memcpy(f->P_out, hP + s * SP, SP * sizeof(double));
        }
        for (int e = 0; e < f->count[s]; e++) {
            int kd = f->kind[s * 4 + e], m = (kd == GNSS || kd == VELOCITY) ? 2 : 1;
            const unsigned char *mk = f->mask + (s * 4 + e) * n;
            const double *val = f->value + (s * 4 + e) * n * 2;
            for (int v = 0; v < n; v++) {
                int finite = isfinite(val[2 * v]) && (m == 1 || isfinite(val[2 * v + 1]));   /* else ignored */
                if (mk[v] && finite)
                    apply_sample(kd, f->velocity_world, val + 2 * v, f->Rd + 2 * kd, f->gate, f->z_out + v * NZ,
                                 f->P_out + v * NZ * NZ);
            }
        }
    }
    int nlost = 0;
    for (int v = 0; v < n; v++) nlost += lost(f->z_out + v * NZ, f->P_out + v * NZ * NZ, f->bounds);
    return nlost;
}
