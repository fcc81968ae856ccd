/* kc_fmu_outputs.h -- what both kernels (jacobi_kernel.c, gs_kernel.c) share to read an
 * FMU unit's outputs, as FmuUnit.get_outputs does: the unit's slice of y holds its Real
 * outputs first (fmi2GetReal straight into y), then its Integer and Enumeration outputs
 * (fmi2GetInteger), then its Boolean ones (fmi2GetBoolean), each read into an int
 * scratch array and converted to double exactly. A Real output that comes out NaN or
 * infinite with a status of at most fmi2Warning is KC_NONFINITE.
 *
 * Not compiled alone: orchestrator/cosim/native inlines it where a kernel says
 * `#include "kc_fmu_outputs.h"` (the cache key is the text compiled).
 */
#include <math.h>
#include <stddef.h>

typedef int (*kc_get_real_fn)(void *, const unsigned *, size_t, double *);
typedef int (*kc_get_int_fn)(void *, const unsigned *, size_t, int *);

enum { KC_WARNING = 1 };    /* fmi2Warning: the last status that lets the step go on */
enum { KC_NONFINITE = 16 }; /* not an FMI status: an output read with OK is NaN or infinite */

/* Keep in step with KcTypedOutputs in orchestrator/cosim/native/unit_binding.py. */
typedef struct {
    size_t n_real;              /* Real outputs, the first of the slice */
    kc_get_int_fn get_integer;  /* fmi2GetInteger (NULL when n_integer is 0) */
    const unsigned *integer_vr; /* then n_integer Integer/Enumeration outputs */
    size_t n_integer;
    kc_get_int_fn get_boolean; /* fmi2GetBoolean (NULL when n_boolean is 0) */
    const unsigned *boolean_vr; /* then n_boolean Boolean outputs */
    size_t n_boolean;
    int *scratch; /* n_integer + n_boolean ints */
} KcTypedOutputs;

/* Read every output of an FMU into out; the worst status, or KC_NONFINITE. */
static int kc_read_fmu_outputs(void *component, kc_get_real_fn get_real, const unsigned *real_vr,
                               const KcTypedOutputs *typed, double *out) {
    size_t j;
    int status = get_real(component, real_vr, typed->n_real, out);
    int worst = status;
    if (status > KC_WARNING) return status;
    for (j = 0; j < typed->n_real; j++)
        if (!isfinite(out[j])) return KC_NONFINITE; /* FmuUnit.get_outputs raises */
    if (typed->n_integer) {
        status = typed->get_integer(component, typed->integer_vr, typed->n_integer,
                                    typed->scratch);
        if (status > KC_WARNING) return status;
        if (status > worst) worst = status;
        for (j = 0; j < typed->n_integer; j++) out[typed->n_real + j] = (double)typed->scratch[j];
    }
    if (typed->n_boolean) {
        int *flags = typed->scratch + typed->n_integer;
        status = typed->get_boolean(component, typed->boolean_vr, typed->n_boolean, flags);
        if (status > KC_WARNING) return status;
        if (status > worst) worst = status;
        for (j = 0; j < typed->n_boolean; j++)
            out[typed->n_real + typed->n_integer + j] = flags[j] ? 1.0 : 0.0;
    }
    return worst;
}
