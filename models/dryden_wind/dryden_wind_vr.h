/* Value references of DrydenWind; names and numbers equal modelDescription.xml. */
#ifndef DRYDEN_WIND_VR_H
#define DRYDEN_WIND_VR_H
typedef enum {
    VR_wind_nominal = 0,
    VR_intensity_factor = 1,
    VR_seed = 2,
    VR_noise_sample_time = 3,
    VR_airspeed_source = 4,
    VR_altitude_min = 5,
    VR_altitude = 6,
    VR_airspeed = 7,
    VR_wind_x = 8,
    VR_wind_y = 9,
    VR_wind_z = 10,
    VR_turbulence_x = 11,
    VR_turbulence_y = 12,
    VR_turbulence_z = 13,
    VR_turbulence_norm = 14,
    VR_sigma_u = 15,
    VR_sigma_w = 16,
    VR_scale_length_u = 17,
    VR_scale_length_w = 18,
    VR_initial_state = 19,
    VR_wind_profile = 20,
    VR_reference_height = 21,
    VR_roughness_length = 22,
    VR_shear_exponent = 23,
    VR_wind_mean = 24,
    DRYDEN_N_VARIABLES = 25
} DrydenWindValueReference;
#endif
