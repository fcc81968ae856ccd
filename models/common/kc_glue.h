/*
 * kc_glue.h -- what the files of kitecosim's FMI 2.0 co-simulation glue share
 * (never seen by a model, which sees kc_model.h only):
 *
 *   kc_api.c       the fmi2 entry points, each with ONE state check against
 *                  the table of which call each state allows
 *   kc_instance.c  instantiate, free, reset, initialisation, resources
 *   kc_values.c    get/set by value reference (one routine for the four
 *                  types), lazy outputs, their finiteness check
 *   kc_step.c      doStep: the integer clock, RK4 sub-steps, sample updates,
 *                  input ramps (canInterpolateInputs)
 *   kc_state.c     FMU state save/restore and (de)serialisation
 *   kc_log.c       messages to the master's logger, the error mode
 *
 * Time is an integer nanosecond counter (`tick`); the communication point a
 * master passes must match it within KC_TIME_TOLERANCE, after which the
 * counter is re-aligned to the master's value so that no drift accumulates.
 * A doStep works on a scratch copy of the model data and commits only when
 * every sub-step succeeded, so an fmi2Error leaves the last good state, from
 * which fmi2SetFMUstate or fmi2Reset can resume.  A state saved in the error
 * mode resumes in the mode the error interrupted.  Serialised states carry a
 * checksum: corrupted bytes are rejected, never restored.  A Real output that
 * comes out NaN or infinite (an overflow with extreme values) is an fmi2Error
 * naming it, never a value handed out.  A model may also refuse its outputs
 * for inputs outside its domain (KC_DISCARD, kc_model.h): fmi2Discard.
 *
 * Every function declared here has hidden visibility (CMake's preset): only
 * the fmi2 entry points leave the shared library.
 */
#ifndef KC_GLUE_H
#define KC_GLUE_H

#include <stddef.h>
#include <stdint.h>

#include "fmi2Functions.h"
#include "kc_model.h"

#define KC_TICKS_PER_SECOND 1000000000LL /* 1 ns resolution */
#define KC_MAX_SUBSTEPS 1000000LL        /* bound on the work of one doStep */
#define KC_MAX_TIME 9.0e9                /* [s] keeps ticks inside int64 */
#define KC_TIME_TOLERANCE 1.0e-9         /* [s] plus 1e-12 relative */

#if defined(__GNUC__)
#define KC_PRINTF(fmt, first) __attribute__((format(printf, fmt, first)))
#else
#define KC_PRINTF(fmt, first)
#endif

typedef enum {
    MODE_INSTANTIATED,
    MODE_INITIALIZATION,
    MODE_STEP_COMPLETE,
    MODE_TERMINATED,
    MODE_ERROR
} Mode;

/* Sets of modes, for the table of allowed calls (kc_api.c). */
enum {
    ALLOW_INSTANTIATED = 1 << MODE_INSTANTIATED,
    ALLOW_INITIALIZATION = 1 << MODE_INITIALIZATION,
    ALLOW_STEP_COMPLETE = 1 << MODE_STEP_COMPLETE,
    ALLOW_TERMINATED = 1 << MODE_TERMINATED,
    ALLOW_ERROR = 1 << MODE_ERROR,
    ALLOW_ANY = ALLOW_INSTANTIATED | ALLOW_INITIALIZATION | ALLOW_STEP_COMPLETE |
                ALLOW_TERMINATED | ALLOW_ERROR
};

/* Everything of an instance that an FMU state must capture, beside the model
 * data: plain values only. */
typedef struct {
    int mode;
    int outputs_stale;
    int64_t tick;
    double start_time;
    double stop_time;
    int stop_time_defined;
    int good_mode; /* the mode an error interrupted (valid while mode is MODE_ERROR) */
} Clock;

typedef struct {
    const KcModelSpec *spec;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    char resource_dir[KC_STRING_MAX];
    Clock clock;
    void *resources;
    unsigned char *data;
    unsigned char *scratch;
    double *rk_work; /* 6 * n_continuous doubles */
    /* first-order input derivatives set for the next doStep (canInterpolateInputs):
     * during the step a Real input is base + slope * (t - t_k) */
    double *input_slope; /* per value reference */
    double *input_base;  /* per value reference */
    int has_slopes;
    /* the resources were prepared from the data as they are (no value set since):
     * outputs read in initialisation mode need not prepare them again */
    int resources_current;
    KcError err;
} Instance;

/* ---- kc_log.c ---- */
const char *kc_mode_name(int mode);
/* Errors and warnings always reach the logger; fmi2OK messages only with logging on. */
void kc_log(const Instance *inst, fmi2Status status, const char *category, const char *fmt, ...)
    KC_PRINTF(4, 5);
/* Logs "function: message", enters the error mode, returns fmi2Error. */
fmi2Status kc_error(Instance *inst, const char *function, const char *fmt, ...) KC_PRINTF(3, 4);
/* 1 when the instance's mode is in `allowed`; else an error naming function and mode. */
int kc_mode_allows(Instance *inst, const char *function, int allowed);

/* ---- kc_instance.c ---- */
fmi2Component kc_instantiate(fmi2String instance_name, fmi2Type fmu_type, fmi2String guid,
                             fmi2String resource_location,
                             const fmi2CallbackFunctions *functions, fmi2Boolean logging_on);
void kc_free_instance(Instance *inst);
fmi2Status kc_setup_experiment(Instance *inst, double start_time, int stop_time_defined,
                               double stop_time);
fmi2Status kc_exit_initialization(Instance *inst);
fmi2Status kc_reset(Instance *inst);
/* (Re)creates the resources from the parameters; 0 (error logged) on failure. */
int kc_prepare_resources(Instance *inst, const char *function);
double kc_current_time(const Instance *inst);
double *kc_data_double(unsigned char *data, size_t offset);

/* ---- kc_values.c ---- */
const KcVariable *kc_find_variable(const Instance *inst, fmi2ValueReference vr);
/* The variable of vr if it exists and has `type`; else NULL (error logged). */
const KcVariable *kc_lookup(Instance *inst, fmi2ValueReference vr, KcType type,
                            const char *function);
/* Computes stale outputs (when the mode has any): fmi2OK, fmi2Discard (the model's
 * KC_DISCARD, its message logged; outputs stay stale) or fmi2Error (logged). */
fmi2Status kc_update_outputs(Instance *inst, const char *function);
/* `values` is an array of fmi2Real, fmi2Integer, fmi2Boolean or fmi2String for `type`. */
fmi2Status kc_get_values(Instance *inst, const char *function, KcType type,
                         const fmi2ValueReference vr[], size_t nvr, void *values);
fmi2Status kc_set_values(Instance *inst, const char *function, KcType type,
                         const fmi2ValueReference vr[], size_t nvr, const void *values);
/* Writes every parameter's and input's start value into zeroed data. */
void kc_write_start_values(const KcModelSpec *spec, unsigned char *data);

/* ---- kc_step.c ---- */
fmi2Status kc_do_step(Instance *inst, double communication_point, double step_size);
fmi2Status kc_set_input_derivatives(Instance *inst, const fmi2ValueReference vr[], size_t nvr,
                                    const fmi2Integer order[], const fmi2Real value[]);

/* ---- kc_state.c ---- */
size_t kc_state_size(const Instance *inst);
fmi2Status kc_get_state(Instance *inst, fmi2FMUstate *state);
fmi2Status kc_set_state(Instance *inst, fmi2FMUstate state);
fmi2Status kc_serialize_state(Instance *inst, fmi2FMUstate state, fmi2Byte out[], size_t size);
fmi2Status kc_deserialize_state(Instance *inst, const fmi2Byte bytes[], size_t size,
                                fmi2FMUstate *state);

#endif
