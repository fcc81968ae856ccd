/* kite_plant_3d_vr.h -- value references, names exactly as in modelDescription.xml:
 * KitePlant's (kite_plant_vr.h, the same numbers), then the 3-D ones. */
#ifndef KITE_PLANT_3D_VR_H
#define KITE_PLANT_3D_VR_H

#include "kite_plant_vr.h"

typedef enum {
    VR_phi_start = 36,
    VR_dphi_start = 37,
    VR_roll_angle = 38,
    VR_phi = 39,
    VR_dphi = 40,
    VR_y = 41
} KitePlant3DValueReference;

#endif
