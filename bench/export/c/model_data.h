/*
 * model_data.h - the parts of an exported FMU's model.c that depend only on its ModelData
 * (bench/export): the variable table expanded from MODEL_VARIABLES (config.h), the data block's
 * size, and reset to the start values.  Include it after ModelData is defined; ModelData must
 * begin with the arrays r[N_REAL], i[N_INTEGER], b[N_BOOLEAN] that the table's slots index.
 */
#ifndef EXPORT_MODEL_DATA_H
#define EXPORT_MODEL_DATA_H

#define OFFSET_Real(slot) (offsetof(ModelData, r) + (size_t)(slot) * sizeof(double))
#define OFFSET_Integer(slot) (offsetof(ModelData, i) + (size_t)(slot) * sizeof(fmi2Integer))
#define OFFSET_Boolean(slot) (offsetof(ModelData, b) + (size_t)(slot) * sizeof(fmi2Boolean))

static const VarInfo VARS[] = {
#define X(name, vr, type, caus, vari, slot, start) \
    {name, vr, VT_##type, CAUS_##caus, VARI_##vari, OFFSET_##type(slot), start},
    MODEL_VARIABLES(X)
#undef X
};

#define M(comp) ((ModelData *)(comp)->model)

size_t model_data_size(void) { return sizeof(ModelData); }

const VarInfo *model_variables(size_t *n)
{
    *n = sizeof VARS / sizeof VARS[0];
    return VARS;
}

void model_reset(Instance *comp)
{
    ModelData *m = M(comp);
    size_t i;
    memset(m, 0, sizeof *m);
    for (i = 0; i < sizeof VARS / sizeof VARS[0]; i++) {
        void *p = (char *)m + VARS[i].offset;
        switch (VARS[i].type) {
        case VT_Real: *(double *)p = VARS[i].start; break;
        case VT_Integer: *(fmi2Integer *)p = (fmi2Integer)VARS[i].start; break;
        case VT_Boolean: *(fmi2Boolean *)p = VARS[i].start != 0.0; break;
        default: break;
        }
    }
}

void model_free(Instance *comp) { (void)comp; }

#endif
