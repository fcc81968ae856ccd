/* winch_motor.h -- drum and electric machine of the ground station (plain C). */
#ifndef WINCH_MOTOR_H
#define WINCH_MOTOR_H

#include "kc_model.h"

enum { WINCH_STATE_LENGTH, WINCH_STATE_OMEGA, WINCH_N_STATES };

typedef struct {
    /* parameters */
    double drum_radius;     /* r_d [m] */
    double inertia;         /* J [kg m^2], drum and machine */
    double torque_constant; /* k_m [N m / V] */
    double efficiency;      /* eta [-], electric <-> mechanical */
    double length_start;    /* [m] */
    double speed_start;     /* [m/s], reel-out positive */
    double solver_step;     /* [s] */
    /* inputs */
    double tension; /* T [N] */
    double u_e;     /* motor voltage [V] */
    /* continuous states: tether length [m], drum speed omega [rad/s] */
    double state[WINCH_N_STATES];
    /* outputs */
    double tether_length;     /* [m] */
    double reel_speed;        /* [m/s] */
    double reel_acceleration; /* [m/s^2] */
    double omega;             /* [rad/s] */
    double motor_torque;      /* tau_e = -k_m u_e [N m], on the drum, reel-out positive */
    double power_mechanical;  /* T * reel_speed [W] */
    double power_electric;    /* to the grid [W]: > 0 generating, < 0 drawn */
} WinchMotorData;

/* Drum acceleration from J domega/dt = T r_d - k_m u_e [rad/s^2]. */
double winch_angular_acceleration(const WinchMotorData *d, double tension, double u_e);
/* Electric power to the grid [W] for the shaft power the machine absorbs. */
double winch_electric_power(double shaft_power, double efficiency);

/* Initial states and outputs from the start values in d. */
void winch_derive_from_starts(WinchMotorData *d);
int winch_prepare(WinchMotorData *d, KcError *err);
int winch_begin_step(const WinchMotorData *d, KcError *err);
int winch_derivatives(const WinchMotorData *d, const double *x, double *dx, KcError *err);
void winch_outputs(WinchMotorData *d);

#endif
