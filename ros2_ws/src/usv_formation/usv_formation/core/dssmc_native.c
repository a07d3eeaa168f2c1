/* One DSSMC control period in C: eq. (9), (14)-(36) of the paper, scalar, one vessel.
 *
 * A twin of the Python reference: DSSMCController.step/_start/_alpha_and_p
 * (dssmc.py), DisturbanceObserver (observer.py), FirstOrderFilter (filters.py)
 * and TrackingDifferentiator (lvtd.py).  Read those for the maths and the
 * corrections listed in docs/method.md; every expression here keeps their operations and
 * their order, so the commands are equal bit for bit (tests/test_native.py).
 * Compiled by usv_sim/core/native.py with -ffp-contract=off, without -ffast-math.
 */
#include <math.h>

/* cfg: what the controller is built with (dssmc_native.py writes it) */
enum {
    K1, K2, CW, T1, T2, LAMBDA1, LAMBDA2, LAMBDA3, ETA1, ETA2, EPS1, EPS2,      /* Gains */
    TAU_U_MAX, TAU_R_MAX, DTAU_U_MAX, DTAU_R_MAX,                            /* limits */
    M11, M22, M33, D11, D11_ABS, D22, D22_ABS, D33, D33_ABS,                 /* nominal model */
    LD_U, LD_V, LD_R, DECAY_U, DECAY_V, DECAY_R,                             /* observer */
    DT, LVTD_RR, USE_LVTD, ALPHA_U_MIN, ANTI_WINDUP, SWAY_IN_VDOT, POS_KI, POS_ZONE,
    POS_REF_FORM, FORWARD_ONLY, SOFT_START_S, APPROACH_GAIN, APPROACH_S,
    N_CFG
};

/* st: the controller's state between periods */
enum {
    STARTED, Z_U, Z_V, Z_R, PENDING, P_U, P_V, P_R, P_TAU_U, P_TAU_R, N0_U, N0_V, N0_R,
    INT_UE, INT_VE, TAU_PREV_U, TAU_PREV_R, XU, XU_DOT, XP, XP_DOT, LV_X1, LV_X2, V_DOT_PREV,
    INT_XE, INT_YE, N_STEPS,
    N_ST
};

/* terms: the inner terms of the last period, in dssmc.py's order */
enum {
    T_XE, T_YE, T_ALPHA_U, T_ALPHA_V, T_U_E, T_V_E, T_S1, T_S2, T_X_U, T_X_U_DOT, T_X_P, T_X_P_DOT,
    T_V_DOT, T_V_DDOT, T_R_DOT_D, T_D_HAT_U, T_D_HAT_V, T_D_HAT_R, T_TAU_U_RAW, T_TAU_R_RAW,
    N_TERMS
};

int usv_dssmc_sizes(int which) { return which == 0 ? N_CFG : which == 1 ? N_ST : N_TERMS; }

/* observer.py _n: n = M * body_acceleration(u, v, r, tau_u, tau_r, 0, 0, 0) */
static void observer_n(const double *c, double u, double v, double r, double tau_u, double tau_r, double *n)
{
    double d1 = c[D11] + c[D11_ABS] * fabs(u), d2 = c[D22] + c[D22_ABS] * fabs(v),
           d3 = c[D33] + c[D33_ABS] * fabs(r);
    double u_dot = (c[M22] * v * r - d1 * u + tau_u + 0.0) / c[M11];
    double v_dot = (-c[M11] * u * r - d2 * v + 0.0) / c[M22];
    double r_dot = ((c[M11] - c[M22]) * u * v - d3 * r + tau_r + 0.0) / c[M33];
    n[0] = c[M11] * u_dot;
    n[1] = c[M22] * v_dot;
    n[2] = c[M33] * r_dot;
}

/* dssmc.py _sway_acceleration: v'_f from eq. (3), row 5, nominal model */
static double sway_acceleration(const double *c, double u, double v, double r, double d_hat_v)
{
    double d_v = c[SWAY_IN_VDOT] != 0.0 ? d_hat_v : 0.0;
    double d2 = c[D22] + c[D22_ABS] * fabs(v);
    return (-c[M11] * u * r - d2 * v + d_v) / c[M22];
}

/* dssmc.py soft_start: the smoothstep scale of k1, k2 at time t (soft_start_s) and its rate */
static void soft_start(double t, double duration, double *f, double *f_dot)
{
    if (duration <= 0.0 || t >= duration) {
        *f = 1.0;
        *f_dot = 0.0;
        return;
    }
    double x = t / duration;
    *f = x * x * (3.0 - 2.0 * x);
    *f_dot = 6.0 * x * (1.0 - x) / duration;
}

/* dssmc.py approach: the scale of k1, k2 at time t, approach_gain easing to 1, and its rate */
static void approach(double t, double gain, double duration, double *a, double *a_dot)
{
    if (gain == 1.0 || duration <= 0.0 || t >= duration) {
        *a = 1.0;
        *a_dot = 0.0;
        return;
    }
    double s, s_dot;
    soft_start(t, duration, &s, &s_dot);
    *a = gain - (gain - 1.0) * s;
    *a_dot = -(gain - 1.0) * s_dot;
}

/* dssmc.py _integral_rates: x_e, y_e within the zone (position_integral), 0 farther off */
static void integral_rates(const double *c, double xe, double ye, double *xe_rate, double *ye_rate)
{
    int near = sqrt(xe * xe + ye * ye) < c[POS_ZONE];
    *xe_rate = near ? xe : 0.0;
    *ye_rate = near ? ye : 0.0;
}

/* dssmc.py _alpha_and_p: eq. (18), eq. (28) corrected, and the position integrals' rates */
static void alpha_and_p(const double *c, const double *st, const double *s_, const double *ref,
                        double *alpha_u, double *alpha_v, double *p, double *xe_rate, double *ye_rate)
{
    double x = s_[0], y = s_[1], psi = s_[2], u = s_[3], v = s_[4];
    double cs = cos(psi), sn = sin(psi);
    double xe = x - ref[0], ye = y - ref[1];                 /* eq. (14) */
    double x_dot = ref[2], y_dot = ref[3], x_ddot = ref[4], y_ddot = ref[5];
    double ki = c[POS_KI];
    int reference = ki != 0.0 && c[POS_REF_FORM] != 0.0;
    int exact = ki != 0.0 && !reference;
    *xe_rate = 0.0;                                          /* the integrals' rates, in eq. (27) */
    *ye_rate = 0.0;
    if (ki != 0.0)
        integral_rates(c, xe, ye, xe_rate, ye_rate);
    if (reference) {                                         /* position_integral, "reference" form */
        x_dot = x_dot - ki * st[INT_XE];
        y_dot = y_dot - ki * st[INT_YE];
        x_ddot = x_ddot - ki * *xe_rate;
        y_ddot = y_ddot - ki * *ye_rate;
    }
    double f, f_dot;                                         /* soft_start_s, not in the paper */
    soft_start(st[N_STEPS] * c[DT], c[SOFT_START_S], &f, &f_dot);
    double a, a_dot;                      /* approach_gain, not in the paper: eq. (18) f g, eq. (27) (f g)' */
    approach(st[N_STEPS] * c[DT], c[APPROACH_GAIN], c[APPROACH_S], &a, &a_dot);
    f_dot = f_dot * a + f * a_dot;
    f = f * a;
    double k1 = f * c[K1], k2 = f * c[K2];
    double W = sqrt(xe * xe + ye * ye + c[CW]);              /* eq. (18) */
    double A = x_dot - k1 * xe / W;
    double B = y_dot - k2 * ye / W;
    if (exact) {                                             /* position_integral, "exact" form */
        A = A - ki * st[INT_XE];
        B = B - ki * st[INT_YE];
    }
    *alpha_u = cs * A + sn * B;                              /* eq. (18): R(psi)^T [A, B] */
    *alpha_v = -sn * A + cs * B;
    if (c[FORWARD_ONLY] != 0.0 && *alpha_u < c[ALPHA_U_MIN]) /* forward_only: eq. (18), not in the paper */
        *alpha_u = c[ALPHA_U_MIN];
    double xe_dot = u * cs - v * sn - x_dot;                 /* eq. (15) */
    double ye_dot = u * sn + v * cs - y_dot;
    double W1 = 1.0 / W, W3 = 1.0 / (W * W * W);
    /* eq. (27)/(28), bracket derivatives with x''_fd / y''_fd (corrected) */
    double A_dot = x_ddot - k1 * (W1 - W3 * xe * xe) * xe_dot + k1 * W3 * xe * ye * ye_dot;
    double B_dot = y_ddot - k2 * (W1 - W3 * ye * ye) * ye_dot + k2 * W3 * xe * ye * xe_dot;
    if (f_dot != 0.0) {                                      /* soft_start_s: eq. (27)'s -f' k xe / W */
        A_dot = A_dot - f_dot * c[K1] * xe / W;
        B_dot = B_dot - f_dot * c[K2] * ye / W;
    }
    if (exact) {
        A_dot = A_dot - ki * *xe_rate;
        B_dot = B_dot - ki * *ye_rate;
    }
    *p = -A_dot * sn + B_dot * cs;                           /* eq. (28) */
}

static double clip(double a, double lo, double hi) { return a < lo ? lo : a > hi ? hi : a; }

/* dssmc.py _start: initialise every block from the first measurement */
static void start(const double *c, double *st, const double *s_, const double *ref)
{
    double u = s_[3], v = s_[4], r = s_[5];
    double vel[3] = {u, v, r}, M[3] = {c[M11], c[M22], c[M33]};
    for (int i = 0; i < 3; i++)
        st[Z_U + i] = 0.0 - c[LD_U + i] * M[i] * vel[i];     /* observer.reset, d_hat0 = 0 */
    st[PENDING] = 0.0;
    st[INT_UE] = 0.0 * u;
    st[INT_VE] = 0.0 * u;
    st[INT_XE] = 0.0 * u;
    st[INT_YE] = 0.0 * u;
    st[TAU_PREV_U] = 0.0 * u;
    st[TAU_PREV_R] = 0.0 * u;
    st[N_STEPS] = 0.0;
    double alpha_u, alpha_v, p, xe_rate, ye_rate;
    alpha_and_p(c, st, s_, ref, &alpha_u, &alpha_v, &p, &xe_rate, &ye_rate);
    st[XU] = alpha_u;                                        /* X_u(0) = alpha_u(0), eq. (21) */
    st[XU_DOT] = 0.0 * alpha_u;
    st[XP] = p;                                              /* X_p(0) = p(0), eq. (29) */
    st[XP_DOT] = 0.0 * p;
    double v_dot0 = sway_acceleration(c, u, v, r, 0.0 * u);
    if (c[USE_LVTD] != 0.0) {
        st[LV_X1] = v_dot0;
        st[LV_X2] = 0.0 * v_dot0;
    }
    st[V_DOT_PREV] = v_dot0;
    st[STARTED] = 1.0;
}

/* filters.py FirstOrderFilter.__call__ on (X, X') in st[i], st[i + 1] */
static void filter_step(double T, double dt, double *st, int i, double a)
{
    st[i + 1] = (a - st[i]) / (T + dt);
    st[i] = (T * st[i] + dt * a) / (T + dt);
}

/* dssmc.py DSSMCController.step: s_ = (x, y, psi, u, v, r) measured, ref = Reference;
 * writes (tau_u, tau_r) to tau and the inner terms to terms. */
void usv_dssmc_step(const double *c, double *st, const double *s_, const double *ref, double *tau,
                    double *terms)
{
    if (st[STARTED] == 0.0)
        start(c, st, s_, ref);
    double dt = c[DT];
    double x = s_[0], y = s_[1], u = s_[3], v = s_[4], r = s_[5];
    double M[3] = {c[M11], c[M22], c[M33]}, vel[3] = {u, v, r};

    /* eq. (9): observer.estimate, completing the last update first */
    if (st[PENDING] != 0.0) {
        double n1[3];
        observer_n(c, u, v, r, st[P_TAU_U], st[P_TAU_R], n1);
        for (int i = 0; i < 3; i++) {
            /* eq. (9), line 2: zero-order-hold solution over one period */
            double w = c[LD_U + i] * M[i] * st[P_U + i] + 0.5 * (st[N0_U + i] + n1[i]);
            st[Z_U + i] = -w + (st[Z_U + i] + w) * c[DECAY_U + i];
        }
        st[PENDING] = 0.0;
    }
    double d_hat[3];
    for (int i = 0; i < 3; i++)
        d_hat[i] = st[Z_U + i] + c[LD_U + i] * M[i] * vel[i];   /* eq. (9), line 1 */
    double d_hat_u = d_hat[0], d_hat_v = d_hat[1], d_hat_r = d_hat[2];

    double alpha_u, alpha_v, p, xe_rate, ye_rate;                /* the rates: in eq. (27) and below */
    alpha_and_p(c, st, s_, ref, &alpha_u, &alpha_v, &p, &xe_rate, &ye_rate);
    double xe = x - ref[0], ye = y - ref[1];                 /* eq. (14) */

    /* surge: eq. (21)-(22), (19), (24) */
    filter_step(c[T1], dt, st, XU, alpha_u);                 /* eq. (21)-(22) */
    double X_u = st[XU], X_u_dot = st[XU_DOT];
    double u_e = u - alpha_u;
    double s1 = u_e + c[LAMBDA1] * st[INT_UE];               /* eq. (19) */
    double d1 = c[D11] + c[D11_ABS] * fabs(u), d3 = c[D33] + c[D33_ABS] * fabs(r);
    /* eq. (24), with d_hat_u */
    double tau_u = (-d_hat_u - c[M22] * v * r + d1 * u
                    + c[M11] * (X_u_dot - c[LAMBDA1] * u_e - c[EPS1] * tanh(s1) - c[ETA1] * s1));

    /* yaw: eq. (29)-(31), (35), (25), (34), (36) */
    filter_step(c[T2], dt, st, XP, p);                       /* eq. (29)-(30) */
    double X_p = st[XP], X_p_dot = st[XP_DOT];
    double alpha_v_dot = X_p - r * alpha_u;                  /* eq. (31) */
    double v_dot_model = sway_acceleration(c, u, v, r, d_hat_v);   /* eq. (3), row 5 */
    double v_dot, v_ddot;
    if (c[USE_LVTD] != 0.0) {
        double rr = c[LVTD_RR], x1 = st[LV_X1], x2 = st[LV_X2];     /* eq. (35) */
        st[LV_X1] = x1 + dt * x2;
        st[LV_X2] = x2 + dt * (-rr * rr * (x1 - v_dot_model) - 2.0 * rr * x2);
        v_dot = st[LV_X1];
        v_ddot = st[LV_X2];
    } else {
        v_dot = v_dot_model;
        v_ddot = (v_dot_model - st[V_DOT_PREV]) / dt;
    }
    st[V_DOT_PREV] = v_dot_model;
    double v_e = v - alpha_v;
    double v_e_dot = v_dot - alpha_v_dot;
    /* eq. (25) */
    double s2 = v_e_dot + c[LAMBDA2] * v_e + c[LAMBDA3] * st[INT_VE];
    double alpha_u_g = fabs(alpha_u) >= c[ALPHA_U_MIN] ? alpha_u : copysign(c[ALPHA_U_MIN], alpha_u);
    /* eq. (34), corrected, |alpha_u| floored */
    double r_dot_d = (-v_ddot + X_p_dot - r * X_u_dot - c[LAMBDA2] * v_e_dot - c[LAMBDA3] * v_e
                      - c[EPS2] * tanh(s2) - c[ETA2] * s2) / alpha_u_g;
    /* eq. (36), corrected */
    double tau_r = -d_hat_r - (c[M11] - c[M22]) * u * v + d3 * r + c[M33] * r_dot_d;

    /* limits, observer, integrals */
    double tau_u_raw = tau_u, tau_r_raw = tau_r;
    double pu = st[TAU_PREV_U], pr = st[TAU_PREV_R];
    double du = dt * c[DTAU_U_MAX], dr = dt * c[DTAU_R_MAX];
    tau_u = clip(clip(tau_u, pu - du, pu + du), -c[TAU_U_MAX], c[TAU_U_MAX]);
    tau_r = clip(clip(tau_r, pr - dr, pr + dr), -c[TAU_R_MAX], c[TAU_R_MAX]);
    st[TAU_PREV_U] = tau_u;
    st[TAU_PREV_R] = tau_r;
    /* observer.apply */
    st[P_U] = u; st[P_V] = v; st[P_R] = r;
    st[P_TAU_U] = tau_u; st[P_TAU_R] = tau_r;
    observer_n(c, u, v, r, tau_u, tau_r, st + N0_U);
    st[PENDING] = 1.0;
    if (c[ANTI_WINDUP] != 0.0) {
        st[INT_UE] = st[INT_UE] + (tau_u == tau_u_raw ? dt * u_e : 0.0);
        st[INT_VE] = st[INT_VE] + (tau_r == tau_r_raw ? dt * v_e : 0.0);
    } else {
        st[INT_UE] = st[INT_UE] + dt * u_e;
        st[INT_VE] = st[INT_VE] + dt * v_e;
    }
    if (c[POS_KI] != 0.0) {                                  /* only near the reference */
        st[INT_XE] = st[INT_XE] + dt * xe_rate;
        st[INT_YE] = st[INT_YE] + dt * ye_rate;
    }
    st[N_STEPS] = st[N_STEPS] + 1.0;

    tau[0] = tau_u;
    tau[1] = tau_r;
    double t[N_TERMS] = {xe, ye, alpha_u, alpha_v, u_e, v_e, s1, s2, X_u, X_u_dot, X_p, X_p_dot,
                         v_dot, v_ddot, r_dot_d, d_hat_u, d_hat_v, d_hat_r, tau_u_raw, tau_r_raw};
    for (int i = 0; i < N_TERMS; i++)
        terms[i] = t[i];
}
