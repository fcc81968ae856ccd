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

/* Start values and ranges as declared in modelDescription.xml
 * (tests/fmus/test_variable_tables.py checks that they agree). */
static const KcVariable kp_variables[] = {
    KC_REAL_PARAMETER(mass, 7.0, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_PARAMETER(area, 16.0, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_PARAMETER(rho_air, 1.225, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_PARAMETER(gravity, 9.81, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(tether_diameter, 0.005, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(tether_density, 970.0, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(tether_drag_coefficient, 1.2, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(k_alpha, 0.3 * KP_PI / 180.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_STRING_PARAMETER(polar_file, "naca4415.csv"),
    KC_REAL_PARAMETER(solver_step, 1e-3, 1e-6, 10.0, 0),
    KC_REAL_PARAMETER(theta_start, 70.0 * KP_PI / 180.0, -KP_PI, KP_PI, 0),
    KC_REAL_PARAMETER(dtheta_start, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(alpha0_start, -65.0 * KP_PI / 180.0, -KP_PI, KP_PI, 0),
    KC_REAL_INPUT(u_alpha, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(wind_x, 10.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(wind_y, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(wind_z, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(tether_length, 500.0, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_INPUT(reel_speed, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(reel_acceleration, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_OUTPUT(theta),
    KC_REAL_OUTPUT(dtheta),
    KC_REAL_OUTPUT(alpha0),
    KC_REAL_OUTPUT(alpha),
    KC_REAL_OUTPUT(delta_alpha),
    KC_REAL_OUTPUT(airspeed),
    KC_REAL_OUTPUT(tension),
    KC_REAL_OUTPUT(lift),
    KC_REAL_OUTPUT(drag),
    KC_REAL_OUTPUT(x),
    KC_REAL_OUTPUT(z),
    KC_BOOLEAN_OUTPUT(tether_slack),
    KC_REAL_OUTPUT(cl),
    KC_REAL_OUTPUT(cd),
    KC_REAL_OUTPUT(mass_cable),
    KC_REAL_OUTPUT(ddtheta),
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
