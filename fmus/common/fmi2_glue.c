/*
 * fmi2_glue.c - the FMI 2.0 co-simulation entry points, shared by engine and ecu.
 *
 * One place checks every argument (NULL pointers, unknown value references, wrong
 * variable kind, setting a non-tunable parameter after initialisation, calls in the
 * wrong state) and reports it through the environment's logger with fmi2Error, in the
 * spirit of modelica/Reference-FMUs fmi2Functions.c (fmus/MODEL.md [S21]).
 * Optional capabilities that the modelDescription declares false (FMU state,
 * directional derivatives, input interpolation, asynchronous steps) return fmi2Error
 * with a logged explanation.
 */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <math.h>
#include "fmi2_glue.h"

/* fmu_guid.h is written by fmus/build.py (GUID derived from the source hash) and packed into
 * sources/, so the source-code FMU compiles the same way. */
#include "fmu_guid.h"
#ifndef MODEL_GUID
#error "MODEL_GUID must be defined in fmu_guid.h"
#endif

/* ---------------------------------------------------------------- helpers */

void glue_log(const Instance *comp, fmi2Status status, const char *category, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    if (comp == NULL || comp->cb == NULL || comp->cb->logger == NULL) return;
    /* Errors are always reported; other messages only with debug logging on. */
    if (status == fmi2OK && !comp->loggingOn) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    comp->cb->logger(comp->cb->componentEnvironment, comp->instanceName, status, category, "%s", buf);
}

void *glue_calloc(const Instance *comp, size_t n, size_t size)
{
    return comp->cb->allocateMemory(n, size);
}

void glue_free(const Instance *comp, void *p)
{
    if (p != NULL) comp->cb->freeMemory(p);
}

/* An FMU whose outputs depend directly on its inputs (the models exported by bench/export:
 * A w(t)) defines GLUE_REFRESH_OUTPUTS in its fmu_guid.h and provides model_refresh(): every
 * fmi2Get* then first recomputes the outputs when an input or parameter was set or a step was
 * taken since the last recomputation.  The engine and ECU read their outputs from memory. */
#ifdef GLUE_REFRESH_OUTPUTS
static void refresh(Instance *comp)
{
    if (comp->dirty && (comp->state & (ST_InitializationMode | ST_StepComplete))) {
        model_refresh(comp);
        comp->dirty = 0;
    }
}
#define MARK_DIRTY(comp) ((comp)->dirty = 1)
#define REFRESH(comp) refresh(comp)
#else
#define MARK_DIRTY(comp) ((void)(comp))
#define REFRESH(comp) ((void)(comp))
#endif

#define ERR(comp, ...) (glue_log((comp), fmi2Error, "logStatusError", __VA_ARGS__), fmi2Error)

static int state_ok(Instance *comp, const char *fn, int mask)
{
    if (comp == NULL) return 0;
    if (!(comp->state & mask)) {
        glue_log(comp, fmi2Error, "logStatusError", "%s: not allowed in the current state (%d)", fn,
                 (int)comp->state);
        return 0;
    }
    return 1;
}

static const VarInfo *find_var(Instance *comp, fmi2ValueReference vr, VarType type, const char *fn)
{
    const VarInfo *v = vr < comp->n_vr ? comp->by_vr[vr] : NULL;
    if (v == NULL) {
        glue_log(comp, fmi2Error, "logStatusError", "%s: unknown value reference %u", fn, vr);
        return NULL;
    }
    if (v->type != type) {
        glue_log(comp, fmi2Error, "logStatusError", "%s: value reference %u (%s) is not of this type", fn, vr,
                 v->name);
        return NULL;
    }
    return v;
}

static int may_set(Instance *comp, const VarInfo *v, const char *fn)
{
    if (v->causality == CAUS_output || v->causality == CAUS_local) {
        glue_log(comp, fmi2Error, "logStatusError", "%s: %s is an output and cannot be set", fn, v->name);
        return 0;
    }
    if (v->causality == CAUS_parameter && v->variability == VARI_fixed &&
        !(comp->state & (ST_Instantiated | ST_InitializationMode))) {
        glue_log(comp, fmi2Error, "logStatusError",
                 "%s: parameter %s is not tunable and cannot be set after initialisation", fn, v->name);
        return 0;
    }
    return 1;
}

static void *var_ptr(Instance *comp, const VarInfo *v)
{
    return (char *)comp->model + v->offset;
}

/* ---------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (comp == NULL) return fmi2Error;
    if (nCategories > 0 && categories == NULL) return ERR(comp, "fmi2SetDebugLogging: categories is NULL");
    for (i = 0; i < nCategories; i++) {
        const char *k = categories[i];
        if (k == NULL || (strcmp(k, "logEvents") && strcmp(k, "logStatusWarning") &&
                          strcmp(k, "logStatusError") && strcmp(k, "logAll")))
            return ERR(comp, "fmi2SetDebugLogging: unknown log category '%s'", k ? k : "(null)");
    }
    comp->loggingOn = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance *comp;
    size_t len;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, "?", fmi2Error, "logStatusError",
                              "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "fmi2Instantiate: %s supports co-simulation only", MODEL_IDENTIFIER_STRING);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "fmi2Instantiate: GUID '%s' does not match this binary (%s)",
                              fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }
    comp = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (comp == NULL) return NULL;
    comp->cb = functions;
    len = strlen(instanceName);
    comp->instanceName = (char *)functions->allocateMemory(len + 1, 1);
    comp->model = functions->allocateMemory(1, model_data_size());
    {
        /* direct value-reference lookup table, so get/set cost O(1) per variable */
        size_t n, i;
        const VarInfo *t = model_variables(&n);
        comp->n_vr = 0;
        for (i = 0; i < n; i++)
            if (t[i].vr + 1 > comp->n_vr) comp->n_vr = t[i].vr + 1;
        comp->by_vr = (const VarInfo **)functions->allocateMemory(comp->n_vr, sizeof(VarInfo *));
        if (comp->by_vr != NULL)
            for (i = 0; i < n; i++) comp->by_vr[t[i].vr] = &t[i];
    }
    if (comp->instanceName == NULL || comp->model == NULL || comp->by_vr == NULL) {
        if (comp->instanceName) functions->freeMemory(comp->instanceName);
        if (comp->model) functions->freeMemory(comp->model);
        if (comp->by_vr) functions->freeMemory((void *)comp->by_vr);
        functions->freeMemory(comp);
        return NULL;
    }
    memcpy(comp->instanceName, instanceName, len + 1);
    comp->loggingOn = loggingOn ? 1 : 0;
    comp->time = 0.0;
    comp->startTime = 0.0;
    comp->stopTime = 0.0;
    comp->stopTimeDefined = 0;
    model_reset(comp);
    MARK_DIRTY(comp);
    comp->state = ST_Instantiated;
    return comp;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *comp = (Instance *)c;
    const fmi2CallbackFunctions *cb;
    if (comp == NULL) return;
    cb = comp->cb;
    model_free(comp);
    cb->freeMemory(comp->model);
    cb->freeMemory((void *)comp->by_vr);
    cb->freeMemory(comp->instanceName);
    cb->freeMemory(comp);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *comp = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!state_ok(comp, "fmi2SetupExperiment", ST_Instantiated)) return fmi2Error;
    if (!isfinite(startTime)) return ERR(comp, "fmi2SetupExperiment: startTime is not finite");
    if (stopTimeDefined && !(stopTime >= startTime))
        return ERR(comp, "fmi2SetupExperiment: stopTime %g < startTime %g", stopTime, startTime);
    comp->startTime = startTime;
    comp->time = startTime;
    comp->stopTimeDefined = stopTimeDefined ? 1 : 0;
    comp->stopTime = stopTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *comp = (Instance *)c;
    if (!state_ok(comp, "fmi2EnterInitializationMode", ST_Instantiated)) return fmi2Error;
    comp->state = ST_InitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *comp = (Instance *)c;
    fmi2Status s;
    if (!state_ok(comp, "fmi2ExitInitializationMode", ST_InitializationMode)) return fmi2Error;
    s = model_exit_initialization(comp);
    if (s > fmi2Warning) {
        comp->state = ST_Error;
        return s;
    }
    comp->state = ST_StepComplete;
    MARK_DIRTY(comp);
    return s;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *comp = (Instance *)c;
    if (!state_ok(comp, "fmi2Terminate", ST_StepComplete | ST_StepFailed)) return fmi2Error;
    comp->state = ST_Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *comp = (Instance *)c;
    if (comp == NULL) return fmi2Error;
    /* Allowed from any state except after a fatal error; buffers are kept (no reallocation). */
    model_reset(comp);
    comp->time = 0.0;
    comp->startTime = 0.0;
    comp->stopTime = 0.0;
    comp->stopTimeDefined = 0;
    MARK_DIRTY(comp);
    comp->state = ST_Instantiated;
    return fmi2OK;
}

/* ---------------------------------------------------------------- get / set */

#define GET_STATES (ST_InitializationMode | ST_StepComplete | ST_StepFailed | ST_Terminated | ST_Error)
#define SET_STATES (ST_Instantiated | ST_InitializationMode | ST_StepComplete)

#define CHECK_ARRAYS(fn)                                                         \
    do {                                                                         \
        if (nvr > 0 && (vr == NULL || value == NULL))                           \
            return ERR(comp, fn ": NULL value-reference or value array");       \
    } while (0)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (!state_ok(comp, "fmi2GetReal", GET_STATES)) return fmi2Error;
    CHECK_ARRAYS("fmi2GetReal");
    REFRESH(comp);
    for (i = 0; i < nvr; i++) {
        const VarInfo *v = find_var(comp, vr[i], VT_Real, "fmi2GetReal");
        if (v == NULL) return fmi2Error;
        value[i] = *(const double *)var_ptr(comp, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (!state_ok(comp, "fmi2GetInteger", GET_STATES)) return fmi2Error;
    CHECK_ARRAYS("fmi2GetInteger");
    REFRESH(comp);
    for (i = 0; i < nvr; i++) {
        const VarInfo *v = find_var(comp, vr[i], VT_Integer, "fmi2GetInteger");
        if (v == NULL) return fmi2Error;
        value[i] = *(const fmi2Integer *)var_ptr(comp, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (!state_ok(comp, "fmi2GetBoolean", GET_STATES)) return fmi2Error;
    CHECK_ARRAYS("fmi2GetBoolean");
    REFRESH(comp);
    for (i = 0; i < nvr; i++) {
        const VarInfo *v = find_var(comp, vr[i], VT_Boolean, "fmi2GetBoolean");
        if (v == NULL) return fmi2Error;
        value[i] = *(const fmi2Boolean *)var_ptr(comp, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (!state_ok(comp, "fmi2GetString", GET_STATES)) return fmi2Error;
    CHECK_ARRAYS("fmi2GetString");
    for (i = 0; i < nvr; i++)
        if (find_var(comp, vr[i], VT_String, "fmi2GetString") == NULL) return fmi2Error;
    return fmi2OK; /* no String variables are declared; the loop above always errors for nvr > 0 */
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (!state_ok(comp, "fmi2SetReal", SET_STATES)) return fmi2Error;
    CHECK_ARRAYS("fmi2SetReal");
    for (i = 0; i < nvr; i++) {
        const VarInfo *v = find_var(comp, vr[i], VT_Real, "fmi2SetReal");
        if (v == NULL || !may_set(comp, v, "fmi2SetReal")) return fmi2Error;
        if (!isfinite(value[i]))
            return ERR(comp, "fmi2SetReal: %s = %g is not finite", v->name, value[i]);
        *(double *)var_ptr(comp, v) = value[i];
        MARK_DIRTY(comp);
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (!state_ok(comp, "fmi2SetInteger", SET_STATES)) return fmi2Error;
    CHECK_ARRAYS("fmi2SetInteger");
    for (i = 0; i < nvr; i++) {
        const VarInfo *v = find_var(comp, vr[i], VT_Integer, "fmi2SetInteger");
        if (v == NULL || !may_set(comp, v, "fmi2SetInteger")) return fmi2Error;
        *(fmi2Integer *)var_ptr(comp, v) = value[i];
        MARK_DIRTY(comp);
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (!state_ok(comp, "fmi2SetBoolean", SET_STATES)) return fmi2Error;
    CHECK_ARRAYS("fmi2SetBoolean");
    for (i = 0; i < nvr; i++) {
        const VarInfo *v = find_var(comp, vr[i], VT_Boolean, "fmi2SetBoolean");
        if (v == NULL || !may_set(comp, v, "fmi2SetBoolean")) return fmi2Error;
        *(fmi2Boolean *)var_ptr(comp, v) = value[i] ? fmi2True : fmi2False;
        MARK_DIRTY(comp);
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    Instance *comp = (Instance *)c;
    size_t i;
    if (!state_ok(comp, "fmi2SetString", SET_STATES)) return fmi2Error;
    CHECK_ARRAYS("fmi2SetString");
    for (i = 0; i < nvr; i++)
        if (find_var(comp, vr[i], VT_String, "fmi2SetString") == NULL) return fmi2Error;
    return fmi2OK;
}

/* ---------------------------------------------------------------- unsupported capabilities */

#define UNSUPPORTED(name, what)                                                  \
    do {                                                                        \
        Instance *comp_ = (Instance *)c;                                        \
        if (comp_ == NULL) return fmi2Error;                                    \
        glue_log(comp_, fmi2Error, "logStatusError", name ": " what);           \
        return fmi2Error;                                                       \
    } while (0)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    UNSUPPORTED("fmi2GetFMUstate", "canGetAndSetFMUstate is false for this FMU");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    (void)FMUstate;
    UNSUPPORTED("fmi2SetFMUstate", "canGetAndSetFMUstate is false for this FMU");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    UNSUPPORTED("fmi2FreeFMUstate", "canGetAndSetFMUstate is false for this FMU");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate;
    (void)size;
    UNSUPPORTED("fmi2SerializedFMUstateSize", "canSerializeFMUstate is false for this FMU");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    UNSUPPORTED("fmi2SerializeFMUstate", "canSerializeFMUstate is false for this FMU");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    UNSUPPORTED("fmi2DeSerializeFMUstate", "canSerializeFMUstate is false for this FMU");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    UNSUPPORTED("fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false for this FMU");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives", "canInterpolateInputs is false for this FMU");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0 for this FMU");
}
fmi2Status fmi2CancelStep(fmi2Component c)
{
    UNSUPPORTED("fmi2CancelStep", "doStep never returns fmi2Pending (canRunAsynchronuously is false)");
}

/* ---------------------------------------------------------------- stepping and status */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *comp = (Instance *)c;
    fmi2Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!state_ok(comp, "fmi2DoStep", ST_StepComplete)) return fmi2Error;
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize))
        return ERR(comp, "fmi2DoStep: communicationStepSize must be > 0; got %g", communicationStepSize);
    if (fabs(currentCommunicationPoint - comp->time) > 1e-9 * (1.0 + fabs(comp->time)))
        return ERR(comp, "fmi2DoStep: currentCommunicationPoint %.12g does not match the FMU time %.12g",
                   currentCommunicationPoint, comp->time);
    s = model_do_step(comp, communicationStepSize);
    MARK_DIRTY(comp);
    if (s > fmi2Warning) {
        /* A rejected step size leaves the state untouched: the master may retry. */
        if (s == fmi2Discard) return s;
        if (s == fmi2Error && comp->state == ST_StepComplete) return s;
        comp->state = ST_Error;
    }
    return s;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    Instance *comp = (Instance *)c;
    if (comp == NULL) return fmi2Error;
    if (value == NULL) return ERR(comp, "fmi2GetStatus: value is NULL");
    if (s == fmi2DoStepStatus) {
        *value = fmi2OK; /* steps are synchronous */
        return fmi2OK;
    }
    glue_log(comp, fmi2Discard, "logStatusError", "fmi2GetStatus: status kind %d not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *comp = (Instance *)c;
    if (comp == NULL) return fmi2Error;
    if (value == NULL) return ERR(comp, "fmi2GetRealStatus: value is NULL");
    if (s == fmi2LastSuccessfulTime) {
        *value = comp->time;
        return fmi2OK;
    }
    glue_log(comp, fmi2Discard, "logStatusError", "fmi2GetRealStatus: status kind %d not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    Instance *comp = (Instance *)c;
    (void)value;
    if (comp == NULL) return fmi2Error;
    glue_log(comp, fmi2Discard, "logStatusError", "fmi2GetIntegerStatus: status kind %d not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *comp = (Instance *)c;
    if (comp == NULL) return fmi2Error;
    if (value == NULL) return ERR(comp, "fmi2GetBooleanStatus: value is NULL");
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the FMU never requests termination */
        return fmi2OK;
    }
    glue_log(comp, fmi2Discard, "logStatusError", "fmi2GetBooleanStatus: status kind %d not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    Instance *comp = (Instance *)c;
    (void)value;
    if (comp == NULL) return fmi2Error;
    glue_log(comp, fmi2Discard, "logStatusError", "fmi2GetStringStatus: status kind %d not available", (int)s);
    return fmi2Discard;
}
