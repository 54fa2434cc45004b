/* ua_controller.c: the FF, EL and NO controllers of one planned motion, in C99 (see ua_controller.h).
 *
 * ${provenance}
 *
 * The model below is written from the same equations as underact's compiled kernels
 * (underact_cli/core/kernels.py): the inverse dynamics M(q) q'' + c + g + d = B u, solved for the
 * free accelerations by LDL^T, differentiated implicitly; RK4 under zero-order hold with its
 * forward sensitivities, so A = d f^[m]/d x and S = d f^[m]/d u are those of the map computed.
 */
#include "ua_controller.h"

#include <math.h>
#include <string.h>

#define UA_TORQUE 0
#define UA_ACCELERATION 1

/* ======================================================================
 * The motion and the model (generated)
 * ====================================================================== */
${tables}

/* ======================================================================
 * The engine (the same for every motion)
 * ====================================================================== */
enum { L_M, L_JQ, L_JQD, L_LF, L_CD, L_SD };          /* layers of mats */
enum { V_COS, V_SIN, V_OMEGA, V_ALPHA, V_BIAS, V_DFRIC }; /* rows of vec */
#define NZ (UA_NX + UA_NU)

/* ---- inverse dynamics: M(q), bias = c + g + d, dID/dq and dID/dq' ---- */

/* tanh(x) as the kernels compute it (tanh in underact_cli/core/models/scratch.py): 1 - 2 / (exp(2|x|) + 1)
 * beyond |x| = 0.625, Cephes' rational approximation within, 1 in magnitude from |x| = 22. */
static double ua_tanh(double x)
{
    static const double P[3] = {-1.61468768441708447952e3, -9.92877231001918586564e1, -9.64399179425052238628e-1};
    static const double Q[3] = {4.84406305325125486048e3, 2.23548839060100448583e3, 1.12811678491632931402e2};
    const double a = fabs(x);
    double s, z;
    if (a > 0.625) {
        z = a >= 22.0 ? 1.0 : 1.0 - 2.0 / (exp(2.0 * a) + 1.0);
        return x > 0.0 ? z : -z;
    }
    s = x * x;
    z = (P[0] + s * (P[1] + s * P[2])) / (Q[0] + s * (Q[1] + s * (Q[2] + s)));
    return x + x * s * z;
}

/* bias += b q' + c tanh(q'/eps), and its derivative d/dq' (diagonal) */
static void friction(const double *x, ua_workspace *w)
{
    const double eps = ua_params[2 * UA_N];
    int i;
    for (i = 0; i < UA_N; ++i) {
        const double t = ua_tanh(x[UA_N + i] / eps);
        w->vec[V_BIAS][i] += ua_params[i] * x[UA_N + i] + ua_params[UA_N + i] * t;
        w->vec[V_DFRIC][i] = ua_params[i] + ua_params[UA_N + i] * (1.0 - t * t) / eps;
    }
}

${dynamics}
/* ---- small dense linear algebra ---- */

/* A = L D L^T in place for the SPD matrix A (n x n, row stride ld): the unit lower triangle of L below the
 * diagonal, D^-1 on it (no square roots; a solve multiplies by it); 0 if not positive definite. */
static int ldl(double *A, int n, int ld)
{
    int i, j, k;
    for (j = 0; j < n; ++j) {
        double d = A[j * ld + j];
        for (k = 0; k < j; ++k)
            d -= A[j * ld + k] * A[j * ld + k] / A[k * ld + k];
        if (!(d > 0.0))
            return 0;
        A[j * ld + j] = 1.0 / d;
        for (i = j + 1; i < n; ++i) {
            double s = A[i * ld + j];
            for (k = 0; k < j; ++k)
                s -= A[i * ld + k] * A[j * ld + k] / A[k * ld + k];
            A[i * ld + j] = s / d;
        }
    }
    return 1;
}

/* Solve (L D L^T) X = B[:n, c0:c1] in place (B with row stride ldb), L and D^-1 from ldl. */
static void ldl_solve(const double *F, int n, int ld, double *B, int ldb, int c0, int c1)
{
    int c, i, k;
    for (c = c0; c < c1; ++c) {
        for (i = 0; i < n; ++i) {
            double s = B[i * ldb + c];
            for (k = 0; k < i; ++k)
                s -= F[i * ld + k] * B[k * ldb + c];
            B[i * ldb + c] = s;
        }
        for (i = n - 1; i >= 0; --i) {
            double s = B[i * ldb + c] * F[i * ld + i];
            for (k = i + 1; k < n; ++k)
                s -= F[k * ld + i] * B[k * ldb + c];
            B[i * ldb + c] = s;
        }
    }
}

/* ---- forward dynamics with exact Jacobians ---- */

/* q'' at x under u in D[:, 0]; with with_jac also dq''/dq, dq''/dq', dq''/du in D[:, 1:].
 * Returns 0 if the free block of the mass matrix is not positive definite. */
static int forward_dynamics(const double *x, const double *u, int with_jac, ua_workspace *w)
{
    int r, c, i;
    mass_bias(x, w);
    /* known rows: q''_K = u, so dq''_K/d(q, q') = 0 and dq''_K/du = I */
    for (r = 0; r < UA_NK; ++r) {
        i = ua_known[r];
        for (c = 0; c < UA_NC; ++c)
            w->D[i][c] = 0.0;
        w->D[i][0] = u[r];
        w->D[i][1 + 2 * UA_N + r] = 1.0;
    }
    /* free rows (section II): M_FF q''_F = B_F u - bias_F - M_FK q''_K */
    for (r = 0; r < UA_NF; ++r) {
        double s;
        i = ua_free[r];
        s = -w->vec[V_BIAS][i];
        for (c = 0; c < UA_NK; ++c)
            s -= w->mats[L_M][i][ua_known[c]] * u[c];
#if UA_MODE == UA_TORQUE
        if (ua_inp[i] >= 0)
            s += u[ua_inp[i]];
#endif
        w->rhs[r][0] = s;
        for (c = 0; c < UA_NF; ++c)
            w->mats[L_LF][r][c] = w->mats[L_M][i][ua_free[c]];
    }
    if (!ldl(&w->mats[L_LF][0][0], UA_NF, UA_N))
        return 0;
    ldl_solve(&w->mats[L_LF][0][0], UA_NF, UA_N, &w->rhs[0][0], UA_NC, 0, 1);
    for (r = 0; r < UA_NF; ++r)
        w->D[ua_free[r]][0] = w->rhs[r][0];
    if (!with_jac)
        return 1;
    /* implicit differentiation of ID_F(q, q', q'') = B_F u:
     * M_FF dq''_F = -dID_F/dq dq - dID_F/dq' dq' + (B_F - M_FK) du */
    id_jacobians(x, w);
    for (r = 0; r < UA_NF; ++r) {
        i = ua_free[r];
        for (c = 0; c < UA_N; ++c) {
            w->rhs[r][1 + c] = -w->mats[L_JQ][i][c];
            w->rhs[r][1 + UA_N + c] = -w->mats[L_JQD][i][c];
        }
        for (c = 0; c < UA_NU; ++c) {
#if UA_MODE == UA_TORQUE
            w->rhs[r][1 + 2 * UA_N + c] = ua_inp[i] == c ? 1.0 : 0.0;
#else
            w->rhs[r][1 + 2 * UA_N + c] = -w->mats[L_M][i][ua_known[c]];
#endif
        }
    }
    ldl_solve(&w->mats[L_LF][0][0], UA_NF, UA_N, &w->rhs[0][0], UA_NC, 1, UA_NC);
    for (r = 0; r < UA_NF; ++r)
        for (c = 1; c < UA_NC; ++c)
            w->D[ua_free[r]][c] = w->rhs[r][c];
    return 1;
}

/* ---- RK4 with sensitivities and the m-step map (eq. 2, 3) ---- */

/* One classical RK4 step of length h under constant u; the new state in ks[4]. With with_jac,
 * dk_s = K_s (W + c_s h dk_{s-1}) + [0 | U_s] in dks[0..3] and [dx_next/dx, dx_next/du] in dks[4]. */
static int rk4_step(const double *x, const double *u, double h, int with_jac, ua_workspace *w)
{
    int s, i, j, col, ok = 1;
    for (s = 0; s < 4; ++s) {
        const double c = s == 0 ? 0.0 : (s == 3 ? 1.0 : 0.5), ch = c * h;
        for (i = 0; i < UA_NX; ++i)
            w->ks[4][i] = s > 0 ? x[i] + ch * w->ks[s - 1][i] : x[i];
        ok &= forward_dynamics(w->ks[4], u, with_jac, w);
        for (i = 0; i < UA_N; ++i) {
            w->ks[s][i] = w->ks[4][UA_N + i];
            w->ks[s][UA_N + i] = w->D[i][0];
        }
        if (!with_jac)
            continue;
        /* Y = W + c_s h dk_{s-1}, built in layer 4 */
        for (i = 0; i < UA_NX; ++i) {
            for (col = 0; col < NZ; ++col)
                w->dks[4][i][col] = s > 0 ? ch * w->dks[s - 1][i][col] : 0.0;
            w->dks[4][i][i] += 1.0;
        }
        /* dk_s = K_s Y + [0 | U_s], K_s Y = [Y_bottom; Jq Y_top + Jv Y_bottom] */
        for (i = 0; i < UA_N; ++i) {
            for (col = 0; col < NZ; ++col) {
                w->dks[s][i][col] = w->dks[4][UA_N + i][col];
                w->dks[s][UA_N + i][col] = col >= UA_NX ? w->D[i][1 + col] : 0.0;
            }
            for (j = 0; j < UA_N; ++j) {
                const double jq = w->D[i][1 + j], jv = w->D[i][1 + UA_N + j];
                for (col = 0; col < NZ; ++col)
                    w->dks[s][UA_N + i][col] += jq * w->dks[4][j][col] + jv * w->dks[4][UA_N + j][col];
            }
        }
    }
    for (i = 0; i < UA_NX; ++i)
        w->ks[4][i] = x[i] + h / 6.0 * (w->ks[0][i] + 2.0 * w->ks[1][i] + 2.0 * w->ks[2][i] + w->ks[3][i]);
    if (with_jac) {
        for (i = 0; i < UA_NX; ++i) {
            for (col = 0; col < NZ; ++col)
                w->dks[4][i][col] = h / 6.0 * (w->dks[0][i][col] + 2.0 * w->dks[1][i][col]
                                               + 2.0 * w->dks[2][i][col] + w->dks[3][i][col]);
            w->dks[4][i][i] += 1.0;
        }
    }
    return ok;
}

/* x_f = f^[len](x0, r), each r_b held one sample of UA_SUBSTEPS RK4 steps; with with_jac
 * [A | S] of x_f in w->Z (UA_NX + len UA_NU columns). Returns 0 if the state became non-finite
 * or the mass matrix lost positive definiteness. */
static int rollout(const double *x0, const double *r, int len, int with_jac, double *xf, ua_workspace *w)
{
    const int zw = UA_NX + len * UA_NU;
    double x[UA_NX];
    int b, i, j, c, sub;
    memcpy(x, x0, sizeof x);
    if (with_jac)
        for (i = 0; i < UA_NX; ++i)
            for (c = 0; c < zw; ++c)
                w->Z[i][c] = i == c ? 1.0 : 0.0;
    for (b = 0; b < len; ++b) {
        const double *u = r + b * UA_NU;
        const int ncols = UA_NX + (b + 1) * UA_NU; /* columns of later samples are still zero */
        for (sub = 0; sub < UA_SUBSTEPS; ++sub) {
            if (!rk4_step(x, u, UA_H, with_jac, w))
                return 0;
            memcpy(x, w->ks[4], sizeof x);
            if (!with_jac)
                continue;
            /* Z <- Phi_x Z + Phi_u E_b, Phi = dks[4] */
            for (i = 0; i < UA_NX; ++i) {
                for (c = 0; c < ncols; ++c)
                    w->tmp[i][c] = 0.0;
                for (j = 0; j < UA_NX; ++j) {
                    const double phi = w->dks[4][i][j];
                    for (c = 0; c < ncols; ++c)
                        w->tmp[i][c] += phi * w->Z[j][c];
                }
            }
            for (i = 0; i < UA_NX; ++i) {
                for (c = 0; c < ncols; ++c)
                    w->Z[i][c] = w->tmp[i][c];
                for (c = 0; c < UA_NU; ++c)
                    w->Z[i][UA_NX + b * UA_NU + c] += w->dks[4][i][UA_NX + c];
            }
        }
        for (i = 0; i < UA_NX; ++i)
            if (!isfinite(x[i]))
                return 0;
    }
    memcpy(xf, x, sizeof x);
    return 1;
}

/* e = x_f - target and ||e|| */
static double residual(const double *xf, const double *target, double *e)
{
    double norm2 = 0.0;
    int i;
    for (i = 0; i < UA_NX; ++i) {
        e[i] = xf[i] - target[i];
        norm2 += e[i] * e[i];
    }
    return sqrt(norm2);
}

/* r_out = r - S^T (S S^T + mu^2 I)^{-1} e (eq. 10, 15), S = Z[:, UA_NX:] of a rollout over len samples */
static void damped_step(int len, const double *e, const double *r, double mu, double *r_out, ua_workspace *w)
{
    const int nr = len * UA_NU;
    double v[UA_NX];
    int i, j, c;
    for (i = 0; i < UA_NX; ++i) {
        for (j = 0; j <= i; ++j) {
            double s = 0.0;
            for (c = 0; c < nr; ++c)
                s += w->Z[i][UA_NX + c] * w->Z[j][UA_NX + c];
            w->SSt[i][j] = s;
            w->SSt[j][i] = s;
        }
        w->SSt[i][i] += mu * mu;
    }
    memcpy(v, e, sizeof v);
    ldl(&w->SSt[0][0], UA_NX, UA_NX);
    ldl_solve(&w->SSt[0][0], UA_NX, UA_NX, v, 1, 0, 1);
    for (c = 0; c < nr; ++c) {
        double s = 0.0;
        for (i = 0; i < UA_NX; ++i)
            s += w->Z[i][UA_NX + c] * v[i];
        r_out[c] = r[c] - s;
    }
}

static double clip(double v, double lower, double upper)
{
    return v < lower ? lower : (v > upper ? upper : v);
}

/* Levenberg-Marquardt iterations (eq. 15) on ||f^[len](x0, r) - target||^2 from r, in place, within the input
 * limits: at most max_steps trials while ||e|| > UA_NO_TOLERANCE; a trial is taken only if it lowers ||e||.
 * Adaptive damping (Marquardt): mu falls by UA_NO_FACTOR after a taken step and rises by it after a failed
 * one, which is retried from the Jacobian at hand; fixed damping: a failed trial ends the iterations.
 * out = [||e|| before, ||e|| after, trials]. Returns 0 if the rollout from r failed. */
static int lm_solve(const double *x0, double *r, int len, const double *target, double mu, int max_steps,
                    ua_workspace *w, double out[3])
{
    double xf[UA_NX], e[UA_NX], e_try[UA_NX], res, res_try;
    int tried = 0, b, i;
    if (!rollout(x0, r, len, 1, xf, w))
        return 0;
    res = residual(xf, target, e);
    out[0] = res;
    while (tried < max_steps && res > UA_NO_TOLERANCE) {
        damped_step(len, e, r, mu, w->r_try, w);
        for (b = 0; b < len; ++b)
            for (i = 0; i < UA_NU; ++i)
                w->r_try[b * UA_NU + i] = clip(w->r_try[b * UA_NU + i], ua_lower[i], ua_upper[i]);
        ++tried;
        res_try = rollout(x0, w->r_try, len, 0, xf, w) ? residual(xf, target, e_try) : INFINITY;
        if (res_try < res) {
            memcpy(r, w->r_try, (size_t)len * UA_NU * sizeof *r);
            rollout(x0, r, len, 1, xf, w);
            res = residual(xf, target, e);
            if (UA_NO_ADAPTIVE)
                mu /= UA_NO_FACTOR;
        } else if (UA_NO_ADAPTIVE) {
            mu *= UA_NO_FACTOR;
        } else {
            break;
        }
    }
    out[1] = res;
    out[2] = tried;
    return 1;
}

/* ---- the controllers ---- */

void ua_init(ua_state *s)
{
    memset(s, 0, sizeof *s);
    s->no_iterations = UA_NO_ITERATIONS;
    s->no_mu = UA_NO_MU;
    s->el_sub = -1;
    s->no_ready = -1;
    s->no_last_k = -1;
    s->no_last.k = -1;
}

int ua_ff_step(ua_state *s, int k, const double y[UA_NX], double u[UA_NU])
{
    (void)s;
    (void)y;
    if (k < 0 || k >= UA_N_SAMPLES)
        return UA_ERR_SAMPLE;
    memcpy(u, ua_u + k * UA_NU, UA_NU * sizeof *u);
    return UA_OK;
}

/* delta = R_j (x - x_hat_k), the correction of the m_S inputs of sub-interval j = k / m_S (eq. 5, 19) */
static void el_correction(int k, const double *x, double *delta)
{
    const int j = k / UA_M_S;
    double dx[UA_NX];
    int c, i;
    for (i = 0; i < UA_NX; ++i)
        dx[i] = x[i] - ua_x_hat[k][i];
    for (c = 0; c < UA_M_S * UA_NU; ++c) {
        double s = 0.0;
        for (i = 0; i < UA_NX; ++i)
            s += ua_R[j][c][i] * dx[i];
        delta[c] = s;
    }
}

int ua_el_step(ua_state *s, int k, const double y[UA_NX], double u[UA_NU])
{
    const int j = k / UA_M_S, i = k % UA_M_S;
    int c;
    if (k < 0 || k >= UA_N_SAMPLES)
        return UA_ERR_SAMPLE;
    if (i == 0) { /* eq. (5): r(x_k) = u_hat_k + R_j (x_k - x_hat_k), over the sub-interval */
        el_correction(k, y, s->el_correction);
        s->el_sub = j;
    } else if (s->el_sub != j) {
        return UA_ERR_ORDER;
    }
    for (c = 0; c < UA_NU; ++c)
        u[c] = clip(ua_u[k * UA_NU + c] + s->el_correction[i * UA_NU + c], ua_lower[c], ua_upper[c]);
    return UA_OK;
}

int ua_predict(ua_state *s, const double x[UA_NX], const double u[UA_NU], double x_next[UA_NX])
{
    return rollout(x, u, 1, 0, x_next, &s->work) ? UA_OK : UA_ERR_MODEL;
}

/* ||f^[len](x, r) - target||, infinite where the rollout fails */
static double predicted_residual(ua_state *s, const double *x, const double *r, int len, const double *target)
{
    double xf[UA_NX], e[UA_NX];
    return rollout(x, r, len, 0, xf, &s->work) ? residual(xf, target, e) : INFINITY;
}

/* The start `which` (0, 1, 2) of NO's sample k = j m_S + i, in the order ShrinkingHorizonNO.starts tries them:
 * at a sub-interval start eq. (19) and u_hat (with the guarded start the one of smaller predicted residual
 * first), else the previous solution without its first element and u_hat; then u_last held. */
static void no_start(ua_state *s, int k, const double *x_pred, const double *target, const double *u_last,
                     int which, double *r)
{
    const int i = k % UA_M_S, len = UA_M_S - i;
    const double *u_hat = ua_u + k * UA_NU;
    double r_el[UA_M_S * UA_NU];
    int c, el_first = 1;
    if (which == 2) {
        for (c = 0; c < len * UA_NU; ++c)
            r[c] = u_last[c % UA_NU];
        return;
    }
    if (i > 0) {
        if (which == 0)
            memmove(r, s->no_r + UA_NU, (size_t)len * UA_NU * sizeof *r);
        else
            memcpy(r, u_hat, (size_t)len * UA_NU * sizeof *r);
        return;
    }
    el_correction(k, x_pred, r_el);
    for (c = 0; c < UA_M_S * UA_NU; ++c)
        r_el[c] += u_hat[c]; /* eq. (19) */
    if (UA_NO_GUARDED)
        el_first = !(predicted_residual(s, x_pred, u_hat, len, target) < predicted_residual(s, x_pred, r_el, len,
                                                                                             target));
    memcpy(r, (which == 0) == el_first ? r_el : u_hat, (size_t)len * UA_NU * sizeof *r);
}

/* NO at sample k = j m_S + i from the prediction x~_k: minimise ||f^[m_S - i](x~_k, r) - x_hat_{(j+1) m_S}||^2
 * (eq. 20) by LM steps (eq. 15) from the first start (no_start) whose rollout succeeds, else hold u_last, the
 * input applied over the sample before k. */
static int no_solve(ua_state *s, int k, const double *x_pred, const double *u_last)
{
    const int i = k % UA_M_S, len = UA_M_S - i;
    const double *target = ua_x_hat[(k / UA_M_S + 1) * UA_M_S];
    double r[UA_M_S * UA_NU], out[3];
    int c, which;
    for (which = 0; which < 3; ++which) {
        no_start(s, k, x_pred, target, u_last, which, r);
        for (c = 0; c < len * UA_NU; ++c)
            r[c] = clip(r[c], ua_lower[c % UA_NU], ua_upper[c % UA_NU]);
        if (lm_solve(x_pred, r, len, target, s->no_mu, s->no_iterations, &s->work, out))
            break;
    }
    if (which == 3) { /* no start has a rollout: the last input held (r holds it), without iterations */
        out[0] = out[1] = INFINITY;
        out[2] = 0.0;
    }
    memcpy(s->no_r, r, (size_t)len * UA_NU * sizeof *r);
    s->no_horizon = len;
    s->no_ready = k;
    s->no_last.k = k;
    s->no_last.horizon = len;
    s->no_last.fallbacks = which;
    s->no_last.residual_before = out[0];
    s->no_last.residual_after = out[1];
    s->no_last.iterations = (int)out[2];
    return UA_OK;
}

int ua_no_output(ua_state *s, int k, const double y[UA_NX], double u[UA_NU])
{
    int rc;
    if (k < 0 || k >= UA_N_SAMPLES)
        return UA_ERR_SAMPLE;
    if (k == 0) { /* at rest before the start, the prediction of y_0 is y_0 itself */
        rc = no_solve(s, 0, y, ua_u);
        if (rc != UA_OK)
            return rc;
    }
    if (s->no_ready != k)
        return UA_ERR_ORDER;
    memcpy(u, s->no_r, UA_NU * sizeof *u);
    memcpy(s->no_y, y, sizeof s->no_y);
    memcpy(s->no_u, u, sizeof s->no_u);
    s->no_last_k = k;
    return UA_OK;
}

int ua_no_prepare(ua_state *s)
{
    double x_pred[UA_NX];
    const int next = s->no_last_k + 1;
    if (s->no_last_k < 0 || s->no_ready == next)
        return s->no_last_k < 0 ? UA_ERR_ORDER : UA_OK;
    if (next >= UA_N_SAMPLES)
        return UA_OK;
    /* computed during [k T_S, (k+1) T_S), ready at k + 1 (section V-B): x~_{k+1} = f(y_k, u_k) */
    if (ua_predict(s, s->no_y, s->no_u, x_pred) != UA_OK)
        return UA_ERR_MODEL;
    return no_solve(s, next, x_pred, s->no_u);
}

int ua_no_step(ua_state *s, int k, const double y[UA_NX], double u[UA_NU])
{
    const int rc = ua_no_output(s, k, y, u);
    return rc != UA_OK ? rc : ua_no_prepare(s);
}

int ua_desired_state(int k, double x_hat[UA_NX])
{
    if (k < 0 || k > UA_N_SAMPLES)
        return UA_ERR_SAMPLE;
    memcpy(x_hat, ua_x_hat[k], sizeof ua_x_hat[k]);
    return UA_OK;
}

const char *ua_error_text(int code)
{
    switch (code) {
    case UA_OK:
        return "ok";
    case UA_ERR_SAMPLE:
        return "sample k outside the motion";
    case UA_ERR_ORDER:
        return "samples out of order";
    case UA_ERR_MODEL:
        return "NO's model failed (non-finite state or mass matrix not positive definite)";
    default:
        return "unknown error";
    }
}
