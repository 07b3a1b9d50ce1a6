/*
 * run_export_fmu.c - a plain C master (dlopen, own callbacks, no Python) for the FMUs that
 * `enginebench export` writes (bench/export): the innovations model and the score monitor.
 *
 * usage: run_export_fmu <lib.so> <guid> <step s> <feedthrough|step> <in-vrs> <out-vrs> [T:VR=V ...]
 *   in-vrs, out-vrs  comma-separated value references of the Real inputs and Real outputs
 *   T:VR=V           parameters set before initialisation, T one of r (Real), i (Integer),
 *                    b (Boolean 0/1), e.g. i:12=7 (seed 7) or b:13=0 (noise off)
 * stdin: one line per sample, the input values comma-separated in in-vrs order.
 * stdout: one line per sample, the outputs (%.17g) comma-separated:
 *   feedthrough (the model FMU): set the inputs of sample k, read its outputs, doStep;
 *   step (the monitor FMU): set the inputs of sample k, doStep, read the outputs.
 * Prints "<samples> samples, <us> us per sample" on stderr (process CPU time).
 * tests/bench/test_export.py compiles it and compares its output with Python's:
 *   gcc -std=c99 -O2 -D_POSIX_C_SOURCE=200809L -I<fmpy>/c-code -Ifmus/master \
 *       benchmarks/c/run_export_fmu.c -o run_export_fmu -ldl
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "fmi2Functions.h"
#include "fmi2_master.h" /* fmus/master: logger, LOAD, CHECK */

#define MAXV 256

static int parse_vrs(const char *s, fmi2ValueReference *vr)
{
    int n = 0;
    char *end;
    while (*s && n < MAXV) {
        vr[n++] = (fmi2ValueReference)strtoul(s, &end, 10);
        if (end == s) return -1;
        s = *end == ',' ? end + 1 : end;
    }
    return n;
}

int main(int argc, char **argv)
{
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enterInit;
    fmi2ExitInitializationModeTYPE *exitInit;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2SetBooleanTYPE *setBoolean;
    fmi2GetRealTYPE *getReal;
    fmi2DoStepTYPE *doStep;
    fmi2TerminateTYPE *terminate;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    fmi2ValueReference in_vr[MAXV], out_vr[MAXV];
    fmi2Real u[MAXV], y[MAXV];
    int nin, nout, feed, i, first = 1;
    long k = 0;
    double h, cpu = 0.0;
    char line[1 << 16];
    struct timespec t0, t1;

    if (argc < 7) {
        fprintf(stderr, "usage: %s lib.so guid step feedthrough|step in-vrs out-vrs [T:VR=V ...]\n", argv[0]);
        return 1;
    }
    h = atof(argv[3]);
    feed = strcmp(argv[4], "feedthrough") == 0;
    if (!feed && strcmp(argv[4], "step") != 0) { fprintf(stderr, "mode must be feedthrough or step\n"); return 1; }
    nin = parse_vrs(argv[5], in_vr);
    nout = parse_vrs(argv[6], out_vr);
    if (nin < 1 || nout < 1) { fprintf(stderr, "bad value-reference list\n"); return 1; }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(freeInstance, "fmi2FreeInstance");
    LOAD(setup, "fmi2SetupExperiment");
    LOAD(enterInit, "fmi2EnterInitializationMode");
    LOAD(exitInit, "fmi2ExitInitializationMode");
    LOAD(setReal, "fmi2SetReal");
    LOAD(setInteger, "fmi2SetInteger");
    LOAD(setBoolean, "fmi2SetBoolean");
    LOAD(getReal, "fmi2GetReal");
    LOAD(doStep, "fmi2DoStep");
    LOAD(terminate, "fmi2Terminate");
    c = instantiate("export", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 3; }
    CHECK(setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(enterInit(c));
    for (i = 7; i < argc; i++) {
        char t;
        unsigned vr;
        double v;
        if (sscanf(argv[i], "%c:%u=%lf", &t, &vr, &v) != 3) { fprintf(stderr, "bad parameter %s\n", argv[i]); return 1; }
        fmi2ValueReference r = vr;
        if (t == 'r') { fmi2Real x = v; CHECK(setReal(c, &r, 1, &x)); }
        else if (t == 'i') { fmi2Integer x = (fmi2Integer)v; CHECK(setInteger(c, &r, 1, &x)); }
        else if (t == 'b') { fmi2Boolean x = v != 0.0; CHECK(setBoolean(c, &r, 1, &x)); }
        else { fprintf(stderr, "bad parameter type in %s\n", argv[i]); return 1; }
    }
    while (fgets(line, sizeof line, stdin)) {
        char *s = line, *end;
        for (i = 0; i < nin; i++) {
            u[i] = strtod(s, &end);
            if (end == s) { fprintf(stderr, "line %ld: expected %d numbers\n", k + 1, nin); return 1; }
            s = *end == ',' ? end + 1 : end;
        }
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t0);
        CHECK(setReal(c, in_vr, (size_t)nin, u));
        if (first) { CHECK(exitInit(c)); first = 0; }
        if (feed) {
            CHECK(getReal(c, out_vr, (size_t)nout, y));
            CHECK(doStep(c, (double)k * h, h, fmi2True));
        } else {
            CHECK(doStep(c, (double)k * h, h, fmi2True));
            CHECK(getReal(c, out_vr, (size_t)nout, y));
        }
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t1);
        cpu += (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        for (i = 0; i < nout; i++) printf(i ? ",%.17g" : "%.17g", y[i]);
        putchar('\n');
        k++;
    }
    if (!first) CHECK(terminate(c));
    freeInstance(c);
    fprintf(stderr, "%ld samples, %.3f us per sample\n", k, k ? 1e6 * cpu / (double)k : 0.0);
    return 0;
}
