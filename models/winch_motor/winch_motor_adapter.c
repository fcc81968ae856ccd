/* winch_motor_adapter.c -- routes WinchMotor's value references to its data. */
#include <stddef.h>

#include "kc_model.h"
#include "winch_motor.h"
#include "winch_motor_vr.h"

#define KC_DATA WinchMotorData

/* Start values and ranges as declared in modelDescription.xml
 * (tests/fmus/test_variable_tables.py checks that they agree). */
static const KcVariable variables[WINCH_N_VARIABLES] = {
    KC_REAL_PARAMETER(drum_radius, 0.3, 0.0, 100.0, 1),
    KC_REAL_PARAMETER(inertia, 2.25, 0.0, 1e6, 1),
    KC_REAL_PARAMETER(torque_constant, 2.0, 0.0, 1e6, 1),
    KC_REAL_PARAMETER(efficiency, 0.8, 0.0, 1.0, 1),
    KC_REAL_PARAMETER(length_start, 500.0, 0.0, 1e6, 1),
    KC_REAL_PARAMETER(speed_start, 0.0, -1e3, 1e3, 0),
    KC_REAL_PARAMETER(solver_step, 1e-3, 1e-6, 10.0, 0),
    KC_REAL_INPUT(tension, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(u_e, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_OUTPUT(tether_length),
    KC_REAL_OUTPUT(reel_speed),
    KC_REAL_OUTPUT(reel_acceleration),
    KC_REAL_OUTPUT(omega),
    KC_REAL_OUTPUT(motor_torque),
    KC_REAL_OUTPUT(power_mechanical),
    KC_REAL_OUTPUT(power_electric),
};

static void derive_from_starts(void *data) { winch_derive_from_starts((WinchMotorData *)data); }

static int prepare(void *data, void **resources, const char *resource_dir, KcError *err) {
    (void)resource_dir;
    *resources = NULL;
    return winch_prepare((WinchMotorData *)data, err);
}

static int begin_step(void *data, void *resources, KcError *err) {
    (void)resources;
    return winch_begin_step((const WinchMotorData *)data, err);
}

static int derivatives(const void *data, const void *resources, const double *x, double *dx,
                       KcError *err) {
    (void)resources;
    return winch_derivatives((const WinchMotorData *)data, x, dx, err);
}

static int compute_outputs(void *data, void *resources, KcError *err) {
    (void)resources;
    (void)err;
    winch_outputs((WinchMotorData *)data);
    return 0;
}

const KcModelSpec kc_model_spec = {
    .identifier = "WinchMotor",
    .guid = "{d616afe1-9375-4514-b9a5-20e2682d66a3}",
    .variables = variables,
    .n_variables = WINCH_N_VARIABLES,
    .data_size = sizeof(WinchMotorData),
    .n_continuous = WINCH_N_STATES,
    .state_offset = offsetof(WinchMotorData, state),
    .step_offset = offsetof(WinchMotorData, solver_step),
    .derive_from_starts = derive_from_starts,
    .prepare = prepare,
    .release = NULL, /* no resources */
    .begin_step = begin_step,
    .derivatives = derivatives,
    .sample_update = NULL,
    .compute_outputs = compute_outputs,
};
