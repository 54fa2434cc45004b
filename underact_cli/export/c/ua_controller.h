/* ua_controller.h: the FF, EL and NO controllers of one planned motion, in C99.
 *
 * ${provenance}
 *
 * Units are SI: angles [rad], positions [m], time [s]; the state is
 * x = [q_1 .. q_n, q'_1 .. q'_n]; the input u is ${input_units}.
 * No dynamic allocation and no mutable state outside the caller's ua_state.
 */
#ifndef UA_CONTROLLER_H
#define UA_CONTROLLER_H

/* ---- the motion (generated) ------------------------------------------- */
#define UA_N ${n}                  /* joints */
#define UA_NX ${nx}                 /* states, 2 n */
#define UA_NU ${n_u}                 /* inputs, one per active joint */
#define UA_M_S ${m_S}                /* controller samples per sub-interval */
#define UA_N_SUB ${n_sub}             /* sub-intervals, a m */
#define UA_N_SAMPLES ${n_samples}         /* controller samples, a m m_S */
#define UA_T_S ${T_S}       /* controller sample time T_S [s] */
#define UA_NO_ITERATIONS ${iterations}       /* NO's iteration budget p per sample (default of ua_state.no_iterations) */
#define UA_NO_MU ${mu}           /* mu_NO, the Levenberg-Marquardt damping of each sample's first step */

/* ---- sizes of the caller-owned workspace -------------------------------- */
#define UA_NC (1 + 2 * UA_N + UA_NU)       /* columns of [q'' | dq''/dq | dq''/dq' | dq''/du] */
#define UA_ZW (UA_NX + UA_M_S * UA_NU)     /* columns of [A | S] over the longest horizon */

/* Return codes of the step functions. */
enum {
    UA_OK = 0,
    UA_ERR_SAMPLE = 1, /* k outside 0 .. UA_N_SAMPLES - 1 */
    UA_ERR_ORDER = 2,  /* samples out of order (EL: a sub-interval not started at its first sample;
                          NO: k is not the sample after the last, or k = 0 restarts) */
    UA_ERR_MODEL = 3   /* NO's model failed: a non-finite state, or a mass matrix not positive definite */
};

/* Scratch of the model, its sensitivities and the least-squares step. */
typedef struct {
    double mats[6][UA_N][UA_N];          /* M, dID/dq, dID/dq', LDL^T factors, cos and sin of angle differences */
    double vec[6][UA_N];                 /* cos, sin, absolute velocities, accelerations, bias, friction slope */
    double rhs[UA_N][UA_NC];
    double D[UA_N][UA_NC];               /* q'' and its Jacobians */
    double ks[5][UA_NX];                 /* RK4 stage slopes; the new state */
    double dks[5][UA_NX][UA_NX + UA_NU]; /* their derivatives; the step's Jacobian */
    double Z[UA_NX][UA_ZW];              /* [A | S] of the rollout */
    double tmp[UA_NX][UA_ZW];
    double SSt[UA_NX][UA_NX];            /* S S^T + mu^2 I, then its LDL^T factors */
    double r_try[UA_M_S * UA_NU];
} ua_workspace;

/* What NO did at its last solve. */
typedef struct {
    int k;                  /* the sample solved for */
    int horizon;            /* remaining samples of the sub-interval, m_S - j */
    int iterations;         /* LM steps tried */
    int fallbacks;          /* starts passed over because their rollout failed (0: the regular start; 3: none had
                               one, the last input is held) */
    double residual_before; /* ||f^[m_S - j](x~_k, r) - x_hat_target|| at the initial value */
    double residual_after;  /* the same at the solution */
} ua_no_statistics;

/* A controller's state: one per controller instance, owned by the caller. */
typedef struct {
    int no_iterations;            /* NO's iteration budget p per sample */
    double no_mu;                 /* mu_NO */
    ua_no_statistics no_last;     /* NO's last solve */
    /* internal */
    int el_sub;                   /* sub-interval of el_correction, -1 before the first */
    double el_correction[UA_M_S * UA_NU];
    int no_ready;                 /* sample whose input NO has computed, -1 none */
    int no_last_k;                /* last sample output, -1 none */
    int no_horizon;
    double no_r[UA_M_S * UA_NU];  /* NO's solution over the remaining horizon */
    double no_y[UA_NX];           /* the last measurement, */
    double no_u[UA_NU];           /* the input output at it */
    ua_workspace work;
} ua_state;

/* Reset a state for a new run of the motion (also sets the NO settings above to their configured values). */
void ua_init(ua_state *s);

/* The input u_k of sample k (applied over [k T_S, (k + 1) T_S)) from the measurement y_k.
 * ff: the feedforward u_hat, open loop (y unused).
 * el: extended linearisation (section IV-A): at a sub-interval start k = j m_S, the correction
 *     R_j (y_k - x_hat_k) for the sub-interval's m_S samples (eq. 5); call every sample in order.
 * no: nonlinear online optimisation on shrinking horizons (section V): returns the input computed
 *     during the previous sample and then computes u_{k+1} from the prediction x~_{k+1} = f(y_k, u_k)
 *     (section V-B); u_k does not depend on y_k except at k = 0. Call k = 0, 1, 2, ... in order.
 * Each returns UA_OK or an error code. */
int ua_ff_step(ua_state *s, int k, const double y[UA_NX], double u[UA_NU]);
int ua_el_step(ua_state *s, int k, const double y[UA_NX], double u[UA_NU]);
int ua_no_step(ua_state *s, int k, const double y[UA_NX], double u[UA_NU]);

/* ua_no_step in its two halves, for a real-time loop: at the sample instant ua_no_output writes u_k
 * (at once; at k = 0 it solves first), to be applied; ua_no_prepare then computes u_{k+1} within the
 * sample time. */
int ua_no_output(ua_state *s, int k, const double y[UA_NX], double u[UA_NU]);
int ua_no_prepare(ua_state *s);

/* NO's model: x_next = f(x, u), one sample T_S of RK4 under zero-order hold. */
int ua_predict(ua_state *s, const double x[UA_NX], const double u[UA_NU], double x_next[UA_NX]);

/* The planned state x_hat_k, k = 0 .. UA_N_SAMPLES; UA_ERR_SAMPLE outside. */
int ua_desired_state(int k, double x_hat[UA_NX]);

/* A return code in words. */
const char *ua_error_text(int code);

#endif /* UA_CONTROLLER_H */
