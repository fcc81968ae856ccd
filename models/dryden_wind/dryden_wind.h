/*
 * dryden_wind.h -- MIL-F-8785C low-altitude Dryden turbulence (plain C).
 *
 * Saraiva, De Lellis, Trofino (2014), Sec. 5, eq. (12): sigma_w = mu * W_n,
 * sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, h in feet.
 * Three independent unit-variance shaping filters in normalised time
 * t' = t V / L, advanced by their exact (covariance-equivalent) discrete
 * equivalents at each sample and scaled by sigma at the output.
 * See readme.md for the derivation.
 */
#ifndef DRYDEN_WIND_H
#define DRYDEN_WIND_H

#include <stdint.h>

#include "kc_model.h"

#define DRYDEN_FEET_PER_METRE (1.0 / 0.3048)

/* Bounds on the sample time (the adapter's table and modelDescription.xml declare them). */
#define DRYDEN_SAMPLE_TIME_MIN 1e-4 /* [s] */
#define DRYDEN_SAMPLE_TIME_MAX 100.0 /* [s] */

enum { DRYDEN_AIRSPEED_NOMINAL = 0, DRYDEN_AIRSPEED_INPUT = 1 };

/* Mean wind profiles W_n(z) (readme.md, "Wind shear"). */
enum { DRYDEN_PROFILE_CONSTANT = 0, DRYDEN_PROFILE_LOG = 1, DRYDEN_PROFILE_POWER = 2 };

/* MIL-F-8785C's W20: the mean wind at 20 ft sets sigma_w = mu W20. */
#define DRYDEN_W20_HEIGHT (20.0 * 0.3048) /* [m] */

/* xoshiro256** generator state plus the cached second normal of a polar pair. */
typedef struct {
    uint64_t s[4];
    double spare; /* second N(0,1) deviate of the last Marsaglia polar pair */
    int has_spare;
} DrydenRng;

/* Discrete first-order recursion y+ = a y + b n (cached for one T'). */
typedef struct {
    double t_norm; /* normalised step T' these coefficients belong to, < 0: none */
    double a;
    double b;
} DrydenCoeffs1;

/* Discrete second-order recursion x+ = Phi x + Lq n, Lq = chol(Q) lower. */
typedef struct {
    double t_norm; /* normalised step T' these coefficients belong to, < 0: none */
    double phi[2][2];
    double l11, l21, l22;
} DrydenCoeffs2;

/* Intensities and scale lengths for one altitude (SI units). */
typedef struct {
    double sigma_u;        /* = sigma_v [m/s] */
    double sigma_w;        /* [m/s] */
    double scale_length_u; /* = L_v [m] */
    double scale_length_w; /* [m] */
} DrydenScales;

typedef struct {
    /* parameters */
    double wind_nominal;      /* W_n [m/s], along +x */
    double intensity_factor;  /* mu [-]: sigma_w = mu W_n */
    int seed;                 /* PRNG seed */
    double noise_sample_time; /* T_s [s], the discrete unit's step */
    int airspeed_source;      /* 0: V = W_n, 1: V = airspeed input */
    double altitude_min;      /* floor for h in sigma and L [m] */
    int initial_state;        /* 0: stationary draw at t = 0, 1: at rest (zero filter states) */
    int wind_profile;         /* DRYDEN_PROFILE_*: W_n(z) */
    double reference_height;  /* z_ref [m]: W_n(z_ref) = wind_nominal (log, power) */
    double roughness_length;  /* z0 [m] (log) */
    double shear_exponent;    /* a [-] (power) */
    /* inputs */
    double altitude; /* z_a [m] */
    double airspeed; /* [m/s], used only with airspeed_source = 1 */
    /* outputs */
    double wind_x, wind_y, wind_z;                   /* W_n + W_t [m/s] */
    double turbulence_x, turbulence_y, turbulence_z; /* W_t = (u, v, w) [m/s] */
    double turbulence_norm;                          /* |W_t| [m/s] */
    double sigma_u, sigma_w;               /* held at the last sample [m/s] */
    double scale_length_u, scale_length_w; /* held at the last sample [m] */
    double wind_mean;                      /* W_n(h) held at the last sample [m/s] */
    /* discrete states: normalised, unit-variance filter states */
    double state_u;
    double state_v[2];
    double state_w[2];
    DrydenRng rng;
    /* coefficient caches (a pure function of T': recomputed when T' changes) */
    DrydenCoeffs1 coeffs_u;
    DrydenCoeffs2 coeffs_v;
    DrydenCoeffs2 coeffs_w;
} DrydenWindData;

/* ---- physics, usable without FMI ---- */

/* MIL-F-8785C low-altitude law at h = max(altitude, altitude_min) [m],
 * sigma_w = intensity_factor * wind_20ft. */
void dryden_scales(double altitude, double altitude_min, double wind_20ft,
                   double intensity_factor, DrydenScales *out);
/* Mean wind W_n(z) [m/s] of the profile of d at height z [m] (z > z0 for the
 * log profile, z > 0 for the power law: check_parameters and the altitude
 * floor guarantee it). */
double dryden_profile_speed(const DrydenWindData *d, double z);
/* Exact discrete equivalents for a normalised step t_norm = T_s V / L >= 0. */
void dryden_coeffs1(double t_norm, DrydenCoeffs1 *c);
void dryden_coeffs2(double t_norm, DrydenCoeffs2 *c);

/* ---- PRNG: splitmix64 seeding + xoshiro256**, Marsaglia polar normals ---- */
void dryden_rng_seed(DrydenRng *r, int seed);
uint64_t dryden_rng_next(DrydenRng *r);
double dryden_rng_normal(DrydenRng *r);

/* ---- hooks ---- */
/* What follows from the start values: no cached filter coefficients. */
void dryden_derive_from_starts(DrydenWindData *d);
int dryden_prepare(DrydenWindData *d, KcError *err);
int dryden_sample_update(DrydenWindData *d, KcError *err);
void dryden_outputs(DrydenWindData *d);

#endif
