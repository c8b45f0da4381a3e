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
 *    with) and OPENBLAS_NUM_THREADS=1 for the interpreter pythonfmu starts;
 * 2. loads pythonfmu's library from its own folder and forwards every FMI call to it;
 * 3. instantiates with logging on, so that an error starting the slave (a missing
 *    package, with what to install) reaches the host's logger whatever its logging
 *    setting, then sets the host's logging setting.
 *
 * The build defines AWE_LIBPYTHON (absolute path), AWE_LIBPYTHON_SONAME, AWE_PYTHONHOME,
 * AWE_PYTHONPATH and PYTHONFMU_LIBRARY (file name).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void *lib = NULL;
static char error[2048];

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
    fmi2Component c = p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation,
                                        functions, visible, fmi2True);
    if (c != NULL && !loggingOn) {
        p_fmi2SetDebugLogging(c, fmi2False, 0, NULL);
    }
    return c;
}

/* The other functions need an instance, hence the library. */
#define CALL(name, ...) return lib ? p_##name(__VA_ARGS__) : fmi2Error

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    CALL(fmi2SetDebugLogging, c, on, n, cat);
}

void fmi2FreeInstance(fmi2Component c)
{
    if (lib) {
        p_fmi2FreeInstance(c);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop)
{
    CALL(fmi2SetupExperiment, c, tolDefined, tol, start, stopDefined, stop);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CALL(fmi2EnterInitializationMode, c); }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { CALL(fmi2ExitInitializationMode, c); }

fmi2Status fmi2Terminate(fmi2Component c) { CALL(fmi2Terminate, c); }

fmi2Status fmi2Reset(fmi2Component c) { CALL(fmi2Reset, c); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    CALL(fmi2GetReal, c, vr, n, v);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[])
{
    CALL(fmi2GetInteger, c, vr, n, v);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[])
{
    CALL(fmi2GetBoolean, c, vr, n, v);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[])
{
    CALL(fmi2GetString, c, vr, n, v);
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

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { CALL(fmi2SetFMUstate, c, s); }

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

fmi2Status fmi2CancelStep(fmi2Component c) { CALL(fmi2CancelStep, c); }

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
