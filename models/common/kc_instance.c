/*
 * kc_instance.c -- the life cycle of an instance: instantiate, free, reset,
 * the experiment set-up, the end of initialisation and the resources.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kc_glue.h"

double kc_current_time(const Instance *inst) {
    return inst->clock.start_time + (double)inst->clock.tick / (double)KC_TICKS_PER_SECOND;
}

double *kc_data_double(unsigned char *data, size_t offset) {
    return (double *)(void *)(data + offset);
}

/* Zeroed data, the table's start values, then what the model derives from them. */
static void write_defaults(const KcModelSpec *spec, unsigned char *data) {
    memset(data, 0, spec->data_size);
    kc_write_start_values(spec, data);
    spec->derive_from_starts(data);
}

static void release_resources(Instance *inst) {
    if (inst->resources && inst->spec->release) inst->spec->release(inst->resources);
    inst->resources = NULL;
    inst->resources_current = 0;
}

static void release_kept_resources(Instance *inst) {
    if (inst->kept_resources && inst->spec->release) inst->spec->release(inst->kept_resources);
    inst->kept_resources = NULL;
}

static int resource_path_from_uri(const char *uri, char *out, size_t size) {
    const char *p = uri;
    size_t n = 0;
    if (!uri) {
        out[0] = '\0';
        return 1;
    }
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    /* percent-decoding */
    while (*p && n + 1 < size) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], '\0'};
            char *end = NULL;
            long v = strtol(hex, &end, 16);
            if (end != hex + 2) return 0;
            out[n++] = (char)v;
            p += 3;
        } else {
            out[n++] = *p++;
        }
    }
    if (*p) return 0;
    while (n > 1 && out[n - 1] == '/') n--;
    out[n] = '\0';
    return 1;
}

/* A native path (FMI 3's resourcePath, NULL when the FMU has no resources):
 * copied without its trailing separators; 0 if it does not fit. */
static int plain_resource_path(const char *path, char *out, size_t size) {
    size_t n = path ? strlen(path) : 0;
    if (n >= size) return 0;
    if (n) memcpy(out, path, n);
    while (n > 1 && out[n - 1] == '/') n--;
    out[n] = '\0';
    return 1;
}

/* 1 when the arguments can make an instance; else 0 (error logged). */
static int arguments_usable(const Instance *tmp, const KcInstantiation *args) {
    const KcModelSpec *spec = tmp->spec;
    const char *function = args->function;
    size_t i;
    if (!args->instance_name || !args->instance_name[0]) {
        kc_log(tmp, KC_STATUS_ERROR, "logStatusError", "%s: missing instance name", function);
        return 0;
    }
    if (args->refusal) {
        kc_log(tmp, KC_STATUS_ERROR, "logStatusError", "%s: %s", function, args->refusal);
        return 0;
    }
    if (!args->token || strcmp(args->token, spec->guid) != 0) {
        kc_log(tmp, KC_STATUS_ERROR, "logStatusError", "%s: expected %s %s but was %s", function,
               args->flavour->token_name, spec->guid, args->token ? args->token : "(null)");
        return 0;
    }
    for (i = 0; i < spec->n_variables; i++) {
        if (spec->variables[i].vr != i) {
            kc_log(tmp, KC_STATUS_ERROR, "logStatusError",
                   "%s: variable table of %s is not in value-reference order at %s", function,
                   spec->identifier, spec->variables[i].name);
            return 0;
        }
    }
    return 1;
}

Instance *kc_instantiate(const KcInstantiation *args) {
    const KcModelSpec *spec = &kc_model_spec;
    const char *instance_name = args->instance_name;
    Instance tmp;
    Instance *inst;
    int decoded;
    memset(&tmp, 0, sizeof tmp);
    tmp.spec = spec;
    tmp.flavour = args->flavour;
    tmp.name = (char *)(instance_name ? instance_name : "?");
    tmp.host = args->host;
    if (!arguments_usable(&tmp, args)) return NULL;
    inst = (Instance *)calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->spec = spec;
    inst->flavour = args->flavour;
    inst->host = args->host;
    inst->logging_on = args->logging_on ? 1 : 0;
    inst->name = (char *)malloc(strlen(instance_name) + 1);
    inst->data = (unsigned char *)calloc(1, spec->data_size);
    inst->scratch = (unsigned char *)calloc(1, spec->data_size);
    inst->rk_work = (double *)calloc(6 * (spec->n_continuous + 1), sizeof(double));
    inst->input_slope = (double *)calloc(spec->n_variables + 1, sizeof(double));
    inst->input_base = (double *)calloc(spec->n_variables + 1, sizeof(double));
    inst->ramped = (size_t *)calloc(spec->n_variables + 1, sizeof(size_t));
    if (!inst->name || !inst->data || !inst->scratch || !inst->rk_work || !inst->input_slope ||
        !inst->input_base || !inst->ramped) {
        kc_free_instance(inst);
        return NULL;
    }
    strcpy(inst->name, instance_name);
    decoded = args->resources_is_uri
                  ? resource_path_from_uri(args->resources, inst->resource_dir,
                                           sizeof inst->resource_dir)
                  : plain_resource_path(args->resources, inst->resource_dir,
                                        sizeof inst->resource_dir);
    if (!decoded) {
        kc_log(inst, KC_STATUS_ERROR, "logStatusError", "%s: cannot decode %s '%s'",
               args->function, args->resources_is_uri ? "fmuResourceLocation" : "resourcePath",
               args->resources);
        kc_free_instance(inst);
        return NULL;
    }
    write_defaults(spec, inst->data);
    inst->clock.mode = MODE_INSTANTIATED;
    inst->clock.outputs_stale = 1;
    kc_log(inst, KC_STATUS_OK, "logEvents", "%s: %s, resources in '%s'", args->function,
           spec->identifier, inst->resource_dir);
    return inst;
}

void kc_free_instance(Instance *inst) {
    release_resources(inst);
    release_kept_resources(inst);
    free(inst->name);
    free(inst->data);
    free(inst->scratch);
    free(inst->rk_work);
    free(inst->input_slope);
    free(inst->input_base);
    free(inst->ramped);
    free(inst);
}

KcStatus kc_setup_experiment(Instance *inst, const char *function, double start_time,
                             int stop_time_defined, double stop_time) {
    if (!isfinite(start_time) || fabs(start_time) > KC_MAX_TIME)
        return kc_error(inst, function, "startTime = %g is not a usable time", start_time);
    if (stop_time_defined && (!isfinite(stop_time) || stop_time < start_time))
        return kc_error(inst, function, "stopTime = %g is before startTime = %g", stop_time,
                        start_time);
    inst->clock.start_time = start_time;
    inst->clock.stop_time = stop_time;
    inst->clock.stop_time_defined = stop_time_defined ? 1 : 0;
    inst->clock.tick = 0;
    return KC_STATUS_OK;
}

KcStatus kc_enter_initialization(Instance *inst) {
    inst->clock.mode = MODE_INITIALIZATION;
    inst->clock.outputs_stale = 1;
    return KC_STATUS_OK;
}

int kc_prepare_resources(Instance *inst, const char *function) {
    inst->err.message[0] = '\0';
    release_resources(inst);
    if (inst->spec->keeps_resources) { /* prepare keeps them or releases them */
        inst->resources = inst->kept_resources;
        inst->kept_resources = NULL;
    }
    if (inst->spec->prepare(inst->data, &inst->resources, inst->resource_dir, &inst->err)) {
        release_resources(inst);
        kc_error(inst, function, "%s", inst->err.message);
        return 0;
    }
    inst->resources_current = 1;
    return 1;
}

KcStatus kc_exit_initialization(Instance *inst, const char *function) {
    KcStatus outputs;
    if (!kc_prepare_resources(inst, function)) return KC_STATUS_ERROR;
    inst->clock.outputs_stale = 1;
    /* a discard: the inputs set are outside the model's domain; the instance
     * stays in initialisation mode, where other inputs may be set */
    outputs = kc_update_outputs(inst, function);
    if (outputs != KC_STATUS_OK) return outputs;
    inst->clock.mode = MODE_STEP_COMPLETE;
    return KC_STATUS_OK;
}

KcStatus kc_reset(Instance *inst) {
    if (inst->spec->keeps_resources && inst->resources) {
        /* no longer the instance's resources (the data go back to their defaults):
         * the next prepare decides whether they are still right */
        release_kept_resources(inst);
        inst->kept_resources = inst->resources;
        inst->resources = NULL;
    }
    release_resources(inst);
    write_defaults(inst->spec, inst->data);
    memset(&inst->clock, 0, sizeof inst->clock);
    memset(inst->input_slope, 0, inst->spec->n_variables * sizeof(double));
    inst->has_slopes = 0;
    inst->clock.mode = MODE_INSTANTIATED;
    inst->clock.outputs_stale = 1;
    return KC_STATUS_OK;
}
