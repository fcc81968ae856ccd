/*
 * kc_block.h -- the glue of a block FMU: a stateless block whose law is a
 * casadi-generated C function y = f(u, p, tables...) (casadi's C function ABI,
 * casadi_int = long long), wrapped as an algebraic model of kc_model.h.
 *
 * Everything of one block is generated from its FunctionBlock
 * (orchestrator/cosim/block_fmu.py): the casadi C, the variable table
 * (parameters, then inputs, then outputs, value references 0..n-1), one
 * KcBlock describing them, and thin hooks that hand the KcBlock to the
 * functions below.  A block with tables also links one loader per table
 * (KC_TABLE_LOADER), written by hand beside it (e.g. models/dive_controller).
 *
 * Evaluation: the inputs and parameters are gathered from the model data,
 * the function is called, the outputs are stored back.  Then the block's
 * status output (if it has one) and the outputs' finiteness are checked, in
 * that order, exactly as FunctionBlock.failure does, and a failure is
 * KC_DISCARD with the text of FunctionBlock.failure_message:
 *   "<signal> = <value %.17g> <unit> <message>"  (a code of the block), or
 *   "output <name> is not finite (inputs <name> = <value>, ...)".
 */
#ifndef KC_BLOCK_H
#define KC_BLOCK_H

#include <stddef.h>

#include "kc_model.h"

/* casadi's C function ABI */
typedef int (*KcCasadiFunction)(const double **arg, double **res, long long *iw, double *w,
                                int mem);

/* Fills `values` (size doubles) from the resource file at `path`; 0 on success,
 * else a message naming the file into err (kc_fail) and non-zero. */
#define KC_TABLE_LOADER(name) \
    int name(const char *path, size_t size, double *values, KcError *err)
typedef KC_TABLE_LOADER((*KcTableLoader));

typedef struct {
    const char *name;     /* the table's name in the FunctionBlock */
    const char *resource; /* its file inside resources/ */
    size_t size;          /* number of doubles the function takes */
    KcTableLoader load;
} KcBlockTable;

typedef enum { KC_SIGNAL_INPUT, KC_SIGNAL_OUTPUT } KcSignalKind;

/* One non-zero code of the status output: its message is
 * prefix + value of the signal (%.17g) + suffix. */
typedef struct {
    double code;
    KcSignalKind kind;
    size_t index; /* of the signal among the inputs or the outputs */
    const char *prefix;
    const char *suffix;
} KcBlockFailure;

typedef struct {
    const char *function_name;
    KcCasadiFunction function;
    size_t sz_arg, sz_res, sz_iw, sz_w; /* casadi's work sizes */
    /* rows of the variable table: n_parameters + n_inputs + n_outputs in this order */
    const KcVariable *variables;
    size_t n_parameters, n_inputs, n_outputs;
    const KcBlockTable *tables;
    size_t n_tables;
    long status; /* index of the status output, or -1 */
    const char *status_name;
    const KcBlockFailure *failures;
    size_t n_failures;
} KcBlock;

/* Hooks of kc_model.h; the generated adapter passes its KcBlock. */
void kc_block_derive_from_starts(void *data);
int kc_block_prepare(const KcBlock *block, void **resources, const char *resource_dir,
                     KcError *err);
void kc_block_release(void *resources);
/* 0, KC_DISCARD (failure message in err) or 1 (an error in err). */
int kc_block_evaluate(const KcBlock *block, void *data, void *resources, KcError *err);

#endif
