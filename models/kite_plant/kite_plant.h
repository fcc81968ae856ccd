/*
 * kite_plant.h -- longitudinal downwind kite model (Saraiva, De Lellis,
 * Trofino 2014, eq. (1)-(4) with phi = 0): point-mass kite on a rigid tether
 * whose length, speed and acceleration are imposed by the winch.  Plain C,
 * no FMI types.  Equations, frames and units: readme.md.
 */
#ifndef KITE_PLANT_H
#define KITE_PLANT_H

#include "kc_model.h"
#include "kite_plant_polar.h"

/* Continuous states, integrated by the glue's RK4, in this order. */
enum { KP_THETA, KP_DTHETA, KP_ALPHA0, KP_R, KP_DR, KP_N_STATES };

typedef struct {
    /* parameters (causality parameter, variability fixed) */
    double mass;                    /* kite mass m [kg] */
    double area;                    /* characteristic area A [m^2] */
    double rho_air;                 /* air density rho [kg/m^3] */
    double gravity;                 /* g [m/s^2] */
    double tether_diameter;         /* d_c [m] */
    double tether_density;          /* rho_c [kg/m^3] */
    double tether_drag_coefficient; /* C_c [-] */
    double k_alpha;                 /* pitch gain k_alpha [rad/(s V)] */
    char polar_file[KC_STRING_MAX]; /* CSV path, relative to resources/ or absolute */
    double solver_step;             /* RK4 sub-step [s] */
    double theta_start;             /* initial theta [rad] */
    double dtheta_start;            /* initial dtheta/dt [rad/s] */
    double alpha0_start;            /* initial base angle of attack [rad] */

    /* inputs (held over a communication step) */
    double u_alpha;           /* pitch motor voltage [V] */
    double wind_x;            /* total wind W_1, inertial x [m/s] */
    double wind_y;            /* total wind W_1, inertial y [m/s] */
    double wind_z;            /* total wind W_1, inertial z [m/s] */
    double tether_length;     /* r [m] */
    double reel_speed;        /* dr/dt [m/s] */
    double reel_acceleration; /* d2r/dt2 [m/s^2] */

    /* continuous states: theta [rad], dtheta [rad/s], alpha0 [rad], r [m], dr [m/s] */
    double state[KP_N_STATES];

    /* outputs */
    double theta;       /* [rad] */
    double dtheta;      /* [rad/s] */
    double alpha0;      /* [rad] */
    double alpha;       /* total angle of attack alpha0 + delta_alpha [rad] */
    double delta_alpha; /* [rad] */
    double airspeed;    /* |W_e| [m/s] */
    double tension;     /* T [N] */
    double lift;        /* 0.5 rho A C_l |W_e|^2 [N] (signed with C_l) */
    double drag;        /* kite + cable drag [N] */
    double x;           /* kite position, inertial x = r sin(theta) [m] */
    double z;           /* kite position, inertial z = r cos(theta) [m] */
    int tether_slack;   /* tension <= 0 */
    double cl;          /* C_l(alpha) [-] */
    double cd;          /* C_d(alpha) [-] */
    double mass_cable;  /* m_c [kg] */
    double ddtheta;     /* d2theta/dt2 [rad/s^2] */
} KitePlantData;

/* Everything the force balance yields at one instant. */
typedef struct {
    double we[3];       /* effective wind in (e_theta, e_phi, e_r) [m/s] */
    double airspeed;    /* |W_e| [m/s] */
    double delta_alpha; /* asin(W_e . e_r / |W_e|) [rad] */
    double alpha;       /* alpha0 + delta_alpha [rad] */
    double cl, cd;      /* [-] */
    double lift;        /* 0.5 rho A C_l |W_e|^2 [N] */
    double drag;        /* kite + cable drag 0.5 rho (A C_d + C_c r d_c cos(da)/4) |W_e|^2 [N] */
    double mass_cable;  /* [kg] */
    double span_normal; /* |W_e x e_phi| = sqrt(W_etheta^2 + W_er^2), the lift's normaliser [m/s] */
    double f_theta;     /* (G + P + aero) . e_theta [N] */
    double f_r;         /* (G + P + aero) . e_r [N] */
} KpForces;

/* Initial states and state outputs from the start values in d. */
void kp_derive_from_starts(KitePlantData *d);

/* Validates the parameters and the tether length. */
int kp_check_parameters(const KitePlantData *d, KcError *err);

/* The aerodynamic magnitudes of the effective wind we (in e_theta, e_phi, e_r) at base angle
 * of attack alpha0 and tether length r: every field of f but f_theta and f_r.  Shared with
 * the 3-D plant (kite_plant_3d.c). */
int kp_aero(const KitePlantData *d, const KpPolar *polar, const double we[3], double alpha0,
            double r, KpForces *f, KcError *err);

/* Forces at (theta, dtheta, alpha0, r, dr) with the wind inputs of d. */
int kp_forces(const KitePlantData *d, const KpPolar *polar, double theta, double dtheta,
              double alpha0, double r, double dr, KpForces *f, KcError *err);

/* State derivative dx = f(x) with the inputs of d held. */
int kp_derivatives(const KitePlantData *d, const KpPolar *polar, const double *x, double *dx,
                   KcError *err);

/* Loads the polar (relative paths against resource_dir) and sets the states.
 * *polar is NULL or the polar of the initialisation before a reset: kept when read
 * from the same file, unchanged (kp_polar_is_file), else freed and read again. */
int kp_prepare(KitePlantData *d, KpPolar **polar, const char *resource_dir, KcError *err);

/* Resets r and dr from the inputs at the start of a communication step. */
int kp_begin_step(KitePlantData *d, KcError *err);

/* Outputs from the states theta, dtheta, alpha0 and the current inputs. */
int kp_compute_outputs(KitePlantData *d, const KpPolar *polar, KcError *err);

#endif
