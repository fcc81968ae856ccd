/*
 * dive_controller_tables.c -- reads the polar (resources/polar.csv) of the
 * DiveController and of the DiveEstimator into their tables, with the KitePlant's
 * own reader and Bessel slopes (models/kite_plant/kite_plant_polar.c, compiled into
 * these FMUs too): their models and the plant interpolate the same numbers.
 */
#include "dive_controller_tables.h"

#include <string.h>

#include "kite_plant_polar.h"

/* The polar table of the block `block` (its model identifier, for the messages). */
static int load_polar(const char *block, const char *path, size_t size, double *values,
                      KcError *err) {
    KpPolar *polar = NULL;
    const size_t n = size / 5;
    if (size % 5 != 0 || n < KP_POLAR_MIN_ROWS)
        return kc_fail(err, "polar '%s': a table of %zu values is not 5 x n knots (n >= %d)",
                       path, size, KP_POLAR_MIN_ROWS);
    if (kp_polar_load(path, &polar, err)) return 1;
    if (polar->n != n) {
        kc_fail(err,
                "polar '%s' has %zu knots, but this %s FMU was generated for a polar "
                "of %zu knots (regenerate it for the new polar)",
                path, polar->n, block, n);
        kp_polar_free(polar);
        return 1;
    }
    memcpy(values, polar->alpha, n * sizeof(double));
    memcpy(values + n, polar->cl, n * sizeof(double));
    memcpy(values + 2 * n, polar->m_cl, n * sizeof(double));
    memcpy(values + 3 * n, polar->cd, n * sizeof(double));
    memcpy(values + 4 * n, polar->m_cd, n * sizeof(double));
    kp_polar_free(polar);
    return 0;
}

KC_TABLE_LOADER(DiveController_load_polar) {
    return load_polar("DiveController", path, size, values, err);
}

KC_TABLE_LOADER(DiveEstimator_load_polar) {
    return load_polar("DiveEstimator", path, size, values, err);
}
