/* dryden_wind_adapter.c -- routes DrydenWind's value references to its data. */
#include <limits.h>
#include <stddef.h>

#include "dryden_wind.h"
#include "dryden_wind_vr.h"
#include "kc_model.h"

#define KC_DATA DrydenWindData

/* Start values and ranges as declared in modelDescription.xml
 * (tests/fmus/test_variable_tables.py checks that they agree). */
static const KcVariable variables[DRYDEN_N_VARIABLES] = {
    KC_REAL_PARAMETER(wind_nominal, 10.0, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(intensity_factor, 0.1, 0.0, KC_UNBOUNDED, 0),
    KC_INTEGER_PARAMETER(seed, 1, (double)INT_MIN, (double)INT_MAX),
    KC_REAL_PARAMETER(noise_sample_time, 0.01, DRYDEN_SAMPLE_TIME_MIN, DRYDEN_SAMPLE_TIME_MAX, 0),
    KC_INTEGER_PARAMETER(airspeed_source, DRYDEN_AIRSPEED_NOMINAL, 0.0, 1.0),
    KC_REAL_PARAMETER(altitude_min, 10.0, 0.0, KC_UNBOUNDED, 1),
    /* inputs: any finite value is accepted at set; a negative altitude or a
     * non-positive airspeed (when used) is an error at the sample update
     * that would use it */
    KC_REAL_INPUT(altitude, 171.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(airspeed, 10.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_OUTPUT(wind_x),
    KC_REAL_OUTPUT(wind_y),
    KC_REAL_OUTPUT(wind_z),
    KC_REAL_OUTPUT(turbulence_x),
    KC_REAL_OUTPUT(turbulence_y),
    KC_REAL_OUTPUT(turbulence_z),
    KC_REAL_OUTPUT(turbulence_norm),
    KC_REAL_OUTPUT(sigma_u),
    KC_REAL_OUTPUT(sigma_w),
    KC_REAL_OUTPUT(scale_length_u),
    KC_REAL_OUTPUT(scale_length_w),
    KC_INTEGER_PARAMETER(initial_state, 0, 0.0, 1.0),
    KC_INTEGER_PARAMETER(wind_profile, DRYDEN_PROFILE_CONSTANT, 0.0, 2.0),
    KC_REAL_PARAMETER(reference_height, 10.0, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_PARAMETER(roughness_length, 0.1, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_PARAMETER(shear_exponent, 1.0 / 7.0, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_OUTPUT(wind_mean),
};

static void derive_from_starts(void *data) { dryden_derive_from_starts((DrydenWindData *)data); }

static int prepare(void *data, void **resources, const char *resource_dir, KcError *err) {
    (void)resource_dir;
    *resources = NULL;
    return dryden_prepare((DrydenWindData *)data, err);
}

static int sample_update(void *data, void *resources, KcError *err) {
    (void)resources;
    return dryden_sample_update((DrydenWindData *)data, err);
}

static int compute_outputs(void *data, void *resources, KcError *err) {
    (void)resources;
    (void)err;
    dryden_outputs((DrydenWindData *)data);
    return 0;
}

const KcModelSpec kc_model_spec = {
    .identifier = "DrydenWind",
    .guid = "{9e9afa01-56ce-4f96-b649-91c6392c34bb}",
    .variables = variables,
    .n_variables = DRYDEN_N_VARIABLES,
    .data_size = sizeof(DrydenWindData),
    .n_continuous = 0, /* purely discrete */
    .state_offset = 0,
    .step_offset = offsetof(DrydenWindData, noise_sample_time), /* the sample time is the step */
    .derive_from_starts = derive_from_starts,
    .prepare = prepare,
    .release = NULL, /* no resources */
    .begin_step = NULL, /* nothing to check before the sample updates */
    .derivatives = NULL,
    .sample_update = sample_update,
    .compute_outputs = compute_outputs,
};
