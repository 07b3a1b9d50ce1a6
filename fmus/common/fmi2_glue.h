/*
 * fmi2_glue.h - generic FMI 2.0 co-simulation glue shared by the engine and ecu FMUs.
 *
 * Layout follows modelica/Reference-FMUs (fmus/MODEL.md [S21]): the glue
 * (fmi2_glue.c) implements every fmi2* entry point, the state machine and all argument
 * checks once; each FMU provides a variable table generated from its variables.h
 * X-macro file plus four model hooks (reset, exit-initialisation, step, free).
 * variables.h is also the single source of modelDescription.xml (fmus/build.py).
 */
#ifndef FMI2_GLUE_H
#define FMI2_GLUE_H

#include <stddef.h>
#include "fmi2Functions.h"

typedef enum { VT_Real, VT_Integer, VT_Boolean, VT_String } VarType;
typedef enum { CAUS_parameter, CAUS_input, CAUS_output, CAUS_local } Causality;
typedef enum { VARI_fixed, VARI_tunable, VARI_continuous, VARI_discrete } Variability;
typedef enum { INIT_exact, INIT_calculated, INIT_approx } Initial;

typedef struct {
    const char *name;
    fmi2ValueReference vr;
    VarType type;
    Causality causality;
    Variability variability;
    size_t offset;   /* byte offset of the value inside the model data block */
    double start;    /* start value (Integer/Boolean stored as double) */
} VarInfo;

typedef enum {
    ST_Instantiated = 1,
    ST_InitializationMode = 2,
    ST_StepComplete = 4,
    ST_StepFailed = 8,
    ST_Terminated = 16,
    ST_Error = 32
} GlueState;

typedef struct Instance {
    const fmi2CallbackFunctions *cb;
    char *instanceName;
    GlueState state;
    int loggingOn;
    double time;         /* current communication point */
    double startTime;
    double stopTime;
    int stopTimeDefined;
    void *model;         /* model data block (size model_data_size()) */
    const VarInfo **by_vr; /* value reference -> variable (NULL where unused) */
    fmi2ValueReference n_vr; /* length of by_vr (max value reference + 1) */
    int dirty;           /* GLUE_REFRESH_OUTPUTS: inputs set or a step taken since model_refresh */
} Instance;

/* --- provided by each FMU's model.c ------------------------------------------------ */
extern const char *const MODEL_IDENTIFIER_STRING;
size_t model_data_size(void);
const VarInfo *model_variables(size_t *n);
/* Set every variable to its start value and clear all internal states. */
void model_reset(Instance *comp);
/* Leave initialisation mode: derive initial states and outputs from the parameters/inputs. */
fmi2Status model_exit_initialization(Instance *comp);
/* Advance from comp->time by h (h already checked > 0). */
fmi2Status model_do_step(Instance *comp, double h);
/* Release memory owned by the model data (ring buffers). */
void model_free(Instance *comp);
/* Only where fmu_guid.h defines GLUE_REFRESH_OUTPUTS (outputs with direct feedthrough, the
 * FMUs of bench/export): recompute the outputs from the state and the current inputs; the glue
 * calls it before an fmi2Get* that follows a set or a step. */
void model_refresh(Instance *comp);

/* --- provided by the glue, for model.c -------------------------------------------- */
void glue_log(const Instance *comp, fmi2Status status, const char *category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
void *glue_calloc(const Instance *comp, size_t n, size_t size);
void glue_free(const Instance *comp, void *p);

#endif
