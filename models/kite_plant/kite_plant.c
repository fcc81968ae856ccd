/*
 * kite_plant.c -- force balance and state derivatives of the longitudinal
 * downwind kite model (see kite_plant.h and readme.md).
 */
#include "kite_plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* The states from the parameters and the tether inputs. */
static void set_states(KitePlantData *d) {
    d->state[KP_THETA] = d->theta_start;
    d->state[KP_DTHETA] = d->dtheta_start;
    d->state[KP_ALPHA0] = d->alpha0_start;
    d->state[KP_R] = d->tether_length;
    d->state[KP_DR] = d->reel_speed;
}

void kp_derive_from_starts(KitePlantData *d) {
    set_states(d);
    d->theta = d->theta_start;
    d->dtheta = d->dtheta_start;
    d->alpha0 = d->alpha0_start;
}

int kp_check_parameters(const KitePlantData *d, KcError *err) {
    if (!(d->mass > 0.0) || !isfinite(d->mass)) {
        return kc_fail(err, "mass = %g kg must be finite and > 0", d->mass);
    }
    if (!(d->area > 0.0) || !isfinite(d->area)) {
        return kc_fail(err, "area = %g m2 must be finite and > 0", d->area);
    }
    if (!(d->rho_air > 0.0) || !isfinite(d->rho_air)) {
        return kc_fail(err, "rho_air = %g kg/m3 must be finite and > 0", d->rho_air);
    }
    if (!(d->gravity >= 0.0) || !isfinite(d->gravity)) {
        return kc_fail(err, "gravity = %g m/s2 must be finite and >= 0", d->gravity);
    }
    if (!(d->tether_diameter >= 0.0) || !isfinite(d->tether_diameter)) {
        return kc_fail(err, "tether_diameter = %g m must be finite and >= 0", d->tether_diameter);
    }
    if (!(d->tether_density >= 0.0) || !isfinite(d->tether_density)) {
        return kc_fail(err, "tether_density = %g kg/m3 must be finite and >= 0",
                       d->tether_density);
    }
    if (!(d->tether_drag_coefficient >= 0.0) || !isfinite(d->tether_drag_coefficient)) {
        return kc_fail(err, "tether_drag_coefficient = %g must be finite and >= 0",
                       d->tether_drag_coefficient);
    }
    if (!isfinite(d->k_alpha)) {
        return kc_fail(err, "k_alpha = %g rad/(s V) must be finite", d->k_alpha);
    }
    if (!(d->solver_step >= 1e-6 && d->solver_step <= 10.0)) {
        return kc_fail(err, "solver_step = %g s must lie in [1e-6, 10]", d->solver_step);
    }
    if (!isfinite(d->theta_start) || !isfinite(d->dtheta_start) || !isfinite(d->alpha0_start)) {
        return kc_fail(err, "start values must be finite: theta_start = %g, dtheta_start = %g, "
                            "alpha0_start = %g", d->theta_start, d->dtheta_start, d->alpha0_start);
    }
    if (!(d->tether_length > 0.0) || !isfinite(d->tether_length)) {
        return kc_fail(err, "tether_length = %g m must be finite and > 0", d->tether_length);
    }
    return 0;
}

int kp_aero(const KitePlantData *d, const KpPolar *polar, const double we[3], double alpha0,
            double r, KpForces *f, KcError *err) {
    const double we_t = we[0], we_p = we[1], we_r = we[2];
    const double va = sqrt(we_t * we_t + we_p * we_p + we_r * we_r);
    if (!(va > 0.0)) {
        return kc_fail(err,
                       "airspeed |W_e| = %g m/s: angle of attack undefined (wind_x = %g, wind_y = "
                       "%g, wind_z = %g, W_e = [%g, %g, %g] m/s in (e_theta, e_phi, e_r), r = %g m)",
                       va, d->wind_x, d->wind_y, d->wind_z, we_t, we_p, we_r, r);
    }
    const double n_xz = sqrt(we_t * we_t + we_r * we_r); /* |W_e x e_phi| */
    if (!(n_xz > 0.0)) {
        return kc_fail(err,
                       "effective wind purely lateral (W_e = [0, %g, 0] m/s): lift direction "
                       "undefined",
                       we_p);
    }
    const double da = asin(we_r / va);
    const double alpha = alpha0 + da;
    double cl, cd;
    if (kp_polar_eval(polar, alpha, &cl, &cd, err) != 0) {
        return 1;
    }
    const double q = 0.5 * d->rho_air * va * va;
    f->we[0] = we_t;
    f->we[1] = we_p;
    f->we[2] = we_r;
    f->airspeed = va;
    f->delta_alpha = da;
    f->alpha = alpha;
    f->cl = cl;
    f->cd = cd;
    f->lift = q * d->area * cl;
    f->drag = q * (d->area * cd +
                   0.25 * d->tether_drag_coefficient * r * d->tether_diameter * cos(da));
    f->mass_cable = 0.25 * d->tether_density * KP_PI * d->tether_diameter * d->tether_diameter * r;
    f->span_normal = n_xz;
    return 0;
}

int kp_forces(const KitePlantData *d, const KpPolar *polar, double theta, double dtheta,
              double alpha0, double r, double dr, KpForces *f, KcError *err) {
    const double st = sin(theta), ct = cos(theta);
    /* eq. (1), phi = 0: W_e = R_i^l W_1 - [r dtheta, 0, dr] in (e_theta, e_phi, e_r) */
    const double we_t = ct * d->wind_x - st * d->wind_z - r * dtheta;
    const double we_r = st * d->wind_x + ct * d->wind_z - dr;
    const double we[3] = {we_t, d->wind_y, we_r};
    if (kp_aero(d, polar, we, alpha0, r, f, err) != 0) {
        return 1;
    }
    const double va = f->airspeed, n_xz = f->span_normal, lift = f->lift, drag = f->drag;
    /* drag along W_e, lift along (W_e x e_phi)/|W_e x e_phi| = (-W_er, 0, W_etheta)/n_xz;
     * the e_phi components are taken by the roll controller */
    const double aero_t = drag * we_t / va - lift * we_r / n_xz;
    const double aero_r = drag * we_r / va + lift * we_t / n_xz;
    const double mg = (d->mass + 0.5 * f->mass_cable) * d->gravity;
    const double g_t = mg * st, g_r = -mg * ct;
    const double p_t = -2.0 * d->mass * dr * dtheta; /* phi_dot = 0 */
    const double p_r = d->mass * r * dtheta * dtheta;
    f->f_theta = g_t + p_t + aero_t;
    f->f_r = g_r + p_r + aero_r;
    return 0;
}

int kp_derivatives(const KitePlantData *d, const KpPolar *polar, const double *x, double *dx,
                   KcError *err) {
    const double r = x[KP_R];
    if (!(r > 0.0)) {
        return kc_fail(err,
                       "tether length r = %g m within the step is not positive (tether_length = %g "
                       "m, reel_speed = %g m/s, reel_acceleration = %g m/s2 at step start)",
                       r, d->tether_length, d->reel_speed, d->reel_acceleration);
    }
    KpForces f;
    if (kp_forces(d, polar, x[KP_THETA], x[KP_DTHETA], x[KP_ALPHA0], r, x[KP_DR], &f, err) != 0) {
        return 1;
    }
    dx[KP_THETA] = x[KP_DTHETA];
    dx[KP_DTHETA] = f.f_theta / (d->mass * r);
    dx[KP_ALPHA0] = d->k_alpha * d->u_alpha;
    dx[KP_R] = x[KP_DR];
    dx[KP_DR] = d->reel_acceleration;
    return 0;
}

static int is_absolute(const char *p) {
    if (p[0] == '/' || p[0] == '\\') {
        return 1;
    }
    return ((p[0] >= 'A' && p[0] <= 'Z') || (p[0] >= 'a' && p[0] <= 'z')) && p[1] == ':' &&
           (p[2] == '/' || p[2] == '\\');
}

/* The polar file's path: polar_file, absolute or relative to resource_dir. */
static int polar_path(const KitePlantData *d, const char *resource_dir, char *path, size_t size,
                      KcError *err) {
    if (d->polar_file[0] == '\0') {
        return kc_fail(err, "polar_file is empty");
    }
    if (is_absolute(d->polar_file)) {
        snprintf(path, size, "%s", d->polar_file);
        return 0;
    }
    if (resource_dir == NULL || resource_dir[0] == '\0') {
        return kc_fail(err, "polar_file '%s' is relative but the FMU has no resource directory",
                       d->polar_file);
    }
    const size_t len = strlen(resource_dir);
    const int has_sep = resource_dir[len - 1] == '/' || resource_dir[len - 1] == '\\';
    const int w = snprintf(path, size, "%s%s%s", resource_dir, has_sep ? "" : "/", d->polar_file);
    if (w < 0 || (size_t)w >= size) {
        return kc_fail(err, "polar_file '%s': resolved path too long", d->polar_file);
    }
    return 0;
}

int kp_prepare(KitePlantData *d, KpPolar **polar, const char *resource_dir, KcError *err) {
    /* *polar: NULL, or the polar of the initialisation before a reset */
    char path[2 * KC_STRING_MAX];
    if (kp_check_parameters(d, err) != 0 ||
        polar_path(d, resource_dir, path, sizeof path, err) != 0) {
        return 1; /* the glue releases *polar */
    }
    if (!kp_polar_is_file(*polar, path)) { /* not read from this file as it is now */
        kp_polar_free(*polar);
        *polar = NULL;
        if (kp_polar_load(path, polar, err) != 0) {
            return 1;
        }
    }
    set_states(d);
    return 0;
}

int kp_begin_step(KitePlantData *d, KcError *err) {
    if (!(d->tether_length > 0.0) || !isfinite(d->tether_length)) {
        return kc_fail(err, "tether_length = %g m must be finite and > 0", d->tether_length);
    }
    if (!isfinite(d->reel_speed) || !isfinite(d->reel_acceleration)) {
        return kc_fail(err, "reel_speed = %g m/s and reel_acceleration = %g m/s2 must be finite",
                       d->reel_speed, d->reel_acceleration);
    }
    d->state[KP_R] = d->tether_length;
    d->state[KP_DR] = d->reel_speed;
    return 0;
}

int kp_compute_outputs(KitePlantData *d, const KpPolar *polar, KcError *err) {
    if (polar == NULL) {
        return kc_fail(err, "polar_file '%s' not loaded yet (outputs need the polar)",
                       d->polar_file);
    }
    const double r = d->tether_length;
    if (!(r > 0.0) || !isfinite(r)) {
        return kc_fail(err, "tether_length = %g m must be finite and > 0", r);
    }
    const double theta = d->state[KP_THETA], dtheta = d->state[KP_DTHETA];
    KpForces f;
    if (kp_forces(d, polar, theta, dtheta, d->state[KP_ALPHA0], r, d->reel_speed, &f, err) != 0) {
        return 1;
    }
    d->theta = theta;
    d->dtheta = dtheta;
    d->alpha0 = d->state[KP_ALPHA0];
    d->alpha = f.alpha;
    d->delta_alpha = f.delta_alpha;
    d->airspeed = f.airspeed;
    d->tension = f.f_r - d->mass * d->reel_acceleration; /* m r_ddot = F_r - T */
    d->lift = f.lift;
    d->drag = f.drag;
    d->x = r * sin(theta);
    d->z = r * cos(theta);
    d->tether_slack = d->tension <= 0.0;
    d->cl = f.cl;
    d->cd = f.cd;
    d->mass_cable = f.mass_cable;
    d->ddtheta = f.f_theta / (d->mass * r);
    return 0;
}
