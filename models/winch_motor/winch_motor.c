/* winch_motor.c -- J domega/dt = T r_d - k_m u_e, reel-out positive. */
#include "winch_motor.h"

double winch_angular_acceleration(const WinchMotorData *d, double tension, double u_e) {
    return (tension * d->drum_radius - d->torque_constant * u_e) / d->inertia;
}

double winch_electric_power(double shaft_power, double efficiency) {
    /* generating: the grid receives less than the shaft gives; motoring: the
     * grid supplies more than the shaft receives */
    return shaft_power >= 0.0 ? efficiency * shaft_power : shaft_power / efficiency;
}

/* The states (tether length, drum speed) from the start parameters. */
static void set_states(WinchMotorData *d) {
    d->state[WINCH_STATE_LENGTH] = d->length_start;
    d->state[WINCH_STATE_OMEGA] = d->speed_start / d->drum_radius;
}

void winch_derive_from_starts(WinchMotorData *d) {
    set_states(d);
    winch_outputs(d);
}

int winch_prepare(WinchMotorData *d, KcError *err) {
    (void)err; /* ranges of single parameters are checked when they are set */
    set_states(d);
    return 0;
}

static int check_drum_not_empty(double tether_length, KcError *err) {
    if (!(tether_length > 0.0))
        return kc_fail(err, "tether_length = %g m: the drum is empty (length must stay > 0)",
                       tether_length);
    return 0;
}

int winch_begin_step(const WinchMotorData *d, KcError *err) {
    return check_drum_not_empty(d->state[WINCH_STATE_LENGTH], err);
}

int winch_derivatives(const WinchMotorData *d, const double *x, double *dx, KcError *err) {
    if (check_drum_not_empty(x[WINCH_STATE_LENGTH], err)) return 1;
    dx[WINCH_STATE_LENGTH] = d->drum_radius * x[WINCH_STATE_OMEGA];
    dx[WINCH_STATE_OMEGA] = winch_angular_acceleration(d, d->tension, d->u_e);
    return 0;
}

void winch_outputs(WinchMotorData *d) {
    const double omega = d->state[WINCH_STATE_OMEGA];
    d->tether_length = d->state[WINCH_STATE_LENGTH];
    d->omega = omega;
    d->reel_speed = d->drum_radius * omega;
    d->reel_acceleration = d->drum_radius * winch_angular_acceleration(d, d->tension, d->u_e);
    d->motor_torque = -d->torque_constant * d->u_e;
    d->power_mechanical = d->tension * d->reel_speed;
    /* shaft power the machine absorbs: -tau_e * omega */
    d->power_electric = winch_electric_power(-d->motor_torque * omega, d->efficiency);
}
