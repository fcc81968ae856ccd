/*
 * kc_values.c -- get and set by value reference, one routine for the four
 * FMI types; start values; lazy outputs and their finiteness check.
 */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "kc_glue.h"

const KcVariable *kc_find_variable(const Instance *inst, KcValueReference vr) {
    const KcModelSpec *spec = inst->spec;
    /* value references are 0..n-1 in table order (checked at instantiate) */
    if (vr < spec->n_variables && spec->variables[vr].vr == vr) return &spec->variables[vr];
    return NULL;
}

int kc_is_time(const Instance *inst, KcValueReference vr) {
    return inst->flavour->time_variable && vr == inst->spec->n_variables;
}

const KcVariable *kc_lookup(Instance *inst, KcValueReference vr, KcType type,
                            const char *function) {
    const char *const *type_names = inst->flavour->type_names;
    const KcVariable *v = kc_find_variable(inst, vr);
    if (!v && kc_is_time(inst, vr)) {
        kc_error(inst, function,
                 "value reference %u (time) is the independent variable: a %s, read only",
                 (unsigned)vr, type_names[KC_REAL]);
        return NULL;
    }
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

KcStatus kc_update_outputs(Instance *inst, const char *function) {
    int rc;
    if (!inst->clock.outputs_stale || inst->clock.mode == MODE_INSTANTIATED) return KC_STATUS_OK;
    /* in initialisation mode the start values may still change: derive the
     * initial states and resources afresh before computing outputs (unless no
     * value was set since they were) */
    if (inst->clock.mode == MODE_INITIALIZATION && !inst->resources_current &&
        !kc_prepare_resources(inst, function))
        return KC_STATUS_ERROR;
    inst->err.message[0] = '\0';
    rc = inst->spec->compute_outputs(inst->data, inst->resources, &inst->err);
    if (rc == KC_DISCARD) {
        /* the model's own text, as it is; the outputs stay stale */
        kc_log(inst, KC_STATUS_DISCARD, "logStatusDiscard", "%s", inst->err.message);
        return KC_STATUS_DISCARD;
    }
    if (rc) {
        kc_error(inst, function, "%s (t = %.17g)", inst->err.message, kc_current_time(inst));
        return KC_STATUS_ERROR;
    }
    if (!check_outputs_finite(inst, function)) return KC_STATUS_ERROR;
    inst->clock.outputs_stale = 0;
    return KC_STATUS_OK;
}

/* ---- get ------------------------------------------------------------------- */

KcStatus kc_get_values(Instance *inst, const char *function, KcType type,
                       const KcValueReference vr[], size_t nvr, void *values) {
    size_t i;
    int reads_output = 0;
    KcStatus outputs = KC_STATUS_OK;
    if (nvr > 0 && (!vr || !values)) return kc_error(inst, function, "null array argument");
    for (i = 0; i < nvr; i++) {
        const KcVariable *v;
        if (type == KC_REAL && kc_is_time(inst, vr[i])) continue;
        v = kc_lookup(inst, vr[i], type, function);
        if (!v) return KC_STATUS_ERROR;
        if (v->kind == KC_OUTPUT) reads_output = 1;
    }
    if (reads_output) {
        outputs = kc_update_outputs(inst, function);
        if (outputs == KC_STATUS_ERROR) return KC_STATUS_ERROR;
    }
    /* after a discard too: the values the model computed (its status output
     * says why they are not valid) */
    for (i = 0; i < nvr; i++) {
        const unsigned char *field;
        if (type == KC_REAL && kc_is_time(inst, vr[i])) {
            ((double *)values)[i] = kc_current_time(inst);
            continue;
        }
        field = inst->data + kc_find_variable(inst, vr[i])->offset;
        switch (type) {
        case KC_REAL: ((double *)values)[i] = *(const double *)(const void *)field; break;
        case KC_INTEGER: ((int *)values)[i] = *(const int *)(const void *)field; break;
        case KC_BOOLEAN:
            if (inst->flavour->bool_booleans)
                ((bool *)values)[i] = *(const int *)(const void *)field != 0;
            else
                ((int *)values)[i] = *(const int *)(const void *)field ? 1 : 0;
            break;
        case KC_STRING: ((const char **)values)[i] = (const char *)field; break;
        }
    }
    return outputs;
}

KcStatus kc_refuse_type(Instance *inst, const char *function, const char *type_name,
                        const KcValueReference vr[], size_t nvr) {
    const KcVariable *v;
    if (nvr == 0) return KC_STATUS_OK;
    if (!vr) return kc_error(inst, function, "null array argument");
    v = kc_find_variable(inst, vr[0]);
    if (v)
        return kc_error(inst, function, "value reference %u (%s) is a %s, not a %s",
                        (unsigned)vr[0], v->name, inst->flavour->type_names[v->type], type_name);
    if (kc_is_time(inst, vr[0]))
        return kc_error(inst, function, "value reference %u (time) is a %s, not a %s",
                        (unsigned)vr[0], inst->flavour->type_names[KC_REAL], type_name);
    return kc_error(inst, function, "unknown value reference %u", (unsigned)vr[0]);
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
        const double x = ((const double *)values)[i];
        if (!isfinite(x)) {
            kc_error(inst, function, "%s = %g is not a finite number", v->name, x);
            return 0;
        }
        return in_range(v, x) || range_error(inst, function, v, x);
    }
    case KC_INTEGER: {
        const double x = (double)((const int *)values)[i];
        return in_range(v, x) || range_error(inst, function, v, x);
    }
    case KC_BOOLEAN: return 1;
    case KC_STRING: {
        const char *text = ((const char *const *)values)[i];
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

/* values[i] into field; Boolean arrays of int (bool_booleans = 0) or bool */
static void store(unsigned char *field, KcType type, int bool_booleans, const void *values,
                  size_t i) {
    switch (type) {
    case KC_REAL: *(double *)(void *)field = ((const double *)values)[i]; break;
    case KC_INTEGER: *(int *)(void *)field = ((const int *)values)[i]; break;
    case KC_BOOLEAN:
        *(int *)(void *)field =
            (bool_booleans ? ((const bool *)values)[i] : ((const int *)values)[i] != 0) ? 1 : 0;
        break;
    case KC_STRING: strcpy((char *)field, ((const char *const *)values)[i]); break;
    }
}

KcStatus kc_set_values(Instance *inst, const char *function, KcType type,
                       const KcValueReference vr[], size_t nvr, const void *values) {
    size_t i;
    if (nvr > 0 && (!vr || !values)) return kc_error(inst, function, "null array argument");
    /* validate everything first so that a rejected call changes nothing */
    for (i = 0; i < nvr; i++) {
        const KcVariable *v = kc_lookup(inst, vr[i], type, function);
        if (!v || !admissible(inst, function, v, values, i)) return KC_STATUS_ERROR;
    }
    for (i = 0; i < nvr; i++)
        store(inst->data + kc_find_variable(inst, vr[i])->offset, type,
              inst->flavour->bool_booleans, values, i);
    if (nvr > 0) {
        inst->clock.outputs_stale = 1;
        inst->resources_current = 0;
    }
    return KC_STATUS_OK;
}

void kc_write_start_values(const KcModelSpec *spec, unsigned char *data) {
    size_t i;
    for (i = 0; i < spec->n_variables; i++) {
        const KcVariable *v = &spec->variables[i];
        const double real = v->start;
        const int integer = (int)v->start;
        const int boolean = v->start != 0.0 ? 1 : 0;
        const char *text = v->start_text ? v->start_text : "";
        const void *value = v->type == KC_REAL      ? (const void *)&real
                            : v->type == KC_INTEGER ? (const void *)&integer
                            : v->type == KC_BOOLEAN ? (const void *)&boolean
                                                    : (const void *)&text;
        if (v->kind != KC_OUTPUT) store(data + v->offset, v->type, 0, value, 0);
    }
}
