/*
 * kc_values.c -- get and set by value reference, one routine for the four
 * FMI types; start values; lazy outputs and their finiteness check.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "kc_glue.h"

static const char *const type_names[] = {"Real", "Integer", "Boolean", "String"};

const KcVariable *kc_find_variable(const Instance *inst, fmi2ValueReference vr) {
    const KcModelSpec *spec = inst->spec;
    /* value references are 0..n-1 in table order (checked at instantiate) */
    if (vr < spec->n_variables && spec->variables[vr].vr == vr) return &spec->variables[vr];
    return NULL;
}

const KcVariable *kc_lookup(Instance *inst, fmi2ValueReference vr, KcType type,
                            const char *function) {
    const KcVariable *v = kc_find_variable(inst, vr);
    if (!v) {
        kc_error(inst, function, "unknown value reference %u", (unsigned)vr);
        return NULL;
    }
    if (v->type != type) {
        kc_error(inst, function, "value reference %u (%s) is a %s, not a %s", (unsigned)vr,
                 v->name, type_names[v->type], type_names[type]);
        return NULL;
    }
    return v;
}

/* ---- outputs --------------------------------------------------------------- */

/* "name = value, ..." of the Real inputs, for messages. */
static void describe_inputs(const Instance *inst, char *out, size_t size) {
    size_t i, used = 0;
    out[0] = '\0';
    for (i = 0; i < inst->spec->n_variables && used < size; i++) {
        const KcVariable *v = &inst->spec->variables[i];
        int n;
        if (v->kind != KC_INPUT || v->type != KC_REAL) continue;
        n = snprintf(out + used, size - used, "%s%s = %g", used ? ", " : "", v->name,
                     *kc_data_double(inst->data, v->offset));
        if (n < 0) break;
        used += (size_t)n;
    }
}

/* A Real output that is NaN or infinite (e.g. an overflow with extreme
 * parameters or inputs) is an error naming it, never a value handed out. */
static int check_outputs_finite(Instance *inst, const char *function) {
    size_t i;
    for (i = 0; i < inst->spec->n_variables; i++) {
        const KcVariable *v = &inst->spec->variables[i];
        double value;
        char inputs[512];
        if (v->kind != KC_OUTPUT || v->type != KC_REAL) continue;
        value = *kc_data_double(inst->data, v->offset);
        if (isfinite(value)) continue;
        describe_inputs(inst, inputs, sizeof inputs);
        kc_error(inst, function, "output %s = %g is not finite (inputs: %s; t = %.17g)", v->name,
                 value, inputs[0] ? inputs : "none", kc_current_time(inst));
        return 0;
    }
    return 1;
}

fmi2Status kc_update_outputs(Instance *inst, const char *function) {
    int rc;
    if (!inst->clock.outputs_stale || inst->clock.mode == MODE_INSTANTIATED) return fmi2OK;
    /* in initialisation mode the start values may still change: derive the
     * initial states and resources afresh before computing outputs (unless no
     * value was set since they were) */
    if (inst->clock.mode == MODE_INITIALIZATION && !inst->resources_current &&
        !kc_prepare_resources(inst, function))
        return fmi2Error;
    inst->err.message[0] = '\0';
    rc = inst->spec->compute_outputs(inst->data, inst->resources, &inst->err);
    if (rc == KC_DISCARD) {
        /* the model's own text, as it is; the outputs stay stale */
        kc_log(inst, fmi2Discard, "logStatusDiscard", "%s", inst->err.message);
        return fmi2Discard;
    }
    if (rc) {
        kc_error(inst, function, "%s (t = %.17g)", inst->err.message, kc_current_time(inst));
        return fmi2Error;
    }
    if (!check_outputs_finite(inst, function)) return fmi2Error;
    inst->clock.outputs_stale = 0;
    return fmi2OK;
}

/* ---- get ------------------------------------------------------------------- */

fmi2Status kc_get_values(Instance *inst, const char *function, KcType type,
                         const fmi2ValueReference vr[], size_t nvr, void *values) {
    size_t i;
    int reads_output = 0;
    fmi2Status outputs = fmi2OK;
    if (nvr > 0 && (!vr || !values)) return kc_error(inst, function, "null array argument");
    for (i = 0; i < nvr; i++) {
        const KcVariable *v = kc_lookup(inst, vr[i], type, function);
        if (!v) return fmi2Error;
        if (v->kind == KC_OUTPUT) reads_output = 1;
    }
    if (reads_output) {
        outputs = kc_update_outputs(inst, function);
        if (outputs == fmi2Error) return fmi2Error;
    }
    /* after fmi2Discard too: the values the model computed (its status output
     * says why they are not valid) */
    for (i = 0; i < nvr; i++) {
        const unsigned char *field = inst->data + kc_find_variable(inst, vr[i])->offset;
        switch (type) {
        case KC_REAL: ((fmi2Real *)values)[i] = *(const double *)(const void *)field; break;
        case KC_INTEGER: ((fmi2Integer *)values)[i] = *(const int *)(const void *)field; break;
        case KC_BOOLEAN:
            ((fmi2Boolean *)values)[i] = *(const int *)(const void *)field ? fmi2True : fmi2False;
            break;
        case KC_STRING: ((fmi2String *)values)[i] = (const char *)field; break;
        }
    }
    return outputs;
}

/* ---- set ------------------------------------------------------------------- */

static int in_range(const KcVariable *v, double x) {
    if (x < v->min || x > v->max) return 0;
    if (v->min_exclusive && x <= v->min) return 0;
    return 1;
}

static int range_error(Instance *inst, const char *function, const KcVariable *v, double x) {
    kc_error(inst, function, "%s = %.17g is outside its admissible range %s%.17g, %.17g]",
             v->name, x, v->min_exclusive ? "(" : "[", v->min, v->max);
    return 0;
}

/* May values[i] be set into v now?  0 (error logged) if not. */
static int admissible(Instance *inst, const char *function, const KcVariable *v,
                      const void *values, size_t i) {
    if (v->kind == KC_OUTPUT) {
        kc_error(inst, function, "%s is an output and cannot be set", v->name);
        return 0;
    }
    if (v->kind == KC_PARAMETER && inst->clock.mode != MODE_INSTANTIATED &&
        inst->clock.mode != MODE_INITIALIZATION) {
        kc_error(inst, function,
                 "parameter %s can only be set before initialisation ends (state %s)", v->name,
                 kc_mode_name(inst->clock.mode));
        return 0;
    }
    switch (v->type) {
    case KC_REAL: {
        const double x = ((const fmi2Real *)values)[i];
        if (!isfinite(x)) {
            kc_error(inst, function, "%s = %g is not a finite number", v->name, x);
            return 0;
        }
        return in_range(v, x) || range_error(inst, function, v, x);
    }
    case KC_INTEGER: {
        const double x = (double)((const fmi2Integer *)values)[i];
        return in_range(v, x) || range_error(inst, function, v, x);
    }
    case KC_BOOLEAN: return 1;
    case KC_STRING: {
        const char *text = ((const fmi2String *)values)[i];
        if (!text) {
            kc_error(inst, function, "%s: null string", v->name);
            return 0;
        }
        if (strlen(text) >= KC_STRING_MAX) {
            kc_error(inst, function, "%s: value of %zu characters exceeds %d", v->name,
                     strlen(text), KC_STRING_MAX - 1);
            return 0;
        }
        return 1;
    }
    }
    return 0;
}

static void store(unsigned char *field, KcType type, const void *values, size_t i) {
    switch (type) {
    case KC_REAL: *(double *)(void *)field = ((const fmi2Real *)values)[i]; break;
    case KC_INTEGER: *(int *)(void *)field = ((const fmi2Integer *)values)[i]; break;
    case KC_BOOLEAN: *(int *)(void *)field = ((const fmi2Boolean *)values)[i] ? 1 : 0; break;
    case KC_STRING: strcpy((char *)field, ((const fmi2String *)values)[i]); break;
    }
}

fmi2Status kc_set_values(Instance *inst, const char *function, KcType type,
                         const fmi2ValueReference vr[], size_t nvr, const void *values) {
    size_t i;
    if (nvr > 0 && (!vr || !values)) return kc_error(inst, function, "null array argument");
    /* validate everything first so that a rejected call changes nothing */
    for (i = 0; i < nvr; i++) {
        const KcVariable *v = kc_lookup(inst, vr[i], type, function);
        if (!v || !admissible(inst, function, v, values, i)) return fmi2Error;
    }
    for (i = 0; i < nvr; i++)
        store(inst->data + kc_find_variable(inst, vr[i])->offset, type, values, i);
    if (nvr > 0) {
        inst->clock.outputs_stale = 1;
        inst->resources_current = 0;
    }
    return fmi2OK;
}

void kc_write_start_values(const KcModelSpec *spec, unsigned char *data) {
    size_t i;
    for (i = 0; i < spec->n_variables; i++) {
        const KcVariable *v = &spec->variables[i];
        const fmi2Real real = v->start;
        const fmi2Integer integer = (fmi2Integer)v->start;
        const fmi2Boolean boolean = v->start != 0.0 ? fmi2True : fmi2False;
        const fmi2String text = v->start_text ? v->start_text : "";
        const void *value = v->type == KC_REAL      ? (const void *)&real
                            : v->type == KC_INTEGER ? (const void *)&integer
                            : v->type == KC_BOOLEAN ? (const void *)&boolean
                                                    : (const void *)&text;
        if (v->kind != KC_OUTPUT) store(data + v->offset, v->type, value, 0);
    }
}
