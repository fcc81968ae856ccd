/*
 * kc_fmu_driver.c -- drives kitecosim's plant FMUs from plain C (dlopen, no
 * Python), for memory checks: valgrind memcheck, AddressSanitizer with leak
 * detection, and the RSS bound of repeated instantiate/free.
 *
 *   kc_fmu_driver cycle DIR N
 *       N times: instantiate, setup, initialise, 3 doSteps, get/serialise/
 *       deserialise/set/free an FMU state, terminate, free.  Prints the
 *       resident set size and the malloc heap in use after N/10 warm-up
 *       cycles and at the end.
 *   kc_fmu_driver maneuver KITE_DIR WINCH_DIR WIND_DIR [SECONDS]
 *       The open-loop reel-in of scenarios/open_loop_turbulence.toml
 *       (u_alpha = 0, u_e = 20 V, Dryden mu = 0.1, 10 ms steps), the rigid
 *       tether loop kite.tension <-> winch.reel_acceleration solved at every
 *       communication point (secant on the affine loop), FMU state saved,
 *       serialised and restored every second, a rollback at mid-run, input
 *       derivatives on the winch.  Prints the final state.
 *
 * DIR is an unzipped FMU (modelDescription.xml, binaries/linux64/<id>.so,
 * resources/).  Exit status 0 only if every call answered fmi2OK (and, for
 * the maneuver, the rollback reproduced the run bit for bit).
 */
#define _GNU_SOURCE /* mallinfo2 */
#include <dlfcn.h>
#include <malloc.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2FunctionTypes.h"

static int g_errors = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    char text[2048];
    va_list args;
    (void)env;
    (void)category;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fprintf(stderr, "[%s status %d] %s\n", name, (int)status, text);
}

typedef struct {
    char dir[1024];
    char identifier[128];
    char guid[128];
    char uri[1100];
    char *xml;
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2SetRealInputDerivativesTYPE *set_input_derivatives;
} Fmu;

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    long n;
    char *text;
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fseek(f, 0, SEEK_SET);
    text = (char *)malloc((size_t)n + 1);
    if (text && fread(text, 1, (size_t)n, f) != (size_t)n) {
        free(text);
        text = NULL;
    }
    if (text) text[n] = '\0';
    fclose(f);
    return text;
}

/* value of attribute `key="..."` after position `from` in the XML */
static int attribute(const char *from, const char *key, char *out, size_t size) {
    char pattern[128];
    const char *p, *end;
    snprintf(pattern, sizeof pattern, " %s=\"", key);
    p = strstr(from, pattern);
    if (!p) return 0;
    p += strlen(pattern);
    end = strchr(p, '"');
    if (!end || (size_t)(end - p) >= size) return 0;
    memcpy(out, p, (size_t)(end - p));
    out[end - p] = '\0';
    return 1;
}

static fmi2ValueReference vr_of(const Fmu *f, const char *name) {
    char pattern[160], value[32];
    const char *p;
    snprintf(pattern, sizeof pattern, "name=\"%s\"", name);
    p = strstr(f->xml, pattern);
    if (!p || !attribute(p, "valueReference", value, sizeof value)) {
        fprintf(stderr, "%s: no variable %s\n", f->identifier, name);
        exit(2);
    }
    return (fmi2ValueReference)strtoul(value, NULL, 10);
}

#define SYMBOL(field, name)                                                 \
    do {                                                                    \
        *(void **)(&f->field) = dlsym(f->lib, name);                        \
        if (!f->field) {                                                    \
            fprintf(stderr, "%s: missing symbol %s\n", f->identifier, name); \
            return 0;                                                       \
        }                                                                   \
    } while (0)

static int load(Fmu *f, const char *dir) {
    char path[1300];
    memset(f, 0, sizeof *f);
    snprintf(f->dir, sizeof f->dir, "%s", dir);
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    f->xml = read_file(path);
    if (!f->xml || !attribute(f->xml, "guid", f->guid, sizeof f->guid) ||
        !attribute(f->xml, "modelIdentifier", f->identifier, sizeof f->identifier)) {
        fprintf(stderr, "cannot read %s\n", path);
        return 0;
    }
    snprintf(f->uri, sizeof f->uri, "file://%s/resources", dir);
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, f->identifier);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 0;
    }
    SYMBOL(instantiate, "fmi2Instantiate");
    SYMBOL(free_instance, "fmi2FreeInstance");
    SYMBOL(setup, "fmi2SetupExperiment");
    SYMBOL(enter_init, "fmi2EnterInitializationMode");
    SYMBOL(exit_init, "fmi2ExitInitializationMode");
    SYMBOL(terminate, "fmi2Terminate");
    SYMBOL(set_real, "fmi2SetReal");
    SYMBOL(get_real, "fmi2GetReal");
    SYMBOL(set_integer, "fmi2SetInteger");
    SYMBOL(do_step, "fmi2DoStep");
    SYMBOL(get_state, "fmi2GetFMUstate");
    SYMBOL(set_state, "fmi2SetFMUstate");
    SYMBOL(free_state, "fmi2FreeFMUstate");
    SYMBOL(serialized_size, "fmi2SerializedFMUstateSize");
    SYMBOL(serialize, "fmi2SerializeFMUstate");
    SYMBOL(deserialize, "fmi2DeSerializeFMUstate");
    SYMBOL(set_input_derivatives, "fmi2SetRealInputDerivatives");
    return 1;
}

static void unload(Fmu *f) {
    if (f->lib) dlclose(f->lib);
    free(f->xml);
    f->lib = NULL;
    f->xml = NULL;
}

static int ok(fmi2Status status, const Fmu *f, const char *what) {
    if (status == fmi2OK) return 1;
    fprintf(stderr, "%s: %s answered status %d\n", f->identifier, what, (int)status);
    g_errors++;
    return 0;
}

#define OK(f, call) \
    do {            \
        if (!ok((call), (f), #call)) return 0; \
    } while (0)

static int set1(Fmu *f, const char *name, double value) {
    const fmi2ValueReference vr = vr_of(f, name);
    OK(f, f->set_real(f->c, &vr, 1, &value));
    return 1;
}

static int get1(Fmu *f, const char *name, double *value) {
    const fmi2ValueReference vr = vr_of(f, name);
    OK(f, f->get_real(f->c, &vr, 1, value));
    return 1;
}

static int start(Fmu *f, const char *instance) {
    f->c = f->instantiate(instance, fmi2CoSimulation, f->guid, f->uri, &callbacks, fmi2False,
                          fmi2False);
    if (!f->c) {
        fprintf(stderr, "%s: fmi2Instantiate returned NULL\n", f->identifier);
        g_errors++;
        return 0;
    }
    OK(f, f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    return 1;
}

/* save, serialise, deserialise into a second state, restore from it, free both */
static int state_round_trip(Fmu *f) {
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    fmi2Byte *bytes;
    OK(f, f->get_state(f->c, &state));
    OK(f, f->serialized_size(f->c, state, &size));
    bytes = (fmi2Byte *)malloc(size);
    if (!bytes) return 0;
    if (f->serialize(f->c, state, bytes, size) != fmi2OK ||
        f->deserialize(f->c, bytes, size, &copy) != fmi2OK || f->set_state(f->c, copy) != fmi2OK) {
        free(bytes);
        fprintf(stderr, "%s: state round trip failed\n", f->identifier);
        g_errors++;
        return 0;
    }
    free(bytes);
    OK(f, f->free_state(f->c, &state));
    OK(f, f->free_state(f->c, &copy));
    return 1;
}

/* ---- cycle ---------------------------------------------------------------- */

static long rss_kib(void) {
    long pages_total = 0, pages_resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (!f) return -1;
    if (fscanf(f, "%ld %ld", &pages_total, &pages_resident) != 2) pages_resident = -1;
    fclose(f);
    return pages_resident * (sysconf(_SC_PAGESIZE) / 1024);
}

static long heap_in_use(void) {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
    return (long)mallinfo2().uordblks;
#else
    return -1;
#endif
}

static int one_cycle(Fmu *f) {
    double t = 0.0;
    int k;
    if (!start(f, "cycle")) return 0;
    OK(f, f->enter_init(f->c));
    OK(f, f->exit_init(f->c));
    for (k = 0; k < 3; k++) {
        OK(f, f->do_step(f->c, t, 0.01, fmi2True));
        t += 0.01;
    }
    if (!state_round_trip(f)) return 0;
    OK(f, f->terminate(f->c));
    f->free_instance(f->c);
    f->c = NULL;
    return 1;
}

static int run_cycles(const char *dir, long n) {
    Fmu f;
    long i, warm = n / 10 > 0 ? n / 10 : 1, rss0, heap0, rss_mid, rss1, heap1;
    if (!load(&f, dir)) return 1;
    for (i = 0; i < warm; i++)
        if (!one_cycle(&f)) return 1;
    rss0 = rss_kib();
    heap0 = heap_in_use();
    for (i = 0; i < n / 2; i++)
        if (!one_cycle(&f)) return 1;
    rss_mid = rss_kib();
    for (; i < n; i++)
        if (!one_cycle(&f)) return 1;
    rss1 = rss_kib();
    heap1 = heap_in_use();
    printf("unit=%s cycles=%ld warmup=%ld rss_before_kib=%ld rss_mid_kib=%ld rss_after_kib=%ld "
           "heap_before_bytes=%ld heap_after_bytes=%ld\n",
           f.identifier, n, warm, rss0, rss_mid, rss1, heap0, heap1);
    unload(&f);
    return g_errors ? 1 : 0;
}

/* ---- maneuver --------------------------------------------------------------- */

typedef struct {
    Fmu kite, winch, wind;
} Plant;

/* Winch acceleration the kite's tension produces when the kite is given the
 * acceleration `a` (no step: both outputs have direct feedthrough). */
static int loop_residual(Plant *p, double a, double *residual, double *tension) {
    double a_winch;
    if (!set1(&p->kite, "reel_acceleration", a) || !get1(&p->kite, "tension", tension) ||
        !set1(&p->winch, "tension", *tension) || !get1(&p->winch, "reel_acceleration", &a_winch))
        return 0;
    *residual = a_winch - a;
    return 1;
}

/* Connect the outputs at the current communication point: winch kinematics and
 * wind to the kite, the loop solved (it is affine in a: one secant step is exact
 * up to rounding; a second one polishes). */
static int exchange(Plant *p, double *tension_out) {
    double length, speed, a0 = 0.0, a1 = 1.0, r0, r1, tension, z, airspeed, w[3];
    int k;
    if (!get1(&p->winch, "tether_length", &length) || !get1(&p->winch, "reel_speed", &speed) ||
        !set1(&p->kite, "tether_length", length) || !set1(&p->kite, "reel_speed", speed))
        return 0;
    if (!get1(&p->wind, "wind_x", &w[0]) || !get1(&p->wind, "wind_y", &w[1]) ||
        !get1(&p->wind, "wind_z", &w[2]) || !set1(&p->kite, "wind_x", w[0]) ||
        !set1(&p->kite, "wind_y", w[1]) || !set1(&p->kite, "wind_z", w[2]))
        return 0;
    if (!loop_residual(p, a0, &r0, &tension) || !loop_residual(p, a1, &r1, &tension)) return 0;
    for (k = 0; k < 2 && r1 != r0; k++) {
        const double a2 = a1 - r1 * (a1 - a0) / (r1 - r0);
        a0 = a1;
        r0 = r1;
        a1 = a2;
        if (!loop_residual(p, a1, &r1, &tension)) return 0;
    }
    if (!get1(&p->kite, "z", &z) || !get1(&p->kite, "airspeed", &airspeed) ||
        !set1(&p->wind, "altitude", z) || !set1(&p->wind, "airspeed", airspeed))
        return 0;
    *tension_out = tension;
    return 1;
}

static int step_all(Plant *p, double t, double h) {
    /* the winch ramps its tension input over the step (canInterpolateInputs) */
    const fmi2ValueReference vr = vr_of(&p->winch, "tension");
    const fmi2Integer order = 1;
    const fmi2Real slope = 0.0;
    OK(&p->winch, p->winch.set_input_derivatives(p->winch.c, &vr, 1, &order, &slope));
    OK(&p->kite, p->kite.do_step(p->kite.c, t, h, fmi2False));
    OK(&p->winch, p->winch.do_step(p->winch.c, t, h, fmi2False));
    OK(&p->wind, p->wind.do_step(p->wind.c, t, h, fmi2False));
    return 1;
}

static int run_maneuver(const char *kite_dir, const char *winch_dir, const char *wind_dir,
                        double seconds) {
    Plant p;
    Fmu *all[3];
    const double h = 0.01;
    const long n = (long)llround(seconds / h), rollback_at = n / 2, replay = 100;
    double tension = 0.0, t, first[2] = {0.0, 0.0}, again[2] = {0.0, 0.0};
    fmi2FMUstate saved[3] = {NULL, NULL, NULL};
    long k;
    int i;
    if (!load(&p.kite, kite_dir) || !load(&p.winch, winch_dir) || !load(&p.wind, wind_dir))
        return 1;
    all[0] = &p.kite;
    all[1] = &p.winch;
    all[2] = &p.wind;
    for (i = 0; i < 3; i++)
        if (!start(all[i], all[i]->identifier)) return 1;
    {
        const fmi2ValueReference seed = vr_of(&p.wind, "seed");
        const fmi2Integer seven = 7;
        if (!set1(&p.wind, "intensity_factor", 0.1) ||
            !ok(p.wind.set_integer(p.wind.c, &seed, 1, &seven), &p.wind, "seed"))
            return 1;
    }
    if (!set1(&p.kite, "u_alpha", 0.0) || !set1(&p.winch, "u_e", 20.0)) return 1;
    for (i = 0; i < 3; i++)
        if (!ok(all[i]->enter_init(all[i]->c), all[i], "enter_init")) return 1;
    for (i = 0; i < 3; i++)
        if (!ok(all[i]->exit_init(all[i]->c), all[i], "exit_init")) return 1;
    for (k = 0; k < n; k++) {
        t = (double)k * h;
        if (!exchange(&p, &tension)) return 1;
        if (k % 100 == 0)
            for (i = 0; i < 3; i++)
                if (!state_round_trip(all[i])) return 1;
        if (k == rollback_at)
            for (i = 0; i < 3; i++)
                if (!ok(all[i]->get_state(all[i]->c, &saved[i]), all[i], "save")) return 1;
        if (!step_all(&p, t, h)) return 1;
        if (k == rollback_at + replay) { /* roll back and replay: bit-identical */
            if (!get1(&p.winch, "tether_length", &first[0]) || !get1(&p.kite, "theta", &first[1]))
                return 1;
            for (i = 0; i < 3; i++)
                if (!ok(all[i]->set_state(all[i]->c, saved[i]), all[i], "restore")) return 1;
            for (long j = rollback_at; j <= rollback_at + replay; j++) {
                if (!exchange(&p, &tension) || !step_all(&p, (double)j * h, h)) return 1;
            }
            if (!get1(&p.winch, "tether_length", &again[0]) || !get1(&p.kite, "theta", &again[1]))
                return 1;
            for (i = 0; i < 3; i++)
                if (!ok(all[i]->free_state(all[i]->c, &saved[i]), all[i], "free state")) return 1;
            if (memcmp(first, again, sizeof first) != 0) {
                fprintf(stderr, "rollback did not reproduce the run\n");
                g_errors++;
            }
        }
    }
    {
        double length, theta, speed;
        if (!exchange(&p, &tension) || !get1(&p.winch, "tether_length", &length) ||
            !get1(&p.winch, "reel_speed", &speed) || !get1(&p.kite, "theta", &theta))
            return 1;
        printf("maneuver t=%.2f s steps=%ld tether_length=%.3f m reel_speed=%.3f m/s "
               "theta=%.3f deg tension=%.1f N rollback_identical=%d\n",
               (double)n * h, n, length, speed, theta * 180.0 / 3.14159265358979323846,
               tension, memcmp(first, again, sizeof first) == 0);
    }
    for (i = 0; i < 3; i++) {
        if (!ok(all[i]->terminate(all[i]->c), all[i], "terminate")) return 1;
        all[i]->free_instance(all[i]->c);
        unload(all[i]);
    }
    return g_errors ? 1 : 0;
}

int main(int argc, char **argv) {
    if (argc == 4 && strcmp(argv[1], "cycle") == 0) return run_cycles(argv[2], atol(argv[3]));
    if ((argc == 5 || argc == 6) && strcmp(argv[1], "maneuver") == 0)
        return run_maneuver(argv[2], argv[3], argv[4], argc == 6 ? atof(argv[5]) : 20.0);
    fprintf(stderr,
            "usage: %s cycle DIR N | maneuver KITE_DIR WINCH_DIR WIND_DIR [SECONDS]\n", argv[0]);
    return 2;
}
