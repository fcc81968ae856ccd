/* request_fmu.c -- a tiny FMI 2.0 co-simulation FMU that makes requests of its master.
 *
 * Test material of kitecosim (tests/support/request_fmu.py builds and packs it).
 * Variables (value references):
 *   0 counter       output    Real  steps taken (a staircase, like the Reference FMU Stair)
 *   1 x             output    Real  the FMU's time [s]
 *   2 terminate_at  parameter Real  the first communication point [s] from which doStep is
 *                                   refused with fmi2Discard and fmi2Terminated = fmi2True
 *   3 nan_at        parameter Real  from this time [s] on, counter reads NaN (with fmi2OK)
 *   4 inf_out       parameter Real  non-zero: the bad output is +Inf instead of NaN
 *   5 reject_at     parameter Real  from this point [s] on, doStep is refused with fmi2Discard
 *                                   and fmi2Terminated stays false (a plain rejection)
 *   6 fatal_at      parameter Real  from this point [s] on, doStep answers fmi2Fatal; any
 *                                   later call, fmi2FreeInstance included, aborts the process
 *                                   (FMI allows none: a master that makes one crashes)
 * A time parameter's default 1e300 means never.  With -DKC_NO_STATUS_INQUIRY,
 * fmi2GetBooleanStatus answers fmi2Error with a log line (as pythonfmu 0.7 does).  fmi2GetFMUstate / fmi2SetFMUstate work (one
 * copy of the data); the packer can declare canGetAndSetFMUstate="false" anyway, and with
 * -DKC_NO_STATE they refuse with fmi2Error, as an FMU without the capability may.
 * Decisions compare against the step counter so that no rounding decides them.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    double counter, x, terminate_at, nan_at, inf_out, reject_at, fatal_at;
    int terminated, fatal;
} Data;

typedef struct {
    Data d;
    fmi2CallbackFunctions cb;
    fmi2String name;
} Instance;

#define NVARS 7
/* after fmi2Fatal no call is allowed: make one visible */
#define NO_CALL_AFTER_FATAL(c) \
    if (((Instance *)(c))->d.fatal) abort()
static double *slot(Data *d, fmi2ValueReference vr) {
    switch (vr) {
    case 0: return &d->counter;
    case 1: return &d->x;
    case 2: return &d->terminate_at;
    case 3: return &d->nan_at;
    case 4: return &d->inf_out;
    case 5: return &d->reject_at;
    case 6: return &d->fatal_at;
    default: return NULL;
    }
}

static void say(Instance *inst, fmi2Status status, const char *text) {
    if (inst->cb.logger) inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, "log", text);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String loc,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)guid; (void)loc; (void)vis; (void)log;
    if (type != fmi2CoSimulation) return NULL;
    Instance *inst = calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->cb = *cb;
    inst->name = name;
    inst->d.terminate_at = 1e300;
    inst->d.nan_at = 1e300;
    inst->d.reject_at = 1e300;
    inst->d.fatal_at = 1e300;
    return inst;
}
void fmi2FreeInstance(fmi2Component c) {
    NO_CALL_AFTER_FATAL(c);
    free(c);
}
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Instance *)c)->d.x = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) {
    NO_CALL_AFTER_FATAL(c);
    return fmi2OK;
}
fmi2Status fmi2Reset(fmi2Component c) {
    Data *d = &((Instance *)c)->d;
    NO_CALL_AFTER_FATAL(c);
    memset(d, 0, sizeof *d);
    d->terminate_at = 1e300;
    d->nan_at = 1e300;
    d->reject_at = 1e300;
    d->fatal_at = 1e300;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Data *d = &((Instance *)c)->d;
    NO_CALL_AFTER_FATAL(c);
    for (size_t i = 0; i < n; i++) {
        double *p = slot(d, vr[i]);
        if (!p) return fmi2Error;
        v[i] = *p;
        if (vr[i] == 0 && d->x >= d->nan_at) v[i] = d->inf_out != 0.0 ? HUGE_VAL : NAN;
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Data *d = &((Instance *)c)->d;
    NO_CALL_AFTER_FATAL(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < 2 || vr[i] >= NVARS) return fmi2Error;
        *slot(d, vr[i]) = v[i];
    }
    return fmi2OK;
}
#define NO_VALUES(kind, T)                                                                        \
    fmi2Status fmi2Get##kind(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) {  \
        (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;                                \
    }                                                                                             \
    fmi2Status fmi2Set##kind(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) { \
        (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;                                \
    }
NO_VALUES(Integer, fmi2Integer)
NO_VALUES(Boolean, fmi2Boolean)
NO_VALUES(String, fmi2String)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *inst = (Instance *)c;
    Data *d = &inst->d;
    (void)no_prior;
    NO_CALL_AFTER_FATAL(c);
    if (t >= d->fatal_at) {
        d->fatal = 1;
        say(inst, fmi2Fatal, "the model is lost: fatal_at reached");
        return fmi2Fatal;
    }
    if (d->terminated || t >= d->terminate_at) {
        d->terminated = 1;
        say(inst, fmi2Discard, "the model ends here: terminate_at reached");
        return fmi2Discard;
    }
    if (t >= d->reject_at) {
        say(inst, fmi2Discard, "step refused: reject_at reached");
        return fmi2Discard;
    }
    d->counter += 1.0;
    d->x = t + h;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; *v = fmi2OK; return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Instance *)c)->d.x;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
#ifdef KC_NO_STATUS_INQUIRY
    say((Instance *)c, fmi2Error, "FMI function not supported: fmi2GetBooleanStatus");
    (void)s; (void)v;
    return fmi2Error;
#endif
    if (s != fmi2Terminated) return fmi2Discard;
    *v = ((Instance *)c)->d.terminated ? fmi2True : fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    NO_CALL_AFTER_FATAL(c);
#ifdef KC_NO_STATE
    say((Instance *)c, fmi2Error, "fmi2GetFMUstate: not supported (canGetAndSetFMUstate=false)");
    (void)state;
    return fmi2Error;
#else
    if (!*state) *state = malloc(sizeof(Data));
    if (!*state) return fmi2Error;
    memcpy(*state, &((Instance *)c)->d, sizeof(Data));
    return fmi2OK;
#endif
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    NO_CALL_AFTER_FATAL(c);
#ifdef KC_NO_STATE
    (void)c; (void)state;
    return fmi2Error;
#else
    memcpy(&((Instance *)c)->d, state, sizeof(Data));
    return fmi2OK;
#endif
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    NO_CALL_AFTER_FATAL(c);
    free(*state);
    *state = NULL;
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)o; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)o; (void)v; return n ? fmi2Error : fmi2OK;
}
