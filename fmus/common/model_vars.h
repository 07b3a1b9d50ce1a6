/*
 * model_vars.h - the variable table of one FMU, generated from its variables.h X-macro list
 * (the same list fmus/build.py turns into modelDescription.xml). Include it exactly once, from
 * model.c, after config.h; the model's data block must start with a member `Vars v`
 * (MODEL_VARS_FIRST checks it), so an offset inside Vars is also one inside the data block,
 * which is what the glue (fmi2_glue.c) reads and writes through.
 */
#ifndef ENGINEBENCH_MODEL_VARS_H
#define ENGINEBENCH_MODEL_VARS_H

#include <stddef.h>
#include "fmi2_glue.h"

#define CT_Real double
#define CT_Integer fmi2Integer
#define CT_Boolean fmi2Boolean

/* every variable of variables.h, by name */
typedef struct {
#define VAR(type, name, vr, caus, vari, init, start, unit, desc) CT_##type name;
#include "variables.h"
#undef VAR
} Vars;

static const VarInfo VARS[] = {
#define VAR(type, name, vr, caus, vari, init, start, unit, desc) \
    {#name, vr, VT_##type, CAUS_##caus, VARI_##vari, offsetof(Vars, name), start},
#include "variables.h"
#undef VAR
};

/* compile-time check (C99 has no _Static_assert): Vars is the first member of the data block */
#define MODEL_VARS_FIRST(ModelData) \
    typedef char model_vars_must_be_first_[offsetof(ModelData, v) == 0 ? 1 : -1]

const VarInfo *model_variables(size_t *n)
{
    *n = sizeof VARS / sizeof VARS[0];
    return VARS;
}

/* every variable to its start value */
static void vars_set_start(Vars *v)
{
    size_t i;
    for (i = 0; i < sizeof VARS / sizeof VARS[0]; i++) {
        void *p = (char *)v + VARS[i].offset;
        switch (VARS[i].type) {
        case VT_Real: *(double *)p = VARS[i].start; break;
        case VT_Integer: *(fmi2Integer *)p = (fmi2Integer)VARS[i].start; break;
        case VT_Boolean: *(fmi2Boolean *)p = VARS[i].start != 0.0; break;
        default: break;
        }
    }
}

#endif
