/*
 * kc_model.h -- the contract between our shared co-simulation glue (kc_*.c,
 * see kc_glue.h; its FMI 2.0 and FMI 3.0 layers answer fmi2* or fmi3* status
 * values, named fmi2 below) and one unit's model code.  No FMI types appear here: a unit
 * describes its variables with a table of offsets into ONE plain struct that
 * holds all of its mutable data (parameters, inputs, states, outputs), and
 * provides plain C hooks.  The glue owns the instance life cycle, the FMI
 * state machine, get/set by value reference, time (an integer tick counter),
 * fixed-step sub-stepping (RK4 for continuous states, sample updates on an
 * absolute grid for discrete ones), FMU state save/restore/serialisation and
 * logging.
 *
 * Call sequence the glue guarantees to a model:
 *   1. the table's start values written into zeroed data, then
 *      derive_from_starts(data)                   at instantiate and reset
 *   2. set of parameters/inputs via the table     (range-checked by the glue)
 *   3. prepare(data, &resources, dir, err)        at exit of initialisation
 *      (validate parameter combinations, load files, set initial states)
 *   4. per communication step:
 *        begin_step(data, resources, err)         inputs are held from here
 *        derivatives(...) via RK4 sub-steps       if n_continuous > 0
 *        sample_update(data, resources, err)      at each absolute sample tick
 *   5. compute_outputs(data, resources, err)      lazily, before outputs are read
 *   6. release(resources)                         at reset and free
 * The hooks begin_step, derivatives, sample_update and release may be NULL.
 * Every hook returns 0 on success; on failure it writes a message naming the
 * offending variable and value into err and returns non-zero.  The glue then
 * answers fmi2Error and leaves the committed data unchanged.
 *
 * compute_outputs may instead return KC_DISCARD: the inputs lie outside the
 * model's domain (an angle beyond a table), so the outputs are no valid
 * answer.  The glue logs err's message as it is (status fmi2Discard, category
 * logStatusDiscard), answers the call that needed the outputs with fmi2Discard
 * and stays in its mode: a master may set other inputs and ask again.
 *
 * An algebraic model (algebraic = 1: no continuous states, no sample update)
 * has outputs that are a function of its parameters and inputs alone.  The
 * glue evaluates them whenever they are read after a parameter or input
 * changed, and in every doStep, which is refused (fmi2Discard, time not
 * advanced) when they are not valid; it has no solver step (step_offset is
 * unused) and takes no input derivatives (canInterpolateInputs="false").
 */
#ifndef KC_MODEL_H
#define KC_MODEL_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#define KC_STRING_MAX 1024 /* longest String value incl. NUL */
#define KC_ERR_MAX 1024
#define KC_DISCARD 2 /* compute_outputs: the inputs are outside the model's domain */

typedef struct {
    char message[KC_ERR_MAX];
} KcError;

/* printf-style helper; always returns 1 so hooks can `return kc_fail(...)`. */
int kc_fail(KcError *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

typedef enum { KC_REAL, KC_INTEGER, KC_BOOLEAN, KC_STRING } KcType;

/* Causality/variability class, which decides when a variable may be set. */
typedef enum {
    KC_PARAMETER, /* causality=parameter variability=fixed: set before init end */
    KC_INPUT,     /* causality=input: set any time after instantiation          */
    KC_OUTPUT     /* causality=output: read only                                 */
} KcKind;

typedef struct {
    unsigned int vr;  /* value reference, as in modelDescription.xml */
    const char *name; /* variable name, as in modelDescription.xml   */
    KcType type;
    KcKind kind;
    size_t offset; /* offsetof(ModelData, field): double, int or char[KC_STRING_MAX] */
    /* Start value of a parameter or input, as in modelDescription.xml: a Real,
     * Integer or Boolean in `start`, a String in `start_text` (outputs: none). */
    double start;
    const char *start_text;
    /* Admissible range for Real/Integer values set from outside (checked by
     * the glue; NaN and infinities are always rejected for Reals).  A value
     * must satisfy min <= v <= max, and v > min when min_exclusive.  The
     * modelDescription declares the same min and max (absent = unbounded,
     * +-HUGE_VAL here, or the fmi2Integer range) and an exclusive minimum as
     * <Annotations><Tool name="kitecosim"><Range minExclusive="true"/>. */
    double min;
    double max;
    int min_exclusive;
} KcVariable;

/* Rows of a unit's variable table.  The adapter defines KC_DATA as its data
 * struct (fields named as the variables) and includes its VR_<name> enum. */
#define KC_UNBOUNDED HUGE_VAL
#define KC_ROW(name, type, kind, start, text, lo, hi, lo_open) \
    {VR_##name, #name, type, kind, offsetof(KC_DATA, name), start, text, lo, hi, lo_open}
#define KC_REAL_PARAMETER(name, start, lo, hi, lo_open) \
    KC_ROW(name, KC_REAL, KC_PARAMETER, start, NULL, lo, hi, lo_open)
#define KC_REAL_INPUT(name, start, lo, hi, lo_open) \
    KC_ROW(name, KC_REAL, KC_INPUT, start, NULL, lo, hi, lo_open)
#define KC_INTEGER_PARAMETER(name, start, lo, hi) \
    KC_ROW(name, KC_INTEGER, KC_PARAMETER, start, NULL, lo, hi, 0)
#define KC_STRING_PARAMETER(name, text) KC_ROW(name, KC_STRING, KC_PARAMETER, 0.0, text, 0.0, 0.0, 0)
#define KC_REAL_OUTPUT(name) \
    KC_ROW(name, KC_REAL, KC_OUTPUT, 0.0, NULL, -KC_UNBOUNDED, KC_UNBOUNDED, 0)
#define KC_BOOLEAN_OUTPUT(name) KC_ROW(name, KC_BOOLEAN, KC_OUTPUT, 0.0, NULL, 0.0, 1.0, 0)

typedef struct {
    const char *identifier; /* modelIdentifier */
    const char *guid;       /* must equal modelDescription.xml's guid */
    const KcVariable *variables;
    size_t n_variables;
    size_t data_size; /* sizeof the model's data struct */

    /* Continuous states integrated by the glue with RK4: n_continuous doubles
     * stored contiguously at state_offset inside the data struct. */
    size_t n_continuous;
    size_t state_offset;
    /* Offset of the double holding the solver step [s] (RK4 sub-step, or the
     * sample time of a discrete unit); the glue reads it to sub-step. */
    size_t step_offset;
    /* 1: outputs are a function of parameters and inputs alone (see above). */
    int algebraic;

    /* What follows from the start values (initial states, caches, outputs). */
    void (*derive_from_starts)(void *data);
    int (*prepare)(void *data, void **resources, const char *resource_dir, KcError *err);
    void (*release)(void *resources);
    /* 1: resources survive a reset. prepare() then finds in *resources NULL or the
     * resources of the initialisation before the reset, and either keeps them (when
     * they are what it would make now, e.g. the same file, unchanged) or releases
     * them and makes new ones; on failure it leaves in *resources what is to be
     * released. 0 (the default): *resources is always NULL at prepare(). */
    int keeps_resources;
    int (*begin_step)(void *data, void *resources, KcError *err);
    /* dx = f(x) with the inputs held; x and dx have n_continuous entries. */
    int (*derivatives)(const void *data, const void *resources, const double *x, double *dx,
                       KcError *err);
    /* One discrete update at an absolute multiple of the sample time; NULL
     * for purely continuous units. */
    int (*sample_update)(void *data, void *resources, KcError *err);
    int (*compute_outputs)(void *data, void *resources, KcError *err);
} KcModelSpec;

/* Each unit defines exactly one of these (in its adapter). */
extern const KcModelSpec kc_model_spec;

#endif
