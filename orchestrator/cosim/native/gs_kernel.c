/* gs_kernel.c -- many Gauss-Seidel communication steps of a whole system in one call.
 *
 * The native fast path of the master's default mode (algorithm = "gauss-seidel",
 * with or without step retries; and of the Jacobi mode when a unit is not an FMU or a
 * connection is transformed, step 0 below), for systems whose units are all FMUs, function units
 * (stateless Python units whose outputs a casadi Function computes: a FunctionUnit of
 * orchestrator/cosim/function_unit.py, called here through casadi's C function ABI
 * on the unit's own arrays) or table units (the built-in Python units of
 * orchestrator/cosim/python_unit.py, constant and piecewise_linear: np.interp of their
 * table at the unit's time, in numpy's arithmetic); any other Python unit is called
 * back (orchestrator/cosim/native/unit_callback.py: its set_inputs, get_outputs and
 * do_step on the master's buffers). Per step it does what the Python algorithm
 * (orchestrator/cosim/algorithms/gauss_seidel.py) and the run's arrival at the next
 * point (orchestrator/cosim/recording.py) do, with the same calls in the same order
 * on the same buffers, so the results are bit-identical:
 *
 *   0. the Jacobi mode only (algorithms/native.py, KernelJacobi): the transfer
 *      (Jacobi.transfer), every connected input set from y, in order (phase KC_GS_SET);
 *      its point is then the reads of every output, with no actions and no resets
 *   1. input extrapolation (GaussSeidel.set_slopes): for every extrapolated unit,
 *      if k > 0: slope = (in_buf - in_prev) / h, fmi2SetRealInputDerivatives;
 *      (t = (start_ns + k step_ns) / 1e9 and h = t_{k+1} - t_k: the integer-
 *      nanosecond clock of RunSettings.point_time)
 *      then in_prev = in_buf                          (phase KC_GS_SLOPES)
 *   2. with step retries (save_states): fmi2GetFMUstate of every FMU into its state
 *      object, the same one at every step (phase KC_GS_GET_STATE); then
 *      fmi2DoStep(t, h, fmi2True) of every FMU in the master's order; a
 *      function unit is marked stale                  (phase KC_GS_DO_STEP)
 *      A refused step with save_states returns KC_GS_FAILED with the states at t
 *      kept: the caller rolls back and redoes the step in halves on the Python path
 *   3. k = k + 1, t = t_{k+1}, and the point (GaussSeidel.solve_point):
 *      the reads of fresh outputs, the scheduled actions (gather a unit's
 *      inputs from y and set them, then get its outputs into y), the final
 *      input sets                                     (phases KC_GS_SET, KC_GS_GET)
 *      An algebraic loop is solved as loops.solve_loop does: Newton's method
 *      on the loop's tear values with a finite-difference Jacobian, inverted
 *      by the Gauss-Jordan elimination of orchestrator/cosim/loops.py (the same
 *      operations in the same order) and kept between points (phase KC_GS_LOOP)
 *   4. the record row, if k is a recorded point (times[rows], rec[rows, :])
 *   5. the stop conditions, in their order: the first value below its lower
 *      or above its upper bound ends the run.
 *
 * A function unit's evaluation fails as FunctionBlock.failure defines it: its status
 * output (if it has one) is not 0, or an output is not finite (status KC_DISCARD); or
 * the casadi function itself returns non-zero (KC_ERROR). The Python side turns that
 * into the Python path's error from the unit's u and y, which the call left in place.
 *
 * kc_gs_run does that up to max_steps times and returns KC_GS_BUDGET (steps
 * left to do), KC_GS_END (k reached n_steps), KC_GS_STOP (stop_hit is the
 * condition) or KC_GS_FAILED (failed_unit, phase, status; for a loop failed_unit
 * is the loop, status 1 if it did not converge and 2 if its Jacobian is singular).
 * k, rows and the buffers are always left as the Python path leaves them at the
 * same event, so the master carries on (ends, records, reports) in Python.
 *
 * The FMU function pointers and buffers are those of the units loaded by
 * fmpy (orchestrator/cosim/fmu.py); this file only needs the FMI 2 calling
 * convention and casadi's function ABI (casadi_int = long long, as
 * orchestrator/cosim/native/casadi_native.py generates it). C11, warning-free with
 * -Wall -Wextra -Wpedantic. Built at first use by orchestrator/cosim/native.
 */
#include <math.h>
#include <stddef.h>

#include "kc_fmu_outputs.h"

typedef int (*kc_set_real_fn)(void *, const unsigned *, size_t, const double *);
typedef int (*kc_do_step_fn)(void *, double, double, int);
typedef int (*kc_get_state_fn)(void *, void **);
typedef int (*kc_set_derivatives_fn)(void *, const unsigned *, size_t, const int *,
                                     const double *);
/* casadi's generated functions: int f(const casadi_real **arg, casadi_real **res,
 * casadi_int *iw, casadi_real *w, int mem) */
/* a Python unit's call (unit, KC_CALL_*, t, h): 0, or KC_ERROR if it raised */
typedef int (*kc_callback_fn)(int unit, int call, double t, double h);
typedef int (*kc_casadi_fn)(const double **arg, double **res, long long *iw, double *w, int mem);

enum { KC_GS_BUDGET = 0, KC_GS_END = 1, KC_GS_STOP = 2, KC_GS_FAILED = 3 };
enum {
    KC_GS_SLOPES = 0,
    KC_GS_DO_STEP = 1,
    KC_GS_SET = 2,
    KC_GS_GET = 3,
    KC_GS_LOOP = 4,
    KC_GS_GET_STATE = 5
};
enum { KC_LOOP_NOT_CONVERGED = 1, KC_LOOP_SINGULAR = 2 };
enum { KC_ACTION_GET = 0, KC_ACTION_SET_GET = 1, KC_ACTION_LOOP = 2 };
enum { KC_KIND_FMU = 0, KC_KIND_CASADI = 1, KC_KIND_TABLE = 2, KC_KIND_CALLBACK = 3 };
/* a called-back Python unit's calls (orchestrator/cosim/native/unit_callback.py) */
enum { KC_CALL_SET_INPUTS = 0, KC_CALL_GET_OUTPUTS = 1, KC_CALL_DO_STEP = 2 };
enum { KC_STEP_LINEAR = 0, KC_STEP_UNITS = 1 };
/* fmi2Warning: the last status that lets the step go on; fmi2Discard and fmi2Error are
 * also what a function unit's failed evaluation returns */
enum { KC_DISCARD = 2, KC_ERROR = 3 };

/* Keep in step with KcGsUnit in orchestrator/cosim/native/gauss_seidel.py. */
typedef struct {
    int kind;
    int stale; /* function unit: inputs set (or stepped) since the last evaluation */
    /* FMU */
    void *component;
    kc_set_real_fn set_real;
    kc_get_real_fn get_real;
    kc_do_step_fn do_step;
    kc_set_derivatives_fn set_derivatives; /* NULL: the unit takes no input slopes */
    const unsigned *in_vr;
    const int *in_order; /* derivative orders (all 1) */
    const unsigned *out_vr;
    /* function unit: function(arg, res, iw, w, 0) reads the unit's u (and its parameters
     * and tables) and writes its outputs y_unit */
    kc_casadi_fn function;
    const double **arg;
    double **res;
    long long *iw;
    double *w;
    double *u;                /* the unit's whole input vector */
    const ptrdiff_t *u_index; /* where each connected input goes in u */
    const double *y_unit;     /* the unit's outputs, n_out of them */
    ptrdiff_t status_index;   /* the status output in y_unit, -1: none */
    /* both: the buffers (BUFFER_FIELDS in orchestrator/cosim/native/unit_binding.py) */
    size_t n_in;
    const ptrdiff_t *in_src; /* positions in y of the connected sources */
    double *in_buf;          /* the inputs as set (the master's buffer) */
    size_t n_out;
    double *out;      /* this unit's slice of y */
    double *in_prev;  /* extrapolated units: the inputs at the previous point */
    double *in_slope; /* extrapolated units: the slopes set */
    KcTypedOutputs typed; /* FMU: the outputs by type (kc_fmu_outputs.h) */
    /* table unit (a built-in Python unit: constant, piecewise_linear): output j at time t
     * is np.interp(t, table_times, table_values[j * n_points ...]) */
    double time; /* the unit's time (PythonUnit.time): t + h after a step */
    const double *table_times;
    const double *table_values; /* n_out x n_points, row-major */
    size_t n_points;
    kc_callback_fn callback; /* a Python unit called back: its set/get/step */
    /* FMU, step retries: fmi2GetFMUstate into the same state object at every step (FMI 2
     * lets the master pass an existing state to be overwritten); the caller frees it */
    /* connection transformations of the inputs (orchestrator/cosim/ssp_transforms.py),
     * applied in order to in_buf[step_position[s]] after the gather: kind KC_STEP_LINEAR
     * v * c0 + c1 (LinearTransformation.apply), KC_STEP_UNITS (c0 v + c1 - c2) / c3
     * (UnitConversion.apply), the same operations in the same order */
    size_t n_input_steps;
    const ptrdiff_t *step_position;
    const int *step_kind;
    const double *step_coefficients; /* 4 per step */
    kc_get_state_fn get_state;
    kc_get_state_fn free_state; /* the same signature: fmi2FreeFMUstate */
    int reuse_state; /* the FMU overwrites a state passed back (ours); else freed first */
    void *state;
} KcGsUnit;

/* Keep in step with KcLoop in orchestrator/cosim/native/gauss_seidel.py. */
typedef struct {
    const int *units; /* the loop's units, in the master's order */
    size_t n_units;
    const ptrdiff_t *source_index; /* positions in y of the tear values */
    size_t n;
    double *jacobian; /* n x n, row-major */
    double *inverse;  /* n x n, row-major, valid while has_inverse */
    int has_inverse;
    double *work; /* 6 n + 2 n^2 doubles */
    int *iterations; /* out: evaluations per solved point, n_iterations of them */
    long n_iterations;
    double residual; /* out: max |r| when the loop failed */
    int failed_iterations; /* out: the evaluations when it failed */
} KcLoop;

/* Keep in step with KcGs in orchestrator/cosim/native/gauss_seidel.py. */
typedef struct {
    KcGsUnit *units;
    KcLoop *loops;
    double loop_tolerance;
    int loop_max_iterations;
    double *y;
    const int *order; /* units in the master's stepping order */
    size_t n_order;
    const int *reads; /* units whose outputs without feedthrough are read first */
    size_t n_reads;
    const int *actions;     /* the schedule: unit (or loop) per action */
    const int *action_sets; /* KC_ACTION_GET, KC_ACTION_SET_GET or KC_ACTION_LOOP */
    size_t n_actions;
    const int *resets; /* units whose inputs are set once more at the end of the point */
    size_t n_resets;
    const int *transfers; /* units whose inputs are set at the top of every step (Jacobi) */
    size_t n_transfers;
    const int *extrapolated;
    size_t n_extrapolated;
    long long start_ns; /* the start time [ns] */
    long long step_ns;  /* the communication step [ns] */
    long n_steps;
    long record_every;
    double *times;
    double *rec; /* rows x n_rec */
    const ptrdiff_t *rec_idx;
    size_t n_rec;
    const ptrdiff_t *stop_idx;
    const double *stop_below;
    const double *stop_above;
    size_t n_stop;
    /* in and out */
    long k;    /* the current point */
    long rows; /* rows recorded */
    /* out */
    int stop_hit;
    int failed_unit;
    int phase;
    int status;
    int save_states; /* step retries: every FMU's state saved at t before the step */
} KcGs;

static int fail(KcGs *ctx, int unit, int phase, int status) {
    ctx->failed_unit = unit;
    ctx->phase = phase;
    ctx->status = status;
    return KC_GS_FAILED;
}

/* Gather unit i's connected inputs from y and set them (FmuUnit/PythonUnit.set_inputs). */
static int set_inputs(KcGs *ctx, int i) {
    KcGsUnit *u = &ctx->units[i];
    size_t j;
    for (j = 0; j < u->n_in; j++) u->in_buf[j] = ctx->y[u->in_src[j]];
    for (j = 0; j < u->n_input_steps; j++) { /* SystemState.input_setter */
        const double *c = u->step_coefficients + 4 * j;
        double *v = &u->in_buf[u->step_position[j]];
        if (u->step_kind[j] == KC_STEP_LINEAR)
            *v = *v * c[0] + c[1];
        else
            *v = (c[0] * *v + c[1] - c[2]) / c[3];
    }
    if (u->kind == KC_KIND_FMU) return u->set_real(u->component, u->in_vr, u->n_in, u->in_buf);
    if (u->kind == KC_KIND_CALLBACK) return u->callback(i, KC_CALL_SET_INPUTS, 0.0, 0.0);
    for (j = 0; j < u->n_in; j++) u->u[u->u_index[j]] = u->in_buf[j];
    u->stale = 1;
    return 0;
}

/* A function unit's evaluation is valid (FunctionBlock.failure): status 0, if it has a
 * status output, and every output finite. */
static int function_valid(const KcGsUnit *u) {
    size_t j;
    if (u->status_index >= 0 && u->y_unit[u->status_index] != 0.0) return 0;
    for (j = 0; j < u->n_out; j++)
        if (!isfinite(u->y_unit[j])) return 0;
    return 1;
}

/* np.interp(x, xp, fp) with numpy's default ends (fp[0], fp[n - 1]) and its arithmetic
 * (numpy's arr_interp in compiled_base.c): the same value to the last bit. */
static double interp(double x, const double *xp, const double *fp, size_t n) {
    size_t lo = 0, hi = n - 1;
    double slope, value;
    if (n == 1) return fp[0];
    if (isnan(x)) return x;
    if (x > xp[n - 1]) return fp[n - 1];
    if (x < xp[0]) return fp[0];
    while (hi - lo > 1) { /* the last j with xp[j] <= x */
        const size_t mid = lo + (hi - lo) / 2;
        if (xp[mid] <= x)
            lo = mid;
        else
            hi = mid;
    }
    if (xp[hi] <= x) lo = hi;
    if (lo == n - 1 || xp[lo] == x) return fp[lo];
    slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo]);
    value = slope * (x - xp[lo]) + fp[lo];
    if (isnan(value)) { /* numpy tries the other end, then a flat segment */
        value = slope * (x - xp[lo + 1]) + fp[lo + 1];
        if (isnan(value) && fp[lo] == fp[lo + 1]) value = fp[lo];
    }
    return value;
}

/* Unit i's outputs into its slice of y (FmuUnit/PythonUnit.get_outputs). */
static int get_outputs(KcGs *ctx, int i) {
    KcGsUnit *u = &ctx->units[i];
    size_t j;
    if (u->kind == KC_KIND_FMU)
        return kc_read_fmu_outputs(u->component, u->get_real, u->out_vr, &u->typed, u->out);
    if (u->kind == KC_KIND_CALLBACK) return u->callback(i, KC_CALL_GET_OUTPUTS, 0.0, 0.0);
    if (u->kind == KC_KIND_TABLE) {
        for (j = 0; j < u->n_out; j++)
            u->out[j] = interp(u->time, u->table_times, u->table_values + j * u->n_points,
                               u->n_points);
        return 0;
    }
    if (u->stale) {
        if (u->function(u->arg, u->res, u->iw, u->w, 0)) return KC_ERROR;
        if (!function_valid(u)) return KC_DISCARD;
        u->stale = 0;
    }
    for (j = 0; j < u->n_out; j++) u->out[j] = u->y_unit[j];
    return 0;
}

/* ------------------------------------------------------------------ algebraic loops */

/* max |v_i| w_i, NaN if any term is NaN (numpy's max) */
static double scaled_max(const double *v, const double *w, size_t n) {
    double m = -INFINITY;
    size_t i;
    for (i = 0; i < n; i++) {
        const double x = w ? fabs(v[i]) * w[i] : fabs(v[i]);
        if (isnan(x)) return x;
        if (x > m) m = x;
    }
    return m;
}

/* r = y[src] - z after setting y[src] = z and evaluating the members
 * (loops.loop_residual): every member's inputs first, then every output. */
static int loop_residual(KcGs *ctx, KcLoop *loop, const double *z, double *r) {
    size_t i;
    int status;
    for (i = 0; i < loop->n; i++) ctx->y[loop->source_index[i]] = z[i];
    for (i = 0; i < loop->n_units; i++) {
        status = set_inputs(ctx, loop->units[i]);
        if (status > KC_WARNING) return fail(ctx, loop->units[i], KC_GS_SET, status);
    }
    for (i = 0; i < loop->n_units; i++) {
        status = get_outputs(ctx, loop->units[i]);
        if (status > KC_WARNING) return fail(ctx, loop->units[i], KC_GS_GET, status);
    }
    for (i = 0; i < loop->n; i++) r[i] = ctx->y[loop->source_index[i]] - z[i];
    return KC_GS_BUDGET;
}

/* The inverse of the n x n row-major a by Gauss-Jordan elimination with partial
 * pivoting (orchestrator/cosim/loops.py: invert_small); 1 if a pivot is exactly 0. */
static int invert_small(const double *a, double *inverse, double *m, size_t n) {
    size_t row, col, j, p;
    for (row = 0; row < n; row++)
        for (j = 0; j < n; j++) {
            m[row * n + j] = a[row * n + j];
            inverse[row * n + j] = row == j ? 1.0 : 0.0;
        }
    for (col = 0; col < n; col++) {
        double best = fabs(m[col * n + col]), pivot;
        p = col;
        for (row = col + 1; row < n; row++)
            if (fabs(m[row * n + col]) > best) {
                best = fabs(m[row * n + col]);
                p = row;
            }
        if (m[p * n + col] == 0.0) return 1;
        if (p != col)
            for (j = 0; j < n; j++) {
                double swap = m[p * n + j];
                m[p * n + j] = m[col * n + j];
                m[col * n + j] = swap;
                swap = inverse[p * n + j];
                inverse[p * n + j] = inverse[col * n + j];
                inverse[col * n + j] = swap;
            }
        pivot = m[col * n + col];
        for (j = 0; j < n; j++) {
            m[col * n + j] /= pivot;
            inverse[col * n + j] /= pivot;
        }
        for (row = 0; row < n; row++) {
            double factor;
            if (row == col) continue;
            factor = m[row * n + col];
            for (j = 0; j < n; j++) {
                m[row * n + j] -= factor * m[col * n + j];
                inverse[row * n + j] -= factor * inverse[col * n + j];
            }
        }
    }
    return 0;
}

static int loop_fail(KcGs *ctx, int index, KcLoop *loop, int iterations, const double *r,
                     int why) {
    loop->failed_iterations = iterations;
    loop->residual = scaled_max(r, NULL, loop->n);
    return fail(ctx, index, KC_GS_LOOP, why);
}

/* loops.solve_loop: Newton on the tear values, the Jacobian refreshed when the
 * scaled residual falls by less than a factor 4 per iteration. */
static int solve_loop(KcGs *ctx, int index) {
    KcLoop *loop = &ctx->loops[index];
    const size_t n = loop->n;
    double *z = loop->work, *r = z + n, *scale = r + n, *zp = scale + n, *rp = zp + n;
    double *step = rp + n, *m = step + n;
    double norm, previous = INFINITY;
    int iterations = 1;
    size_t i, j;

    for (i = 0; i < n; i++) z[i] = ctx->y[loop->source_index[i]];
    if (loop_residual(ctx, loop, z, r) != KC_GS_BUDGET) return KC_GS_FAILED;
    for (i = 0; i < n; i++) scale[i] = 1.0 / (1.0 + fabs(z[i]));
    norm = scaled_max(r, scale, n);
    while (norm > ctx->loop_tolerance) {
        if (iterations >= ctx->loop_max_iterations) {
            loop->iterations[loop->n_iterations++] = iterations;
            return loop_fail(ctx, index, loop, iterations, r, KC_LOOP_NOT_CONVERGED);
        }
        if (!loop->has_inverse || norm > 0.25 * previous) {
            for (j = 0; j < n; j++) {
                const double dz = 1e-6 * (fabs(z[j]) > 1.0 ? fabs(z[j]) : 1.0);
                for (i = 0; i < n; i++) zp[i] = z[i];
                zp[j] += dz;
                if (loop_residual(ctx, loop, zp, rp) != KC_GS_BUDGET) return KC_GS_FAILED;
                for (i = 0; i < n; i++) m[i * n + j] = (rp[i] - r[i]) / dz;
            }
            if (loop_residual(ctx, loop, z, rp) != KC_GS_BUDGET) return KC_GS_FAILED;
            iterations += (int)n;
            for (i = 0; i < n * n; i++) loop->jacobian[i] = m[i];
            if (invert_small(loop->jacobian, loop->inverse, m, n)) {
                loop->has_inverse = 0;
                return loop_fail(ctx, index, loop, iterations, r, KC_LOOP_SINGULAR);
            }
            loop->has_inverse = 1;
        }
        previous = norm;
        for (i = 0; i < n; i++) {
            double sum = 0.0;
            for (j = 0; j < n; j++) sum += loop->inverse[i * n + j] * r[j];
            step[i] = z[i] - sum;
        }
        for (i = 0; i < n; i++) z[i] = step[i];
        if (loop_residual(ctx, loop, z, r) != KC_GS_BUDGET) return KC_GS_FAILED;
        norm = scaled_max(r, scale, n);
        iterations += 1;
    }
    loop->iterations[loop->n_iterations++] = iterations;
    return KC_GS_BUDGET;
}

static int point(KcGs *ctx) {
    size_t a;
    int status;
    for (a = 0; a < ctx->n_reads; a++) {
        status = get_outputs(ctx, ctx->reads[a]);
        if (status > KC_WARNING) return fail(ctx, ctx->reads[a], KC_GS_GET, status);
    }
    for (a = 0; a < ctx->n_actions; a++) {
        const int i = ctx->actions[a];
        if (ctx->action_sets[a] == KC_ACTION_LOOP) {
            if (solve_loop(ctx, i) != KC_GS_BUDGET) return KC_GS_FAILED;
            continue;
        }
        if (ctx->action_sets[a] == KC_ACTION_SET_GET) {
            status = set_inputs(ctx, i);
            if (status > KC_WARNING) return fail(ctx, i, KC_GS_SET, status);
        }
        status = get_outputs(ctx, i);
        if (status > KC_WARNING) return fail(ctx, i, KC_GS_GET, status);
    }
    for (a = 0; a < ctx->n_resets; a++) {
        status = set_inputs(ctx, ctx->resets[a]);
        if (status > KC_WARNING) return fail(ctx, ctx->resets[a], KC_GS_SET, status);
    }
    return KC_GS_BUDGET;
}

/* Time of point k [s], as RunSettings.point_time computes it (exact int64 -> double
 * below 2**53 ns, then one correctly rounded division). */
static double point_time(const KcGs *ctx, long k) {
    return (double)(ctx->start_ns + (long long)k * ctx->step_ns) / 1e9;
}

/* Up to max_steps steps from point ctx->k; see the header for the return values. */
int kc_gs_run(KcGs *ctx, long max_steps) {
    long s;
    size_t a, j;
    int status;

    for (s = 0; s < max_steps; s++) {
        double t = point_time(ctx, ctx->k);
        const double t_next = point_time(ctx, ctx->k + 1);
        const double h = t_next - t;
        if (ctx->k >= ctx->n_steps) return KC_GS_END;
        for (a = 0; a < ctx->n_transfers; a++) { /* Jacobi.transfer */
            status = set_inputs(ctx, ctx->transfers[a]);
            if (status > KC_WARNING) return fail(ctx, ctx->transfers[a], KC_GS_SET, status);
        }
        for (a = 0; a < ctx->n_extrapolated; a++) {
            KcGsUnit *u = &ctx->units[ctx->extrapolated[a]];
            if (ctx->k > 0) {
                for (j = 0; j < u->n_in; j++) u->in_slope[j] = (u->in_buf[j] - u->in_prev[j]) / h;
                if (u->set_derivatives && u->n_in) {
                    status = u->set_derivatives(u->component, u->in_vr, u->n_in, u->in_order,
                                                u->in_slope);
                    if (status > KC_WARNING)
                        return fail(ctx, ctx->extrapolated[a], KC_GS_SLOPES, status);
                }
            }
            for (j = 0; j < u->n_in; j++) u->in_prev[j] = u->in_buf[j];
        }
        for (a = 0; ctx->save_states && a < ctx->n_order; a++) {
            KcGsUnit *u = &ctx->units[ctx->order[a]];
            if (u->kind != KC_KIND_FMU) continue; /* stateless: the caller rebuilds theirs */
            if (u->state && !u->reuse_state) {
                status = u->free_state(u->component, &u->state);
                u->state = NULL;
                if (status > KC_WARNING) return fail(ctx, ctx->order[a], KC_GS_GET_STATE, status);
            }
            status = u->get_state(u->component, &u->state);
            if (status > KC_WARNING) return fail(ctx, ctx->order[a], KC_GS_GET_STATE, status);
        }
        for (a = 0; a < ctx->n_order; a++) {
            KcGsUnit *u = &ctx->units[ctx->order[a]];
            if (u->kind == KC_KIND_CASADI) {
                u->stale = 1;
                continue;
            }
            if (u->kind == KC_KIND_TABLE) { /* PythonUnit.do_step: time = t + h */
                u->time = t + h;
                continue;
            }
            status = u->kind == KC_KIND_CALLBACK
                         ? u->callback(ctx->order[a], KC_CALL_DO_STEP, t, h)
                         : u->do_step(u->component, t, h, 1);
            if (status > KC_WARNING) return fail(ctx, ctx->order[a], KC_GS_DO_STEP, status);
        }
        ctx->k += 1;
        t = t_next;
        if (point(ctx) != KC_GS_BUDGET) return KC_GS_FAILED;
        if (ctx->k % ctx->record_every == 0 || ctx->k == ctx->n_steps) {
            ctx->times[ctx->rows] = t;
            for (j = 0; j < ctx->n_rec; j++)
                ctx->rec[(size_t)ctx->rows * ctx->n_rec + j] = ctx->y[ctx->rec_idx[j]];
            ctx->rows += 1;
        }
        for (j = 0; j < ctx->n_stop; j++) {
            const double v = ctx->y[ctx->stop_idx[j]];
            if (v < ctx->stop_below[j] || v > ctx->stop_above[j]) {
                ctx->stop_hit = (int)j;
                return KC_GS_STOP;
            }
        }
    }
    return ctx->k >= ctx->n_steps ? KC_GS_END : KC_GS_BUDGET;
}
