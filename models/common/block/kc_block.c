/*
 * kc_block.c -- evaluation and checks of a block FMU's casadi function (see
 * kc_block.h): work arrays and tables as the instance's resources, the
 * status and finiteness checks of FunctionBlock.failure, and its messages.
 */
#include "kc_block.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double *u, *p, *y;   /* inputs, parameters, outputs of the function */
    double **tables;     /* n_tables arrays of the tables' sizes */
    size_t n_tables;
    const double **arg;  /* sz_arg argument pointers: u, p, tables... */
    double **res;        /* sz_res result pointers: y */
    long long *iw;       /* sz_iw */
    double *w;           /* sz_w */
} BlockResources;

static size_t at_least_one(size_t n) { return n > 0 ? n : 1; }

static double read_double(const unsigned char *data, size_t offset) {
    double value;
    memcpy(&value, data + offset, sizeof value);
    return value;
}

void kc_block_derive_from_starts(void *data) {
    (void)data; /* nothing follows from the start values: outputs are computed */
}

void kc_block_release(void *resources) {
    BlockResources *r = (BlockResources *)resources;
    size_t i;
    if (!r) return;
    for (i = 0; r->tables && i < r->n_tables; i++) free(r->tables[i]);
    free(r->tables);
    free(r->u);
    free(r->p);
    free(r->y);
    free(r->arg);
    free(r->res);
    free(r->iw);
    free(r->w);
    free(r);
}

static BlockResources *allocate(const KcBlock *b) {
    BlockResources *r = (BlockResources *)calloc(1, sizeof *r);
    size_t i;
    if (!r) return NULL;
    r->u = (double *)calloc(at_least_one(b->n_inputs), sizeof(double));
    r->p = (double *)calloc(at_least_one(b->n_parameters), sizeof(double));
    r->y = (double *)calloc(at_least_one(b->n_outputs), sizeof(double));
    r->tables = (double **)calloc(at_least_one(b->n_tables), sizeof(double *));
    r->arg = (const double **)calloc(at_least_one(b->sz_arg), sizeof(double *));
    r->res = (double **)calloc(at_least_one(b->sz_res), sizeof(double *));
    r->iw = (long long *)calloc(at_least_one(b->sz_iw), sizeof(long long));
    r->w = (double *)calloc(at_least_one(b->sz_w), sizeof(double));
    if (!r->u || !r->p || !r->y || !r->tables || !r->arg || !r->res || !r->iw || !r->w) {
        kc_block_release(r);
        return NULL;
    }
    r->n_tables = b->n_tables;
    for (i = 0; i < b->n_tables; i++) {
        r->tables[i] = (double *)calloc(at_least_one(b->tables[i].size), sizeof(double));
        if (!r->tables[i]) {
            kc_block_release(r);
            return NULL;
        }
    }
    return r;
}

/* Reads table i from resources/ and checks that every value is finite. */
static int load_table(const KcBlock *b, size_t i, double *values, const char *resource_dir,
                      KcError *err) {
    const KcBlockTable *table = &b->tables[i];
    char path[2 * KC_STRING_MAX];
    size_t k;
    int n;
    if (!resource_dir[0])
        return kc_fail(err, "table %s: no fmuResourceLocation was given, so resources/%s cannot "
                            "be read",
                       table->name, table->resource);
    n = snprintf(path, sizeof path, "%s/%s", resource_dir, table->resource);
    if (n < 0 || (size_t)n >= sizeof path)
        return kc_fail(err, "table %s: fmuResourceLocation '%.200s...' is too long", table->name,
                       resource_dir);
    if (table->load(path, table->size, values, err)) {
        char reason[KC_ERR_MAX];
        memcpy(reason, err->message, sizeof reason);
        reason[sizeof reason - 1] = '\0';
        return kc_fail(err, "table %s from the fmuResourceLocation: %.900s", table->name, reason);
    }
    for (k = 0; k < table->size; k++)
        if (!isfinite(values[k]))
            return kc_fail(err, "table %s read from '%s': value %zu is %g, not a finite number",
                           table->name, path, k, values[k]);
    return 0;
}

int kc_block_prepare(const KcBlock *b, void **resources, const char *resource_dir,
                     KcError *err) {
    BlockResources *r = allocate(b);
    size_t i;
    *resources = r;
    if (!r) return kc_fail(err, "%s: out of memory for the work arrays", b->function_name);
    for (i = 0; i < b->n_tables; i++)
        if (load_table(b, i, r->tables[i], resource_dir, err)) return 1;
    r->arg[0] = r->u;
    r->arg[1] = r->p;
    for (i = 0; i < b->n_tables; i++) r->arg[2 + i] = r->tables[i];
    r->res[0] = r->y;
    return 0;
}

/* ---- messages (the text of FunctionBlock.failure_message) ------------------ */

/* Python's format(value, ".17g"): as C's, but NaN of either sign is "nan". */
static void format_value(char *out, size_t size, double value) {
    if (isnan(value))
        snprintf(out, size, "nan");
    else
        snprintf(out, size, "%.17g", value);
}

/* Appends text to err's message (used characters so far), truncating at its end. */
static void append(KcError *err, size_t *used, const char *text) {
    const size_t room = sizeof err->message - 1 - *used;
    size_t n = strlen(text);
    if (n > room) n = room;
    memcpy(err->message + *used, text, n);
    *used += n;
    err->message[*used] = '\0';
}

static int non_finite_message(const KcBlock *b, const BlockResources *r, KcError *err) {
    const KcVariable *inputs = b->variables + b->n_parameters;
    const KcVariable *outputs = inputs + b->n_inputs;
    const char *bad = "?";
    char value[64];
    size_t i, used = 0;
    for (i = 0; i < b->n_outputs; i++)
        if (!isfinite(r->y[i])) {
            bad = outputs[i].name;
            break;
        }
    err->message[0] = '\0';
    append(err, &used, "output ");
    append(err, &used, bad);
    append(err, &used, " is not finite (inputs ");
    for (i = 0; i < b->n_inputs; i++) {
        if (i > 0) append(err, &used, ", ");
        append(err, &used, inputs[i].name);
        append(err, &used, " = ");
        format_value(value, sizeof value, r->u[i]);
        append(err, &used, value);
    }
    append(err, &used, ")");
    return KC_DISCARD;
}

/* A non-zero status: Python's int(status) selects the message. */
static int status_message(const KcBlock *b, const BlockResources *r, double status,
                          KcError *err) {
    double code = trunc(status);
    char value[64];
    size_t i;
    if (code == 0.0) code = 0.0; /* int(-0.5) is 0, not -0 */
    if (code == -1.0) return non_finite_message(b, r, err); /* NON_FINITE_OUTPUT */
    for (i = 0; i < b->n_failures; i++) {
        const KcBlockFailure *f = &b->failures[i];
        if (f->code != code) continue;
        format_value(value, sizeof value,
                     f->kind == KC_SIGNAL_INPUT ? r->u[f->index] : r->y[f->index]);
        kc_fail(err, "%s%s%s", f->prefix, value, f->suffix);
        return KC_DISCARD;
    }
    kc_fail(err, "status %s = %.0f, which is not a failure code of the block", b->status_name,
            code);
    return KC_DISCARD;
}

/* ---- evaluation -------------------------------------------------------------- */

int kc_block_evaluate(const KcBlock *b, void *data, void *resources, KcError *err) {
    BlockResources *r = (BlockResources *)resources;
    unsigned char *bytes = (unsigned char *)data;
    const KcVariable *parameters = b->variables;
    const KcVariable *inputs = parameters + b->n_parameters;
    const KcVariable *outputs = inputs + b->n_inputs;
    size_t i;
    int rc;
    if (!r)
        return kc_fail(err, "output %s: %s has no work arrays and tables (initialisation did not "
                            "end)",
                       b->n_outputs ? outputs[0].name : "?", b->function_name);
    for (i = 0; i < b->n_inputs; i++) r->u[i] = read_double(bytes, inputs[i].offset);
    for (i = 0; i < b->n_parameters; i++) r->p[i] = read_double(bytes, parameters[i].offset);
    rc = b->function(r->arg, r->res, r->iw, r->w, 0);
    if (rc != 0)
        return kc_fail(err, "output %s: the casadi function %s returned %d",
                       b->n_outputs ? outputs[0].name : "?", b->function_name, rc);
    for (i = 0; i < b->n_outputs; i++) memcpy(bytes + outputs[i].offset, &r->y[i], sizeof(double));
    if (b->status >= 0) {
        const double status = r->y[b->status];
        /* a status that is not a number is reported as a non-finite output */
        if (status != 0.0 && isfinite(status)) return status_message(b, r, status, err);
    }
    for (i = 0; i < b->n_outputs; i++)
        if (!isfinite(r->y[i])) return non_finite_message(b, r, err);
    return 0;
}
