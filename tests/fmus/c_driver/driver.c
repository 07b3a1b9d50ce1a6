/*
 * driver.c - stand-alone FMI 2.0 co-simulation master for the engine FMU, with no FMPy.
 *
 * dlopen()s the engine shared library extracted from the .fmu, instantiates it with its own
 * callbacks, sets fixed inputs (TPS, rpm_setpoint, VIgnition, SA) and a fixed fpw, runs open
 * loop for a given time at a given communication step and prints CSV (%.17g) to stdout.
 * tests/fmus/test_c_driver.py compares this against an FMPy run of the same experiment.
 *
 * usage: driver <engine.so> <guid> <resource-uri> <duration s> <step s> <seed> name=value...
 *        the name=value pairs are Real inputs/parameters set before initialisation; the value
 *        references are looked up from a small table that mirrors engine/variables.h.
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "fmi2_master.h" /* fmus/master: logger, LOAD, CHECK */

static void *alloc(size_t n, size_t size) { return calloc(n, size); }

struct named { const char *name; fmi2ValueReference vr; };
static const struct named REALS[] = {
    {"TPS", 1}, {"fpw", 2}, {"SA", 3}, {"VIgnition", 4}, {"rpm_setpoint", 5}, {"p_amb", 6}, {"T_amb", 7},
    {"rpm_start", 17}, {"Tcool_start", 18}, {"deadtime_scale", 19}, {"injector_gain", 26},
    {"afr_sensor_bias", 22},
};
/* recorded outputs, in CSV column order after t */
static const struct named OUTS[] = {
    {"afr", 100}, {"afr_true", 101}, {"torque", 102}, {"maf", 103}, {"map", 104}, {"rpm", 105},
    {"Tcool", 106}, {"Texh", 107}, {"fpw_eff", 108}, {"transport_delay", 109}, {"m_film", 110},
};
#define NOUT (sizeof OUTS / sizeof OUTS[0])

int main(int argc, char **argv)
{
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInit;
    fmi2ExitInitializationModeTYPE *exitInit;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2GetRealTYPE *getReal;
    fmi2DoStepTYPE *doStep;
    fmi2TerminateTYPE *terminate;
    fmi2CallbackFunctions cb;
    fmi2Component c;
    fmi2ValueReference out_vr[NOUT];
    fmi2Real out[NOUT];
    double duration, h, t = 0.0;
    long n, k;
    size_t i, j;
    fmi2Integer seed;
    fmi2ValueReference seed_vr = 10;

    if (argc < 7) {
        fprintf(stderr, "usage: %s engine.so guid resource-uri duration step seed [name=value...]\n", argv[0]);
        return 1;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(freeInstance, "fmi2FreeInstance");
    LOAD(setupExperiment, "fmi2SetupExperiment");
    LOAD(enterInit, "fmi2EnterInitializationMode");
    LOAD(exitInit, "fmi2ExitInitializationMode");
    LOAD(setReal, "fmi2SetReal");
    LOAD(setInteger, "fmi2SetInteger");
    LOAD(getReal, "fmi2GetReal");
    LOAD(doStep, "fmi2DoStep");
    LOAD(terminate, "fmi2Terminate");

    duration = atof(argv[4]);
    h = atof(argv[5]);
    seed = atoi(argv[6]);
    cb.logger = logger;
    cb.allocateMemory = alloc;
    cb.freeMemory = free;
    cb.stepFinished = NULL;
    cb.componentEnvironment = NULL;
    c = instantiate("engine", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate returned NULL\n"); return 3; }
    CHECK(setupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(enterInit(c));
    CHECK(setInteger(c, &seed_vr, 1, &seed));
    for (j = 7; j < (size_t)argc; j++) {
        char *eq = strchr(argv[j], '=');
        int found = 0;
        if (!eq) { fprintf(stderr, "bad argument %s\n", argv[j]); return 1; }
        *eq = '\0';
        for (i = 0; i < sizeof REALS / sizeof REALS[0]; i++) {
            if (strcmp(REALS[i].name, argv[j]) == 0) {
                fmi2Real v = atof(eq + 1);
                CHECK(setReal(c, &REALS[i].vr, 1, &v));
                found = 1;
            }
        }
        if (!found) { fprintf(stderr, "unknown variable %s\n", argv[j]); return 1; }
    }
    CHECK(exitInit(c));
    for (i = 0; i < NOUT; i++) out_vr[i] = OUTS[i].vr;
    printf("t");
    for (i = 0; i < NOUT; i++) printf(",%s", OUTS[i].name);
    printf("\n");
    n = (long)(duration / h + 0.5);
    for (k = 0; k < n; k++) {
        CHECK(doStep(c, t, h, fmi2True));
        t = (double)(k + 1) * h;
        CHECK(getReal(c, out_vr, NOUT, out));
        printf("%.17g", t);
        for (i = 0; i < NOUT; i++) printf(",%.17g", out[i]);
        printf("\n");
    }
    CHECK(terminate(c));
    freeInstance(c);
    dlclose(lib);
    return 0;
}
