/* dive_controller_tables.h -- the table loaders of the DiveController and DiveEstimator
 * block FMUs (kc_block.h). */
#ifndef DIVE_CONTROLLER_TABLES_H
#define DIVE_CONTROLLER_TABLES_H

#include "kc_block.h"

/* The table "polar" of orchestrator.dive.blocks.controller_block: for n knots,
 * alpha [rad], C_l, dC_l/dalpha [1/rad], C_d, dC_d/dalpha [1/rad] at the knots,
 * one block of n after the other (size = 5 n), read from a polar CSV. */
KC_TABLE_LOADER(DiveController_load_polar);
/* The same table of orchestrator.dive.estimator.estimator_block. */
KC_TABLE_LOADER(DiveEstimator_load_polar);

#endif
