/*
 * fmu_master.h: what the plain C test masters share (c_master.c, c_master3.c, fmi2_fuzz.c; the clock and the
 * libpython check also cosim_master.c and cosim_ssp_master.c): loading an unzipped FMU's binary (dlopen /
 * LoadLibrary) and looking up its symbols, the paths and resource locations of an unzipped FMU, a monotonic
 * clock, the communication points of a fixed step, the table of FMI 2.0 functions and whether libpython is
 * mapped into the process.
 *
 * Header only (static inline, unused ones cost nothing, not even a warning): each master stays one
 * translation unit, compiled as before. On Windows (_WIN32) the library is a .dll and paths take
 * backslashes; elsewhere dlopen (RTLD_NOW | RTLD_LOCAL). A master that includes <windows.h> itself defines
 * WIN32_LEAN_AND_MEAN (or not) before this header.
 */
#ifndef FMU_MASTER_H
#define FMU_MASTER_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE FmLibrary;
#define FM_FMI2_PLATFORM "win64"
#define FM_FMI3_PLATFORM "x86_64-windows"
#define FM_LIBRARY_SUFFIX ".dll"
#else
#include <dlfcn.h>
/* POSIX (XSI), declared here whatever feature macros the master compiles with (c_master3: _POSIX_C_SOURCE). */
char *realpath(const char *__restrict path, char *__restrict resolved);
typedef void *FmLibrary;
#define FM_FMI2_PLATFORM "linux64"
#define FM_FMI3_PLATFORM "x86_64-linux"
#define FM_LIBRARY_SUFFIX ".so"
#endif

/* -- the library ------------------------------------------------------------------------------ */
static inline FmLibrary fm_open(const char *path) {
#ifdef _WIN32
    return LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
#else
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
}

static inline void *fm_symbol(FmLibrary lib, const char *name) {
#ifdef _WIN32
    return (void *)(INT_PTR)GetProcAddress(lib, name);
#else
    return dlsym(lib, name);
#endif
}

/* 0 when unloaded. */
static inline int fm_close(FmLibrary lib) {
#ifdef _WIN32
    return FreeLibrary(lib) ? 0 : -1;
#else
    return dlclose(lib);
#endif
}

/* Why the last open / symbol / close failed (one line). */
static inline const char *fm_error(void) {
#ifdef _WIN32
    static char text[256];
    DWORD e = GetLastError();
    DWORD n = FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, e, 0, text,
                             (DWORD)sizeof text, NULL);
    if (n == 0) snprintf(text, sizeof text, "error %lu", (unsigned long)e);
    for (char *p = text; *p; p++) {
        if (*p == '\r' || *p == '\n') *p = ' ';
    }
    return text;
#else
    const char *e = dlerror();
    return e ? e : "unknown error";
#endif
}

/* -- the FMI 2.0 functions (with fmi2FunctionTypes.h included before this header) ----------------- */
#ifdef fmi2FunctionTypes_h
/* The fmi2* functions the masters call, as X(name): fmi2<name>, of type fmi2<name>TYPE. */
#define FM_FMI2_FUNCTIONS(X)                                                                                   \
    X(Instantiate) X(FreeInstance) X(SetDebugLogging) X(SetupExperiment) X(EnterInitializationMode)           \
    X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) X(SetReal) X(GetInteger) X(SetInteger)          \
    X(GetBoolean) X(SetBoolean) X(GetString) X(SetString) X(DoStep) X(CancelStep) X(GetFMUstate)              \
    X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate)      \
    X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)                  \
    X(GetTypesPlatform) X(GetVersion)

/* A master's table of them (each master binds the ones it calls). */
typedef struct {
#define FM_FIELD(name) fmi2##name##TYPE *name;
    FM_FMI2_FUNCTIONS(FM_FIELD)
#undef FM_FIELD
} FmFmi2;
#endif

/* -- paths -------------------------------------------------------------------------------------- */
/* "<dir>/binaries/<platform>/<id><suffix>" (malloc'd; on Windows every '/' a backslash), or NULL. */
static inline char *fm_library_path(const char *dir, const char *platform, const char *model_identifier) {
    size_t n = strlen(dir) + strlen(platform) + strlen(model_identifier) + 32;
    char *path = (char *)malloc(n);
    if (path == NULL) return NULL;
    snprintf(path, n, "%s/binaries/%s/%s" FM_LIBRARY_SUFFIX, dir, platform, model_identifier);
#ifdef _WIN32
    for (char *p = path; *p; p++) {
        if (*p == '/') *p = '\\';
    }
#endif
    return path;
}

/* The absolute form of ``path`` (malloc'd), or NULL (errno says why). */
static inline char *fm_absolute_path(const char *path) {
#ifdef _WIN32
    return _fullpath(NULL, path, 0);
#else
    return realpath(path, NULL);
#endif
}

/* file://<absolute dir>/resources with the path percent-encoded (RFC 3986), as FMI 2.0 asks for a URI;
 * on Windows file:///C:/dir/resources (backslashes turned into slashes, the drive's colon kept). Malloc'd;
 * NULL when ``dir`` has no absolute form (errno) or there is no memory. */
static inline char *fm_resource_uri(const char *dir) {
    static const char hex[] = "0123456789ABCDEF";
#ifdef _WIN32
    static const char keep[] = "/-._~:";
    const char *scheme = "file:///";
#else
    static const char keep[] = "/-._~";
    const char *scheme = "file://";
#endif
    char *abs = fm_absolute_path(dir);
    char *uri, *q;
    if (abs == NULL) return NULL;
#ifdef _WIN32
    for (char *p = abs; *p; p++) {
        if (*p == '\\') *p = '/';
    }
#endif
    uri = (char *)malloc(3 * strlen(abs) + 32);
    if (uri == NULL) {
        free(abs);
        return NULL;
    }
    q = uri + sprintf(uri, "%s", scheme);
    for (const unsigned char *p = (const unsigned char *)abs; *p; p++) {
        if ((*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z') || (*p >= '0' && *p <= '9') || strchr(keep, *p)) {
            *q++ = (char)*p;
        } else {
            *q++ = '%';
            *q++ = hex[*p >> 4];
            *q++ = hex[*p & 15];
        }
    }
    if (q > uri && q[-1] == '/') q--;
    strcpy(q, "/resources");
    free(abs);
    return uri;
}

/* -- time --------------------------------------------------------------------------------------- */
/* A monotonic clock (s). */
static inline double fm_now_s(void) {
#ifdef _WIN32
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#endif
}

/* Communication point k of a fixed step h from ``start``: start + k·h (no drift; each step the difference of
 * two of them, as fmpy and libcosim do, so t + step is exactly the next point). */
static inline double fm_point(double start, long long k, double h) { return start + (double)k * h; }

/* -- the process -------------------------------------------------------------------------------- */
/* Whether any libpython is mapped into this process: 1 yes, 0 no, -1 unknown (no /proc/self/maps). */
static inline int fm_libpython_mapped(void) {
#ifdef __linux__
    FILE *f = fopen("/proc/self/maps", "r");
    char buf[4096];
    int found = 0;
    if (f == NULL) return -1;
    while (fgets(buf, sizeof buf, f) != NULL) {
        if (strstr(buf, "libpython") != NULL) found = 1;
    }
    fclose(f);
    return found;
#else
    return -1;
#endif
}

#endif
