/* The cart-pole's inverse dynamics for an exported controller (inserted into ua_controller.c at ${dynamics}):
 * mass_bias fills M(q) and bias = c + g + d, id_jacobians dID/dq and dID/dq' at fixed q'' (D[:, 0]);
 * the C of the compiled kernels of underact_cli/core/models/cart_pole.py. */
/* Cart-pole: q = [s, phi], phi from upright. */
static void mass_bias(const double *x, ua_workspace *w)
{
    const double mc = ua_params[5], mp = ua_params[6], lc = ua_params[7], Ip = ua_params[8], g = ua_params[9];
    const double c = cos(x[1]), s = sin(x[1]);
    w->mats[L_M][0][0] = mc + mp;
    w->mats[L_M][0][1] = mp * lc * c;
    w->mats[L_M][1][0] = mp * lc * c;
    w->mats[L_M][1][1] = mp * lc * lc + Ip;
    w->vec[V_BIAS][0] = -mp * lc * s * x[3] * x[3];
    w->vec[V_BIAS][1] = -mp * g * lc * s;
    friction(x, w);
}

static void id_jacobians(const double *x, ua_workspace *w)
{
    const double mp = ua_params[6], lc = ua_params[7], g = ua_params[9];
    const double c = cos(x[1]), s = sin(x[1]);
    w->mats[L_JQ][0][0] = 0.0;
    w->mats[L_JQ][1][0] = 0.0;
    w->mats[L_JQ][0][1] = -mp * lc * (s * w->D[1][0] + c * x[3] * x[3]);
    w->mats[L_JQ][1][1] = -mp * lc * (s * w->D[0][0] + g * c);
    w->mats[L_JQD][0][0] = w->vec[V_DFRIC][0];
    w->mats[L_JQD][0][1] = -2.0 * mp * lc * s * x[3];
    w->mats[L_JQD][1][0] = 0.0;
    w->mats[L_JQD][1][1] = w->vec[V_DFRIC][1];
}
