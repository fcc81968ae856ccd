/*
 * kite_plant_polar.h -- the kite's aerodynamic polar C_l(alpha), C_d(alpha):
 * CSV loading and piecewise-cubic Hermite interpolation with Bessel
 * (three-point parabola) slopes.  Plain C, no FMI types.  The rule is
 * documented in readme.md and implemented identically by the Python side
 * (orchestrator/kite/aero); do not change one without the other.
 */
#ifndef KITE_PLANT_POLAR_H
#define KITE_PLANT_POLAR_H

#include <stddef.h>

#include "kc_model.h"

#define KP_PI 3.14159265358979323846
#define KP_POLAR_MIN_ROWS 4

typedef struct {
    size_t n;       /* number of knots (>= KP_POLAR_MIN_ROWS) */
    double *alpha;  /* knots [rad], strictly increasing */
    double *cl;     /* lift coefficient at the knots [-] */
    double *cd;     /* drag coefficient at the knots [-] */
    double *m_cl;   /* Hermite slopes dC_l/dalpha at the knots [1/rad] */
    double *m_cd;   /* Hermite slopes dC_d/dalpha at the knots [1/rad] */
    char source[KC_STRING_MAX]; /* file name (or label) for messages */
    /* the file it was read from (kp_polar_load): its path, size and the FNV-1a
     * digest of its bytes, taken before parsing; from_file 0 for a polar built from
     * rows */
    int from_file;
    char path[2 * KC_STRING_MAX];
    unsigned long long file_size, file_digest;
} KpPolar;

/* Slopes m[0..n-1] of the interpolant through (x[i], y[i]), n >= 3. */
void kp_hermite_slopes(size_t n, const double *x, const double *y, double *m);

/* Index i of the segment [x[i], x[i+1]] holding a, for x[0] <= a <= x[n-1]:
 * an interior knot belongs to the segment on its right, a == x[n-1] to the
 * last segment. */
size_t kp_hermite_segment(size_t n, const double *x, double a);

/* Value and derivative of the interpolant at a, x[0] <= a <= x[n-1]
 * (the caller checks the range).  deriv may be NULL. */
void kp_hermite_eval(size_t n, const double *x, const double *y, const double *m, double a,
                     double *value, double *deriv);

/* Builds a polar from n rows (alpha in degrees): checks n, finiteness and
 * strict monotonicity, converts to radians and precomputes the slopes.
 * On success *out is a malloc'd polar to be freed with kp_polar_free. */
int kp_polar_from_rows(size_t n, const double *alpha_deg, const double *cl, const double *cd,
                       const char *source, KpPolar **out, KcError *err);

/* Reads a polar CSV: optional '#' comment lines and blank lines, the header
 * line `alpha_deg,cl,cd`, then rows of three numbers. */
int kp_polar_load(const char *path, KpPolar **out, KcError *err);

void kp_polar_free(KpPolar *polar);

/* 1 when polar was read by kp_polar_load from path and the file holds the same
 * bytes now (same size and 64-bit FNV-1a digest; file times are too coarse to tell
 * an edit made right after a read): reading it again would give the same polar. */
int kp_polar_is_file(const KpPolar *polar, const char *path);

/* C_l, C_d at alpha [rad]; alpha outside [alpha_0, alpha_{n-1}] (or NaN) is
 * an error naming alpha in degrees and the polar's range. */
int kp_polar_eval(const KpPolar *polar, double alpha, double *cl, double *cd, KcError *err);

/* dC_l/dalpha, dC_d/dalpha [1/rad] at alpha [rad], same range rule. */
int kp_polar_eval_deriv(const KpPolar *polar, double alpha, double *dcl, double *dcd,
                        KcError *err);

#endif
