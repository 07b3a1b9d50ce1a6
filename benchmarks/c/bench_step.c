/*
 * bench_step.c - CPU cost of fmi2DoStep for the engine and ecu FMUs, without any Python.
 *
 * usage: bench_step <engine.so> <engine-guid> <ecu.so> <ecu-guid> <n_steps> <TPS> <rpm>
 * Couples the two FMUs for 1 s (INTERFACE.md step order) to reach a consistent operating point,
 * then times n_steps engine doSteps of 10 ms with the inputs held, then n_steps ecu doSteps, and
 * prints "engine_us <x> ecu_us <y>": process CPU time per doStep call (loop overhead included,
 * clock read once per loop).
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env; (void)status; (void)category;
    fprintf(stderr, "[%s] %s\n", name, message);
}

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit;
    fmi2DoStepTYPE *step;
    fmi2SetRealTYPE *set;
    fmi2GetRealTYPE *get;
} Api;

static int load(Api *a, const char *path)
{
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 0; }
    *(void **)&a->instantiate = dlsym(lib, "fmi2Instantiate");
    *(void **)&a->setup = dlsym(lib, "fmi2SetupExperiment");
    *(void **)&a->enter = dlsym(lib, "fmi2EnterInitializationMode");
    *(void **)&a->exit = dlsym(lib, "fmi2ExitInitializationMode");
    *(void **)&a->step = dlsym(lib, "fmi2DoStep");
    *(void **)&a->set = dlsym(lib, "fmi2SetReal");
    *(void **)&a->get = dlsym(lib, "fmi2GetReal");
    return a->instantiate && a->setup && a->enter && a->exit && a->step && a->set && a->get;
}

static double cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    Api e, c;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component ce, cc;
    /* engine: TPS 1, rpm_setpoint 5, rpm_start 17 | fpw 2, SA 3; outputs maf 103, rpm 105, map 104, afr 100 */
    fmi2ValueReference e_init[3] = {1, 5, 17}, e_in[2] = {2, 3}, e_out[4] = {103, 105, 104, 100};
    /* ecu: inputs maf 1, rpm 2, map 3, afr 4; outputs fpw 100, SA 101 */
    fmi2ValueReference c_in[4] = {1, 2, 3, 4}, c_out[2] = {100, 101};
    fmi2Real init[3], y[4], u[2];
    double h = 0.01, t = 0.0, te = 0.0, tc = 0.0, t0;
    long n, k;
    if (argc < 8) { fprintf(stderr, "usage: %s engine.so guid ecu.so guid n TPS rpm\n", argv[0]); return 1; }
    if (!load(&e, argv[1]) || !load(&c, argv[3])) return 2;
    n = atol(argv[5]);
    init[0] = atof(argv[6]);
    init[1] = init[2] = atof(argv[7]);
    ce = e.instantiate("engine", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    cc = c.instantiate("ecu", fmi2CoSimulation, argv[4], "", &cb, fmi2False, fmi2False);
    if (!ce || !cc) return 3;
    if (e.setup(ce, fmi2False, 0, 0, fmi2False, 0) || e.enter(ce) || e.set(ce, e_init, 3, init) || e.exit(ce)) return 4;
    if (e.get(ce, e_out, 4, y)) return 4;
    if (c.setup(cc, fmi2False, 0, 0, fmi2False, 0) || c.enter(cc) || c.set(cc, c_in, 4, y) || c.exit(cc)) return 5;
    for (k = 0; k < 100; k++) {
        if (c.get(cc, c_out, 2, u) || e.set(ce, e_in, 2, u)) return 6;
        if (e.step(ce, t, h, fmi2True)) return 7;
        if (e.get(ce, e_out, 4, y) || c.set(cc, c_in, 4, y)) return 6;
        if (c.step(cc, t, h, fmi2True)) return 8;
        t = (double)(k + 1) * h;
    }
    t0 = cpu_s();
    for (k = 0; k < n; k++)
        if (e.step(ce, t + (double)k * h, h, fmi2True)) return 7;
    te = cpu_s() - t0;
    t0 = cpu_s();
    for (k = 0; k < n; k++)
        if (c.step(cc, t + (double)k * h, h, fmi2True)) return 8;
    tc = cpu_s() - t0;
    printf("engine_us %.4f ecu_us %.4f\n", 1e6 * te / (double)n, 1e6 * tc / (double)n);
    return 0;
}
