/*
 * fmi2_master.h - what a stand-alone FMI 2.0 master written in C (dlopen, its own callbacks, no
 * Python) needs around the FMU's functions: a logger to stderr for fmi2CallbackFunctions, LOAD to
 * look a function up in the FMU's library (return 2 from main when it is missing) and CHECK to
 * call one (return 3 from main when its status is above fmi2Warning).
 *
 * Used by tests/fmus/c_driver/driver.c (the engine FMU without FMPy) and
 * benchmarks/c/run_export_fmu.c (the FMUs of `enginebench export`); not an FMU source (fmus/build.py
 * packs fmus/common and each FMU's folder only).  Expects `void *lib` in the calling scope.
 */
#ifndef FMI2_MASTER_H
#define FMI2_MASTER_H

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list ap;
    (void)env;
    fprintf(stderr, "[%s] %d %s: ", name ? name : "?", (int)status, category ? category : "");
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

#define LOAD(var, sym)                                                              \
    do {                                                                            \
        *(void **)(&var) = dlsym(lib, sym);                                         \
        if (!var) { fprintf(stderr, "missing symbol %s\n", sym); return 2; }       \
    } while (0)

#define CHECK(call)                                                                 \
    do {                                                                            \
        fmi2Status s_ = (call);                                                     \
        if (s_ > fmi2Warning) { fprintf(stderr, "%s failed: %d\n", #call, (int)s_); return 3; } \
    } while (0)

#endif
