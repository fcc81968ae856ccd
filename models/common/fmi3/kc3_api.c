/*
 * kc3_api.c -- the FMI 3.0 layer: the fmi3 entry points of every kitecosim FMU
 * 3.0 (co-simulation, without event mode).  Each checks its instance's state
 * once, against the table below, and hands the work to the same
 * version-neutral core as the FMI 2.0 layer (kc_api.c, kc_glue.h): the two
 * layers differ only in the calling conventions of the standards.
 *
 * FMI 3 specifics:
 *   - fmi3InstantiateCoSimulation refuses eventModeUsed (hasEventMode="false");
 *     earlyReturnAllowed and the intermediate-update arguments are ignored:
 *     a doStep never returns early and provides no intermediate update.
 *   - fmi3EnterInitializationMode carries the experiment (fmi2SetupExperiment).
 *   - the independent variable time is a Float64 with value reference
 *     n_variables (KcFlavour.time_variable): fmi3GetFloat64 returns the time.
 *   - every get/set takes nValues, which must equal nValueReferences (every
 *     variable is a scalar); Real, Integer, Boolean, String are Float64, Int32,
 *     Boolean, String; the types no variable has answer fmi3Error naming the
 *     value reference's type.
 *   - every other function of fmi3Functions.h is exported (a master such as
 *     fmpy resolves them at load) and answers fmi3Error with a line naming it.
 */
#include <stdbool.h>
#include <stdio.h>

#include "fmi3Functions.h"
#include "kc_glue.h"

/* The core's status values are those of fmi3Status, its types those of FMI 3. */
_Static_assert(KC_STATUS_OK == (int)fmi3OK && KC_STATUS_WARNING == (int)fmi3Warning &&
                   KC_STATUS_DISCARD == (int)fmi3Discard && KC_STATUS_ERROR == (int)fmi3Error,
               "KcStatus differs from fmi3Status");
_Static_assert(sizeof(fmi3ValueReference) == sizeof(KcValueReference) &&
                   sizeof(fmi3Int32) == sizeof(int) && sizeof(fmi3Boolean) == sizeof(bool) &&
                   sizeof(fmi3Float64) == sizeof(double) && sizeof(fmi3Byte) == 1,
               "FMI 3 types differ from the core's");

#define STATUS(call) ((fmi3Status)(call))

static const KcFlavour fmi3_flavour = {
    {"Float64", "Int32", "Boolean", "String"}, "instantiationToken", 1, 1};

/* fmi3LogMessageCallback takes the message as it is (no printf formatting). */
static void emit(const KcHost *host, const char *instance_name, KcStatus status,
                 const char *category, const char *message) {
    fmi3LogMessageCallback log_message = (fmi3LogMessageCallback)host->callback;
    (void)instance_name;
    log_message(host->env, (fmi3Status)status, category, message);
}

static KcHost host_of(fmi3InstanceEnvironment env, fmi3LogMessageCallback log_message) {
    KcHost host;
    host.emit = emit;
    host.callback = (KcCallback)log_message;
    host.env = env;
    return host;
}

/* ---- which calls each state allows --------------------------------------- */

enum {
    ALLOWED_fmi3SetDebugLogging = KC_ALLOW_ANY,
    ALLOWED_fmi3EnterInitializationMode = KC_ALLOW_EXPERIMENT,
    ALLOWED_fmi3ExitInitializationMode = KC_ALLOW_EXIT_INITIALIZATION,
    ALLOWED_fmi3Terminate = KC_ALLOW_STEP,
    ALLOWED_fmi3Reset = KC_ALLOW_ANY,
    ALLOWED_fmi3GetFloat64 = KC_ALLOW_ANY,
    ALLOWED_fmi3GetInt32 = KC_ALLOW_ANY,
    ALLOWED_fmi3GetBoolean = KC_ALLOW_ANY,
    ALLOWED_fmi3GetString = KC_ALLOW_ANY,
    ALLOWED_fmi3SetFloat64 = KC_ALLOW_SET,
    ALLOWED_fmi3SetInt32 = KC_ALLOW_SET,
    ALLOWED_fmi3SetBoolean = KC_ALLOW_SET,
    ALLOWED_fmi3SetString = KC_ALLOW_SET,
    ALLOWED_fmi3GetFMUState = KC_ALLOW_ANY,
    ALLOWED_fmi3SetFMUState = KC_ALLOW_ANY,
    ALLOWED_fmi3FreeFMUState = KC_ALLOW_ANY,
    ALLOWED_fmi3SerializedFMUStateSize = KC_ALLOW_ANY,
    ALLOWED_fmi3SerializeFMUState = KC_ALLOW_ANY,
    ALLOWED_fmi3DeserializeFMUState = KC_ALLOW_ANY,
    ALLOWED_fmi3DoStep = KC_ALLOW_STEP
};

/* The instance behind `instance`, in a state that allows `function`; else fmi3Error. */
#define ENTER(function) KC_ENTER(instance, function, fmi3Error)

/* ---- inquiry, logging, life cycle ------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    ENTER(fmi3SetDebugLogging);
    (void)nCategories;
    (void)categories;
    inst->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    char refusal[256];
    KcInstantiation args;
    (void)visible;
    /* a doStep never returns early and provides no intermediate update
     * (providesIntermediateUpdate="false"): these may be anything */
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    snprintf(refusal, sizeof refusal,
             "eventModeUsed = true, but %s has no event mode (hasEventMode=\"false\")",
             kc_model_spec.identifier);
    args.function = "fmi3InstantiateCoSimulation";
    args.flavour = &fmi3_flavour;
    args.instance_name = instanceName;
    args.token = instantiationToken;
    args.resources = resourcePath;
    args.resources_is_uri = 0;
    args.refusal = eventModeUsed ? refusal : NULL;
    args.host = host_of(instanceEnvironment, logMessage);
    args.logging_on = loggingOn ? 1 : 0;
    return kc_instantiate(&args);
}

/* The interfaces this FMU does not implement: NULL with a line naming them. */
static fmi3Instance no_instance(const char *function, const char *interface,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback log_message) {
    const KcHost host = host_of(env, log_message);
    kc_host_log(&host, NULL, KC_STATUS_ERROR, "logStatusError",
                "%s: %s is a co-simulation FMU without %s", function, kc_model_spec.identifier,
                interface);
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    return no_instance("fmi3InstantiateModelExchange", "ModelExchange", instanceEnvironment,
                       logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return no_instance("fmi3InstantiateScheduledExecution", "ScheduledExecution",
                       instanceEnvironment, logMessage);
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (instance) kc_free_instance((Instance *)instance); /* any state */
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    KcStatus status;
    ENTER(fmi3EnterInitializationMode);
    (void)toleranceDefined; /* fixed-step solvers: no tolerance */
    (void)tolerance;
    status = kc_setup_experiment(inst, "fmi3EnterInitializationMode", startTime,
                                 stopTimeDefined ? 1 : 0, stopTime);
    if (status != KC_STATUS_OK) return STATUS(status);
    return STATUS(kc_enter_initialization(inst));
}

/* Without event mode, initialisation ends in step mode. */
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ENTER(fmi3ExitInitializationMode);
    return STATUS(kc_exit_initialization(inst, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (!inst) return fmi3Error;
    return STATUS(kc_error(inst, "fmi3EnterStepMode",
                           "%s has no event mode (hasEventMode=\"false\"): "
                           "fmi3ExitInitializationMode enters step mode (state %s)",
                           inst->spec->identifier, kc_mode_name(inst->clock.mode)));
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ENTER(fmi3Terminate);
    inst->clock.mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    ENTER(fmi3Reset);
    return STATUS(kc_reset(inst));
}

/* ---- get / set: one routine for the four types (kc_values.c) ------------------ */

/* Every variable is a scalar: one value per value reference. */
#define CHECK_N_VALUES(function)                                                           \
    if (nValues != nValueReferences)                                                       \
    return STATUS(kc_error(inst, #function,                                                \
                           "nValues = %zu differs from nValueReferences = %zu (every "     \
                           "variable is a scalar)",                                        \
                           nValues, nValueReferences))

#define GET_FUNCTION(function, fmi_type, kc_type)                                          \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                        size_t nValueReferences, fmi_type values[], size_t nValues) {      \
        ENTER(function);                                                                   \
        CHECK_N_VALUES(function);                                                          \
        return STATUS(                                                                     \
            kc_get_values(inst, #function, kc_type, valueReferences, nValueReferences, values)); \
    }
#define SET_FUNCTION(function, fmi_type, kc_type)                                          \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                        size_t nValueReferences, const fmi_type values[], size_t nValues) { \
        ENTER(function);                                                                   \
        CHECK_N_VALUES(function);                                                          \
        return STATUS(                                                                     \
            kc_set_values(inst, #function, kc_type, valueReferences, nValueReferences, values)); \
    }

GET_FUNCTION(fmi3GetFloat64, fmi3Float64, KC_REAL)
GET_FUNCTION(fmi3GetInt32, fmi3Int32, KC_INTEGER)
GET_FUNCTION(fmi3GetBoolean, fmi3Boolean, KC_BOOLEAN)
GET_FUNCTION(fmi3GetString, fmi3String, KC_STRING)
SET_FUNCTION(fmi3SetFloat64, fmi3Float64, KC_REAL)
SET_FUNCTION(fmi3SetInt32, fmi3Int32, KC_INTEGER)
SET_FUNCTION(fmi3SetBoolean, fmi3Boolean, KC_BOOLEAN)
SET_FUNCTION(fmi3SetString, fmi3String, KC_STRING)

/* The types no variable of a kitecosim unit has: fmi3OK for no value
 * references, else fmi3Error naming the first one and its type. */
static fmi3Status wrong_type(fmi3Instance instance, const char *function, const char *type_name,
                             const fmi3ValueReference valueReferences[],
                             size_t nValueReferences) {
    Instance *inst = (Instance *)instance;
    if (!inst) return fmi3Error;
    return STATUS(kc_refuse_type(inst, function, type_name, valueReferences, nValueReferences));
}

#define ABSENT_TYPE(type)                                                                   \
    fmi3Status fmi3Get##type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, fmi3##type values[], size_t nValues) {    \
        (void)values;                                                                       \
        (void)nValues;                                                                      \
        return wrong_type(instance, "fmi3Get" #type, #type, valueReferences, nValueReferences); \
    }                                                                                       \
    fmi3Status fmi3Set##type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const fmi3##type values[],                \
                             size_t nValues) {                                              \
        (void)values;                                                                       \
        (void)nValues;                                                                      \
        return wrong_type(instance, "fmi3Set" #type, #type, valueReferences, nValueReferences); \
    }

ABSENT_TYPE(Float32)
ABSENT_TYPE(Int8)
ABSENT_TYPE(UInt8)
ABSENT_TYPE(Int16)
ABSENT_TYPE(UInt16)
ABSENT_TYPE(UInt32)
ABSENT_TYPE(Int64)
ABSENT_TYPE(UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetBinary", "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetBinary", "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    (void)values;
    return wrong_type(instance, "fmi3GetClock", "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    (void)values;
    return wrong_type(instance, "fmi3SetClock", "Clock", valueReferences, nValueReferences);
}

/* ---- FMU state (kc_state.c) ------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER(fmi3GetFMUState);
    return STATUS(kc_get_state(inst, "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    ENTER(fmi3SetFMUState);
    return STATUS(kc_set_state(inst, "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER(fmi3FreeFMUState);
    (void)inst;
    kc_free_state(FMUState);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    ENTER(fmi3SerializedFMUStateSize);
    return STATUS(kc_serialized_state_size(inst, "fmi3SerializedFMUStateSize", FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    ENTER(fmi3SerializeFMUState);
    return STATUS(
        kc_serialize_state(inst, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    ENTER(fmi3DeserializeFMUState);
    return STATUS(
        kc_deserialize_state(inst, "fmi3DeserializeFMUState", serializedState, size, FMUState));
}

/* ---- stepping (kc_step.c): synchronous, no events, never early ---------------- */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    KcStatus status;
    ENTER(fmi3DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return STATUS(kc_error(inst, "fmi3DoStep", "null out-argument"));
    status = kc_do_step(inst, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False; /* no unit asks to end a simulation */
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = kc_current_time(inst); /* the step's end, or its start if refused */
    return STATUS(status);
}

/* ---- what a co-simulation FMU 3.0 without events and derivatives lacks ---------- */

/* fmi3Error with "<function>: not supported (<reason>)"; the stubs below
 * ignore their further arguments by design. */
static fmi3Status unsupported(fmi3Instance instance, const char *function, const char *reason) {
    Instance *inst = (Instance *)instance;
    if (!inst) return fmi3Error;
    return STATUS(kc_error(inst, function, "not supported by %s (%s)", inst->spec->identifier,
                           reason));
}

#define NO_EVENTS "hasEventMode=\"false\""
#define NO_CLOCKS "it has no clocks"
#define NO_MODEL_EXCHANGE "a co-simulation FMU without ModelExchange"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterEventMode", NO_EVENTS);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies",
                       "providesPerElementDependencies=\"false\"");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    return unsupported(instance, "fmi3GetVariableDependencies",
                       "providesPerElementDependencies=\"false\"");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    return unsupported(instance, "fmi3GetDirectionalDerivative",
                       "providesDirectionalDerivatives=\"false\"");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    return unsupported(instance, "fmi3GetAdjointDerivative",
                       "providesAdjointDerivatives=\"false\"");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode", "it has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode", "it has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    return unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    return unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    return unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    return unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    return unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates",
                       "providesEvaluateDiscreteStates=\"false\"");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    return unsupported(instance, "fmi3UpdateDiscreteStates", NO_EVENTS);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterContinuousTimeMode", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    return unsupported(instance, "fmi3CompletedIntegratorStep", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    return unsupported(instance, "fmi3SetTime", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    return unsupported(instance, "fmi3SetContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    return unsupported(instance, "fmi3GetContinuousStateDerivatives", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    return unsupported(instance, "fmi3GetEventIndicators", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    return unsupported(instance, "fmi3GetContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    return unsupported(instance, "fmi3GetNumberOfEventIndicators", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    return unsupported(instance, "fmi3GetNumberOfContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    return unsupported(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder=\"0\"");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    return unsupported(instance, "fmi3ActivateModelPartition",
                       "a co-simulation FMU without ScheduledExecution");
}

#pragma GCC diagnostic pop
