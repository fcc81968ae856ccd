/*
 * kc_glue.h -- what the files of kitecosim's co-simulation glue share (never
 * seen by a model, which sees kc_model.h only).  The glue has two layers:
 *
 *   kc_api.c          the FMI 2.0 entry points (fmi2*), each with ONE state
 *                     check against the table of which call each state allows
 *   fmi3/kc3_api.c    the FMI 3.0 entry points (fmi3*), the same way
 *
 * and one core, version-neutral (no FMI header, no FMI type), which both
 * layers call with the name of their entry point for the messages:
 *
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
 * every sub-step succeeded, so an error leaves the last good state, from
 * which SetFMUstate or Reset can resume.  A state saved in the error
 * mode resumes in the mode the error interrupted.  Serialised states carry a
 * checksum: corrupted bytes are rejected, never restored.  A Real output that
 * comes out NaN or infinite (an overflow with extreme values) is an error
 * naming it, never a value handed out.  A model may also refuse its outputs
 * for inputs outside its domain (KC_DISCARD, kc_model.h): a discard.
 *
 * Every function declared here has hidden visibility (CMake's preset): only
 * the entry points of the layer linked (fmi2* or fmi3*) leave the shared
 * library.
 */
#ifndef KC_GLUE_H
#define KC_GLUE_H

#include <stddef.h>
#include <stdint.h>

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

/* The status of a call: the values of fmi2Status and fmi3Status (each layer
 * checks that they agree, fmi2Pending aside, which the glue never returns). */
typedef enum {
    KC_STATUS_OK = 0,
    KC_STATUS_WARNING = 1,
    KC_STATUS_DISCARD = 2,
    KC_STATUS_ERROR = 3
} KcStatus;

/* A value reference (fmi2ValueReference, fmi3ValueReference). */
typedef unsigned int KcValueReference;

/* Where the messages go: the layer's emit() hands them to the master's
 * callback (fmi2CallbackLogger or fmi3LogMessageCallback, stored as the
 * generic function pointer type and cast back by emit). */
typedef void (*KcCallback)(void);
typedef struct KcHost KcHost;
struct KcHost {
    void (*emit)(const KcHost *host, const char *instance_name, KcStatus status,
                 const char *category, const char *message);
    KcCallback callback; /* NULL: messages are dropped */
    void *env;           /* the master's componentEnvironment / instanceEnvironment */
};

/* What differs between the FMI versions in the core's work, fixed per layer. */
typedef struct {
    const char *type_names[4]; /* of KC_REAL, KC_INTEGER, KC_BOOLEAN, KC_STRING in messages */
    const char *token_name;    /* "GUID" or "instantiationToken" */
    int bool_booleans;         /* Boolean arrays are C bool (FMI 3), else int (fmi2Boolean) */
    /* FMI 3: the independent variable time, a Real with value reference
     * n_variables (the first one the table leaves free), read-only */
    int time_variable;
} KcFlavour;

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

/* Which states allow each operation: the same in both layers, whose tables
 * (ALLOWED_<entry point>) name these. */
enum {
    KC_ALLOW_ANY = ALLOW_ANY, /* logging, reset, get, FMU states, inquiries */
    KC_ALLOW_EXPERIMENT = ALLOW_INSTANTIATED, /* set up the experiment, enter init. */
    KC_ALLOW_EXIT_INITIALIZATION = ALLOW_INITIALIZATION,
    KC_ALLOW_SET = ALLOW_INSTANTIATED | ALLOW_INITIALIZATION | ALLOW_STEP_COMPLETE,
    KC_ALLOW_STEP = ALLOW_STEP_COMPLETE /* doStep, terminate */
};

/* The instance behind `handle`, in a state that allows `function` (the
 * layer's ALLOWED_<function>); else the layer's `error` status. */
#define KC_ENTER(handle, function, error)                                         \
    Instance *inst = (Instance *)(handle);                                        \
    if (!inst || !kc_mode_allows(inst, #function, ALLOWED_##function)) return error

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
    const KcFlavour *flavour;
    char *name;
    KcHost host;
    int logging_on;
    char resource_dir[KC_STRING_MAX];
    Clock clock;
    void *resources;
    /* keeps_resources units: the resources of the last initialisation before a
     * reset, handed to the next prepare (which keeps them or frees them) */
    void *kept_resources;
    unsigned char *data;
    unsigned char *scratch;
    double *rk_work; /* 6 * n_continuous doubles */
    /* first-order input derivatives set for the next doStep (canInterpolateInputs):
     * during the step a Real input is base + slope * (t - t_k) */
    double *input_slope; /* per value reference */
    double *input_base;  /* per value reference */
    int has_slopes;
    /* during a doStep: the Real inputs with a slope, listed once at its start, so that
     * each RK4 stage ramps only those (not a scan of every variable) */
    size_t *ramped;
    size_t n_ramped;
    /* the resources were prepared from the data as they are (no value set since):
     * outputs read in initialisation mode need not prepare them again */
    int resources_current;
    KcError err;
} Instance;

/* ---- kc_log.c ---- */
const char *kc_mode_name(int mode);
/* A message to the host, before an instance exists (instance_name may be NULL). */
void kc_host_log(const KcHost *host, const char *instance_name, KcStatus status,
                 const char *category, const char *fmt, ...) KC_PRINTF(5, 6);
/* Errors and warnings always reach the logger; KC_STATUS_OK messages only with logging on. */
void kc_log(const Instance *inst, KcStatus status, const char *category, const char *fmt, ...)
    KC_PRINTF(4, 5);
/* Logs "function: message", enters the error mode, returns KC_STATUS_ERROR. */
KcStatus kc_error(Instance *inst, const char *function, const char *fmt, ...) KC_PRINTF(3, 4);
/* 1 when the instance's mode is in `allowed`; else an error naming function and mode. */
int kc_mode_allows(Instance *inst, const char *function, int allowed);

/* ---- kc_instance.c ---- */
typedef struct {
    const char *function; /* the layer's entry point, for messages */
    const KcFlavour *flavour;
    const char *instance_name;
    const char *token; /* GUID / instantiationToken */
    const char *resources;
    int resources_is_uri; /* FMI 2: a file: URI; FMI 3: a path */
    /* why the layer refuses its other arguments (checked after the name), or NULL */
    const char *refusal;
    KcHost host;
    int logging_on;
} KcInstantiation;
/* A new instance, or NULL (the reason logged to args->host). */
Instance *kc_instantiate(const KcInstantiation *args);
void kc_free_instance(Instance *inst);
KcStatus kc_setup_experiment(Instance *inst, const char *function, double start_time,
                             int stop_time_defined, double stop_time);
KcStatus kc_enter_initialization(Instance *inst);
KcStatus kc_exit_initialization(Instance *inst, const char *function);
KcStatus kc_reset(Instance *inst);
/* (Re)creates the resources from the parameters; 0 (error logged) on failure. */
int kc_prepare_resources(Instance *inst, const char *function);
double kc_current_time(const Instance *inst);
double *kc_data_double(unsigned char *data, size_t offset);

/* ---- kc_values.c ---- */
const KcVariable *kc_find_variable(const Instance *inst, KcValueReference vr);
/* The variable of vr if it exists and has `type`; else NULL (error logged). */
const KcVariable *kc_lookup(Instance *inst, KcValueReference vr, KcType type,
                            const char *function);
/* Is vr the independent variable time (FMI 3)? */
int kc_is_time(const Instance *inst, KcValueReference vr);
/* Computes stale outputs (when the mode has any): OK, DISCARD (the model's
 * KC_DISCARD, its message logged; outputs stay stale) or ERROR (logged). */
KcStatus kc_update_outputs(Instance *inst, const char *function);
/* `values` is an array of double, int, the layer's Boolean (int or bool, see
 * KcFlavour) or const char * for `type`. */
KcStatus kc_get_values(Instance *inst, const char *function, KcType type,
                       const KcValueReference vr[], size_t nvr, void *values);
KcStatus kc_set_values(Instance *inst, const char *function, KcType type,
                       const KcValueReference vr[], size_t nvr, const void *values);
/* A get/set of a type no variable has (`type_name`): OK for no value
 * references, else an error naming the first one and its type. */
KcStatus kc_refuse_type(Instance *inst, const char *function, const char *type_name,
                        const KcValueReference vr[], size_t nvr);
/* Writes every parameter's and input's start value into zeroed data. */
void kc_write_start_values(const KcModelSpec *spec, unsigned char *data);

/* ---- kc_step.c ---- */
KcStatus kc_do_step(Instance *inst, const char *function, double communication_point,
                    double step_size);
KcStatus kc_set_input_derivatives(Instance *inst, const char *function,
                                  const KcValueReference vr[], size_t nvr, const int order[],
                                  const double value[]);

/* ---- kc_state.c: an FMU state is a malloc'ed buffer of kc_state_size bytes ---- */
size_t kc_state_size(const Instance *inst);
KcStatus kc_get_state(Instance *inst, const char *function, void **state);
KcStatus kc_set_state(Instance *inst, const char *function, const void *state);
void kc_free_state(void **state);
KcStatus kc_serialized_state_size(Instance *inst, const char *function, const void *state,
                                  size_t *size);
KcStatus kc_serialize_state(Instance *inst, const char *function, const void *state,
                            unsigned char out[], size_t size);
KcStatus kc_deserialize_state(Instance *inst, const char *function, const unsigned char bytes[],
                              size_t size, void **state);

#endif
