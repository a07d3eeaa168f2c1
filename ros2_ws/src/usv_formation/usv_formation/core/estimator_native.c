/* The EKF of estimator.py, its prediction and its update, for n vessels at once.
 *
 * Twin of estimator.EKF._f, _F, _predict and _update: the same model and the same
 * formulas.  Matrix products run in plain loops here and through numpy's matmul
 * there, so the two agree to rounding (about 1e-15 relative per step), not bit for
 * bit; tests/test_estimator.py compares them.  State layout (NZ = 13):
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
        zo[U] += h * (m22 * v * r - d1 * u + tau[2 * i] + zi[DU]) / m11;          /* eq. (3), row 4 */
        zo[V] += h * (-m11 * u * r - d2 * v + zi[DV]) / m22;                     /* eq. (3), row 5 */
        zo[R] += h * ((m11 - m22) * u * v - d3 * r + tau[2 * i + 1] + zi[DR]) / m33;   /* row 6 */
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

/* One update with a measurement of m = 1 or 2 components, for the rows whose mask is set:
 * H (n x m x NZ), innovation nu (n x m, already wrapped where it must be), noise variances
 * Rd (m); a row whose innovation fails the gate is left as it is.  The Joseph form
 * (I - K H) P (I - K H)^T + K R K^T, expanded with HP = H P (m x NZ):
 *     P - K HP - HP^T K^T + K S K^T,   S = HP H^T + R
 * (the same matrix, in O(m NZ^2) instead of O(NZ^3)). */
void usv_ekf_update(int n, int m, const double *H, const double *nu, const double *Rd, const unsigned char *mask,
                    double gate, double *z, double *P) {
    double HP[2 * NZ], K[NZ * 2], KS[NZ * 2];
    for (int i = 0; i < n; i++) {
        if (!mask[i]) continue;
        const double *Hi = H + i * m * NZ;
        double *Pi = P + i * NZ * NZ, *zi = z + i * NZ;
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
        int outlier = 0;                                    /* the gate: nu^2 > GATE S, per component */
        for (int a = 0; a < m; a++)
            if (!(fabs(nu[i * m + a]) <= sqrt(gate) * sqrt(S[a * m + a]))) outlier = 1;
        if (outlier) continue;
        if (m == 1) {
            Si[0] = 1.0 / S[0];
        } else {
            double det = S[0] * S[3] - S[1] * S[2];
            Si[0] = S[3] / det; Si[1] = -S[1] / det; Si[2] = -S[2] / det; Si[3] = S[0] / det;
        }
        for (int a = 0; a < NZ; a++)                        /* K = (HP)^T S^-1 (P symmetric) */
            for (int b = 0; b < m; b++) {
                double s = 0.0;
                for (int k = 0; k < m; k++) s += HP[k * NZ + a] * Si[k * m + b];
                K[a * m + b] = s;
            }
        for (int a = 0; a < NZ; a++) {
            double s = 0.0;
            for (int k = 0; k < m; k++) s += K[a * m + k] * nu[i * m + k];
            zi[a] += s;
        }
        for (int a = 0; a < NZ; a++)                        /* K S */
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
}
