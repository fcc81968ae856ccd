/* native_plant_loop.c -- the 3-FMU plant co-simulated by a plain C loop.
 *
 * The lower bound of a master's cost: the same FMU binaries, the same
 * connections and the same call sequence as libcosim's fixed-step algorithm
 * (and kitecosim's `jacobi` mode), with nothing but the FMI calls and the
 * copies of the transfer in the loop.
 *
 * usage: native_plant_loop CONFIG
 * CONFIG (whitespace separated, written by bench/master_vs_libcosim.py):
 *   units N
 *   N times:  LIB.so GUID RESOURCE_URI NAME NPARAMS  then NPARAMS times: r|i VR VALUE
 *   conns M
 *   M times:  SRC_UNIT SRC_VR DST_UNIT DST_VR        (unit indices 0..N-1)
 *   steps K STEP_SIZE
 * prints: "seconds_per_step <s>" then, per connection, "value <src output at the end>".
 * Exit status 1 on any FMI error.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#define MAX_UNITS 8
#define MAX_CONNS 64
#define MAX_PARAMS 32

typedef struct {
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    /* connected inputs and outputs of this unit, in connection order */
    fmi2ValueReference in_vr[MAX_CONNS], out_vr[MAX_CONNS];
    double in_val[MAX_CONNS], out_val[MAX_CONNS];
    size_t n_in, n_out;
} Unit;

typedef struct {
    int src, dst;          /* unit indices */
    size_t src_pos, dst_pos; /* positions in out_val / in_val */
} Conn;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    (void)category;
    if (status != fmi2OK) fprintf(stderr, "[%s %d] %s\n", name, (int)status, message);
}

#define LOAD(u, field, sym)                                     \
    do {                                                        \
        *(void **)(&(u)->field) = dlsym((u)->lib, #sym);        \
        if (!(u)->field) {                                      \
            fprintf(stderr, "missing %s\n", #sym);              \
            return 1;                                           \
        }                                                       \
    } while (0)

#define CHECK(call, what)                                            \
    do {                                                             \
        if ((call) > fmi2Warning) {                                  \
            fprintf(stderr, "%s failed\n", what);                    \
            return 1;                                                \
        }                                                            \
    } while (0)

static size_t add_vr(fmi2ValueReference *vrs, size_t *n, fmi2ValueReference vr) {
    size_t i;
    for (i = 0; i < *n; i++)
        if (vrs[i] == vr) return i;
    vrs[*n] = vr;
    return (*n)++;
}

static Unit units[MAX_UNITS];
static Conn conns[MAX_CONNS];
static int n_units, n_conns;

static int set_inputs(Unit *u) {
    return u->n_in ? u->set_real(u->c, u->in_vr, u->n_in, u->in_val) : fmi2OK;
}

static int get_outputs(Unit *u) {
    return u->n_out ? u->get_real(u->c, u->out_vr, u->n_out, u->out_val) : fmi2OK;
}

static void transfer(void) {
    int j;
    for (j = 0; j < n_conns; j++)
        units[conns[j].dst].in_val[conns[j].dst_pos] = units[conns[j].src].out_val[conns[j].src_pos];
}

int main(int argc, char **argv) {
    static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    FILE *f;
    char word[64];
    long steps, k;
    long long step_ns;
    double h;
    struct timespec t0, t1;
    int i, j;
    if (argc != 2) {
        fprintf(stderr, "usage: %s CONFIG\n", argv[0]);
        return 2;
    }
    f = fopen(argv[1], "r");
    if (!f || fscanf(f, "%63s %d", word, &n_units) != 2 || n_units < 1 || n_units > MAX_UNITS) {
        fprintf(stderr, "bad config\n");
        return 2;
    }
    for (i = 0; i < n_units; i++) {
        Unit *u = &units[i];
        char lib[4096], guid[128], uri[4096], name[64];
        int n_params, p;
        if (fscanf(f, "%4095s %127s %4095s %63s %d", lib, guid, uri, name, &n_params) != 5 ||
            n_params > MAX_PARAMS)
            return 2;
        u->lib = dlopen(lib, RTLD_NOW | RTLD_LOCAL);
        if (!u->lib) {
            fprintf(stderr, "%s\n", dlerror());
            return 1;
        }
        LOAD(u, instantiate, fmi2Instantiate);
        LOAD(u, setup, fmi2SetupExperiment);
        LOAD(u, enter, fmi2EnterInitializationMode);
        LOAD(u, exit_init, fmi2ExitInitializationMode);
        LOAD(u, set_real, fmi2SetReal);
        LOAD(u, set_integer, fmi2SetInteger);
        LOAD(u, get_real, fmi2GetReal);
        LOAD(u, do_step, fmi2DoStep);
        LOAD(u, terminate, fmi2Terminate);
        LOAD(u, free_instance, fmi2FreeInstance);
        u->c = u->instantiate(name, fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
        if (!u->c) {
            fprintf(stderr, "fmi2Instantiate failed for %s\n", name);
            return 1;
        }
        for (p = 0; p < n_params; p++) {
            char type[4];
            unsigned vr;
            double value;
            if (fscanf(f, "%3s %u %lf", type, &vr, &value) != 3) return 2;
            if (type[0] == 'i') {
                fmi2Integer iv = (fmi2Integer)value;
                CHECK(u->set_integer(u->c, &vr, 1, &iv), "fmi2SetInteger");
            } else {
                CHECK(u->set_real(u->c, &vr, 1, &value), "fmi2SetReal");
            }
        }
    }
    if (fscanf(f, "%63s %d", word, &n_conns) != 2 || n_conns > MAX_CONNS) return 2;
    for (j = 0; j < n_conns; j++) {
        unsigned svr, dvr;
        if (fscanf(f, "%d %u %d %u", &conns[j].src, &svr, &conns[j].dst, &dvr) != 4) return 2;
        if (conns[j].src < 0 || conns[j].src >= n_units || conns[j].dst < 0 ||
            conns[j].dst >= n_units)
            return 2;
        conns[j].src_pos = add_vr(units[conns[j].src].out_vr, &units[conns[j].src].n_out, svr);
        conns[j].dst_pos = add_vr(units[conns[j].dst].in_vr, &units[conns[j].dst].n_in, dvr);
    }
    if (fscanf(f, "%63s %ld %lf", word, &steps, &h) != 3 || steps < 1) return 2;
    fclose(f);

    /* initialisation as libcosim's fixed_step_algorithm: N rounds of get +
     * transfer + set in initialisation mode, leave it, get + transfer */
    for (i = 0; i < n_units; i++) {
        CHECK(units[i].setup(units[i].c, fmi2False, 0.0, 0.0, fmi2False, 0.0),
              "fmi2SetupExperiment");
        CHECK(units[i].enter(units[i].c), "fmi2EnterInitializationMode");
    }
    for (k = 0; k < n_units; k++) {
        for (i = 0; i < n_units; i++) {
            if (k > 0) CHECK(set_inputs(&units[i]), "fmi2SetReal");
            CHECK(get_outputs(&units[i]), "fmi2GetReal");
        }
        transfer();
    }
    for (i = 0; i < n_units; i++) {
        CHECK(set_inputs(&units[i]), "fmi2SetReal");
        CHECK(units[i].exit_init(units[i].c), "fmi2ExitInitializationMode");
        CHECK(get_outputs(&units[i]), "fmi2GetReal");
    }
    transfer();

    /* times from an integer nanosecond clock, as libcosim (and kitecosim's master) pass
     * them: t_k = k h_ns / 1e9, each step t_{k+1} - t_k */
    step_ns = (long long)(h * 1e9 + 0.5); /* h > 0: rounded to the nearest ns */
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (k = 0; k < steps; k++) {
        const double t = (double)(k * step_ns) / 1e9;
        const double h_k = (double)((k + 1) * step_ns) / 1e9 - t;
        for (i = 0; i < n_units; i++) {
            Unit *u = &units[i];
            CHECK(set_inputs(u), "fmi2SetReal");
            CHECK(u->do_step(u->c, t, h_k, fmi2True), "fmi2DoStep");
            CHECK(get_outputs(u), "fmi2GetReal");
        }
        transfer();
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("seconds_per_step %.9e\n",
           ((double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec)) /
               (double)steps);
    for (j = 0; j < n_conns; j++)
        printf("value %.17g\n", units[conns[j].src].out_val[conns[j].src_pos]);
    for (i = 0; i < n_units; i++) {
        units[i].terminate(units[i].c);
        units[i].free_instance(units[i].c);
        dlclose(units[i].lib);
    }
    return 0;
}
