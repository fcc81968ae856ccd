/*
 * kite_plant_adapter.c -- routes the glue's hooks and value references to the
 * KitePlant model (kite_plant.c).  No physics here.
 */
#include <stddef.h>

#include "kc_model.h"
#include "kite_plant.h"
#include "kite_plant_vr.h"

#define KP_GUID "{454c2184-ba7e-4150-9d4d-7a1cf5517cbb}"
#define KC_DATA KitePlantData

/* The rows of kite_plant_variables.h. */
static const KcVariable kp_variables[] = {
#include "kite_plant_variables.h"
};

static void hook_derive_from_starts(void *data) { kp_derive_from_starts((KitePlantData *)data); }

static int hook_prepare(void *data, void **resources, const char *resource_dir, KcError *err) {
    KpPolar *polar = (KpPolar *)*resources; /* kept over a reset, or NULL */
    const int rc = kp_prepare((KitePlantData *)data, &polar, resource_dir, err);
    *resources = polar;
    return rc;
}

static void hook_release(void *resources) { kp_polar_free((KpPolar *)resources); }

static int hook_begin_step(void *data, void *resources, KcError *err) {
    (void)resources;
    return kp_begin_step((KitePlantData *)data, err);
}

static int hook_derivatives(const void *data, const void *resources, const double *x, double *dx,
                            KcError *err) {
    if (resources == NULL) {
        return kc_fail(err, "polar not loaded (derivatives before initialisation ended)");
    }
    return kp_derivatives((const KitePlantData *)data, (const KpPolar *)resources, x, dx, err);
}

static int hook_compute_outputs(void *data, void *resources, KcError *err) {
    return kp_compute_outputs((KitePlantData *)data, (const KpPolar *)resources, err);
}

const KcModelSpec kc_model_spec = {
    .identifier = "KitePlant",
    .guid = KP_GUID,
    .variables = kp_variables,
    .n_variables = sizeof kp_variables / sizeof kp_variables[0],
    .data_size = sizeof(KitePlantData),
    .n_continuous = KP_N_STATES,
    .state_offset = offsetof(KitePlantData, state),
    .step_offset = offsetof(KitePlantData, solver_step),
    .derive_from_starts = hook_derive_from_starts,
    .prepare = hook_prepare,
    .release = hook_release,
    .keeps_resources = 1, /* the polar is read again only when its file changed */
    .begin_step = hook_begin_step,
    .derivatives = hook_derivatives,
    .sample_update = NULL,
    .compute_outputs = hook_compute_outputs,
};
