/* typed_fmu.c -- an FMI 2.0 co-simulation FMU with variables of every FMI 2 type.
 *
 * Test material of kitecosim (tests/support/typed_fmu.py builds and packs it; its VARIABLES
 * table is the one list of the variables: it writes typed_fmu_vars.h with the value
 * references VR_*, the start values START_*, the Level enumeration and the names).
 *
 * doStep(t, h) counts the step (counter) and keeps t (t_from), h (h_seen) and t + h
 * (t_seen, the FMU's time); before the first step t_from = t_seen = the start time, h_seen
 * = 0. The outputs are computed from the current inputs (direct feedthrough) when read:
 *   real_out = real_in * gain + t_seen                  gain2 = 2 * gain (calculated)
 *   int_out  = int_in + int_offset + counter
 *   bool_out = bool_in xor invert xor (counter is odd)
 *   enum_out = 1 + (enum_param - 1 + enum_in - 1 + counter) mod 3   Level: off 1, low 2, high 3
 *   str_out  = "<label>:<str_in>:<counter>"
 * Every value is exact but real_out's multiply and add (contraction is off), so results
 * are known by hand. Refused with fmi2Error and a log line: a value reference that is not
 * a variable of the called function's type; setting an output, gain2 or the constant
 * answer; setting a fixed parameter after fmi2ExitInitializationMode; an Enumeration value
 * that is not a Level item; a Boolean other than 0 or 1; a NULL String or one longer than
 * TEXT_MAX - 1 characters; an int_out outside fmi2Integer; a step that is not positive.
 * From the step counter reject_step (>= 0) on, doStep returns fmi2Discard and
 * fmi2Terminated stays false (a plain rejection).
 *
 * -DKC_INIT_MODE_ONLY: fmi2SetupExperiment forgets every value set before it (each
 *   parameter and input back to its start value), as some tool exports do.
 * -DKC_FIXED_STEP: a doStep whose step differs from the first step by more than 1e-12
 *   relative is refused (the FMU declares canHandleVariableCommunicationStepSize="false").
 *
 * The model (typed_*) is plain C on one struct of state; the FMI functions below it only
 * check calls and move values.
 */
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "typed_fmu_vars.h"

#define OUT_MAX (2 * TEXT_MAX + 32) /* "<label>:<str_in>:<counter>" and its terminator */
#define LOG_MAX 512
#define SAME_STEP 1e-12 /* relative: integer-nanosecond steps differ by ulps, halves by 0.5 */

/* ------------------------------------------------------------------ the model */

typedef enum { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEP, PHASE_TERMINATED } Phase;

typedef struct {
    double real_in, gain;
    int int_in, int_offset, reject_step;
    int bool_in, invert;
    int enum_in, enum_param;
    char str_in[TEXT_MAX], label[TEXT_MAX];
    int counter;                 /* doSteps done */
    double t_from, h_seen, t_seen; /* the last step's t and h, and t + h */
    double first_h;              /* the first step (0 before it) */
    char str_out[OUT_MAX];       /* str_out as last read */
    Phase phase;
} Typed;

/* Every parameter and input at its start value (the rest untouched). */
static void typed_defaults(Typed *s) {
    s->real_in = START_REAL_IN;
    s->gain = START_GAIN;
    s->int_in = START_INT_IN;
    s->int_offset = START_INT_OFFSET;
    s->reject_step = START_REJECT_STEP;
    s->bool_in = START_BOOL_IN;
    s->invert = START_INVERT;
    s->enum_in = START_ENUM_IN;
    s->enum_param = START_ENUM_PARAM;
    strcpy(s->str_in, START_STR_IN);
    strcpy(s->label, START_LABEL);
}

/* No step done yet, the time at ``start`` [s]. */
static void typed_begin(Typed *s, double start) {
    s->counter = 0;
    s->t_from = s->t_seen = start;
    s->h_seen = 0.0;
    s->first_h = 0.0;
}

static int typed_is_level(int value) {
    return value >= LEVEL_FIRST && value < LEVEL_FIRST + LEVEL_COUNT;
}

static double typed_real_out(const Typed *s) { return s->real_in * s->gain + s->t_seen; }
static double typed_gain2(const Typed *s) { return 2.0 * s->gain; }
static long long typed_int_out(const Typed *s) {
    return (long long)s->int_in + s->int_offset + s->counter;
}
static int typed_bool_out(const Typed *s) { return s->bool_in ^ s->invert ^ (s->counter & 1); }
static int typed_enum_out(const Typed *s) {
    int shift = (s->enum_param - LEVEL_FIRST) + (s->enum_in - LEVEL_FIRST) + s->counter % LEVEL_COUNT;
    return LEVEL_FIRST + shift % LEVEL_COUNT;
}
/* Writes str_out; its length, or -1 if it does not fit. */
static int typed_str_out(Typed *s) {
    int n = snprintf(s->str_out, sizeof s->str_out, "%s:%s:%d", s->label, s->str_in, s->counter);
    return n >= 0 && (size_t)n < sizeof s->str_out ? n : -1;
}
/* A step h [s] the fixed-step variant accepts: the first, or within SAME_STEP of it. */
static int typed_same_step(const Typed *s, double h) {
    return s->first_h == 0.0 || fabs(h - s->first_h) <= SAME_STEP * s->first_h;
}
/* One step over [t, t + h]. */
static void typed_step(Typed *s, double t, double h) {
    if (s->first_h == 0.0) s->first_h = h;
    s->counter += 1;
    s->t_from = t;
    s->h_seen = h;
    s->t_seen = t + h;
}

/* ------------------------------------------------------------------ FMI glue */

typedef struct {
    Typed s;
    fmi2CallbackFunctions cb;
    char *name;
} Instance;

#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static void say(Instance *inst, fmi2Status status, const char *format, ...) {
    char text[LOG_MAX];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    if (inst->cb.logger) inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, "log", "%s", text);
}

static fmi2Status refuse(Instance *inst, const char *function, fmi2ValueReference vr, const char *why) {
    const char *name = typed_name(vr);
    if (name) say(inst, fmi2Error, "%s: %s (value reference %u) %s", function, name, vr, why);
    else say(inst, fmi2Error, "%s: no variable has value reference %u", function, vr);
    return fmi2Error;
}

/* May a parameter (``parameter`` true) or an input be set now? Logs why not. */
static int may_set(Instance *inst, const char *function, fmi2ValueReference vr, int parameter) {
    if (inst->s.phase == PHASE_TERMINATED) {
        refuse(inst, function, vr, "cannot be set after fmi2Terminate");
        return 0;
    }
    if (parameter && inst->s.phase == PHASE_STEP) {
        refuse(inst, function, vr, "is a fixed parameter: it cannot be set after initialisation");
        return 0;
    }
    return 1;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String loc,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)loc; (void)vis; (void)log;
    if (!cb || !name) return NULL;
    Instance probe = {.cb = *cb, .name = (char *)name};
    if (type != fmi2CoSimulation) {
        say(&probe, fmi2Error, "fmi2Instantiate: only co-simulation is supported");
        return NULL;
    }
    if (!guid || strcmp(guid, TYPED_GUID) != 0) {
        say(&probe, fmi2Error, "fmi2Instantiate: GUID %s is not %s", guid ? guid : "NULL", TYPED_GUID);
        return NULL;
    }
    Instance *inst = calloc(1, sizeof(Instance));
    char *copy = malloc(strlen(name) + 1);
    if (!inst || !copy) {
        free(inst);
        free(copy);
        say(&probe, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    inst->cb = *cb;
    inst->name = strcpy(copy, name);
    typed_defaults(&inst->s);
    typed_begin(&inst->s, 0.0);
    inst->s.phase = PHASE_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    free(inst->name);
    free(inst);
}
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    Instance *inst = (Instance *)c;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    if (inst->s.phase != PHASE_INSTANTIATED) {
        say(inst, fmi2Error, "fmi2SetupExperiment: only after fmi2Instantiate or fmi2Reset");
        return fmi2Error;
    }
#ifdef KC_INIT_MODE_ONLY
    typed_defaults(&inst->s); /* the values set before now are forgotten */
#endif
    typed_begin(&inst->s, start);
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst->s.phase != PHASE_INSTANTIATED) {
        say(inst, fmi2Error, "fmi2EnterInitializationMode: called twice");
        return fmi2Error;
    }
    inst->s.phase = PHASE_INITIALIZATION;
    return fmi2OK;
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst->s.phase != PHASE_INITIALIZATION) {
        say(inst, fmi2Error, "fmi2ExitInitializationMode: not in initialisation mode");
        return fmi2Error;
    }
    inst->s.phase = PHASE_STEP;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) {
    ((Instance *)c)->s.phase = PHASE_TERMINATED;
    return fmi2OK;
}
fmi2Status fmi2Reset(fmi2Component c) {
    Typed *s = &((Instance *)c)->s;
    typed_defaults(s);
    typed_begin(s, 0.0);
    s->phase = PHASE_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *inst = (Instance *)c;
    const Typed *s = &inst->s;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_REAL_IN: v[i] = s->real_in; break;
        case VR_GAIN: v[i] = s->gain; break;
        case VR_GAIN2: v[i] = typed_gain2(s); break;
        case VR_REAL_OUT: v[i] = typed_real_out(s); break;
        case VR_T_SEEN: v[i] = s->t_seen; break;
        case VR_T_FROM: v[i] = s->t_from; break;
        case VR_H_SEEN: v[i] = s->h_seen; break;
        default: return refuse(inst, "fmi2GetReal", vr[i], "is not a Real");
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Instance *inst = (Instance *)c;
    Typed *s = &inst->s;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_REAL_IN:
            if (!may_set(inst, "fmi2SetReal", vr[i], 0)) return fmi2Error;
            s->real_in = v[i];
            break;
        case VR_GAIN:
            if (!may_set(inst, "fmi2SetReal", vr[i], 1)) return fmi2Error;
            s->gain = v[i];
            break;
        default: return refuse(inst, "fmi2SetReal", vr[i], "cannot be set (not a Real input or parameter)");
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Instance *inst = (Instance *)c;
    const Typed *s = &inst->s;
    for (size_t i = 0; i < n; i++) {
        long long out;
        switch (vr[i]) {
        case VR_INT_IN: v[i] = s->int_in; break;
        case VR_INT_OFFSET: v[i] = s->int_offset; break;
        case VR_INT_OUT:
            out = typed_int_out(s);
            if (out < INT_MIN || out > INT_MAX) {
                say(inst, fmi2Error, "fmi2GetInteger: int_out = %lld is outside fmi2Integer", out);
                return fmi2Error;
            }
            v[i] = (fmi2Integer)out;
            break;
        case VR_COUNTER: v[i] = s->counter; break;
        case VR_REJECT_STEP: v[i] = s->reject_step; break;
        case VR_ANSWER: v[i] = START_ANSWER; break;
        case VR_ENUM_IN: v[i] = s->enum_in; break;
        case VR_ENUM_PARAM: v[i] = s->enum_param; break;
        case VR_ENUM_OUT: v[i] = typed_enum_out(s); break;
        default: return refuse(inst, "fmi2GetInteger", vr[i], "is not an Integer or Enumeration");
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Instance *inst = (Instance *)c;
    Typed *s = &inst->s;
    for (size_t i = 0; i < n; i++) {
        int *slot;
        int parameter = 1, level = 0;
        switch (vr[i]) {
        case VR_INT_IN: slot = &s->int_in; parameter = 0; break;
        case VR_INT_OFFSET: slot = &s->int_offset; break;
        case VR_REJECT_STEP: slot = &s->reject_step; break;
        case VR_ENUM_IN: slot = &s->enum_in; parameter = 0; level = 1; break;
        case VR_ENUM_PARAM: slot = &s->enum_param; level = 1; break;
        default:
            return refuse(inst, "fmi2SetInteger", vr[i],
                          "cannot be set (not an Integer or Enumeration input or parameter)");
        }
        if (!may_set(inst, "fmi2SetInteger", vr[i], parameter)) return fmi2Error;
        if (level && !typed_is_level(v[i])) {
            say(inst, fmi2Error, "fmi2SetInteger: %s = %d is not an item of Level (%d to %d)",
                typed_name(vr[i]), v[i], LEVEL_FIRST, LEVEL_FIRST + LEVEL_COUNT - 1);
            return fmi2Error;
        }
        *slot = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Instance *inst = (Instance *)c;
    const Typed *s = &inst->s;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_BOOL_IN: v[i] = s->bool_in; break;
        case VR_INVERT: v[i] = s->invert; break;
        case VR_BOOL_OUT: v[i] = typed_bool_out(s); break;
        default: return refuse(inst, "fmi2GetBoolean", vr[i], "is not a Boolean");
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Instance *inst = (Instance *)c;
    Typed *s = &inst->s;
    for (size_t i = 0; i < n; i++) {
        int *slot;
        int parameter = 1;
        switch (vr[i]) {
        case VR_BOOL_IN: slot = &s->bool_in; parameter = 0; break;
        case VR_INVERT: slot = &s->invert; break;
        default: return refuse(inst, "fmi2SetBoolean", vr[i], "cannot be set (not a Boolean input or parameter)");
        }
        if (!may_set(inst, "fmi2SetBoolean", vr[i], parameter)) return fmi2Error;
        if (v[i] != fmi2True && v[i] != fmi2False) {
            say(inst, fmi2Error, "fmi2SetBoolean: %s = %d is neither fmi2True nor fmi2False",
                typed_name(vr[i]), v[i]);
            return fmi2Error;
        }
        *slot = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Instance *inst = (Instance *)c;
    Typed *s = &inst->s;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_STR_IN: v[i] = s->str_in; break;
        case VR_LABEL: v[i] = s->label; break;
        case VR_STR_OUT:
            if (typed_str_out(s) < 0) {
                say(inst, fmi2Error, "fmi2GetString: str_out does not fit %d characters", OUT_MAX - 1);
                return fmi2Error;
            }
            v[i] = s->str_out;
            break;
        default: return refuse(inst, "fmi2GetString", vr[i], "is not a String");
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Instance *inst = (Instance *)c;
    Typed *s = &inst->s;
    for (size_t i = 0; i < n; i++) {
        char *slot;
        int parameter = 1;
        switch (vr[i]) {
        case VR_STR_IN: slot = s->str_in; parameter = 0; break;
        case VR_LABEL: slot = s->label; break;
        default: return refuse(inst, "fmi2SetString", vr[i], "cannot be set (not a String input or parameter)");
        }
        if (!may_set(inst, "fmi2SetString", vr[i], parameter)) return fmi2Error;
        if (!v[i] || strlen(v[i]) >= TEXT_MAX) {
            say(inst, fmi2Error, "fmi2SetString: %s must be a text of at most %d characters",
                typed_name(vr[i]), TEXT_MAX - 1);
            return fmi2Error;
        }
        strcpy(slot, v[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *inst = (Instance *)c;
    Typed *s = &inst->s;
    (void)no_prior;
    if (s->phase != PHASE_STEP) {
        say(inst, fmi2Error, "fmi2DoStep: not after fmi2ExitInitializationMode");
        return fmi2Error;
    }
    if (!(h > 0.0)) {
        say(inst, fmi2Error, "fmi2DoStep: step %.17g s at t = %.17g s is not positive", h, t);
        return fmi2Error;
    }
#ifdef KC_FIXED_STEP
    if (!typed_same_step(s, h)) {
        say(inst, fmi2Error,
            "fmi2DoStep: step %.17g s at t = %.17g s differs from the first step %.17g s "
            "(canHandleVariableCommunicationStepSize=false)", h, t, s->first_h);
        return fmi2Error;
    }
#else
    (void)typed_same_step;
#endif
    if (s->reject_step >= 0 && s->counter >= s->reject_step) {
        say(inst, fmi2Discard, "step refused: reject_step %d reached at t = %.17g s", s->reject_step, t);
        return fmi2Discard;
    }
    typed_step(s, t, h);
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) {
    say((Instance *)c, fmi2Error, "fmi2CancelStep: steps are never asynchronous");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Instance *)c)->s.t_seen;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c;
    if (k != fmi2Terminated) return fmi2Discard;
    *v = fmi2False; /* this FMU never asks to end the simulation */
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *inst = (Instance *)c;
    if (!*state) *state = malloc(sizeof(Typed));
    if (!*state) {
        say(inst, fmi2Error, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(*state, &inst->s, sizeof(Typed));
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *inst = (Instance *)c;
    if (!state) {
        say(inst, fmi2Error, "fmi2SetFMUstate: NULL state");
        return fmi2Error;
    }
    memcpy(&inst->s, state, sizeof(Typed));
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

static fmi2Status unsupported(fmi2Component c, const char *function) {
    say((Instance *)c, fmi2Error, "%s: not supported by this FMU", function);
    return fmi2Error;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)b; (void)n; (void)s;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)o; (void)v;
    return n ? unsupported(c, "fmi2SetRealInputDerivatives (canInterpolateInputs=false)") : fmi2OK;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)o; (void)v;
    return n ? unsupported(c, "fmi2GetRealOutputDerivatives") : fmi2OK;
}
