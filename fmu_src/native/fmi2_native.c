/*
 * The project's own FMI 2.0 Co-Simulation layer for a pythonfmu slave (see docs/native-fmi.md).
 *
 * Why it exists: the stock PythonFMU export library needs the host to be a Python process,
 * crosses into Python on every call and crashes some hosts at unload. This layer
 *   - loads anywhere: the Python C API is resolved at run time (dlsym); when the host has no
 *     interpreter, the libpython recorded at build time is loaded (RTLD_GLOBAL) and started;
 *   - never finalizes an interpreter and owns no C++ static objects, so fmi2FreeInstance,
 *     dlclose and process exit have nothing to tear down twice;
 *   - keeps the hot path native: fmi2SetReal of inputs, fmi2DoStep and fmi2GetReal run on
 *     buffers the slave shares with this layer and call the slave's compiled step directly
 *     (a C function pointer, e.g. a numba cfunc), without the GIL;
 *   - returns real statuses (fmi2Error, fmi2Discard) that the slave reports through the
 *     Python bridge module (fmu_src/native/fmi2_bridge.py), which also owns the messages.
 * Everything not on the hot path (instantiate, parameters, initialization, states, reset and
 * every unusual call) goes to the bridge, which decides the status and refreshes the shared
 * "hot" table below.
 */
#define _GNU_SOURCE /* dladdr */
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "fmi2Functions.h"

/* ---------------------------------------------------------------------------------------- */
/* The Python C API, resolved at run time (no link-time dependency on libpython).             */

typedef struct PyObj PyObject; /* opaque: only ever handled through API functions */
typedef intptr_t Py_ssize_t_;
typedef int PyGILState_STATE_;

static struct {
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    void *(*SaveThread)(void);
    PyGILState_STATE_ (*GILStateEnsure)(void);
    void (*GILStateRelease)(PyGILState_STATE_);
    void (*SetPythonHome)(const wchar_t *);
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    PyObject *(*ImportModule)(const char *);
    PyObject *(*CallMethod)(PyObject *, const char *, const char *, ...);
    long long (*LongAsLongLong)(PyObject *);
    PyObject *(*SysGetObject)(const char *);
    int (*ListInsert)(PyObject *, Py_ssize_t_, PyObject *);
    int (*ListAppend)(PyObject *, PyObject *);
    int (*SequenceContains)(PyObject *, PyObject *);
    PyObject *(*UnicodeDecodeFSDefault)(const char *);
    void (*IncRef)(PyObject *);
    void (*DecRef)(PyObject *);
    PyObject *(*ErrOccurred)(void);
    void (*ErrPrint)(void);
    PyObject *(*BytesFromStringAndSize)(const char *, Py_ssize_t_);
    int (*BytesAsStringAndSize)(PyObject *, char **, Py_ssize_t_ *);
    PyObject *None;
} py;

/* ---------------------------------------------------------------------------------------- */
/* The table the slave and this layer share (mirrored field by field in fmi2_bridge.py: HOT). */

#define HOT_MAX_INPUTS 8
/* The slave's compiled step: advance ``state`` to t1 with ``inputs`` reached at t1, write the
 * outputs; 0 = OK, anything else = failed (the slave's ``step_failed`` explains it). */
typedef int32_t (*hot_step_fn)(double t1, double *inputs, double *state, double *out, double *fdata,
                               int64_t n_fdata, int64_t *idata, int64_t n_idata, double *fwork,
                               int64_t *iwork, double *ctrl);
typedef struct {
    int64_t ready; /* 1: setReal of inputs, doStep and getReal may run here */
    int64_t error; /* 1: latched fmi2Error; every call but reset/free/setFMUstate answers Error */
    double time;   /* the slave's current time (s) */
    hot_step_fn step;
    double *real; /* values of all Real variables, indexed by valueReference */
    int64_t n_real;
    int64_t n_inputs;
    int64_t input_vr[HOT_MAX_INPUTS];
    double input_lo[HOT_MAX_INPUTS];
    double input_hi[HOT_MAX_INPUTS];
    double input_quiet_hi[HOT_MAX_INPUTS]; /* above it the bridge steps (it has a warning to give) */
    double *inputs;                        /* the inputs as the step takes them (contiguous) */
    double *out;
    double *state;
    double *backup;
    int64_t n_state;
    double *fdata;
    int64_t n_fdata;
    int64_t *idata;
    int64_t n_idata;
    double *fwork;
    int64_t *iwork;
    double *ctrl;
} Hot;

typedef struct {
    Hot hot; /* first: the bridge writes it through its address */
    PyObject *py; /* the bridge's instance object */
    fmi2CallbackFunctions cb;
    char *name;
    fmi2Status last_step_status;
} Instance;

/* ---------------------------------------------------------------------------------------- */
/* Logging: every message the bridge produces comes through here.                             */

static void log_raw(Instance *inst, fmi2Status status, const char *category, const char *msg) {
    if (inst == NULL || inst->cb.logger == NULL) return;
    /* The message goes as the format itself, '%' doubled: loggers written in languages that cannot
     * read C varargs (fmpy's ctypes callback) see only the format. */
    size_t n = strlen(msg), extra = 0;
    for (size_t i = 0; i < n; i++) extra += msg[i] == '%';
    char *fmt = malloc(n + extra + 1), *o = fmt;
    if (fmt == NULL) return;
    for (size_t i = 0; i < n; i++) {
        *o++ = msg[i];
        if (msg[i] == '%') *o++ = '%';
    }
    *o = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, category, fmt);
    free(fmt);
}

/* Called by the bridge (through ctypes, with the GIL held). */
static void bridge_log(void *c_inst, int64_t status, const char *category, const char *msg) {
    log_raw((Instance *)c_inst, (fmi2Status)status, category ? category : "logAll", msg ? msg : "");
}

static void log_msg(Instance *inst, fmi2Status status, const char *fmt, ...) {
    char buf[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log_raw(inst, status, status >= fmi2Error ? "logStatusError" : "logAll", buf);
}

/* ---------------------------------------------------------------------------------------- */
/* Finding and starting Python.                                                               */

static pthread_mutex_t g_init_lock = PTHREAD_MUTEX_INITIALIZER;
static int g_python_ready = 0;
static char g_python_error[1024] = "";

static int resolve_api(void *h) {
#define SYM(field, name)                                                                           \
    do {                                                                                           \
        *(void **)(&py.field) = dlsym(h, name);                                                    \
        if (py.field == NULL) {                                                                    \
            snprintf(g_python_error, sizeof g_python_error, "Python C API symbol %s not found", name); \
            return 0;                                                                              \
        }                                                                                          \
    } while (0)
    SYM(IsInitialized, "Py_IsInitialized");
    SYM(InitializeEx, "Py_InitializeEx");
    SYM(SaveThread, "PyEval_SaveThread");
    SYM(GILStateEnsure, "PyGILState_Ensure");
    SYM(GILStateRelease, "PyGILState_Release");
    SYM(SetPythonHome, "Py_SetPythonHome");
    SYM(DecodeLocale, "Py_DecodeLocale");
    SYM(ImportModule, "PyImport_ImportModule");
    SYM(CallMethod, "PyObject_CallMethod");
    SYM(LongAsLongLong, "PyLong_AsLongLong");
    SYM(SysGetObject, "PySys_GetObject");
    SYM(ListInsert, "PyList_Insert");
    SYM(ListAppend, "PyList_Append");
    SYM(SequenceContains, "PySequence_Contains");
    SYM(UnicodeDecodeFSDefault, "PyUnicode_DecodeFSDefault");
    SYM(IncRef, "Py_IncRef");
    SYM(DecRef, "Py_DecRef");
    SYM(ErrOccurred, "PyErr_Occurred");
    SYM(ErrPrint, "PyErr_Print");
    SYM(BytesFromStringAndSize, "PyBytes_FromStringAndSize");
    SYM(BytesAsStringAndSize, "PyBytes_AsString" "AndSize");
    SYM(None, "_Py_NoneStruct");
#undef SYM
    return 1;
}

/* resources/fmi2native.txt: key=value lines written by build_fmu.py. */
#define MAX_CONFIG_LINES 256
typedef struct {
    char *lines[MAX_CONFIG_LINES];
    int n;
} Config;

static void config_free(Config *c) {
    for (int i = 0; i < c->n; i++) free(c->lines[i]);
    c->n = 0;
}

static int config_read(const char *resources, Config *c) {
    char path[4096];
    snprintf(path, sizeof path, "%s/fmi2native.txt", resources);
    FILE *f = fopen(path, "r");
    c->n = 0;
    if (f == NULL) return 0;
    char line[8192];
    while (c->n < MAX_CONFIG_LINES && fgets(line, sizeof line, f)) {
        size_t len = strlen(line);
        while (len && (line[len - 1] == '\n' || line[len - 1] == '\r')) line[--len] = '\0';
        if (len) c->lines[c->n++] = strdup(line);
    }
    fclose(f);
    return 1;
}

static const char *config_get(const Config *c, const char *key, int index) {
    size_t klen = strlen(key);
    for (int i = 0; i < c->n; i++) {
        if (strncmp(c->lines[i], key, klen) == 0 && c->lines[i][klen] == '=') {
            if (index-- == 0) return c->lines[i] + klen + 1;
        }
    }
    return NULL;
}

/* Add a directory to sys.path (at the front or the back) unless it is there. GIL held. */
static void sys_path_add(const char *dir, int front) {
    PyObject *path = py.SysGetObject("path"); /* borrowed */
    PyObject *s = py.UnicodeDecodeFSDefault(dir);
    if (path != NULL && s != NULL && py.SequenceContains(path, s) == 0) {
        if (front)
            py.ListInsert(path, 0, s);
        else
            py.ListAppend(path, s);
    }
    if (s) py.DecRef(s);
    if (py.ErrOccurred()) py.ErrPrint();
}

/* Make sure an interpreter runs in this process; 1 on success. Serialized by g_init_lock. */
static int ensure_python(const Config *cfg) {
    if (g_python_ready) return 1;
    void *self = dlopen(NULL, RTLD_NOW);
    int have = self != NULL && dlsym(self, "Py_IsInitialized") != NULL;
    void *h = self;
    if (!have) { /* no interpreter in the process: load the one recorded at build time */
        const char *lib = config_get(cfg, "libpython", 0);
        if (lib == NULL) {
            snprintf(g_python_error, sizeof g_python_error,
                     "the host process has no Python interpreter and fmi2native.txt names no libpython");
            return 0;
        }
        h = dlopen(lib, RTLD_NOW | RTLD_GLOBAL); /* never closed: Python cannot be unloaded */
        if (h == NULL) {
            snprintf(g_python_error, sizeof g_python_error, "cannot load %s: %s", lib, dlerror());
            return 0;
        }
    }
    if (!resolve_api(h)) return 0;
    if (!py.IsInitialized()) {
        const char *home = config_get(cfg, "home", 0);
        if (home != NULL) {
            /* Without it an embedded interpreter may take the prefix of another python on PATH. */
            wchar_t *w = py.DecodeLocale(home, NULL);
            if (w != NULL) py.SetPythonHome(w); /* kept for the process lifetime, as required */
        }
        py.InitializeEx(0); /* no signal handlers: the host owns them */
        for (int i = 0;; i++) {
            const char *p = config_get(cfg, "path", i);
            if (p == NULL) break;
            sys_path_add(p, 0);
        }
        /* Release the GIL: every call below takes it with PyGILState_Ensure, from any thread.
         * This interpreter is never finalized (numba, numpy and LLVM do not survive that, and the
         * process may still hold objects of it); it ends with the process. */
        py.SaveThread();
    }
    g_python_ready = 1;
    return 1;
}

/* ---------------------------------------------------------------------------------------- */
/* Calling the bridge.                                                                        */

/* The status an int result stands for (a failed call is Error: the bridge catches everything,
 * so this means the bridge itself is broken). GIL held. */
static fmi2Status status_of(Instance *inst, PyObject *r, const char *what) {
    if (r == NULL) {
        log_msg(inst, fmi2Error, "%s: the FMU's Python bridge failed (traceback on stderr)", what);
        py.ErrPrint();
        inst->hot.error = 1;
        return fmi2Error;
    }
    long long s = py.LongAsLongLong(r);
    py.DecRef(r);
    if (py.ErrOccurred()) {
        py.ErrPrint();
        inst->hot.error = 1;
        return fmi2Error;
    }
    return (fmi2Status)s;
}

#define GIL_CALL(inst, what, fmt, ...)                                                             \
    ({                                                                                             \
        PyGILState_STATE_ g__ = py.GILStateEnsure();                                               \
        fmi2Status s__ = status_of((inst), py.CallMethod((inst)->py, (what), (fmt), __VA_ARGS__),  \
                                   (what));                                                        \
        py.GILStateRelease(g__);                                                                   \
        s__;                                                                                       \
    })
#define GIL_CALL0(inst, what)                                                                      \
    ({                                                                                             \
        PyGILState_STATE_ g__ = py.GILStateEnsure();                                               \
        fmi2Status s__ = status_of((inst), py.CallMethod((inst)->py, (what), NULL), (what));       \
        py.GILStateRelease(g__);                                                                   \
        s__;                                                                                       \
    })

/* ---------------------------------------------------------------------------------------- */
/* Small helpers.                                                                             */

static char *resources_from_uri(const char *uri) {
    if (uri == NULL) return NULL;
    const char *p = uri;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    char *out = malloc(strlen(p) + 1), *o = out;
    for (; *p; p++) { /* percent-decoding */
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            *o++ = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = '\0';
    size_t n = strlen(out);
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    return out;
}

/* resources/ of the FMU this library was unpacked with (binaries/<platform>/<id>.so). */
static char *resources_from_library(void) {
    Dl_info info;
    if (!dladdr((void *)&resources_from_library, &info) || info.dli_fname == NULL) return NULL;
    char *path = strdup(info.dli_fname);
    for (int up = 0; up < 3; up++) {
        char *slash = strrchr(path, '/');
        if (slash == NULL) {
            free(path);
            return NULL;
        }
        *slash = '\0';
    }
    char *out = malloc(strlen(path) + 16);
    sprintf(out, "%s/resources", path);
    free(path);
    return out;
}

static int file_exists(const char *dir, const char *name) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "r");
    if (f) fclose(f);
    return f != NULL;
}

#define INST(c) ((Instance *)(c))
#define REFUSE_IF_ERROR(inst, what)                                                                \
    do {                                                                                           \
        if ((inst)->hot.error) {                                                                   \
            log_msg((inst), fmi2Error, "%s refused: the instance is in the error state; call fmi2Reset", (what)); \
            return fmi2Error;                                                                      \
        }                                                                                          \
    } while (0)

/* ---------------------------------------------------------------------------------------- */
/* FMI 2.0: inquiry, life cycle.                                                              */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                          fmi2String resourceLocation,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean loggingOn) {
    Instance tmp = {0};
    if (functions != NULL) tmp.cb = *functions;
    tmp.name = (char *)(instanceName ? instanceName : "");
    if (fmuType != fmi2CoSimulation) {
        log_msg(&tmp, fmi2Error, "fmi2Instantiate: this FMU supports Co-Simulation only");
        return NULL;
    }
    char *res = resources_from_uri(resourceLocation);
    if (res == NULL || !file_exists(res, "fmi2native.txt")) {
        free(res); /* a master that gives no (or a wrong) location: the unpacked FMU's own */
        res = resources_from_library();
    }
    Config cfg = {0};
    if (res == NULL || !config_read(res, &cfg)) {
        log_msg(&tmp, fmi2Error, "fmi2Instantiate: resources/fmi2native.txt not found (resourceLocation %s)",
                resourceLocation ? resourceLocation : "(null)");
        free(res);
        return NULL;
    }
    pthread_mutex_lock(&g_init_lock);
    int ok = ensure_python(&cfg);
    pthread_mutex_unlock(&g_init_lock);
    if (!ok) {
        log_msg(&tmp, fmi2Error, "fmi2Instantiate: no Python interpreter: %s", g_python_error);
        config_free(&cfg);
        free(res);
        return NULL;
    }
    const char *bridge = config_get(&cfg, "bridge", 0);
    const char *slave_module = config_get(&cfg, "slave_module", 0);
    Instance *inst = calloc(1, sizeof(Instance));
    inst->cb = tmp.cb;
    inst->name = strdup(tmp.name);
    PyGILState_STATE_ g = py.GILStateEnsure();
    sys_path_add(res, 1);
    PyObject *mod = bridge ? py.ImportModule(bridge) : NULL;
    if (mod == NULL) {
        log_msg(inst, fmi2Error, "fmi2Instantiate: cannot import the FMU's Python bridge %s from %s "
                "(traceback on stderr)", bridge ? bridge : "(unnamed)", res);
        if (py.ErrOccurred()) py.ErrPrint();
    } else {
        inst->py = py.CallMethod(mod, "instantiate", "KKKssssii", (unsigned long long)(uintptr_t)&inst->hot,
                                 (unsigned long long)(uintptr_t)inst,
                                 (unsigned long long)(uintptr_t)&bridge_log, slave_module ? slave_module : "",
                                 inst->name, guid ? guid : "", res, (int)visible, (int)loggingOn);
        if (inst->py == NULL && py.ErrOccurred()) py.ErrPrint();
        if (inst->py == py.None) { /* the bridge logged why */
            py.DecRef(inst->py);
            inst->py = NULL;
        }
        py.DecRef(mod);
    }
    py.GILStateRelease(g);
    config_free(&cfg);
    free(res);
    if (inst->py == NULL) {
        free(inst->name);
        free(inst);
        return NULL;
    }
    return inst;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = INST(c);
    if (inst == NULL) return;
    PyGILState_STATE_ g = py.GILStateEnsure();
    PyObject *r = py.CallMethod(inst->py, "free", NULL);
    if (r) py.DecRef(r);
    else py.ErrPrint();
    py.DecRef(inst->py);
    py.GILStateRelease(g);
    free(inst->name);
    free(inst);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]) {
    Instance *inst = INST(c);
    return GIL_CALL(inst, "set_debug_logging", "iKn", (int)loggingOn,
                    (unsigned long long)(uintptr_t)categories, (Py_ssize_t_)nCategories);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *inst = INST(c);
    REFUSE_IF_ERROR(inst, "fmi2SetupExperiment");
    return GIL_CALL(inst, "setup_experiment", "iddid", (int)toleranceDefined, tolerance, startTime,
                    (int)stopTimeDefined, stopTime);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = INST(c);
    REFUSE_IF_ERROR(inst, "fmi2EnterInitializationMode");
    return GIL_CALL0(inst, "enter_initialization_mode");
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = INST(c);
    REFUSE_IF_ERROR(inst, "fmi2ExitInitializationMode");
    return GIL_CALL0(inst, "exit_initialization_mode");
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = INST(c);
    REFUSE_IF_ERROR(inst, "fmi2Terminate");
    return GIL_CALL0(inst, "terminate");
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = INST(c);
    inst->last_step_status = fmi2OK;
    return GIL_CALL0(inst, "reset");
}

/* ---------------------------------------------------------------------------------------- */
/* Getting and setting variables.                                                             */

static int hot_input(const Hot *h, fmi2ValueReference vr) {
    for (int64_t i = 0; i < h->n_inputs; i++)
        if (h->input_vr[i] == (int64_t)vr) return (int)i;
    return -1;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    Instance *inst = INST(c);
    Hot *h = &inst->hot;
    if (h->ready && !h->error) {
        size_t i;
        for (i = 0; i < nvr; i++) { /* all or nothing: anything unusual goes to the bridge */
            int k = hot_input(h, vr[i]);
            if (k < 0 || !(value[i] >= h->input_lo[k] && value[i] <= h->input_hi[k])) break;
        }
        if (i == nvr) {
            for (i = 0; i < nvr; i++) h->real[vr[i]] = value[i];
            return fmi2OK;
        }
    }
    REFUSE_IF_ERROR(inst, "fmi2SetReal");
    return GIL_CALL(inst, "set_real", "KKn", (unsigned long long)(uintptr_t)vr,
                    (unsigned long long)(uintptr_t)value, (Py_ssize_t_)nvr);
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = INST(c);
    Hot *h = &inst->hot;
    if (h->ready) {
        size_t i;
        for (i = 0; i < nvr && (int64_t)vr[i] < h->n_real; i++) value[i] = h->real[vr[i]];
        if (i == nvr) return h->error ? fmi2Error : fmi2OK;
    }
    return GIL_CALL(inst, "get_real", "KKn", (unsigned long long)(uintptr_t)vr,
                    (unsigned long long)(uintptr_t)value, (Py_ssize_t_)nvr);
}

#define GET_SET(NAME, CTYPE, METHOD)                                                               \
    FMI2_Export fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, CTYPE value) { \
        Instance *inst = INST(c);                                                                  \
        REFUSE_IF_ERROR(inst, #NAME);                                                              \
        return GIL_CALL(inst, METHOD, "KKn", (unsigned long long)(uintptr_t)vr,                    \
                        (unsigned long long)(uintptr_t)value, (Py_ssize_t_)nvr);                   \
    }
GET_SET(fmi2GetInteger, fmi2Integer *, "get_integer")
GET_SET(fmi2GetBoolean, fmi2Boolean *, "get_boolean")
GET_SET(fmi2GetString, fmi2String *, "get_string")
GET_SET(fmi2SetInteger, const fmi2Integer *, "set_integer")
GET_SET(fmi2SetBoolean, const fmi2Boolean *, "set_boolean")
GET_SET(fmi2SetString, const fmi2String *, "set_string")

/* ---------------------------------------------------------------------------------------- */
/* Stepping.                                                                                  */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real hstep, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Instance *inst = INST(c);
    Hot *h = &inst->hot;
    REFUSE_IF_ERROR(inst, "fmi2DoStep");
    int fast = h->ready && h->step != NULL && isfinite(hstep) && hstep > 0.0 && t + hstep > t &&
               fabs(t - h->time) <= 1e-9 * fmax(1.0, fabs(t));
    for (int64_t k = 0; fast && k < h->n_inputs; k++)
        if (!(h->real[h->input_vr[k]] <= h->input_quiet_hi[k])) fast = 0;
    fmi2Status s;
    if (fast) {
        memcpy(h->backup, h->state, (size_t)h->n_state * sizeof(double));
        int32_t rc = h->step(t + hstep, h->inputs, h->state, h->out, h->fdata, h->n_fdata, h->idata, h->n_idata,
                             h->fwork, h->iwork, h->ctrl);
        if (rc == 0) {
            h->time = t + hstep;
            inst->last_step_status = fmi2OK;
            return fmi2OK;
        }
        memcpy(h->state, h->backup, (size_t)h->n_state * sizeof(double)); /* as before the step */
        s = GIL_CALL(inst, "step_failed", "dd", t, hstep);
    } else {
        s = GIL_CALL(inst, "do_step", "dd", t, hstep);
    }
    inst->last_step_status = s;
    return s;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    log_msg(INST(c), fmi2Error, "fmi2CancelStep: doStep is synchronous here (never returns fmi2Pending)");
    return fmi2Error;
}

static fmi2Status not_provided(fmi2Component c, const char *function, fmi2StatusKind s) {
    log_msg(INST(c), fmi2Error, "%s: status kind %d is not provided", function, (int)s);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Instance *inst = INST(c);
    if (s == fmi2DoStepStatus) {
        *value = inst->last_step_status;
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetStatus", s);
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = INST(c);
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->hot.time;
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetRealStatus", s);
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)value;
    return not_provided(c, "fmi2GetIntegerStatus", s);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the slave never ends the simulation by itself */
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetBooleanStatus", s);
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)value;
    return not_provided(c, "fmi2GetStringStatus", s);
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    log_msg(INST(c), fmi2Error, "fmi2SetRealInputDerivatives: canInterpolateInputs is false for this FMU");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    log_msg(INST(c), fmi2Error, "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0 for this FMU");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown, (void)nUnknown, (void)vKnown, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    log_msg(INST(c), fmi2Error, "fmi2GetDirectionalDerivative: providesDirectionalDerivative is false");
    return fmi2Error;
}

/* ---------------------------------------------------------------------------------------- */
/* FMU states: a state is a Python object of the bridge's (a strong reference).               */

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *inst = INST(c);
    REFUSE_IF_ERROR(inst, "fmi2GetFMUstate");
    PyGILState_STATE_ g = py.GILStateEnsure();
    PyObject *r = py.CallMethod(inst->py, "get_state", NULL);
    fmi2Status s = fmi2OK;
    if (r == NULL || r == py.None) {
        if (r == NULL) py.ErrPrint();
        if (r) py.DecRef(r);
        s = fmi2Error;
    } else {
        if (*state != NULL) py.DecRef((PyObject *)*state); /* the standard: overwrite in place */
        *state = r;
    }
    py.GILStateRelease(g);
    return s;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *inst = INST(c); /* allowed in the error state: the standard's way to recover */
    if (state == NULL) {
        log_msg(inst, fmi2Error, "fmi2SetFMUstate: the state is NULL");
        return fmi2Error;
    }
    return GIL_CALL(inst, "set_state", "O", (PyObject *)state);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state == NULL || *state == NULL) return fmi2OK;
    PyGILState_STATE_ g = py.GILStateEnsure();
    py.DecRef((PyObject *)*state);
    py.GILStateRelease(g);
    *state = NULL;
    return fmi2OK;
}

/* The serialized bytes of ``state`` (a new reference, or NULL after logging). GIL held. */
static PyObject *serialized(Instance *inst, fmi2FMUstate state) {
    PyObject *r = py.CallMethod(inst->py, "serialize", "O", (PyObject *)state);
    if (r == NULL) py.ErrPrint();
    if (r == py.None) {
        py.DecRef(r);
        r = NULL;
    }
    return r;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    Instance *inst = INST(c);
    REFUSE_IF_ERROR(inst, "fmi2SerializedFMUstateSize");
    if (state == NULL) return fmi2Error;
    PyGILState_STATE_ g = py.GILStateEnsure();
    PyObject *b = serialized(inst, state);
    char *buf;
    Py_ssize_t_ n = 0;
    fmi2Status s = (b != NULL && py.BytesAsStringAndSize(b, &buf, &n) == 0) ? fmi2OK : fmi2Error;
    if (b) py.DecRef(b);
    py.GILStateRelease(g);
    *size = (size_t)n;
    return s;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    Instance *inst = INST(c);
    REFUSE_IF_ERROR(inst, "fmi2SerializeFMUstate");
    if (state == NULL) return fmi2Error;
    PyGILState_STATE_ g = py.GILStateEnsure();
    PyObject *b = serialized(inst, state);
    char *buf;
    Py_ssize_t_ n = 0;
    fmi2Status s = fmi2Error;
    if (b != NULL && py.BytesAsStringAndSize(b, &buf, &n) == 0) {
        if ((size_t)n == size) {
            memcpy(bytes, buf, size);
            s = fmi2OK;
        } else {
            log_msg(inst, fmi2Error, "fmi2SerializeFMUstate: size %zu given, the state needs %zu bytes", size,
                    (size_t)n);
        }
    }
    if (b) py.DecRef(b);
    py.GILStateRelease(g);
    return s;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *state) {
    Instance *inst = INST(c);
    REFUSE_IF_ERROR(inst, "fmi2DeSerializeFMUstate");
    PyGILState_STATE_ g = py.GILStateEnsure();
    fmi2Status s = fmi2Error;
    PyObject *b = py.BytesFromStringAndSize(serializedState, (Py_ssize_t_)size);
    PyObject *r = b ? py.CallMethod(inst->py, "deserialize", "O", b) : NULL;
    if (b) py.DecRef(b);
    if (r == NULL) {
        py.ErrPrint();
    } else if (r == py.None) { /* the bridge logged why */
        py.DecRef(r);
    } else {
        if (*state != NULL) py.DecRef((PyObject *)*state);
        *state = r;
        s = fmi2OK;
    }
    py.GILStateRelease(g);
    return s;
}
