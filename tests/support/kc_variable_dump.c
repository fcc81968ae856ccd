/*
 * kc_variable_dump.c -- prints the variable table a unit's C code compiles to
 * (kc_model_spec.variables), one tab-separated line per variable:
 *
 *   vr  name  type  kind  start  start_text  min  max  min_exclusive
 *
 * with type 0..3 = Real, Integer, Boolean, String (KcType), kind 0..2 =
 * parameter, input, output (KcKind) and the numbers as %.17g (exact).  Linked
 * with the .c files of models/common and of the unit by tests/support/kc_native.py, for
 * tests/fmus/test_variable_tables.py.
 */
#include <stdio.h>

#include "kc_model.h"

int main(void) {
    size_t i;
    for (i = 0; i < kc_model_spec.n_variables; i++) {
        const KcVariable *v = &kc_model_spec.variables[i];
        printf("%u\t%s\t%d\t%d\t%.17g\t%s\t%.17g\t%.17g\t%d\n", v->vr, v->name, (int)v->type,
               (int)v->kind, v->start, v->start_text ? v->start_text : "", v->min, v->max,
               v->min_exclusive);
    }
    return 0;
}
