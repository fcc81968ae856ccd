/*
 * kite_plant_variables.h -- the rows of KitePlant's variable table, included inside
 * an initializer of KcVariable by the adapters of KitePlant and KitePlant3D (which
 * defines KC_DATA as KitePlantData for them: its KitePlantData is its first member).
 * Start values and ranges as declared in modelDescription.xml
 * (tests/fmus/test_variable_tables.py checks that they agree).  No include guard:
 * each inclusion writes the rows.
 */
    KC_REAL_PARAMETER(mass, 7.0, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_PARAMETER(area, 16.0, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_PARAMETER(rho_air, 1.225, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_PARAMETER(gravity, 9.81, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(tether_diameter, 0.005, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(tether_density, 970.0, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(tether_drag_coefficient, 1.2, 0.0, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(k_alpha, 0.3 * KP_PI / 180.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_STRING_PARAMETER(polar_file, "naca4415.csv"),
    KC_REAL_PARAMETER(solver_step, 1e-3, 1e-6, 10.0, 0),
    KC_REAL_PARAMETER(theta_start, 70.0 * KP_PI / 180.0, -KP_PI, KP_PI, 0),
    KC_REAL_PARAMETER(dtheta_start, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_PARAMETER(alpha0_start, -65.0 * KP_PI / 180.0, -KP_PI, KP_PI, 0),
    KC_REAL_INPUT(u_alpha, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(wind_x, 10.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(wind_y, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(wind_z, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(tether_length, 500.0, 0.0, KC_UNBOUNDED, 1),
    KC_REAL_INPUT(reel_speed, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_INPUT(reel_acceleration, 0.0, -KC_UNBOUNDED, KC_UNBOUNDED, 0),
    KC_REAL_OUTPUT(theta),
    KC_REAL_OUTPUT(dtheta),
    KC_REAL_OUTPUT(alpha0),
    KC_REAL_OUTPUT(alpha),
    KC_REAL_OUTPUT(delta_alpha),
    KC_REAL_OUTPUT(airspeed),
    KC_REAL_OUTPUT(tension),
    KC_REAL_OUTPUT(lift),
    KC_REAL_OUTPUT(drag),
    KC_REAL_OUTPUT(x),
    KC_REAL_OUTPUT(z),
    KC_BOOLEAN_OUTPUT(tether_slack),
    KC_REAL_OUTPUT(cl),
    KC_REAL_OUTPUT(cd),
    KC_REAL_OUTPUT(mass_cable),
    KC_REAL_OUTPUT(ddtheta),
