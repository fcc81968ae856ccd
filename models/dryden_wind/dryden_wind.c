/*
 * dryden_wind.c -- MIL-F-8785C low-altitude Dryden turbulence: scales,
 * exact discrete shaping filters and the PRNG (plain C, no FMI types).
 * Equations and their derivation: readme.md.
 */
#include "dryden_wind.h"

#include <float.h>
#include <math.h>

#define SQRT3 1.7320508075688772935

/* Above this normalised step the filter memory e^{-T'} (1 + T') is below
 * 1e-300: the sample is independent of the previous one, Phi = 0, Q = P. */
#define T_NORM_INDEPENDENT 700.0

/* ---- MIL-F-8785C low altitude --------------------------------------------- */

void dryden_scales(double altitude, double altitude_min, double wind_20ft,
                   double intensity_factor, DrydenScales *out) {
    /* the floor is the documented parameter altitude_min, not a silent clamp */
    const double h = altitude > altitude_min ? altitude : altitude_min; /* [m] */
    const double h_ft = h * DRYDEN_FEET_PER_METRE;
    const double c = 0.177 + 0.000823 * h_ft; /* [-] */
    out->scale_length_w = h;                  /* L_w = h (any length unit) */
    out->scale_length_u = h / pow(c, 1.2);    /* L_u = L_v = h / c^1.2 */
    out->sigma_w = intensity_factor * wind_20ft;
    out->sigma_u = out->sigma_w / pow(c, 0.4); /* sigma_u = sigma_v */
}

/* ---- mean wind profile ------------------------------------------------------ */

double dryden_profile_speed(const DrydenWindData *d, double z) {
    /* the same operations, in the same order, as orchestrator.kite.wind_profile */
    switch (d->wind_profile) {
    case DRYDEN_PROFILE_LOG:
        return d->wind_nominal * log(z / d->roughness_length) /
               log(d->reference_height / d->roughness_length);
    case DRYDEN_PROFILE_POWER:
        return d->wind_nominal * pow(z / d->reference_height, d->shear_exponent);
    default: /* DRYDEN_PROFILE_CONSTANT (check_parameters refuses other values) */
        return d->wind_nominal;
    }
}

/* ---- exact discrete equivalents ------------------------------------------ */

/* Regularised lower incomplete gamma P(n+1, x) = 1 - e^{-x} sum_{k<=n} x^k/k!
 * for integer n >= 0 and x >= 0.  For x < 1 the series e^{-x} sum_{k>n} x^k/k!
 * avoids the cancellation of the closed form (P(3, x) ~ x^3/6 for small x). */
static double gamma_p_int(int n, double x) {
    double term = 1.0, sum;
    int k;
    if (x < 1.0) {
        for (k = 1; k <= n + 1; k++) term *= x / (double)k; /* x^{n+1}/(n+1)! */
        sum = term;
        for (k = n + 2; k < n + 64; k++) {
            term *= x / (double)k;
            sum += term;
            if (term <= 1e-17 * sum) break;
        }
        return exp(-x) * sum;
    }
    sum = 1.0;
    for (k = 1; k <= n; k++) {
        term *= x / (double)k;
        sum += term;
    }
    return 1.0 - exp(-x) * sum; /* >= 1 - 2.5 e^{-1} > 0.08 for n <= 2: no cancellation */
}

void dryden_coeffs1(double t_norm, DrydenCoeffs1 *c) {
    /* dy/dt' = -y + sqrt(2) xi: y+ = e^{-T'} y + sqrt(1 - e^{-2T'}) n */
    c->t_norm = t_norm;
    if (t_norm <= 0.0) {
        c->a = 1.0;
        c->b = 0.0;
    } else if (t_norm > T_NORM_INDEPENDENT) {
        c->a = 0.0;
        c->b = 1.0;
    } else {
        c->a = exp(-t_norm);
        c->b = sqrt(-expm1(-2.0 * t_norm));
    }
}

void dryden_coeffs2(double t_norm, DrydenCoeffs2 *c) {
    /* x' = A x + B xi, A = [[0,1],[-1,-2]], B = [0,1]^T, P = I/4.
     * Phi = e^{AT} = e^{-T} [[1+T, T], [-T, 1-T]];
     * Q = int_0^T e^{As} B B^T e^{A^T s} ds with e^{As} B = e^{-s} [s, 1-s]^T:
     *   Q11 = I2, Q12 = I1 - I2 = T^2 e^{-2T} / 2, Q22 = I0 - 2 I1 + I2,
     *   I_n = int_0^T s^n e^{-2s} ds = n!/2^{n+1} P(n+1, 2T). */
    const double t = t_norm;
    double e, x, i0, i1, i2, q11, q12, q22, rest;
    c->t_norm = t_norm;
    if (t <= 0.0) {
        c->phi[0][0] = 1.0;
        c->phi[0][1] = 0.0;
        c->phi[1][0] = 0.0;
        c->phi[1][1] = 1.0;
        c->l11 = c->l21 = c->l22 = 0.0;
        return;
    }
    if (t > T_NORM_INDEPENDENT) {
        c->phi[0][0] = c->phi[0][1] = c->phi[1][0] = c->phi[1][1] = 0.0;
        c->l11 = 0.5; /* chol(P) = I/2 */
        c->l21 = 0.0;
        c->l22 = 0.5;
        return;
    }
    e = exp(-t);
    c->phi[0][0] = e * (1.0 + t);
    c->phi[0][1] = e * t;
    c->phi[1][0] = -e * t;
    c->phi[1][1] = e * (1.0 - t);
    x = 2.0 * t;
    i0 = -0.5 * expm1(-x);
    i1 = 0.25 * gamma_p_int(1, x);
    i2 = 0.25 * gamma_p_int(2, x);
    q11 = i2;
    q12 = 0.5 * t * t * e * e;
    q22 = i0 - 2.0 * i1 + i2;
    c->l11 = sqrt(q11);
    /* q11 is 0 only when T'^3 underflows (T' < 1e-100): then q12 ~ T'^2 is
     * negligible against q22 ~ T' as well */
    c->l21 = c->l11 > 0.0 ? q12 / c->l11 : 0.0;
    /* q22 - l21^2 = det(Q)/q11 > 0 exactly (~T'/4 for small T', -> 1/4 for
     * large T'); the guard only absorbs a last-bit rounding */
    rest = q22 - c->l21 * c->l21;
    c->l22 = sqrt(rest > 0.0 ? rest : 0.0);
}

/* ---- PRNG ----------------------------------------------------------------- */
/* splitmix64 (Steele, Lea, Flood 2014) expands the 32-bit seed into the
 * 256-bit xoshiro256** state (Blackman, Vigna 2018); both written here from
 * the published algorithms. */

static uint64_t splitmix64(uint64_t *x) {
    uint64_t z = (*x += UINT64_C(0x9e3779b97f4a7c15));
    z = (z ^ (z >> 30)) * UINT64_C(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94d049bb133111eb);
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t v, int k) { return (v << k) | (v >> (64 - k)); }

void dryden_rng_seed(DrydenRng *r, int seed) {
    /* two's-complement bits of the 32-bit seed: every int is a distinct seed */
    uint64_t x = (uint64_t)(uint32_t)seed;
    int i;
    for (i = 0; i < 4; i++) r->s[i] = splitmix64(&x);
    /* splitmix64 is a bijection of its counter, so the four words cannot all
     * be zero (the one state xoshiro must avoid) */
    r->spare = 0.0;
    r->has_spare = 0;
}

uint64_t dryden_rng_next(DrydenRng *r) {
    uint64_t *s = r->s;
    const uint64_t result = rotl(s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

/* uniform on [-1, 1) with 53 random bits */
static double uniform_pm1(DrydenRng *r) {
    return (double)(dryden_rng_next(r) >> 11) * 0x1.0p-52 - 1.0;
}

double dryden_rng_normal(DrydenRng *r) {
    double u, v, s, f;
    if (r->has_spare) {
        r->has_spare = 0;
        return r->spare;
    }
    do { /* Marsaglia polar method: uniform point in the unit disc */
        u = uniform_pm1(r);
        v = uniform_pm1(r);
        s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    f = sqrt(-2.0 * log(s) / s);
    r->spare = v * f;
    r->has_spare = 1;
    return u * f;
}

/* ---- hooks ------------------------------------------------------------------ */

/* No coefficients cached yet. */
static void forget_coefficients(DrydenWindData *d) {
    d->coeffs_u.t_norm = -1.0;
    d->coeffs_v.t_norm = -1.0;
    d->coeffs_w.t_norm = -1.0;
}

void dryden_derive_from_starts(DrydenWindData *d) { forget_coefficients(d); }

static int check_profile(const DrydenWindData *d, KcError *err) {
    if (d->wind_profile != DRYDEN_PROFILE_CONSTANT && d->wind_profile != DRYDEN_PROFILE_LOG &&
        d->wind_profile != DRYDEN_PROFILE_POWER)
        return kc_fail(err, "wind_profile = %d must be 0 (constant), 1 (log) or 2 (power law)",
                       d->wind_profile);
    if (!(d->reference_height > 0.0 && d->reference_height <= DBL_MAX))
        return kc_fail(err, "reference_height = %.17g m must be finite and > 0",
                       d->reference_height);
    if (!(d->roughness_length > 0.0 && d->roughness_length <= DBL_MAX))
        return kc_fail(err, "roughness_length = %.17g m must be finite and > 0",
                       d->roughness_length);
    if (!(d->shear_exponent >= 0.0 && d->shear_exponent <= DBL_MAX))
        return kc_fail(err, "shear_exponent = %.17g must be finite and >= 0", d->shear_exponent);
    if (d->wind_profile != DRYDEN_PROFILE_LOG) return 0;
    /* ln(z/z0) > 0 at every height the unit evaluates: z_ref, 20 ft and h >= altitude_min */
    if (!(d->reference_height > d->roughness_length))
        return kc_fail(err,
                       "reference_height = %.17g m must exceed roughness_length = %.17g m "
                       "(log profile)",
                       d->reference_height, d->roughness_length);
    if (!(d->altitude_min > d->roughness_length))
        return kc_fail(err,
                       "altitude_min = %.17g m must exceed roughness_length = %.17g m "
                       "(log profile: W_n(h) > 0 at every h >= altitude_min)",
                       d->altitude_min, d->roughness_length);
    if (!(DRYDEN_W20_HEIGHT > d->roughness_length))
        return kc_fail(err,
                       "roughness_length = %.17g m must be below 20 ft = %.17g m (log profile: "
                       "sigma_w = mu W20 needs W20 > 0)",
                       d->roughness_length, DRYDEN_W20_HEIGHT);
    return 0;
}

static int check_parameters(const DrydenWindData *d, KcError *err) {
    /* the glue range-checks every set; this repeats it for data that did not
     * come through a set (defaults, restored states) */
    if (!(d->wind_nominal >= 0.0 && d->wind_nominal <= DBL_MAX))
        return kc_fail(err, "wind_nominal = %.17g m/s must be finite and >= 0", d->wind_nominal);
    if (!(d->intensity_factor >= 0.0 && d->intensity_factor <= DBL_MAX))
        return kc_fail(err, "intensity_factor = %.17g must be finite and >= 0",
                       d->intensity_factor);
    if (!(d->noise_sample_time >= DRYDEN_SAMPLE_TIME_MIN &&
          d->noise_sample_time <= DRYDEN_SAMPLE_TIME_MAX))
        return kc_fail(err, "noise_sample_time = %.17g s is outside [%g, %g] s",
                       d->noise_sample_time, DRYDEN_SAMPLE_TIME_MIN, DRYDEN_SAMPLE_TIME_MAX);
    if (d->airspeed_source != DRYDEN_AIRSPEED_NOMINAL &&
        d->airspeed_source != DRYDEN_AIRSPEED_INPUT)
        return kc_fail(err,
                       "airspeed_source = %d must be 0 (nominal wind speed) or 1 (airspeed input)",
                       d->airspeed_source);
    if (!(d->altitude_min > 0.0 && d->altitude_min <= DBL_MAX))
        return kc_fail(err, "altitude_min = %.17g m must be finite and > 0", d->altitude_min);
    return check_profile(d, err);
}

static int check_altitude(const DrydenWindData *d, KcError *err) {
    if (!(d->altitude >= 0.0 && d->altitude <= DBL_MAX))
        return kc_fail(err,
                       "altitude = %.17g m is negative or not finite: the Dryden scale lengths "
                       "and intensities need a height above ground >= 0",
                       d->altitude);
    return 0;
}

/* Turbulence scales and the mean wind at h = max(altitude, altitude_min), the
 * height the MIL-F-8785C law uses (readme.md, "Wind shear"). */
static void scales_at_altitude(const DrydenWindData *d, DrydenScales *s, double *mean) {
    const double h = d->altitude > d->altitude_min ? d->altitude : d->altitude_min;
    *mean = dryden_profile_speed(d, h);
    dryden_scales(d->altitude, d->altitude_min, dryden_profile_speed(d, DRYDEN_W20_HEIGHT),
                  d->intensity_factor, s);
}

static void store_scales(DrydenWindData *d, const DrydenScales *s) {
    d->sigma_u = s->sigma_u;
    d->sigma_w = s->sigma_w;
    d->scale_length_u = s->scale_length_u;
    d->scale_length_w = s->scale_length_w;
}

int dryden_prepare(DrydenWindData *d, KcError *err) {
    DrydenScales s;
    if (check_parameters(d, err) || check_altitude(d, err)) return 1;
    dryden_rng_seed(&d->rng, d->seed);
    forget_coefficients(d);
    /* initial states from the stationary distribution: Var(u') = 1, P = I/4; at rest
     * (initial_state = 1, the filters of a simulation that starts from zero) the same
     * five normals are drawn and discarded, so both variants see the same innovations */
    d->state_u = dryden_rng_normal(&d->rng);
    d->state_v[0] = 0.5 * dryden_rng_normal(&d->rng);
    d->state_v[1] = 0.5 * dryden_rng_normal(&d->rng);
    d->state_w[0] = 0.5 * dryden_rng_normal(&d->rng);
    d->state_w[1] = 0.5 * dryden_rng_normal(&d->rng);
    if (d->initial_state == 1) {
        d->state_u = 0.0;
        d->state_v[0] = d->state_v[1] = 0.0;
        d->state_w[0] = d->state_w[1] = 0.0;
    }
    scales_at_altitude(d, &s, &d->wind_mean);
    store_scales(d, &s);
    dryden_outputs(d);
    return 0;
}

static void advance2(double x[2], const DrydenCoeffs2 *c, double n1, double n2) {
    const double x0 = x[0], x1 = x[1];
    x[0] = c->phi[0][0] * x0 + c->phi[0][1] * x1 + c->l11 * n1;
    x[1] = c->phi[1][0] * x0 + c->phi[1][1] * x1 + c->l21 * n1 + c->l22 * n2;
}

int dryden_sample_update(DrydenWindData *d, KcError *err) {
    DrydenScales s;
    double mean, speed, tn_u, tn_w, n[5];
    int i;
    if (check_altitude(d, err)) return 1;
    if (d->airspeed_source == DRYDEN_AIRSPEED_INPUT) {
        if (!(d->airspeed > 0.0 && d->airspeed <= DBL_MAX))
            return kc_fail(err,
                           "airspeed = %.17g m/s must be > 0 with airspeed_source = 1 (it "
                           "advects the frozen turbulence field)",
                           d->airspeed);
    }
    scales_at_altitude(d, &s, &mean);
    speed = d->airspeed_source == DRYDEN_AIRSPEED_INPUT ? d->airspeed : mean;
    /* normalised steps T' = T_s V / L (may overflow to +inf: treated as independent) */
    tn_u = d->noise_sample_time * speed / s.scale_length_u;
    tn_w = d->noise_sample_time * speed / s.scale_length_w;
    if (tn_u != d->coeffs_u.t_norm) dryden_coeffs1(tn_u, &d->coeffs_u);
    if (tn_u != d->coeffs_v.t_norm) dryden_coeffs2(tn_u, &d->coeffs_v);
    if (tn_w != d->coeffs_w.t_norm) dryden_coeffs2(tn_w, &d->coeffs_w);
    /* always five draws per sample, in this order: the stream stays aligned
     * whatever the parameters (same seed => same normalised sequences) */
    for (i = 0; i < 5; i++) n[i] = dryden_rng_normal(&d->rng);
    d->state_u = d->coeffs_u.a * d->state_u + d->coeffs_u.b * n[0];
    advance2(d->state_v, &d->coeffs_v, n[1], n[2]);
    advance2(d->state_w, &d->coeffs_w, n[3], n[4]);
    store_scales(d, &s);
    d->wind_mean = mean;
    return 0;
}

void dryden_outputs(DrydenWindData *d) {
    /* outputs are functions of the held states and scales only: no direct
     * feedthrough from altitude or airspeed */
    const double u = d->sigma_u * d->state_u;
    const double v = d->sigma_u * (d->state_v[0] + SQRT3 * d->state_v[1]);
    const double w = d->sigma_w * (d->state_w[0] + SQRT3 * d->state_w[1]);
    d->turbulence_x = u;
    d->turbulence_y = v;
    d->turbulence_z = w;
    d->turbulence_norm = sqrt(u * u + v * v + w * w);
    d->wind_x = d->wind_mean + u;
    d->wind_y = v;
    d->wind_z = w;
}
