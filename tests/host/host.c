/*
 * host: a minimal FMI 2.0 co-simulation host in C (no Python), to prove that an FMU's
 * shared library can be driven by a non-Python program.
 *
 *   host LIBRARY GUID RESOURCE_URI STEP N_STEPS [set VR=VALUE]... [get VR]... [fast-exit]
 *
 * Loads LIBRARY with dlopen, resolves the fmi2 functions with dlsym, instantiates a
 * co-simulation instance, sets the given Real values before initialisation (parameters
 * and inputs, held constant), initialises, does N_STEPS steps of STEP seconds from t = 0
 * and prints one CSV line per communication point (t = k * STEP from an integer
 * counter): the time, then the requested Real variables. Exit code 0 on success, 1 on
 * a usage error, 2 when a library or symbol cannot be loaded, 3 when an FMI call fails.
 *
 * fast-exit: after fmi2FreeInstance, end with _exit(0) instead of returning from main,
 * skipping the shared libraries' exit-time destructors. pythonfmu's library (0.7)
 * releases its global Python state twice there: the C++ destructor of the global frees
 * it, then its destructor function finalizePythonInterpreter decrements a count inside
 * the freed block (valgrind shows the access), and glibc may then abort whoever frees
 * memory next ("free(): corrupted unsorted chunks"), after all results were written
 * (docs/reliability.md, rule (k)). The builtin FMUs' loader releases the state once
 * before both; a plain pythonfmu FMU in a C host should end this way.
 */

#include <dlfcn.h>
#include <unistd.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_VARS 64

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s|%d|%s] ", instance ? instance : "?", (int)status,
            category ? category : "");
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static void *sym(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "host: symbol %s not found: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}

#define CHECK(call, what)                                                       \
    do {                                                                        \
        fmi2Status st_ = (call);                                                \
        if (st_ > fmi2Warning) {                                                \
            fprintf(stderr, "host: %s failed with status %d\n", what, (int)st_); \
            return 3;                                                           \
        }                                                                       \
    } while (0)

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr, "usage: %s LIBRARY GUID RESOURCE_URI STEP N_STEPS "
                        "[set VR=VALUE]... [get VR]...\n", argv[0]);
        return 1;
    }
    const char *library = argv[1], *guid = argv[2], *resources = argv[3];
    double step = atof(argv[4]);
    long n_steps = atol(argv[5]);
    fmi2ValueReference set_vr[MAX_VARS], get_vr[MAX_VARS];
    fmi2Real set_val[MAX_VARS], get_val[MAX_VARS];
    size_t n_set = 0, n_get = 0;
    int fast_exit = 0;
    for (int i = 6; i < argc; i += 2) {
        if (strcmp(argv[i], "fast-exit") == 0) {
            fast_exit = 1;
            i -= 1;
            continue;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "host: %s needs an argument\n", argv[i]);
            return 1;
        }
        if (strcmp(argv[i], "set") == 0 && n_set < MAX_VARS) {
            unsigned vr;
            double value;
            if (sscanf(argv[i + 1], "%u=%lf", &vr, &value) != 2) {
                fprintf(stderr, "host: bad 'set %s' (expected VR=VALUE)\n", argv[i + 1]);
                return 1;
            }
            set_vr[n_set] = vr;
            set_val[n_set++] = value;
        } else if (strcmp(argv[i], "get") == 0 && n_get < MAX_VARS) {
            get_vr[n_get++] = (fmi2ValueReference)strtoul(argv[i + 1], NULL, 10);
        } else {
            fprintf(stderr, "host: unexpected argument %s\n", argv[i]);
            return 1;
        }
    }
    if (!(step > 0.0) || n_steps < 0) {
        fprintf(stderr, "host: STEP must be positive and N_STEPS >= 0\n");
        return 1;
    }

    void *lib = dlopen(library, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "host: cannot load %s: %s\n", library, dlerror());
        return 2;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)sym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)sym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter_init =
        (fmi2EnterInitializationModeTYPE *)sym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init =
        (fmi2ExitInitializationModeTYPE *)sym(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)sym(lib, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)sym(lib, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)sym(lib, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)sym(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)sym(lib, "fmi2FreeInstance");
    fmi2GetVersionTYPE *get_version = (fmi2GetVersionTYPE *)sym(lib, "fmi2GetVersion");

    if (strcmp(get_version(), "2.0") != 0) {
        fprintf(stderr, "host: not an FMI 2.0 library (version %s)\n", get_version());
        return 2;
    }
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c =
        instantiate("host", fmi2CoSimulation, guid, resources, &callbacks, fmi2False, fmi2False);
    if (c == NULL) {
        fprintf(stderr, "host: fmi2Instantiate failed\n");
        return 3;
    }
    CHECK(setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    if (n_set) CHECK(set_real(c, set_vr, n_set, set_val), "fmi2SetReal");
    CHECK(enter_init(c), "fmi2EnterInitializationMode");
    CHECK(exit_init(c), "fmi2ExitInitializationMode");
    for (long k = 0; k <= n_steps; k++) {
        double t = (double)k * step;
        if (n_get) CHECK(get_real(c, get_vr, n_get, get_val), "fmi2GetReal");
        printf("%.17g", t);
        for (size_t j = 0; j < n_get; j++) printf(",%.17g", get_val[j]);
        putchar('\n');
        if (k == n_steps) break;
        CHECK(do_step(c, t, step, fmi2True), "fmi2DoStep");
    }
    fflush(stdout);
    CHECK(terminate(c), "fmi2Terminate");
    free_instance(c);
    if (fast_exit) {
        fflush(stderr);
        _exit(0);
    }
    dlclose(lib);
    return 0;
}
