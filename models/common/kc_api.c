/*
 * kc_api.c -- the FMI 2.0 layer: the fmi2 entry points of every kitecosim FMU
 * 2.0.  Each checks its instance's state once, against the table below, and
 * hands the work to the version-neutral core (kc_glue.h): no other file
 * defines an fmi2 function.
 */
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"
#include "kc_glue.h"

/* The core's status values are those of fmi2Status. */
_Static_assert(KC_STATUS_OK == (int)fmi2OK && KC_STATUS_WARNING == (int)fmi2Warning &&
                   KC_STATUS_DISCARD == (int)fmi2Discard && KC_STATUS_ERROR == (int)fmi2Error,
               "KcStatus differs from fmi2Status");
_Static_assert(sizeof(fmi2ValueReference) == sizeof(KcValueReference) &&
                   sizeof(fmi2Integer) == sizeof(int) && sizeof(fmi2Boolean) == sizeof(int) &&
                   sizeof(fmi2Real) == sizeof(double),
               "FMI 2 types differ from the core's");

#define STATUS(call) ((fmi2Status)(call))

static const KcFlavour fmi2_flavour = {
    {"Real", "Integer", "Boolean", "String"}, "GUID", 0, 0};

static void emit(const KcHost *host, const char *instance_name, KcStatus status,
                 const char *category, const char *message) {
    fmi2CallbackLogger logger = (fmi2CallbackLogger)host->callback;
    logger(host->env, instance_name, (fmi2Status)status, category, "%s", message);
}

/* ---- which calls each state allows --------------------------------------- */

enum {
    ALLOWED_fmi2SetDebugLogging = KC_ALLOW_ANY,
    ALLOWED_fmi2SetupExperiment = KC_ALLOW_EXPERIMENT,
    ALLOWED_fmi2EnterInitializationMode = KC_ALLOW_EXPERIMENT,
    ALLOWED_fmi2ExitInitializationMode = KC_ALLOW_EXIT_INITIALIZATION,
    ALLOWED_fmi2Terminate = KC_ALLOW_STEP,
    ALLOWED_fmi2Reset = KC_ALLOW_ANY,
    ALLOWED_fmi2GetReal = KC_ALLOW_ANY,
    ALLOWED_fmi2GetInteger = KC_ALLOW_ANY,
    ALLOWED_fmi2GetBoolean = KC_ALLOW_ANY,
    ALLOWED_fmi2GetString = KC_ALLOW_ANY,
    ALLOWED_fmi2SetReal = KC_ALLOW_SET,
    ALLOWED_fmi2SetInteger = KC_ALLOW_SET,
    ALLOWED_fmi2SetBoolean = KC_ALLOW_SET,
    ALLOWED_fmi2SetString = KC_ALLOW_SET,
    ALLOWED_fmi2GetFMUstate = KC_ALLOW_ANY,
    ALLOWED_fmi2SetFMUstate = KC_ALLOW_ANY,
    ALLOWED_fmi2FreeFMUstate = KC_ALLOW_ANY,
    ALLOWED_fmi2SerializedFMUstateSize = KC_ALLOW_ANY,
    ALLOWED_fmi2SerializeFMUstate = KC_ALLOW_ANY,
    ALLOWED_fmi2DeSerializeFMUstate = KC_ALLOW_ANY,
    ALLOWED_fmi2GetDirectionalDerivative = KC_ALLOW_ANY,
    ALLOWED_fmi2SetRealInputDerivatives = ALLOW_INITIALIZATION | ALLOW_STEP_COMPLETE,
    ALLOWED_fmi2GetRealOutputDerivatives = KC_ALLOW_ANY,
    ALLOWED_fmi2DoStep = KC_ALLOW_STEP,
    ALLOWED_fmi2CancelStep = KC_ALLOW_ANY,
    ALLOWED_fmi2GetStatus = KC_ALLOW_ANY,
    ALLOWED_fmi2GetRealStatus = KC_ALLOW_ANY,
    ALLOWED_fmi2GetIntegerStatus = KC_ALLOW_ANY,
    ALLOWED_fmi2GetBooleanStatus = KC_ALLOW_ANY,
    ALLOWED_fmi2GetStringStatus = KC_ALLOW_ANY
};

/* The instance behind c, in a state that allows `function`; else fmi2Error. */
#define ENTER(function) KC_ENTER(c, function, fmi2Error)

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
    char refusal[256];
    KcInstantiation args;
    (void)visible;
    snprintf(refusal, sizeof refusal, "%s supports only fmi2CoSimulation, got fmuType = %d",
             kc_model_spec.identifier, (int)fmuType);
    args.function = "fmi2Instantiate";
    args.flavour = &fmi2_flavour;
    args.instance_name = instanceName;
    args.token = fmuGUID;
    args.resources = fmuResourceLocation;
    args.resources_is_uri = 1;
    args.refusal = fmuType == fmi2CoSimulation ? NULL : refusal;
    args.host.emit = emit;
    args.host.callback = functions ? (KcCallback)functions->logger : NULL;
    args.host.env = functions ? functions->componentEnvironment : NULL;
    args.logging_on = loggingOn ? 1 : 0;
    return kc_instantiate(&args);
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
    return STATUS(kc_setup_experiment(inst, "fmi2SetupExperiment", startTime, stopTimeDefined,
                                      stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER(fmi2EnterInitializationMode);
    return STATUS(kc_enter_initialization(inst));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER(fmi2ExitInitializationMode);
    return STATUS(kc_exit_initialization(inst, "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER(fmi2Terminate);
    inst->clock.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER(fmi2Reset);
    return STATUS(kc_reset(inst));
}

/* ---- get / set: one routine for the four types (kc_values.c) ------------------ */

#define GET_FUNCTION(function, fmi_type, kc_type)                                      \
    fmi2Status function(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                        fmi_type value[]) {                                           \
        ENTER(function);                                                               \
        return STATUS(kc_get_values(inst, #function, kc_type, vr, nvr, value));       \
    }
#define SET_FUNCTION(function, fmi_type, kc_type)                                      \
    fmi2Status function(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                        const fmi_type value[]) {                                     \
        ENTER(function);                                                               \
        return STATUS(kc_set_values(inst, #function, kc_type, vr, nvr, value));       \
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
    return STATUS(kc_get_state(inst, "fmi2GetFMUstate", FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(fmi2SetFMUstate);
    return STATUS(kc_set_state(inst, "fmi2SetFMUstate", FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(fmi2FreeFMUstate);
    (void)inst;
    kc_free_state(FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(fmi2SerializedFMUstateSize);
    return STATUS(kc_serialized_state_size(inst, "fmi2SerializedFMUstateSize", FMUstate, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    ENTER(fmi2SerializeFMUstate);
    return STATUS(kc_serialize_state(inst, "fmi2SerializeFMUstate", FMUstate,
                                     (unsigned char *)serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    ENTER(fmi2DeSerializeFMUstate);
    return STATUS(kc_deserialize_state(inst, "fmi2DeSerializeFMUstate",
                                       (const unsigned char *)serializedState, size, FMUstate));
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
    return STATUS(
        kc_error(inst, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false"));
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    ENTER(fmi2SetRealInputDerivatives);
    return STATUS(
        kc_set_input_derivatives(inst, "fmi2SetRealInputDerivatives", vr, nvr, order, value));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    ENTER(fmi2GetRealOutputDerivatives);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return STATUS(
        kc_error(inst, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0"));
}

/* ---- stepping (kc_step.c) and its status: doStep is synchronous ------------------ */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ENTER(fmi2DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    return STATUS(
        kc_do_step(inst, "fmi2DoStep", currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTER(fmi2CancelStep);
    kc_log(inst, KC_STATUS_DISCARD, "logStatusWarning", "fmi2CancelStep: doStep is synchronous");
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
