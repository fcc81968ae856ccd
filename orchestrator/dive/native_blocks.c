/* blocks.c -- the dive's Python units as native algebraic blocks.
 *
 * The Gauss-Seidel kernel (gs_kernel.c) runs a whole co-simulation step in C
 * when every unit can be called from C: FMUs through their FMI functions,
 * stateless Python units through a block function
 *
 *     int evaluate(void *block, const double *u, double *y);
 *
 * that computes the unit's outputs y (its ``outputs`` order) from its inputs u
 * (its ``inputs`` order) and returns 0, or 1 with a message in the block.
 *
 * The functions here are the evaluate() of orchestrator/dive/control.py's
 * DiveReference, TrackingController and RobustnessMonitor, written with the
 * same floating-point operations in the same order, so that both paths give
 * bit-identical outputs (tests/cosim/test_gs_kernel.py checks it on random inputs
 * and on whole dives). The Python methods are the reference; a change there
 * must be made here too, and the parity test fails until it is.
 *
 * C11, warning-free with -Wall -Wextra -Wpedantic; with -std=c11 gcc does not
 * contract a*b+c into fused multiply-adds, which would change the last bits.
 * Built at first use by orchestrator/cosim/native.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>

#define KC_MESSAGE_SIZE 1024

/* ------------------------------------------------------------------ reference */

/* Keep in step with KcReference in orchestrator/dive/native_blocks.py. */
typedef struct {
    double gamma_theta, mu_theta, gamma_r, mu_r, theta_start;
    double reel_speed_min, reel_speed_max, dtheta_max, reel_speed_scale;
    char message[KC_MESSAGE_SIZE];
} KcReference;

/* Reference.evaluate: u = (theta), y = (dtheta_ref, dtheta_ref_slope, dr_ref, dr_ref_slope) */
int kc_reference_evaluate(void *block, const double *u, double *y) {
    const KcReference *r = block;
    const double span = r->theta_start - u[0];
    double dtheta = r->gamma_theta + r->mu_theta * span;
    double dtheta_slope = -r->mu_theta;
    double dr, dr_slope;
    if (dtheta > r->dtheta_max) {
        dtheta = r->dtheta_max;
        dtheta_slope = 0.0;
    }
    dr = r->reel_speed_scale * (r->gamma_r + r->mu_r * span);
    dr_slope = -r->reel_speed_scale * r->mu_r;
    if (dr < r->reel_speed_min) {
        dr = r->reel_speed_min;
        dr_slope = 0.0;
    } else if (dr > r->reel_speed_max) {
        dr = r->reel_speed_max;
        dr_slope = 0.0;
    }
    y[0] = dtheta;
    y[1] = dtheta_slope;
    y[2] = dr;
    y[3] = dr_slope;
    return 0;
}

/* ------------------------------------------------------------------ monitor */

/* Keep in step with KcMonitor in orchestrator/dive/native_blocks.py. */
typedef struct {
    double alpha_crit, wind_nominal;
    char message[KC_MESSAGE_SIZE];
} KcMonitor;

/* RobustnessMonitor.evaluate: u = (alpha, airspeed), y = (sigma) */
int kc_monitor_evaluate(void *block, const double *u, double *y) {
    const KcMonitor *m = block;
    y[0] = u[1] / m->wind_nominal * (u[0] - m->alpha_crit);
    return 0;
}

/* ------------------------------------------------------------------ controller */

/* A casadi-generated function (casadi_int = long long) with its work buffers, as
 * orchestrator/cosim/native/casadi_native.py prepares them: arg[i] points to input i, res[i]
 * to output i. */
typedef int (*kc_casadi_fn)(const double **arg, double **res, long long *iw, double *w, int mem);

/* Keep in step with KcCasadi in orchestrator/dive/native_blocks.py. */
typedef struct {
    kc_casadi_fn function;
    const double **arg;
    double **res;
    long long *iw;
    double *w;
} KcCasadi;

/* Keep in step with KcTracking in orchestrator/dive/native_blocks.py. */
typedef struct {
    KcCasadi angle; /* tracking_alpha(x, wind) -> alpha */
    KcCasadi terms; /* tracking_terms(x, wind, p) -> (ddtheta, f_r, grad ddtheta) */
    const double *knots; /* the polar's knots [rad], n_knots of them */
    size_t n_knots;
    const double *cl; /* (n_knots - 1) x 4 cubic coefficients of C_l per segment */
    const double *cd; /* the same for C_d */
    const char *polar_file; /* named in the message when alpha leaves the polar */
    double mass, drum_inertia, drum_radius, torque_constant, k_alpha;
    double omega, zeta, lambda_r, b11_min, u_alpha_max, u_e_min, u_e_max;
    char message[KC_MESSAGE_SIZE];
} KcTracking;

/* Python's max(a, b) and min(a, b): the first argument unless the second is
 * strictly beyond it (so a NaN first argument passes through, as in Python). */
static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

/* bisect.bisect_right(knots, alpha) - 1, capped at n - 2: the segment of alpha */
static size_t segment(const double *knots, size_t n, double alpha) {
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (alpha < knots[mid])
            hi = mid;
        else
            lo = mid + 1;
    }
    return lo - 1 < n - 2 ? lo - 1 : n - 2;
}

/* TrackingController.evaluate: u = (theta, dtheta, tether_length, reel_speed, alpha0,
 * wind_x, wind_y, wind_z, dtheta_ref, dtheta_ref_slope, dr_ref, dr_ref_slope),
 * y = (u_alpha, u_e, dtheta_error, dr_error, guard). */
int kc_tracking_evaluate(void *block, const double *u, double *y) {
    KcTracking *c = block;
    const double deg = 3.141592653589793 / 180.0;
    const double dtheta = u[1], dr = u[3];
    const double dtheta_ref = u[8], s_theta = u[9], dr_ref = u[10], s_r = u[11];
    double *x = (double *)c->angle.arg[0], *wind = (double *)c->angle.arg[1];
    double *tx = (double *)c->terms.arg[0], *twind = (double *)c->terms.arg[1];
    double *p = (double *)c->terms.arg[2];
    double alpha, s, ddtheta, f_r, beta_r, beta_e, a1, a2, b11, b12, b22;
    double e1, de1, v1, e2, v2, u_e, u_alpha;
    const double *g, *a, *b;
    size_t i, k;
    int guard;

    for (i = 0; i < 5; i++) x[i] = tx[i] = u[i];
    for (i = 0; i < 3; i++) wind[i] = twind[i] = u[5 + i];
    if (c->angle.function(c->angle.arg, c->angle.res, c->angle.iw, c->angle.w, 0)) {
        snprintf(c->message, KC_MESSAGE_SIZE, "casadi function tracking_alpha failed");
        return 1;
    }
    alpha = c->angle.res[0][0];
    if (!(c->knots[0] <= alpha && alpha <= c->knots[c->n_knots - 1])) {
        snprintf(c->message, KC_MESSAGE_SIZE,
                 "alpha = %.3f deg is outside the polar [%.1f, %.1f] deg of %s", alpha / deg,
                 c->knots[0] / deg, c->knots[c->n_knots - 1] / deg, c->polar_file);
        return 1;
    }
    k = segment(c->knots, c->n_knots, alpha);
    s = alpha - c->knots[k];
    a = c->cl + 4 * k;
    b = c->cd + 4 * k;
    p[0] = alpha;
    p[1] = a[0] + s * (a[1] + s * (a[2] + s * a[3]));
    p[2] = a[1] + s * (2 * a[2] + 3 * a[3] * s);
    p[3] = b[0] + s * (b[1] + s * (b[2] + s * b[3]));
    p[4] = b[1] + s * (2 * b[2] + 3 * b[3] * s);
    if (c->terms.function(c->terms.arg, c->terms.res, c->terms.iw, c->terms.w, 0)) {
        snprintf(c->message, KC_MESSAGE_SIZE, "casadi function tracking_terms failed");
        return 1;
    }
    ddtheta = c->terms.res[0][0];
    f_r = c->terms.res[1][0];
    g = c->terms.res[2];
    beta_r = 1.0 / (c->mass + c->drum_inertia / (c->drum_radius * c->drum_radius));
    beta_e = c->torque_constant / c->drum_radius;
    a2 = beta_r * f_r;
    b22 = -beta_r * beta_e;
    a1 = g[0] * dtheta + g[1] * ddtheta + g[2] * dr + g[3] * a2;
    b11 = g[4] * c->k_alpha;
    b12 = g[3] * b22;
    e1 = dtheta - dtheta_ref;
    de1 = ddtheta - s_theta * dtheta;
    v1 = s_theta * ddtheta - 2.0 * c->zeta * c->omega * de1 - (c->omega * c->omega) * e1;
    e2 = dr - dr_ref;
    v2 = s_r * dtheta - c->lambda_r * e2;
    u_e = (v2 - a2) / b22;
    u_e = py_min(py_max(u_e, c->u_e_min), c->u_e_max);
    guard = fabs(b11) < c->b11_min;
    if (guard) b11 = copysign(c->b11_min, b11 != 0.0 ? b11 : 1.0);
    u_alpha = (v1 - a1 - b12 * u_e) / b11;
    u_alpha = py_min(py_max(u_alpha, -c->u_alpha_max), c->u_alpha_max);
    y[0] = u_alpha;
    y[1] = u_e;
    y[2] = e1;
    y[3] = e2;
    y[4] = guard ? 1.0 : 0.0;
    return 0;
}
