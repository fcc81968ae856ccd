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

/* 1 when the arguments of fmi2Instantiate can make an instance; else 0 (error logged). */
static int arguments_usable(const Instance *tmp, fmi2String instance_name, fmi2Type fmu_type,
                            fmi2String guid) {
    const KcModelSpec *spec = tmp->spec;
    size_t i;
    if (!instance_name || !instance_name[0]) {
        kc_log(tmp, fmi2Error, "logStatusError", "fmi2Instantiate: missing instance name");
        return 0;
    }
    if (fmu_type != fmi2CoSimulation) {
        kc_log(tmp, fmi2Error, "logStatusError",
               "fmi2Instantiate: %s supports only fmi2CoSimulation, got fmuType = %d",
               spec->identifier, (int)fmu_type);
        return 0;
    }
    if (!guid || strcmp(guid, spec->guid) != 0) {
        kc_log(tmp, fmi2Error, "logStatusError", "fmi2Instantiate: expected GUID %s but was %s",
               spec->guid, guid ? guid : "(null)");
        return 0;
    }
    for (i = 0; i < spec->n_variables; i++) {
        if (spec->variables[i].vr != i) {
            kc_log(tmp, fmi2Error, "logStatusError",
                   "fmi2Instantiate: variable table of %s is not in value-reference order at %s",
                   spec->identifier, spec->variables[i].name);
            return 0;
        }
    }
    return 1;
}

fmi2Component kc_instantiate(fmi2String instance_name, fmi2Type fmu_type, fmi2String guid,
                             fmi2String resource_location,
                             const fmi2CallbackFunctions *functions, fmi2Boolean logging_on) {
    const KcModelSpec *spec = &kc_model_spec;
    Instance tmp;
    Instance *inst;
    memset(&tmp, 0, sizeof tmp);
    tmp.spec = spec;
    tmp.name = (char *)(instance_name ? instance_name : "?");
    tmp.logger = functions ? functions->logger : NULL;
    tmp.env = functions ? functions->componentEnvironment : NULL;
    if (!arguments_usable(&tmp, instance_name, fmu_type, guid)) return NULL;
    inst = (Instance *)calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->spec = spec;
    inst->logger = tmp.logger;
    inst->env = tmp.env;
    inst->logging_on = logging_on ? 1 : 0;
    inst->name = (char *)malloc(strlen(instance_name) + 1);
    inst->data = (unsigned char *)calloc(1, spec->data_size);
    inst->scratch = (unsigned char *)calloc(1, spec->data_size);
    inst->rk_work = (double *)calloc(6 * (spec->n_continuous + 1), sizeof(double));
    inst->input_slope = (double *)calloc(spec->n_variables + 1, sizeof(double));
    inst->input_base = (double *)calloc(spec->n_variables + 1, sizeof(double));
    if (!inst->name || !inst->data || !inst->scratch || !inst->rk_work || !inst->input_slope ||
        !inst->input_base) {
        kc_free_instance(inst);
        return NULL;
    }
    strcpy(inst->name, instance_name);
    if (!resource_path_from_uri(resource_location, inst->resource_dir,
                                sizeof inst->resource_dir)) {
        kc_log(inst, fmi2Error, "logStatusError",
               "fmi2Instantiate: cannot decode fmuResourceLocation '%s'", resource_location);
        kc_free_instance(inst);
        return NULL;
    }
    write_defaults(spec, inst->data);
    inst->clock.mode = MODE_INSTANTIATED;
    inst->clock.outputs_stale = 1;
    kc_log(inst, fmi2OK, "logEvents", "fmi2Instantiate: %s, resources in '%s'", spec->identifier,
           inst->resource_dir);
    return inst;
}

void kc_free_instance(Instance *inst) {
    release_resources(inst);
    free(inst->name);
    free(inst->data);
    free(inst->scratch);
    free(inst->rk_work);
    free(inst->input_slope);
    free(inst->input_base);
    free(inst);
}

fmi2Status kc_setup_experiment(Instance *inst, double start_time, int stop_time_defined,
                               double stop_time) {
    if (!isfinite(start_time) || fabs(start_time) > KC_MAX_TIME)
        return kc_error(inst, "fmi2SetupExperiment", "startTime = %g is not a usable time",
                        start_time);
    if (stop_time_defined && (!isfinite(stop_time) || stop_time < start_time))
        return kc_error(inst, "fmi2SetupExperiment", "stopTime = %g is before startTime = %g",
                        stop_time, start_time);
    inst->clock.start_time = start_time;
    inst->clock.stop_time = stop_time;
    inst->clock.stop_time_defined = stop_time_defined ? 1 : 0;
    inst->clock.tick = 0;
    return fmi2OK;
}

int kc_prepare_resources(Instance *inst, const char *function) {
    inst->err.message[0] = '\0';
    release_resources(inst);
    if (inst->spec->prepare(inst->data, &inst->resources, inst->resource_dir, &inst->err)) {
        release_resources(inst);
        kc_error(inst, function, "%s", inst->err.message);
        return 0;
    }
    inst->resources_current = 1;
    return 1;
}

fmi2Status kc_exit_initialization(Instance *inst) {
    fmi2Status outputs;
    if (!kc_prepare_resources(inst, "fmi2ExitInitializationMode")) return fmi2Error;
    inst->clock.outputs_stale = 1;
    /* fmi2Discard: the inputs set are outside the model's domain; the instance
     * stays in initialisation mode, where other inputs may be set */
    outputs = kc_update_outputs(inst, "fmi2ExitInitializationMode");
    if (outputs != fmi2OK) return outputs;
    inst->clock.mode = MODE_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status kc_reset(Instance *inst) {
    release_resources(inst);
    write_defaults(inst->spec, inst->data);
    memset(&inst->clock, 0, sizeof inst->clock);
    memset(inst->input_slope, 0, inst->spec->n_variables * sizeof(double));
    inst->has_slopes = 0;
    inst->clock.mode = MODE_INSTANTIATED;
    inst->clock.outputs_stale = 1;
    return fmi2OK;
}
