/* The planar arm's inverse dynamics for an exported controller (inserted into ua_controller.c at ${dynamics}):
 * mass_bias fills M(q) and bias = c + g + d, id_jacobians dID/dq and dID/dq' at fixed q'' (D[:, 0]);
 * the C of the compiled kernels of underact_cli/core/models/planar_arm.py. */
/* a <- L^T a L in place, L the lower-triangular matrix of ones (suffix sums) */
static void suffix_both(double a[UA_N][UA_N])
{
    int j, k;
    for (j = 0; j < UA_N; ++j) {
        double acc = 0.0;
        for (k = UA_N - 1; k >= 0; --k) {
            acc += a[j][k];
            a[j][k] = acc;
        }
    }
    for (k = 0; k < UA_N; ++k) {
        double acc = 0.0;
        for (j = UA_N - 1; j >= 0; --j) {
            acc += a[j][k];
            a[j][k] = acc;
        }
    }
}

/* cos and sin of theta_j - theta_k (CD, SD) and, under gravity only, of theta_j (COS, SIN): the relative angles'
 * on the subdiagonal, the rest by the angle-sum formulas, the diagonal exactly 1 and 0 (as _angle_differences of
 * planar_arm.py). */
static void angle_differences(const double *x, ua_workspace *w)
{
    const double *G = ua_params + 2 * UA_N + 1 + UA_N * UA_N, *H = G + UA_N + UA_N * UA_N;
    int gravity = 0, i, j, k;
    for (i = 1; i < UA_N; ++i) {
        w->mats[L_CD][i][i - 1] = cos(x[i]);
        w->mats[L_SD][i][i - 1] = sin(x[i]);
    }
    for (j = 0; j < UA_N; ++j) {
        w->mats[L_CD][j][j] = 1.0;
        w->mats[L_SD][j][j] = 0.0;
        for (k = j - 2; k >= 0; --k) {
            const double c = w->mats[L_CD][k + 1][k], s = w->mats[L_SD][k + 1][k];
            w->mats[L_CD][j][k] = w->mats[L_CD][j][k + 1] * c - w->mats[L_SD][j][k + 1] * s;
            w->mats[L_SD][j][k] = w->mats[L_SD][j][k + 1] * c + w->mats[L_CD][j][k + 1] * s;
        }
    }
    for (j = 0; j < UA_N; ++j)
        for (k = j + 1; k < UA_N; ++k) {
            w->mats[L_CD][j][k] = w->mats[L_CD][k][j];
            w->mats[L_SD][j][k] = -w->mats[L_SD][k][j];
        }
    for (j = 0; j < UA_N; ++j)
        gravity |= G[j] != 0.0 || H[j] != 0.0;
    if (gravity) {
        w->vec[V_COS][0] = cos(x[0]);
        w->vec[V_SIN][0] = sin(x[0]);
        for (j = 1; j < UA_N; ++j) {
            const double c = w->mats[L_CD][j][j - 1], s = w->mats[L_SD][j][j - 1];
            w->vec[V_COS][j] = w->vec[V_COS][j - 1] * c - w->vec[V_SIN][j - 1] * s;
            w->vec[V_SIN][j] = w->vec[V_SIN][j - 1] * c + w->vec[V_COS][j - 1] * s;
        }
    }
}

/* Planar arm in absolute angles theta = L q:
 * M = L^T (C o cos(theta_j - theta_k) + S o sin(theta_j - theta_k)) L,
 * bias = L^T (C o sin(theta_j - theta_k) - S o cos(theta_j - theta_k)) omega^2
 *        + L^T (G o cos theta - H o sin theta) + d(q');
 * the S and H terms only where a centre of mass lies off its link's line (the flag after H); the motors' rotors'
 * constant R added to M where modelled (the flag after that, then R). */
static void mass_bias(const double *x, ua_workspace *w)
{
    const double *C = ua_params + 2 * UA_N + 1, *G = C + UA_N * UA_N, *S = G + UA_N, *H = S + UA_N * UA_N;
    const double *R = H + UA_N + 2;
    const int off_line = H[UA_N] != 0.0, rotors = H[UA_N + 1] != 0.0;
    double omega = 0.0, acc = 0.0;
    int j, k;
    for (j = 0; j < UA_N; ++j) {
        omega += x[UA_N + j];
        w->vec[V_OMEGA][j] = omega;
    }
    angle_differences(x, w);
    for (j = 0; j < UA_N; ++j)
        for (k = 0; k < UA_N; ++k)
            w->mats[L_M][j][k] = C[j * UA_N + k] * w->mats[L_CD][j][k];
    if (off_line)
        for (j = 0; j < UA_N; ++j)
            for (k = 0; k < UA_N; ++k)
                w->mats[L_M][j][k] += S[j * UA_N + k] * w->mats[L_SD][j][k];
    suffix_both(w->mats[L_M]);
    if (rotors)
        for (j = 0; j < UA_N; ++j)
            for (k = 0; k < UA_N; ++k)
                w->mats[L_M][j][k] += R[j * UA_N + k];
    for (j = UA_N - 1; j >= 0; --j) {
        double s = G[j] * w->vec[V_COS][j];
        for (k = 0; k < UA_N; ++k)
            s += C[j * UA_N + k] * w->mats[L_SD][j][k] * w->vec[V_OMEGA][k] * w->vec[V_OMEGA][k];
        if (off_line) {
            s -= H[j] * w->vec[V_SIN][j];
            for (k = 0; k < UA_N; ++k)
                s -= S[j * UA_N + k] * w->mats[L_CD][j][k] * w->vec[V_OMEGA][k] * w->vec[V_OMEGA][k];
        }
        acc += s;
        w->vec[V_BIAS][j] = acc;
    }
    friction(x, w);
}

/* dID/dq and dID/dq' at fixed q'' (D[:, 0]). With P_jk = C_jk (sin(theta_jk) alpha_k - cos(theta_jk) omega_k^2)
 * - S_jk (cos(theta_jk) alpha_k + sin(theta_jk) omega_k^2): dID_theta/dtheta = P - diag(rowsum P)
 * - diag(G o sin theta + H o cos theta), dID_theta/domega_jk = 2 (C_jk sin(theta_jk) - S_jk cos(theta_jk)) omega_k,
 * both mapped by L^T (.) L; the S and H terms as in mass_bias. */
static void id_jacobians(const double *x, ua_workspace *w)
{
    const double *C = ua_params + 2 * UA_N + 1, *G = C + UA_N * UA_N, *S = G + UA_N, *H = S + UA_N * UA_N;
    const int off_line = H[UA_N] != 0.0;
    double acc = 0.0;
    int i, j, k;
    (void)x;
    for (j = 0; j < UA_N; ++j) {
        acc += w->D[j][0];
        w->vec[V_ALPHA][j] = acc;
    }
    for (j = 0; j < UA_N; ++j) {
        double row = 0.0;
        for (k = 0; k < UA_N; ++k) {
            const double cjk = C[j * UA_N + k], sd = w->mats[L_SD][j][k];
            const double p = cjk * (sd * w->vec[V_ALPHA][k]
                                    - w->mats[L_CD][j][k] * w->vec[V_OMEGA][k] * w->vec[V_OMEGA][k]);
            w->mats[L_JQ][j][k] = p;
            row += p;
            w->mats[L_JQD][j][k] = 2.0 * cjk * sd * w->vec[V_OMEGA][k];
        }
        w->mats[L_JQ][j][j] -= row + G[j] * w->vec[V_SIN][j];
        if (off_line) {
            row = 0.0;
            for (k = 0; k < UA_N; ++k) {
                const double sjk = S[j * UA_N + k], cd = w->mats[L_CD][j][k];
                const double p = -sjk * (cd * w->vec[V_ALPHA][k]
                                         + w->mats[L_SD][j][k] * w->vec[V_OMEGA][k] * w->vec[V_OMEGA][k]);
                w->mats[L_JQ][j][k] += p;
                row += p;
                w->mats[L_JQD][j][k] -= 2.0 * sjk * cd * w->vec[V_OMEGA][k];
            }
            w->mats[L_JQ][j][j] -= row + H[j] * w->vec[V_COS][j];
        }
    }
    suffix_both(w->mats[L_JQ]);
    suffix_both(w->mats[L_JQD]);
    for (i = 0; i < UA_N; ++i)
        w->mats[L_JQD][i][i] += w->vec[V_DFRIC][i];
}
