/*
 * kc_step.c -- doStep: the integer clock, RK4 sub-steps for continuous
 * states, sample updates on the absolute grid for discrete ones, the checked
 * outputs of algebraic ones, and the first-order input ramps of
 * fmi2SetRealInputDerivatives (FMI 2 only).
 */
#include <math.h>
#include <string.h>

#include "kc_glue.h"

/* The sub-steps of one communication step, in ticks. */
typedef struct {
    int64_t step_ticks;   /* the communication step */
    int64_t solver_ticks; /* the RK4 sub-step or the sample time */
    int64_t n_sub;        /* RK4 sub-steps, or sample instants in (tick, tick + step] */
} StepPlan;

static void axpy(double *out, const double *x, double a, const double *k, size_t n) {
    size_t i;
    for (i = 0; i < n; i++) out[i] = x[i] + a * k[i];
}

/* Inputs with a slope follow base + slope * tau, tau = time since t_k [s]. */
static void ramp_inputs(const Instance *inst, unsigned char *data, double tau) {
    size_t r;
    for (r = 0; r < inst->n_ramped; r++) {
        const size_t i = inst->ramped[r];
        *kc_data_double(data, inst->spec->variables[i].offset) =
            inst->input_base[i] + inst->input_slope[i] * tau;
    }
}

/* The Real inputs with a non-zero slope (the ones ramp_inputs moves), in variable order;
 * none without slopes. */
static void list_ramped_inputs(Instance *inst) {
    size_t i;
    inst->n_ramped = 0;
    for (i = 0; inst->has_slopes && i < inst->spec->n_variables; i++) {
        const KcVariable *v = &inst->spec->variables[i];
        if (v->kind == KC_INPUT && v->type == KC_REAL && inst->input_slope[i] != 0.0)
            inst->ramped[inst->n_ramped++] = i;
    }
}

/* One classical RK4 step of size h, starting tau0 after t_k, on the continuous
 * states inside `data`. */
static int rk4_step(const Instance *inst, unsigned char *data, double tau0, double h,
                    KcError *err) {
    const KcModelSpec *spec = inst->spec;
    void *resources = inst->resources;
    double *work = inst->rk_work;
    const size_t n = spec->n_continuous;
    double *x = kc_data_double(data, spec->state_offset);
    double *k1 = work, *k2 = work + n, *k3 = work + 2 * n, *k4 = work + 3 * n;
    double *x0 = work + 4 * n, *xs = work + 5 * n;
    size_t i;
    memcpy(x0, x, n * sizeof(double));
    ramp_inputs(inst, data, tau0);
    if (spec->derivatives(data, resources, x0, k1, err)) return 1;
    axpy(xs, x0, 0.5 * h, k1, n);
    memcpy(x, xs, n * sizeof(double));
    ramp_inputs(inst, data, tau0 + 0.5 * h);
    if (spec->derivatives(data, resources, xs, k2, err)) return 1;
    axpy(xs, x0, 0.5 * h, k2, n);
    memcpy(x, xs, n * sizeof(double));
    if (spec->derivatives(data, resources, xs, k3, err)) return 1;
    axpy(xs, x0, h, k3, n);
    memcpy(x, xs, n * sizeof(double));
    ramp_inputs(inst, data, tau0 + h);
    if (spec->derivatives(data, resources, xs, k4, err)) return 1;
    for (i = 0; i < n; i++) x[i] = x0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    for (i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return kc_fail(err, "state %zu became %g during a solver step of %g s", i, x[i], h);
    return 0;
}

/* Checks the arguments of a doStep and plans its sub-steps; re-aligns the
 * tick counter on the master's clock (no drift). */
static KcStatus plan_step(Instance *inst, const char *function, double point, double size,
                          StepPlan *plan) {
    const KcModelSpec *spec = inst->spec;
    const double now = kc_current_time(inst);
    double solver_step;
    if (!isfinite(point) || fabs(point - now) > KC_TIME_TOLERANCE + 1e-12 * fabs(point))
        return kc_error(inst, function,
                        "expected currentCommunicationPoint = %.17g but was %.17g", now, point);
    if (!isfinite(size) || size <= 0.0)
        return kc_error(inst, function, "communicationStepSize = %g must be positive", size);
    if (point + size - inst->clock.start_time > KC_MAX_TIME)
        return kc_error(inst, function,
                        "communicationStepSize = %g runs past the time limit %g s", size,
                        KC_MAX_TIME);
    plan->step_ticks = llround(size * (double)KC_TICKS_PER_SECOND);
    if (plan->step_ticks < 1)
        return kc_error(inst, function,
                        "communicationStepSize = %g is below the time resolution 1e-9 s", size);
    if (spec->algebraic) { /* no solver step: nothing happens between the points */
        inst->clock.tick =
            llround((point - inst->clock.start_time) * (double)KC_TICKS_PER_SECOND);
        plan->solver_ticks = 0;
        plan->n_sub = 0;
        return KC_STATUS_OK;
    }
    solver_step = *kc_data_double(inst->data, spec->step_offset);
    plan->solver_ticks = llround(solver_step * (double)KC_TICKS_PER_SECOND);
    if (plan->solver_ticks < 1)
        return kc_error(inst, function, "solver step %g s is below the time resolution 1e-9 s",
                        solver_step);
    inst->clock.tick =
        llround((point - inst->clock.start_time) * (double)KC_TICKS_PER_SECOND);
    if (spec->n_continuous > 0)
        plan->n_sub = (plan->step_ticks + plan->solver_ticks - 1) / plan->solver_ticks;
    else /* sample instants k*solver_ticks in (tick, tick + step_ticks] */
        plan->n_sub = (inst->clock.tick + plan->step_ticks) / plan->solver_ticks -
                      inst->clock.tick / plan->solver_ticks;
    if (plan->n_sub > KC_MAX_SUBSTEPS)
        return kc_error(inst, function,
                        "communicationStepSize = %g with step %g s needs %lld sub-steps, more "
                        "than the limit %lld per call",
                        size, solver_step, (long long)plan->n_sub, (long long)KC_MAX_SUBSTEPS);
    return KC_STATUS_OK;
}

/* RK4 sub-steps over the plan on `data` (continuous units). */
static KcStatus integrate(Instance *inst, const char *function, unsigned char *data,
                          const StepPlan *plan, double now) {
    int64_t k, done = 0;
    for (k = 0; k < plan->n_sub; k++) {
        const int64_t this_ticks = (k + 1 < plan->n_sub)
                                       ? plan->solver_ticks
                                       : plan->step_ticks - (plan->n_sub - 1) * plan->solver_ticks;
        const double h = (double)this_ticks / (double)KC_TICKS_PER_SECOND;
        if (rk4_step(inst, data, (double)done / (double)KC_TICKS_PER_SECOND, h, &inst->err))
            return kc_error(inst, function, "%s (t = %.17g)", inst->err.message,
                            now + (double)done / (double)KC_TICKS_PER_SECOND);
        done += this_ticks;
    }
    return KC_STATUS_OK;
}

/* The sample updates at the absolute instants of the plan on `data` (discrete units). */
static KcStatus sample(Instance *inst, const char *function, unsigned char *data,
                       const StepPlan *plan, double now) {
    const int64_t first = inst->clock.tick / plan->solver_ticks + 1;
    int64_t k;
    for (k = 0; k < plan->n_sub; k++) {
        ramp_inputs(inst, data,
                    (double)((first + k) * plan->solver_ticks - inst->clock.tick) /
                        (double)KC_TICKS_PER_SECOND);
        if (inst->spec->sample_update(data, inst->resources, &inst->err))
            return kc_error(inst, function, "%s (t = %.17g)", inst->err.message, now);
    }
    return KC_STATUS_OK;
}

/* The step of an algebraic model: its outputs at the end time are those of the
 * inputs held, evaluated (and checked) now; a discard does not advance time. */
static KcStatus algebraic_step(Instance *inst, const char *function, const StepPlan *plan) {
    const KcStatus outputs = kc_update_outputs(inst, function);
    if (outputs != KC_STATUS_OK) return outputs;
    inst->clock.tick += plan->step_ticks;
    return KC_STATUS_OK;
}

KcStatus kc_do_step(Instance *inst, const char *function, double communication_point,
                    double step_size) {
    const KcModelSpec *spec = inst->spec;
    const double now = kc_current_time(inst);
    unsigned char *work_data = inst->scratch;
    StepPlan plan = {0, 0, 0};
    size_t r;
    if (plan_step(inst, function, communication_point, step_size, &plan) != KC_STATUS_OK)
        return KC_STATUS_ERROR;
    if (spec->algebraic) return algebraic_step(inst, function, &plan);
    memcpy(work_data, inst->data, spec->data_size);
    /* ramps start from the inputs as set now, whatever the order of fmi2SetReal
     * and fmi2SetRealInputDerivatives */
    list_ramped_inputs(inst);
    for (r = 0; r < inst->n_ramped; r++)
        inst->input_base[inst->ramped[r]] =
            *kc_data_double(inst->data, spec->variables[inst->ramped[r]].offset);
    inst->err.message[0] = '\0';
    if (spec->begin_step && spec->begin_step(work_data, inst->resources, &inst->err))
        return kc_error(inst, function, "%s (t = %.17g)", inst->err.message, now);
    if (spec->n_continuous > 0 && integrate(inst, function, work_data, &plan, now) != KC_STATUS_OK)
        return KC_STATUS_ERROR;
    if (spec->n_continuous == 0 && spec->sample_update &&
        sample(inst, function, work_data, &plan, now) != KC_STATUS_OK)
        return KC_STATUS_ERROR;
    /* commit; the inputs keep the values that were set, the slopes are used up */
    if (inst->has_slopes) {
        for (r = 0; r < inst->n_ramped; r++)
            *kc_data_double(work_data, spec->variables[inst->ramped[r]].offset) =
                inst->input_base[inst->ramped[r]];
        memset(inst->input_slope, 0, spec->n_variables * sizeof(double));
        inst->has_slopes = 0;
        inst->n_ramped = 0;
    }
    inst->scratch = inst->data;
    inst->data = work_data;
    inst->clock.tick += plan.step_ticks;
    inst->clock.outputs_stale = 1;
    return KC_STATUS_OK;
}

KcStatus kc_set_input_derivatives(Instance *inst, const char *function,
                                  const KcValueReference vr[], size_t nvr, const int order[],
                                  const double value[]) {
    size_t i;
    if (nvr > 0 && (!vr || !order || !value))
        return kc_error(inst, function, "null array argument");
    for (i = 0; i < nvr; i++) {
        const KcVariable *v = kc_lookup(inst, vr[i], KC_REAL, function);
        if (!v) return KC_STATUS_ERROR;
        if (v->kind != KC_INPUT) return kc_error(inst, function, "%s is not an input", v->name);
        if (inst->spec->algebraic)
            return kc_error(inst, function,
                            "%s: %s is algebraic and takes no input derivatives "
                            "(canInterpolateInputs is false)",
                            v->name, inst->spec->identifier);
        if (order[i] != 1)
            return kc_error(inst, function,
                            "%s: derivative order %d not supported (maxInputDerivativeOrder 1)",
                            v->name, (int)order[i]);
        if (!isfinite(value[i]))
            return kc_error(inst, function, "d%s/dt = %g is not finite", v->name, value[i]);
    }
    for (i = 0; i < nvr; i++) {
        inst->input_slope[vr[i]] = value[i];
        inst->input_base[vr[i]] = *kc_data_double(inst->data, kc_find_variable(inst, vr[i])->offset);
        if (value[i] != 0.0) inst->has_slopes = 1;
    }
    return KC_STATUS_OK;
}
