/*
 * Loader of a pythonfmu FMU's library: binaries/linux64/<modelIdentifier>.so of the
 * builtin FMUs (built by orchestrator/interop/fmu_build.py, Linux only).
 *
 * pythonfmu's library (copied next to this one as PYTHONFMU_LIBRARY) calls libpython but
 * does not link it: loaded into a process without Python it fails with "undefined symbol:
 * _Py_NoneStruct". This library has no such symbols. At fmi2Instantiate it
 *
 * 1. loads libpython with RTLD_GLOBAL (so that the extension modules numpy and scipy load
 *    later also find its symbols) if no Python is in the process yet, and then, unless the
 *    host set them, PYTHONHOME, PYTHONPATH (the Python and site-packages the FMU was built
 *    with), OPENBLAS_NUM_THREADS=1 and PYTHONMALLOC=malloc for the interpreter pythonfmu
 *    starts;
 * 2. loads pythonfmu's library from its own folder and forwards every FMI call to it;
 * 3. keeps pythonfmu's logging on and filters its messages itself: warnings and errors
 *    (a missing package, with what to install; numba missing) always reach the host's
 *    logger, other messages only with the host's logging on (fmi2Instantiate's loggingOn,
 *    fmi2SetDebugLogging; categories are not filtered). pythonfmu passes each message
 *    as a format string; it is forwarded as text.
 * 4. answers reads of fixed parameters after initialisation from values it keeps (they
 *    cannot change then): every Integer, Boolean and String variable of these FMUs (the
 *    build checks it) and the Real ones listed in AWE_FIXED_REALS. A master that reads
 *    every variable at every step (libcosim's observers) would otherwise pay three more
 *    calls into Python per step and per FMU, and read every Real parameter through Python.
 *
 * 5. keeps a Python thread state for every host thread that calls it. pythonfmu wraps each
 *    call in PyGILState_Ensure/Release; from a thread without a Python thread state (the
 *    worker threads of libcosim's fixed-step algorithm) that creates and destroys one per
 *    call, with an mmap/munmap of its frame stack each time (measured: about a third of
 *    libcosim's time per step). The first call of such a thread creates one and releases
 *    the GIL at once (PyGILState_Ensure, PyEval_SaveThread); pythonfmu's calls then reuse
 *    it. (One thread state per thread stays until the interpreter ends.)
 * 6. releases pythonfmu's Python state at the exit, before pythonfmu's library would
 *    release it twice. That library keeps the state in a global std::shared_ptr
 *    (pythonfmu 0.7) and releases it in two places: the C++ destructor of the global,
 *    an exit handler registered when the library is loaded, and the library's destructor
 *    function (finalizePythonInterpreter), run by the dynamic loader after every exit
 *    handler. The first frees the state; the second assigns nullptr to the destroyed
 *    shared_ptr, which still holds the freed pointer, and so decrements a count inside
 *    the freed block: a write into the heap's free lists, found later (at the exit, by
 *    whoever frees next: "corrupted double-linked list", SIGABRT) in some runs and
 *    silent in the others. The library is never unloaded before the exit (it has
 *    unique C++ symbols), so it always runs that way. This library calls
 *    finalizePythonInterpreter itself from an exit handler registered after pythonfmu's
 *    library is loaded, hence run before the C++ destructor: the state is released
 *    once, while the global is alive, and both later releases find it empty. So that
 *    the handler is still there at the exit, this library stays loaded once it has
 *    loaded pythonfmu's (a host's dlclose, which fmpy makes after fmi2FreeInstance,
 *    leaves it).
 *
 * The build defines AWE_LIBPYTHON (absolute path), AWE_LIBPYTHON_SONAME, AWE_PYTHONHOME,
 * AWE_PYTHONPATH, PYTHONFMU_LIBRARY (file name), AWE_N_VR (number of value references)
 * and AWE_FIXED_REALS (the fixed Real value references, after a first entry that is none).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void *lib = NULL;
static void (*p_release_python_state)(void) = NULL; /* pythonfmu's finalizePythonInterpreter */

/* The exit handler of item 6 of the header comment. */
static void release_python_state(void)
{
    if (p_release_python_state != NULL) {
        p_release_python_state();
    }
}
static char error[8192];

/* One instance: pythonfmu's, the host's callbacks, the logging switch, the kept values. */
typedef struct {
    fmi2Component real;
    const fmi2CallbackFunctions *host;
    fmi2CallbackFunctions callbacks; /* given to pythonfmu: logger below, env = this */
    int logging_on;
    int initialized;
    char kept[AWE_N_VR];   /* 1: value of this value reference kept */
    fmi2Integer ints[AWE_N_VR]; /* Integer and Boolean values */
    fmi2Real reals[AWE_N_VR];   /* fixed Real values */
    char *strings[AWE_N_VR];
} Instance;

/* fixed_real[vr]: the Real variable vr is a fixed parameter. */
static const fmi2ValueReference fixed_reals[] = {AWE_FIXED_REALS};
static char fixed_real[AWE_N_VR];

/* Python's thread-state functions (resolved once Python is in the process). */
typedef int PyInt0(void);
typedef int PyEnsure(void);
typedef void *PySave(void);
static PyInt0 *py_is_initialized = NULL, *py_gil_check = NULL;
static PyEnsure *py_gil_ensure = NULL;
static PySave *py_save_thread = NULL;
static __thread int pinned = 0;

/* Give the calling thread a Python thread state that outlives pythonfmu's calls. */
static void pin_thread_state(void)
{
    if (pinned) {
        return;
    }
    if (py_is_initialized == NULL) {
        py_is_initialized = (PyInt0 *)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
        py_gil_check = (PyInt0 *)dlsym(RTLD_DEFAULT, "PyGILState_Check");
        py_gil_ensure = (PyEnsure *)dlsym(RTLD_DEFAULT, "PyGILState_Ensure");
        py_save_thread = (PySave *)dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    }
    if (py_is_initialized == NULL || py_gil_check == NULL || py_gil_ensure == NULL ||
        py_save_thread == NULL || !py_is_initialized()) {
        return;
    }
    pinned = 1;
    if (py_gil_check()) {
        return; /* the caller holds the GIL (its own thread state): leave it so */
    }
    py_gil_ensure(); /* a thread state for this thread, and the GIL */
    py_save_thread(); /* the GIL released, the thread state kept */
}

static void forget(Instance *in)
{
    memset(in->kept, 0, sizeof in->kept);
    for (int i = 0; i < AWE_N_VR; i++) {
        free(in->strings[i]);
        in->strings[i] = NULL;
    }
}

static const char *status_category(fmi2Status s)
{
    switch (s) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static void filter_log(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                       fmi2String category, fmi2String message, ...)
{
    Instance *in = (Instance *)env;
    if (in->host == NULL || in->host->logger == NULL) {
        return;
    }
    if (in->logging_on || status != fmi2OK) {
        in->host->logger(in->host->componentEnvironment, name, status,
                         category ? category : status_category(status), "%s", message);
    }
}

#define POINTER(name) static name##TYPE *p_##name = NULL;
POINTER(fmi2SetDebugLogging)
POINTER(fmi2Instantiate)
POINTER(fmi2FreeInstance)
POINTER(fmi2SetupExperiment)
POINTER(fmi2EnterInitializationMode)
POINTER(fmi2ExitInitializationMode)
POINTER(fmi2Terminate)
POINTER(fmi2Reset)
POINTER(fmi2GetReal)
POINTER(fmi2GetInteger)
POINTER(fmi2GetBoolean)
POINTER(fmi2GetString)
POINTER(fmi2SetReal)
POINTER(fmi2SetInteger)
POINTER(fmi2SetBoolean)
POINTER(fmi2SetString)
POINTER(fmi2GetFMUstate)
POINTER(fmi2SetFMUstate)
POINTER(fmi2FreeFMUstate)
POINTER(fmi2SerializedFMUstateSize)
POINTER(fmi2SerializeFMUstate)
POINTER(fmi2DeSerializeFMUstate)
POINTER(fmi2GetDirectionalDerivative)
POINTER(fmi2SetRealInputDerivatives)
POINTER(fmi2GetRealOutputDerivatives)
POINTER(fmi2DoStep)
POINTER(fmi2CancelStep)
POINTER(fmi2GetStatus)
POINTER(fmi2GetRealStatus)
POINTER(fmi2GetIntegerStatus)
POINTER(fmi2GetBooleanStatus)
POINTER(fmi2GetStringStatus)

#define RESOLVE(name)                                                   \
    p_##name = (name##TYPE *)dlsym(lib, #name);                         \
    if (p_##name == NULL) {                                             \
        snprintf(error, sizeof error, "%s has no %s", path, #name);    \
        return 0;                                                       \
    }

/* Load libpython (if needed) and pythonfmu's library; 0 with `error` set on failure. */
static int load(void)
{
    if (lib != NULL) {
        return 1;
    }
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) { /* no Python in the process */
        void *py = dlopen(AWE_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL);
        if (py == NULL) {
            py = dlopen(AWE_LIBPYTHON_SONAME, RTLD_NOW | RTLD_GLOBAL);
        }
        if (py == NULL) {
            snprintf(error, sizeof error,
                     "cannot load the Python library (%s, or %s on the library path): %s; "
                     "the FMU needs the shared libpython of the Python it was built with",
                     AWE_LIBPYTHON, AWE_LIBPYTHON_SONAME, dlerror());
            return 0;
        }
        setenv("PYTHONHOME", AWE_PYTHONHOME, 0);
        setenv("PYTHONPATH", AWE_PYTHONPATH, 0);
        setenv("OPENBLAS_NUM_THREADS", "1", 0);
        /* Python's small-object allocator off: with it, the shutdown of the interpreter
           pythonfmu starts (Py_FinalizeEx at exit) crashed a C host after the platform
           FMU, every time; with the system allocator it never did (measured). */
        setenv("PYTHONMALLOC", "malloc", 0);
    }
    Dl_info info;
    char path[4096];
    if (dladdr((void *)&load, &info) == 0 || info.dli_fname == NULL) {
        snprintf(error, sizeof error, "cannot find the FMU's binaries folder");
        return 0;
    }
    const char *slash = strrchr(info.dli_fname, '/');
    size_t n = slash ? (size_t)(slash - info.dli_fname + 1) : 0;
    if (n + strlen(PYTHONFMU_LIBRARY) + 1 > sizeof path) {
        snprintf(error, sizeof error, "path of the FMU's binaries folder too long");
        return 0;
    }
    memcpy(path, info.dli_fname, n);
    strcpy(path + n, PYTHONFMU_LIBRARY);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        snprintf(error, sizeof error, "cannot load %s: %s", path, dlerror());
        return 0;
    }
    for (size_t i = 1; i < sizeof fixed_reals / sizeof fixed_reals[0]; i++) {
        if (fixed_reals[i] < AWE_N_VR) {
            fixed_real[fixed_reals[i]] = 1;
        }
    }
    RESOLVE(fmi2SetDebugLogging)
    RESOLVE(fmi2Instantiate)
    RESOLVE(fmi2FreeInstance)
    RESOLVE(fmi2SetupExperiment)
    RESOLVE(fmi2EnterInitializationMode)
    RESOLVE(fmi2ExitInitializationMode)
    RESOLVE(fmi2Terminate)
    RESOLVE(fmi2Reset)
    RESOLVE(fmi2GetReal)
    RESOLVE(fmi2GetInteger)
    RESOLVE(fmi2GetBoolean)
    RESOLVE(fmi2GetString)
    RESOLVE(fmi2SetReal)
    RESOLVE(fmi2SetInteger)
    RESOLVE(fmi2SetBoolean)
    RESOLVE(fmi2SetString)
    RESOLVE(fmi2GetFMUstate)
    RESOLVE(fmi2SetFMUstate)
    RESOLVE(fmi2FreeFMUstate)
    RESOLVE(fmi2SerializedFMUstateSize)
    RESOLVE(fmi2SerializeFMUstate)
    RESOLVE(fmi2DeSerializeFMUstate)
    RESOLVE(fmi2GetDirectionalDerivative)
    RESOLVE(fmi2SetRealInputDerivatives)
    RESOLVE(fmi2GetRealOutputDerivatives)
    RESOLVE(fmi2DoStep)
    RESOLVE(fmi2CancelStep)
    RESOLVE(fmi2GetStatus)
    RESOLVE(fmi2GetRealStatus)
    RESOLVE(fmi2GetIntegerStatus)
    RESOLVE(fmi2GetBooleanStatus)
    RESOLVE(fmi2GetStringStatus)
    /* item 6 of the header comment (absent from a pythonfmu without the global state) */
    p_release_python_state = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    if (p_release_python_state != NULL &&
        dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) != NULL) {
        atexit(release_python_state);
    }
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    if (!load()) {
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal,
                              "logStatusFatal", "%s", error);
        }
        return NULL;
    }
    Instance *in = calloc(1, sizeof *in);
    if (in == NULL) {
        return NULL;
    }
    in->host = functions;
    if (functions != NULL) {
        in->callbacks = *functions;
    }
    in->callbacks.logger = filter_log;
    in->callbacks.componentEnvironment = in;
    in->logging_on = loggingOn;
    in->real = p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation,
                                 &in->callbacks, visible, fmi2True);
    if (in->real == NULL) {
        free(in);
        return NULL;
    }
    return in;
}

/* The other functions need an instance, hence the library. */
#define REAL(c) (((Instance *)(c))->real)
#define CALL(name, c, ...)                                 \
    pin_thread_state();                                    \
    return c ? p_##name(REAL(c), __VA_ARGS__) : fmi2Error
#define CALL0(name, c)                  \
    pin_thread_state();                 \
    return c ? p_##name(REAL(c)) : fmi2Error

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)n;
    (void)cat;
    if (c == NULL) {
        return fmi2Error;
    }
    ((Instance *)c)->logging_on = on;
    return fmi2OK;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c != NULL) {
        p_fmi2FreeInstance(REAL(c));
        forget((Instance *)c);
        free(c);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop)
{
    CALL(fmi2SetupExperiment, c, tolDefined, tol, start, stopDefined, stop);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CALL0(fmi2EnterInitializationMode, c); }

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    pin_thread_state();
    if (c == NULL) {
        return fmi2Error;
    }
    fmi2Status status = p_fmi2ExitInitializationMode(REAL(c));
    ((Instance *)c)->initialized = status == fmi2OK || status == fmi2Warning;
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) { CALL0(fmi2Terminate, c); }

fmi2Status fmi2Reset(fmi2Component c)
{
    if (c == NULL) {
        return fmi2Error;
    }
    ((Instance *)c)->initialized = 0;
    forget((Instance *)c);
    return p_fmi2Reset(REAL(c));
}

/* Largest request split into kept and asked values without allocating. */
#define SPLIT_MAX 1024

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    pin_thread_state();
    if (c == NULL) {
        return fmi2Error;
    }
    Instance *in = (Instance *)c;
    if (!in->initialized || n > SPLIT_MAX) {
        return p_fmi2GetReal(in->real, vr, n, v);
    }
    size_t n_fixed = 0, n_new = 0;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < AWE_N_VR && fixed_real[vr[i]]) {
            n_fixed++;
            n_new += !in->kept[vr[i]];
        }
    }
    if (n_fixed == 0 || n_new > 0) { /* nothing kept to use: ask, and keep the fixed ones */
        fmi2Status status = p_fmi2GetReal(in->real, vr, n, v);
        if (status == fmi2OK && n_fixed > 0) {
            for (size_t i = 0; i < n; i++) {
                if (vr[i] < AWE_N_VR && fixed_real[vr[i]]) {
                    in->reals[vr[i]] = v[i];
                    in->kept[vr[i]] = 1;
                }
            }
        }
        return status;
    }
    fmi2ValueReference ask[SPLIT_MAX];
    fmi2Real got[SPLIT_MAX];
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < AWE_N_VR && fixed_real[vr[i]]) {
            v[i] = in->reals[vr[i]];
        } else {
            ask[m++] = vr[i];
        }
    }
    if (m == 0) {
        return fmi2OK;
    }
    fmi2Status status = p_fmi2GetReal(in->real, ask, m, got);
    for (size_t i = 0, j = 0; i < n; i++) {
        if (!(vr[i] < AWE_N_VR && fixed_real[vr[i]])) {
            v[i] = got[j++];
        }
    }
    return status;
}

/* Whether every value reference of the request is kept (after initialisation). */
static int all_kept(const Instance *in, const fmi2ValueReference vr[], size_t n)
{
    if (!in->initialized) {
        return 0;
    }
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= AWE_N_VR || !in->kept[vr[i]]) {
            return 0;
        }
    }
    return 1;
}

static fmi2Status get_ints(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                           fmi2Integer v[], int boolean)
{
    pin_thread_state();
    if (c == NULL) {
        return fmi2Error;
    }
    Instance *in = (Instance *)c;
    if (all_kept(in, vr, n)) {
        for (size_t i = 0; i < n; i++) {
            v[i] = in->ints[vr[i]];
        }
        return fmi2OK;
    }
    fmi2Status status = boolean ? p_fmi2GetBoolean(in->real, vr, n, (fmi2Boolean *)v)
                                : p_fmi2GetInteger(in->real, vr, n, v);
    if (status == fmi2OK && in->initialized) {
        for (size_t i = 0; i < n; i++) {
            if (vr[i] < AWE_N_VR) {
                in->ints[vr[i]] = v[i];
                in->kept[vr[i]] = 1;
            }
        }
    }
    return status;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[])
{
    return get_ints(c, vr, n, v, 0);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[])
{
    return get_ints(c, vr, n, (fmi2Integer *)v, 1);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[])
{
    pin_thread_state();
    if (c == NULL) {
        return fmi2Error;
    }
    Instance *in = (Instance *)c;
    if (all_kept(in, vr, n)) {
        for (size_t i = 0; i < n; i++) {
            v[i] = in->strings[vr[i]];
        }
        return fmi2OK;
    }
    fmi2Status status = p_fmi2GetString(in->real, vr, n, v);
    if (status == fmi2OK && in->initialized) {
        for (size_t i = 0; i < n; i++) {
            if (vr[i] < AWE_N_VR && v[i] != NULL) {
                char *copy = strdup(v[i]);
                if (copy == NULL) {
                    continue;
                }
                free(in->strings[vr[i]]);
                in->strings[vr[i]] = copy;
                in->kept[vr[i]] = 1;
                v[i] = copy;
            }
        }
    }
    return status;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[])
{
    CALL(fmi2SetReal, c, vr, n, v);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[])
{
    CALL(fmi2SetInteger, c, vr, n, v);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[])
{
    CALL(fmi2SetBoolean, c, vr, n, v);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[])
{
    CALL(fmi2SetString, c, vr, n, v);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { CALL(fmi2GetFMUstate, c, s); }

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    if (c != NULL) {
        forget((Instance *)c); /* the kept values are read again */
    }
    CALL(fmi2SetFMUstate, c, s);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { CALL(fmi2FreeFMUstate, c, s); }

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    CALL(fmi2SerializedFMUstateSize, c, s, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size)
{
    CALL(fmi2SerializeFMUstate, c, s, b, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size,
                                   fmi2FMUstate *s)
{
    CALL(fmi2DeSerializeFMUstate, c, b, size, s);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{
    CALL(fmi2GetDirectionalDerivative, c, u, nu, z, nz, dv, dz);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    CALL(fmi2SetRealInputDerivatives, c, vr, n, order, v);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real v[])
{
    CALL(fmi2GetRealOutputDerivatives, c, vr, n, order, v);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    CALL(fmi2DoStep, c, t, h, noSetPrior);
}

fmi2Status fmi2CancelStep(fmi2Component c) { CALL0(fmi2CancelStep, c); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{
    CALL(fmi2GetStatus, c, s, v);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    CALL(fmi2GetRealStatus, c, s, v);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
    CALL(fmi2GetIntegerStatus, c, s, v);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    CALL(fmi2GetBooleanStatus, c, s, v);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
    CALL(fmi2GetStringStatus, c, s, v);
}
