/*
 * kc_api.c -- the fmi2 entry points of every kitecosim FMU.  Each checks its
 * instance's state once, against the table below, and hands the work to the
 * glue (kc_glue.h): no other file defines an fmi2 function.
 */
#include <stdlib.h>

#include "kc_glue.h"

/* ---- which calls each state allows --------------------------------------- */

#define ALLOW_SET (ALLOW_INSTANTIATED | ALLOW_INITIALIZATION | ALLOW_STEP_COMPLETE)

enum {
    ALLOWED_fmi2SetDebugLogging = ALLOW_ANY,
    ALLOWED_fmi2SetupExperiment = ALLOW_INSTANTIATED,
    ALLOWED_fmi2EnterInitializationMode = ALLOW_INSTANTIATED,
    ALLOWED_fmi2ExitInitializationMode = ALLOW_INITIALIZATION,
    ALLOWED_fmi2Terminate = ALLOW_STEP_COMPLETE,
    ALLOWED_fmi2Reset = ALLOW_ANY,
    ALLOWED_fmi2GetReal = ALLOW_ANY,
    ALLOWED_fmi2GetInteger = ALLOW_ANY,
    ALLOWED_fmi2GetBoolean = ALLOW_ANY,
    ALLOWED_fmi2GetString = ALLOW_ANY,
    ALLOWED_fmi2SetReal = ALLOW_SET,
    ALLOWED_fmi2SetInteger = ALLOW_SET,
    ALLOWED_fmi2SetBoolean = ALLOW_SET,
    ALLOWED_fmi2SetString = ALLOW_SET,
    ALLOWED_fmi2GetFMUstate = ALLOW_ANY,
    ALLOWED_fmi2SetFMUstate = ALLOW_ANY,
    ALLOWED_fmi2FreeFMUstate = ALLOW_ANY,
    ALLOWED_fmi2SerializedFMUstateSize = ALLOW_ANY,
    ALLOWED_fmi2SerializeFMUstate = ALLOW_ANY,
    ALLOWED_fmi2DeSerializeFMUstate = ALLOW_ANY,
    ALLOWED_fmi2GetDirectionalDerivative = ALLOW_ANY,
    ALLOWED_fmi2SetRealInputDerivatives = ALLOW_INITIALIZATION | ALLOW_STEP_COMPLETE,
    ALLOWED_fmi2GetRealOutputDerivatives = ALLOW_ANY,
    ALLOWED_fmi2DoStep = ALLOW_STEP_COMPLETE,
    ALLOWED_fmi2CancelStep = ALLOW_ANY,
    ALLOWED_fmi2GetStatus = ALLOW_ANY,
    ALLOWED_fmi2GetRealStatus = ALLOW_ANY,
    ALLOWED_fmi2GetIntegerStatus = ALLOW_ANY,
    ALLOWED_fmi2GetBooleanStatus = ALLOW_ANY,
    ALLOWED_fmi2GetStringStatus = ALLOW_ANY
};

/* The instance behind c, in a state that allows `function`; else fmi2Error. */
#define ENTER(function)                                                           \
    Instance *inst = (Instance *)c;                                               \
    if (!inst || !kc_mode_allows(inst, #function, ALLOWED_##function)) return fmi2Error

/* ---- inquiry, logging, life cycle ------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    ENTER(fmi2SetDebugLogging);
    (void)nCategories;
    (void)categories;
    inst->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)visible;
    return kc_instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions,
                          loggingOn);
}

void fmi2FreeInstance(fmi2Component c) {
    if (c) kc_free_instance((Instance *)c); /* any state */
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    ENTER(fmi2SetupExperiment);
    (void)toleranceDefined;
    (void)tolerance;
    return kc_setup_experiment(inst, startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER(fmi2EnterInitializationMode);
    inst->clock.mode = MODE_INITIALIZATION;
    inst->clock.outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER(fmi2ExitInitializationMode);
    return kc_exit_initialization(inst);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER(fmi2Terminate);
    inst->clock.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER(fmi2Reset);
    return kc_reset(inst);
}

/* ---- get / set: one routine for the four types (kc_values.c) ------------------ */

#define GET_FUNCTION(function, fmi_type, kc_type)                                      \
    fmi2Status function(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                        fmi_type value[]) {                                           \
        ENTER(function);                                                               \
        return kc_get_values(inst, #function, kc_type, vr, nvr, value);               \
    }
#define SET_FUNCTION(function, fmi_type, kc_type)                                      \
    fmi2Status function(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                        const fmi_type value[]) {                                     \
        ENTER(function);                                                               \
        return kc_set_values(inst, #function, kc_type, vr, nvr, value);               \
    }

GET_FUNCTION(fmi2GetReal, fmi2Real, KC_REAL)
GET_FUNCTION(fmi2GetInteger, fmi2Integer, KC_INTEGER)
GET_FUNCTION(fmi2GetBoolean, fmi2Boolean, KC_BOOLEAN)
GET_FUNCTION(fmi2GetString, fmi2String, KC_STRING)
SET_FUNCTION(fmi2SetReal, fmi2Real, KC_REAL)
SET_FUNCTION(fmi2SetInteger, fmi2Integer, KC_INTEGER)
SET_FUNCTION(fmi2SetBoolean, fmi2Boolean, KC_BOOLEAN)
SET_FUNCTION(fmi2SetString, fmi2String, KC_STRING)

/* ---- FMU state (kc_state.c) ------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(fmi2GetFMUstate);
    return kc_get_state(inst, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(fmi2SetFMUstate);
    return kc_set_state(inst, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(fmi2FreeFMUstate);
    (void)inst;
    if (FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(fmi2SerializedFMUstateSize);
    if (!FMUstate || !size) return kc_error(inst, "fmi2SerializedFMUstateSize", "null argument");
    *size = kc_state_size(inst);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    ENTER(fmi2SerializeFMUstate);
    return kc_serialize_state(inst, FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    ENTER(fmi2DeSerializeFMUstate);
    return kc_deserialize_state(inst, serializedState, size, FMUstate);
}

/* ---- derivatives: inputs ramp (kc_step.c), none are provided --------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    ENTER(fmi2GetDirectionalDerivative);
    (void)vUnknown;
    (void)nUnknown;
    (void)vKnown;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return kc_error(inst, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    ENTER(fmi2SetRealInputDerivatives);
    return kc_set_input_derivatives(inst, vr, nvr, order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    ENTER(fmi2GetRealOutputDerivatives);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return kc_error(inst, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

/* ---- stepping (kc_step.c) and its status: doStep is synchronous ------------------ */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ENTER(fmi2DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    return kc_do_step(inst, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTER(fmi2CancelStep);
    kc_log(inst, fmi2Discard, "logStatusWarning", "fmi2CancelStep: doStep is synchronous");
    return fmi2Discard;
}

/* No status kind is pending; the last successful time and "not terminated" are known. */
#define NO_STATUS_FUNCTION(function, value_type)                                      \
    fmi2Status function(fmi2Component c, const fmi2StatusKind s, value_type *value) { \
        ENTER(function);                                                              \
        (void)inst;                                                                   \
        (void)s;                                                                      \
        (void)value;                                                                  \
        return fmi2Discard;                                                           \
    }

NO_STATUS_FUNCTION(fmi2GetStatus, fmi2Status)
NO_STATUS_FUNCTION(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS_FUNCTION(fmi2GetStringStatus, fmi2String)

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ENTER(fmi2GetRealStatus);
    if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
    *value = kc_current_time(inst);
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ENTER(fmi2GetBooleanStatus);
    (void)inst;
    if (s != fmi2Terminated || !value) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}
