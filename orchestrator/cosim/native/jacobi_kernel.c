/* jacobi_kernel.c -- one Jacobi communication step of every FMU unit in one call.
 *
 * The native fast path of the master's Jacobi mode (algorithm = "jacobi", every
 * unit an FMU). Per step the Python master makes one foreign call instead of
 * three per unit; the call does what Jacobi.transfer, Jacobi.step_all and
 * Jacobi.read_all do (orchestrator/cosim/algorithms/jacobi.py), with the same
 * FMI calls in the same order and on the same buffers:
 *
 *   1. for every unit with connected inputs: in_buf[j] = y[in_src[j]],
 *      fmi2SetReal(in_vr, in_buf)                         (phase KC_SET)
 *   2. if save_states: fmi2GetFMUstate of every unit into a fresh state
 *      (FMU-allocated, as the Python path does)          (phase KC_GET_STATE)
 *   3. fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = fmi2True) of
 *      every unit                                         (phase KC_DO_STEP)
 *   4. if save_states: fmi2FreeFMUstate of every saved state
 *                                                         (phase KC_FREE_STATE)
 *   5. fmi2GetReal(out_vr) of every unit into its slice of y  (phase KC_GET);
 *      an output that is NaN or infinite after it stops the step as a failure of
 *      phase KC_GET with status KC_NONFINITE (FmuUnit.get_outputs raises then)
 *
 * A status above fmi2Warning stops the step: kc_jacobi_step returns 1 and
 * fills failed_unit, phase and status. After a failed fmi2DoStep the saved
 * states are kept (KcUnit.state) for the caller's rollback and freed by it;
 * after any other failure none is left allocated.
 *
 * The FMU function pointers, component pointers and arrays are those of the
 * units already loaded by fmpy (orchestrator/cosim/fmu.py); this file only
 * needs the FMI 2 calling convention, not its headers. C11, warning-free with
 * -Wall -Wextra -Wpedantic. Built at first use by orchestrator/cosim/native.
 */
#include <math.h>
#include <stddef.h>

#include "kc_fmu_outputs.h"

typedef int (*kc_set_real_fn)(void *, const unsigned *, size_t, const double *);
typedef int (*kc_do_step_fn)(void *, double, double, int);
typedef int (*kc_get_state_fn)(void *, void **);
typedef int (*kc_free_state_fn)(void *, void **);

enum { KC_SET = 0, KC_GET_STATE = 1, KC_DO_STEP = 2, KC_FREE_STATE = 3, KC_GET = 4 };


/* Keep in step with KcUnit in orchestrator/cosim/native/jacobi.py. */
typedef struct {
    void *component;
    kc_set_real_fn set_real;
    kc_get_real_fn get_real;
    kc_do_step_fn do_step;
    kc_get_state_fn get_state;   /* may be NULL when the run saves no states */
    kc_free_state_fn free_state; /* may be NULL when the run saves no states */
    const unsigned *in_vr;
    const unsigned *out_vr;
    /* the buffers (BUFFER_FIELDS in orchestrator/cosim/native/unit_binding.py) */
    size_t n_in;
    const ptrdiff_t *in_src; /* positions in y of the connected sources */
    double *in_buf;          /* the inputs as set (the master's buffer) */
    size_t n_out;
    double *out; /* this unit's slice of y */
    void *state; /* saved at t while save_states (NULL otherwise) */
    KcTypedOutputs typed; /* the outputs by type (kc_fmu_outputs.h) */
} KcUnit;

/* Keep in step with KcJacobi in orchestrator/cosim/native/jacobi.py. */
typedef struct {
    KcUnit *units;
    size_t n_units;
    const double *y;
    int save_states;  /* save every state at t before stepping (step retries) */
    int failed_unit;  /* out: index of the unit that failed */
    int phase;        /* out: KC_SET ... KC_GET */
    int status;       /* out: its FMI status */
} KcJacobi;

static int kc_fail(KcJacobi *ctx, size_t unit, int phase, int status) {
    ctx->failed_unit = (int)unit;
    ctx->phase = phase;
    ctx->status = status;
    return 1;
}

/* Free the states saved so far (units [0, n)); the first failure wins. */
static int kc_free_states(KcJacobi *ctx, size_t n, int *failed) {
    size_t i;
    int status, first = 0;
    for (i = 0; i < n; i++) {
        KcUnit *u = &ctx->units[i];
        if (!u->state) continue;
        status = u->free_state(u->component, &u->state);
        u->state = NULL;
        if (status > KC_WARNING && !first) {
            first = 1;
            *failed = (int)i;
            ctx->status = status;
        }
    }
    return first;
}

/* One Jacobi step over [t, t + h]; 0 on success, 1 on failure. */
int kc_jacobi_step(KcJacobi *ctx, double t, double h) {
    KcUnit *units = ctx->units;
    const double *y = ctx->y;
    const size_t n = ctx->n_units;
    size_t i, j;
    int status, failed = 0;

    for (i = 0; i < n; i++) {
        KcUnit *u = &units[i];
        if (!u->n_in) continue;
        for (j = 0; j < u->n_in; j++) u->in_buf[j] = y[u->in_src[j]];
        status = u->set_real(u->component, u->in_vr, u->n_in, u->in_buf);
        if (status > KC_WARNING) return kc_fail(ctx, i, KC_SET, status);
    }
    if (ctx->save_states) {
        for (i = 0; i < n; i++) {
            KcUnit *u = &units[i];
            u->state = NULL; /* NULL: the FMU allocates, as FmuUnit.get_state does */
            status = u->get_state(u->component, &u->state);
            if (status > KC_WARNING) {
                u->state = NULL;
                kc_free_states(ctx, i, &failed);
                return kc_fail(ctx, i, KC_GET_STATE, status);
            }
        }
    }
    for (i = 0; i < n; i++) {
        status = units[i].do_step(units[i].component, t, h, 1);
        if (status > KC_WARNING) return kc_fail(ctx, i, KC_DO_STEP, status);
    }
    if (ctx->save_states && kc_free_states(ctx, n, &failed))
        return kc_fail(ctx, (size_t)failed, KC_FREE_STATE, ctx->status);
    for (i = 0; i < n; i++) {
        KcUnit *u = &units[i];
        status = kc_read_fmu_outputs(u->component, u->get_real, u->out_vr, &u->typed, u->out);
        if (status > KC_WARNING) return kc_fail(ctx, i, KC_GET, status);
    }
    return 0;
}
