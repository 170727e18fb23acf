/*
 * c_master: a plain C FMI 2.0 Co-Simulation master driven by a line script, for tests and benchmarks.
 *
 *   c_master <unzipped_fmu_dir> <modelIdentifier> <guid> <script_file | ->
 *
 * No Python (or any other runtime) in the process: what the tests see is the FMU binary alone.
 * Every command prints exactly one line "<cmd> -> <status>[ extra]" on stdout; the FMU logger prints
 * "LOG <instance> <status> <category> <message>". The grammar is documented in tests/native_masters.py.
 *
 * Exit codes: 0 at the end of the script whatever the FMU returned; 2 for a script error (malformed
 * command, no current instance, unreadable file); 1 when the FMU library cannot be loaded or unloaded,
 * or the master itself runs out of memory or threads; `exit CODE` exits with CODE.
 *
 * Portable: on Linux (and other POSIX hosts) it dlopen()s binaries/linux64/<id>.so; on Windows (_WIN32) it
 * LoadLibrary()s binaries/win64/<id>.dll and passes the resources as file:///C:/... (under wine the Linux
 * file system is drive Z:). On Linux the `libpython` command reports whether any libpython is mapped into
 * the process (/proc/self/maps).
 *
 * Loading the binary, its symbols, the resource URI, the clock, the communication points and the libpython
 * check are fmu_master.h's (beside this file, shared with the other test masters).
 *
 * Compile: cc -O2 -Wall -Wextra -I<fmpy>/c-code c_master.c -o c_master -ldl -lpthread
 *          zig cc -target x86_64-windows-gnu -O2 -I<fmpy>/c-code c_master.c -o c_master.exe
 */

#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1 /* C99 printf (%zu, %lld) and strtod (nan, inf) whatever the CRT */
#define WIN32_LEAN_AND_MEAN
#include <fcntl.h>
#include <io.h>
#include <windows.h>
#else
#define _GNU_SOURCE /* realpath, RTLD_* */
#include <pthread.h>
#endif

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"
#include "fmu_master.h"

#define MAX_TOKENS 4096
#define MAX_INSTANCES 64
#define N_SLOTS 16

/* ---------------------------------------------------------------- platform layer */
/* (the library, paths, the clock and the libpython check: fmu_master.h) */

#ifdef _WIN32
typedef CRITICAL_SECTION Mutex;
static Mutex out_lock;
static void mutex_init(void) {
    InitializeCriticalSection(&out_lock);
    _setmode(_fileno(stdout), _O_BINARY); /* "\n" line ends, as on Linux */
}
static void mutex_lock(void) { EnterCriticalSection(&out_lock); }
static void mutex_unlock(void) { LeaveCriticalSection(&out_lock); }
static void sleep_ms(unsigned long ms) { Sleep((DWORD)ms); }
#else
typedef pthread_mutex_t Mutex;
static Mutex out_lock = PTHREAD_MUTEX_INITIALIZER;
static void mutex_init(void) {}
static void mutex_lock(void) { pthread_mutex_lock(&out_lock); }
static void mutex_unlock(void) { pthread_mutex_unlock(&out_lock); }
static void sleep_ms(unsigned long ms) {
    struct timespec ts;
    ts.tv_sec = (time_t)(ms / 1000);
    ts.tv_nsec = (long)(ms % 1000) * 1000000L;
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}
#endif

static double now_us(void) { return 1e6 * fm_now_s(); }

/* One line of any length from f without its line break; NULL at the end of the file. */
static char *read_line(FILE *f, char **buf, size_t *cap) {
    size_t len = 0;
    if (*buf == NULL || *cap < 256) {
        free(*buf);
        *cap = 256;
        if ((*buf = malloc(*cap)) == NULL) return NULL;
    }
    for (;;) {
        if (fgets(*buf + len, (int)(*cap - len), f) == NULL) return len ? *buf : NULL;
        len += strlen(*buf + len);
        if (len > 0 && (*buf)[len - 1] == '\n') return *buf;
        if (len + 1 == *cap) {
            char *bigger = realloc(*buf, *cap * 2);
            if (bigger == NULL) return NULL;
            *buf = bigger;
            *cap *= 2;
        }
    }
}

/* strtok_r without relying on the C library having it. */
static char *next_token(char **cursor, const char *delims) {
    char *p = *cursor, *tok;
    p += strspn(p, delims);
    if (*p == '\0') {
        *cursor = p;
        return NULL;
    }
    tok = p;
    p += strcspn(p, delims);
    if (*p) *p++ = '\0';
    *cursor = p;
    return tok;
}

/* ---------------------------------------------------------------- FMI API */

/* The fmi2* functions c_master calls (bound at load: a missing one is an error). */
#define C_MASTER_CALLS(X)                                                                                      \
    X(Instantiate) X(FreeInstance) X(SetDebugLogging) X(SetupExperiment) X(EnterInitializationMode)           \
    X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) X(SetReal) X(DoStep) X(GetFMUstate)            \
    X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate)      \
    X(GetRealStatus)

typedef struct {
    fmi2Component c;
    fmi2CallbackFunctions cb; /* the FMU may keep the pointer for the instance's lifetime (FMI 2.0) */
    double time; /* the master's clock for this instance: setup start, advanced by each successful step */
    int freed;
} Instance;

static FmFmi2 api;
static FmLibrary lib;
static const char *guid;
static char *resource_uri;
static Instance instances[MAX_INSTANCES];
static int n_instances;
static int current = -1;
static fmi2FMUstate slots[N_SLOTS];
static double slot_time[N_SLOTS]; /* master clock at getstate; NAN when unknown (deserialized) */
static int line_no;

static const char *status_name(fmi2Status s) {
    static const char *const names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    return (unsigned)s < sizeof names / sizeof names[0] ? names[s] : "Unknown";
}

/* One whole line, flushed at once: the logger may run on FMU threads while the script thread prints. */
static void out(const char *fmt, ...) {
    va_list ap;
    mutex_lock();
    va_start(ap, fmt);
    vfprintf(stdout, fmt, ap);
    va_end(ap);
    fputc('\n', stdout);
    fflush(stdout);
    mutex_unlock();
}

static void script_error(const char *fmt, ...) {
    va_list ap;
    fflush(stdout);
    fprintf(stderr, "c_master: line %d: ", line_no);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(2);
}

static void fail(const char *fmt, ...) {
    va_list ap;
    fflush(stdout);
    fputs("c_master: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(1);
}

static void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (p == NULL) fail("out of memory (%zu bytes)", n);
    return p;
}

static void logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char small[1024];
    char *msg = small;
    va_list ap;
    int n;
    (void)env;
    if (message == NULL) message = "";
    va_start(ap, message);
    n = vsnprintf(small, sizeof small, message, ap);
    va_end(ap);
    if (n >= (int)sizeof small) {
        msg = xmalloc((size_t)n + 1);
        va_start(ap, message);
        vsnprintf(msg, (size_t)n + 1, message, ap);
        va_end(ap);
    }
    /* Keep one log record on one stdout line. */
    for (char *p = msg; *p; p++) {
        if (*p == '\n' || *p == '\r') *p = ' ';
    }
    out("LOG %s %s %s %s", instanceName ? instanceName : "", status_name(status), category ? category : "", msg);
    if (msg != small) free(msg);
}

static void *sym(const char *name) {
    void *f = fm_symbol(lib, name);
    if (f == NULL) fail("symbol %s not found: %s", name, fm_error());
    return f;
}

static void load(const char *dir, const char *model_identifier) {
    char *path = fm_library_path(dir, FM_FMI2_PLATFORM, model_identifier);
    if (path == NULL) fail("out of memory");
    lib = fm_open(path);
    if (lib == NULL) fail("loading %s: %s", path, fm_error());
    free(path);
#define BIND(name) api.name = (fmi2##name##TYPE *)sym("fmi2" #name);
    C_MASTER_CALLS(BIND)
#undef BIND
}

/* The resource URI of fmu_master.h, or exit 1. */
static char *make_resource_uri(const char *dir) {
    char *uri = fm_resource_uri(dir);
    if (uri == NULL) fail("%s: %s", dir, strerror(errno));
    return uri;
}

/* ---------------------------------------------------------------- argument parsing */

static double parse_real(const char *s) {
    char *end;
    double v;
    v = strtod(s, &end); /* accepts nan, inf, -inf */
    if (end == s || *end != '\0') script_error("not a number: '%s'", s);
    return v;
}

static unsigned long parse_ulong(const char *s, unsigned long max) {
    char *end;
    unsigned long v;
    if (s[0] < '0' || s[0] > '9') script_error("not a non-negative integer: '%s'", s);
    errno = 0;
    v = strtoul(s, &end, 10);
    if (*end != '\0' || errno == ERANGE || v > max) script_error("bad integer: '%s' (max %lu)", s, max);
    return v;
}

static fmi2ValueReference parse_vr(const char *s) { return (fmi2ValueReference)parse_ulong(s, UINT_MAX); }

static int parse_slot(const char *s) { return (int)parse_ulong(s, N_SLOTS - 1); }

static void need_args(int argc, int min, int max, const char *usage) {
    if (argc - 1 < min || (max >= 0 && argc - 1 > max)) script_error("usage: %s", usage);
}

static Instance *cur(const char *cmd) {
    if (current < 0) script_error("%s: no current instance", cmd);
    if (instances[current].freed) script_error("%s: instance %d was freed", cmd, current);
    return &instances[current];
}

static char *read_file(const char *path, size_t *size) {
    FILE *f = fopen(path, "rb");
    char *buf;
    long n = 0;
    if (f == NULL) script_error("cannot open %s: %s", path, strerror(errno));
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0)
        script_error("cannot size %s", path);
    buf = xmalloc((size_t)n);
    if (fread(buf, 1, (size_t)n, f) != (size_t)n) script_error("cannot read %s", path);
    fclose(f);
    *size = (size_t)n;
    return buf;
}

static void write_file(const char *path, const char *buf, size_t size) {
    FILE *f = fopen(path, "wb");
    if (f == NULL) script_error("cannot create %s: %s", path, strerror(errno));
    if (fwrite(buf, 1, size, f) != size || fclose(f) != 0) script_error("cannot write %s", path);
}

/* Comma-separated value references, or "-" for none. */
static fmi2ValueReference *parse_vr_list(const char *s, size_t *n) {
    fmi2ValueReference *vrs;
    char *copy, *tok, *save = NULL;
    size_t cap = 1;
    *n = 0;
    if (strcmp(s, "-") == 0) return xmalloc(sizeof *vrs);
    for (const char *p = s; *p; p++) cap += *p == ',';
    vrs = xmalloc(cap * sizeof *vrs);
    copy = strdup(s);
    if (copy == NULL) fail("out of memory");
    save = copy;
    while ((tok = next_token(&save, ",")) != NULL) vrs[(*n)++] = parse_vr(tok);
    free(copy);
    if (*n == 0) script_error("empty value reference list '%s'", s);
    return vrs;
}

/* ---------------------------------------------------------------- commands */

static void execute(int argc, char **argv, const char *rest);

static void cmd_instantiate(int argc, char **argv) {
    const char *name = "inst";
    int logging_on = 1;
    fmi2CallbackFunctions *cb;
    fmi2Component c;
    need_args(argc, 0, 2, "instantiate [name] [logging 0|1]");
    if (argc > 1) name = argv[1];
    if (argc > 2) logging_on = (int)parse_ulong(argv[2], 1);
    if (n_instances == MAX_INSTANCES) script_error("more than %d instances", MAX_INSTANCES);
    cb = &instances[n_instances].cb;
    cb->logger = logger;
    cb->allocateMemory = calloc;
    cb->freeMemory = free;
    cb->stepFinished = NULL;
    cb->componentEnvironment = NULL;
    c = api.Instantiate(name, fmi2CoSimulation, guid, resource_uri, cb, fmi2False, logging_on ? fmi2True : fmi2False);
    if (c == NULL) {
        current = -1; /* later commands fail loudly rather than drive an older instance */
        out("instantiate -> NULL");
        return;
    }
    instances[n_instances].c = c;
    instances[n_instances].time = 0.0;
    instances[n_instances].freed = 0;
    current = n_instances++;
    out("instantiate -> OK");
}

static void cmd_use(int argc, char **argv) {
    int k;
    need_args(argc, 1, 1, "use K");
    k = (int)parse_ulong(argv[1], MAX_INSTANCES);
    if (k >= n_instances) script_error("use: no instance %d", k);
    if (instances[k].freed) script_error("use: instance %d was freed", k);
    current = k;
    out("use -> OK");
}

static void cmd_setup(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    double start, stop = 0.0;
    int stop_defined;
    fmi2Status s;
    need_args(argc, 2, 2, "setup START STOP|none");
    start = parse_real(argv[1]);
    stop_defined = strcmp(argv[2], "none") != 0;
    if (stop_defined) stop = parse_real(argv[2]);
    s = api.SetupExperiment(in->c, fmi2False, 0.0, start, stop_defined ? fmi2True : fmi2False, stop);
    in->time = start;
    out("setup -> %s", status_name(s));
}

static void cmd_simple(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    fmi2Status s;
    need_args(argc, 0, 0, argv[0]);
    if (strcmp(argv[0], "enter_init") == 0) s = api.EnterInitializationMode(in->c);
    else if (strcmp(argv[0], "exit_init") == 0) s = api.ExitInitializationMode(in->c);
    else if (strcmp(argv[0], "terminate") == 0) s = api.Terminate(in->c);
    else s = api.Reset(in->c);
    out("%s -> %s", argv[0], status_name(s));
}

static void cmd_free(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    need_args(argc, 0, 0, "free");
    api.FreeInstance(in->c);
    in->c = NULL;
    in->freed = 1;
    out("free -> OK");
}

static void cmd_debug_logging(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    fmi2Status s;
    need_args(argc, 1, -1, "debug_logging 0|1 [CATEGORY ...]");
    s = api.SetDebugLogging(in->c, parse_ulong(argv[1], 1) ? fmi2True : fmi2False, (size_t)(argc - 2),
                            (const fmi2String *)(argv + 2));
    out("debug_logging -> %s", status_name(s));
}

static void cmd_set(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    size_t n = (size_t)(argc - 1) / 2;
    fmi2ValueReference *vrs;
    double *vals;
    fmi2Status s;
    if (argc < 3 || (argc - 1) % 2 != 0) script_error("usage: set VR VALUE [VR VALUE ...]");
    vrs = xmalloc(n * sizeof *vrs);
    vals = xmalloc(n * sizeof *vals);
    for (size_t i = 0; i < n; i++) {
        vrs[i] = parse_vr(argv[1 + 2 * i]);
        vals[i] = parse_real(argv[2 + 2 * i]);
    }
    s = api.SetReal(in->c, vrs, n, vals);
    out("set -> %s", status_name(s));
    free(vrs);
    free(vals);
}

static void cmd_get(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    size_t n = (size_t)(argc - 1), len = 0;
    fmi2ValueReference *vrs;
    double *vals;
    char *line;
    fmi2Status s;
    need_args(argc, 1, -1, "get VR [VR ...]");
    vrs = xmalloc(n * sizeof *vrs);
    vals = xmalloc(n * sizeof *vals);
    for (size_t i = 0; i < n; i++) {
        vrs[i] = parse_vr(argv[1 + i]);
        vals[i] = NAN;
    }
    s = api.GetReal(in->c, vrs, n, vals);
    line = xmalloc(32 * n + 1);
    line[0] = '\0';
    /* Values only when the FMU vouches for them. */
    if (s == fmi2OK || s == fmi2Warning) {
        for (size_t i = 0; i < n; i++) len += (size_t)sprintf(line + len, " %.17g", vals[i]);
    }
    out("get -> %s%s", status_name(s), line);
    free(line);
    free(vrs);
    free(vals);
}

static void cmd_step(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    double t, h;
    fmi2Status s;
    need_args(argc, 2, 2, "step T H");
    t = parse_real(argv[1]);
    h = parse_real(argv[2]);
    s = api.DoStep(in->c, t, h, fmi2True);
    if (s == fmi2OK || s == fmi2Warning) in->time = t + h;
    out("step -> %s", status_name(s));
}

/* A `run` command's arguments, parsed (vrs, set_vrs and set_vals malloc'd; free_run_args). */
typedef struct {
    double stop, h;
    const char *csv; /* the CSV file, or "-" for none */
    int keep;        /* a CSV: every row stays in memory, written after the loop */
    fmi2ValueReference *vrs, *set_vrs;
    size_t nvr, nset;
    double *set_vals;
} RunArgs;

/* What a run's step loop did: the rows read (one reused row without a CSV), the steps asked for and the
 * failing one (-1: the first get), and the failing call (NULL: none) with its status. */
typedef struct {
    double *rows;
    size_t n_rows, stride;
    long long n, k;
    double elapsed_us;
    const char *failed_call;
    fmi2Status s;
} RunResult;

static void parse_run_args(int argc, char **argv, RunArgs *a) {
    need_args(argc, 4, -1, "run STOP H CSV VR,VR,... [SET VR VALUE ...]");
    a->stop = parse_real(argv[1]);
    a->h = parse_real(argv[2]);
    a->csv = argv[3];
    a->keep = strcmp(a->csv, "-") != 0;
    if (!(a->h > 0.0) || !isfinite(a->h) || !isfinite(a->stop)) script_error("run: need finite STOP and H > 0");
    a->vrs = parse_vr_list(argv[4], &a->nvr);
    a->nset = 0;
    a->set_vrs = NULL;
    a->set_vals = NULL;
    if (argc > 5) {
        if (strcmp(argv[5], "SET") != 0 || argc == 6 || (argc - 6) % 2 != 0)
            script_error("run: expected SET VR VALUE [VR VALUE ...] after the value references");
        a->nset = (size_t)(argc - 6) / 2;
        a->set_vrs = xmalloc(a->nset * sizeof *a->set_vrs);
        a->set_vals = xmalloc(a->nset * sizeof *a->set_vals);
        for (size_t i = 0; i < a->nset; i++) {
            a->set_vrs[i] = parse_vr(argv[6 + 2 * i]);
            a->set_vals[i] = parse_real(argv[7 + 2 * i]);
        }
    }
}

static void free_run_args(RunArgs *a) {
    free(a->vrs);
    free(a->set_vrs);
    free(a->set_vals);
}

/* The steps from ``start`` to STOP, round((STOP - start) / H), and the rows' memory for them (all n + 1 rows
 * with a CSV, else one): a script error beyond 1e18 steps, exit 1 when the rows cannot be held. */
static void plan_run(const RunArgs *a, double start, RunResult *r) {
    double ratio = (a->stop - start) / a->h;
    if (ratio > 1e18) script_error("run: %g steps is too many", ratio);
    r->n = ratio > 0.0 ? (long long)(ratio + 0.5) : 0; /* round(), without needing libm */
    r->stride = a->nvr + 1;
    /* With a CSV all rows stay in memory and are written after the loop: formatting stays out of the timing. */
    if (a->keep && (unsigned long long)r->n + 1 > (size_t)-1 / (r->stride * sizeof(double)))
        fail("run: too many steps");
    r->rows = xmalloc((a->keep ? (size_t)r->n + 1 : 1) * r->stride * sizeof(double));
    r->n_rows = 0;
    r->k = -1;
    r->elapsed_us = 0.0;
    r->failed_call = NULL;
}

/* The timed loop: SET, step, get at each of the n communication points from ``start``; stops at the first
 * call that does not answer fmi2OK. */
static void run_steps(Instance *in, const RunArgs *a, double start, RunResult *r) {
    double t0_us = now_us();
    double *vals;
    for (r->k = 0; r->k < r->n; r->k++) {
        /* Communication points start + k*h (no drift), each step the difference of two of them,
         * as fmpy and libcosim do: then t + step is exactly the next point. */
        double t = fm_point(start, r->k, a->h), t_next = fm_point(start, r->k + 1, a->h);
        if (a->nset && (r->s = api.SetReal(in->c, a->set_vrs, a->nset, a->set_vals)) != fmi2OK) {
            r->failed_call = "set";
            break;
        }
        r->s = api.DoStep(in->c, t, t_next - t, fmi2True);
        if (r->s == fmi2OK || r->s == fmi2Warning) in->time = t_next;
        if (r->s != fmi2OK) {
            r->failed_call = "step";
            break;
        }
        vals = a->keep ? r->rows + (size_t)(r->k + 1) * r->stride : r->rows;
        vals[0] = in->time;
        if ((r->s = api.GetReal(in->c, a->vrs, a->nvr, vals + 1)) != fmi2OK) {
            r->failed_call = "get";
            break;
        }
        r->n_rows++;
    }
    r->elapsed_us = now_us() - t0_us;
}

/* "time,<vr>,..." and the rows read, %.17g. */
static void write_run_csv(const RunArgs *a, const RunResult *r) {
    FILE *f = fopen(a->csv, "wb");
    if (f == NULL) script_error("run: cannot create %s: %s", a->csv, strerror(errno));
    fputs("time", f);
    for (size_t i = 0; i < a->nvr; i++) fprintf(f, ",%u", a->vrs[i]);
    fputc('\n', f);
    for (size_t row = 0; row < r->n_rows; row++) {
        for (size_t i = 0; i < r->stride; i++) fprintf(f, i ? ",%.17g" : "%.17g", r->rows[row * r->stride + i]);
        fputc('\n', f);
    }
    if (fclose(f) != 0) script_error("run: cannot write %s", a->csv);
}

static void cmd_run(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    RunArgs a;
    RunResult r;
    double start;
    parse_run_args(argc, argv, &a);
    start = in->time;
    plan_run(&a, start, &r);
    r.rows[0] = start;
    r.s = api.GetReal(in->c, a.vrs, a.nvr, r.rows + 1);
    if (r.s != fmi2OK) {
        r.failed_call = "get";
    } else {
        r.n_rows = 1;
        run_steps(in, &a, start, &r);
    }
    if (a.keep) write_run_csv(&a, &r);
    if (r.failed_call == NULL)
        out("run -> OK steps=%lld us_per_step=%.6g", r.n, r.n > 0 ? r.elapsed_us / (double)r.n : 0.0);
    else
        out("run -> %s step=%lld call=%s", status_name(r.s), r.k, r.failed_call);
    free(r.rows);
    free_run_args(&a);
}

static void cmd_state(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    int k;
    fmi2Status s;
    need_args(argc, 1, 1, "getstate|setstate|freestate K");
    k = parse_slot(argv[1]);
    if (strcmp(argv[0], "getstate") == 0) {
        s = api.GetFMUstate(in->c, &slots[k]);
        slot_time[k] = in->time;
    } else if (strcmp(argv[0], "setstate") == 0) {
        s = api.SetFMUstate(in->c, slots[k]);
        /* The master's clock follows the restored state when it is known. */
        if ((s == fmi2OK || s == fmi2Warning) && !isnan(slot_time[k])) in->time = slot_time[k];
    } else {
        s = api.FreeFMUstate(in->c, &slots[k]);
        slots[k] = NULL; /* the FMU should have done it; never pass a freed pointer on */
    }
    out("%s -> %s", argv[0], status_name(s));
}

static void cmd_serialize(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    size_t size = 0;
    char *buf;
    fmi2Status s;
    int k;
    need_args(argc, 2, 2, "serialize K FILE");
    k = parse_slot(argv[1]);
    s = api.SerializedFMUstateSize(in->c, slots[k], &size);
    if (s != fmi2OK && s != fmi2Warning) {
        out("serialize -> %s", status_name(s));
        return;
    }
    buf = xmalloc(size);
    s = api.SerializeFMUstate(in->c, slots[k], (fmi2Byte *)buf, size);
    if (s == fmi2OK || s == fmi2Warning) write_file(argv[2], buf, size);
    free(buf);
    out("serialize -> %s size=%zu", status_name(s), size);
}

static void cmd_deserialize(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    size_t size;
    char *buf;
    fmi2Status s;
    int k;
    need_args(argc, 2, 2, "deserialize FILE K");
    buf = read_file(argv[1], &size);
    k = parse_slot(argv[2]);
    s = api.DeSerializeFMUstate(in->c, (const fmi2Byte *)buf, size, &slots[k]);
    slot_time[k] = NAN; /* bytes carry no master clock; use `time T` after setstate */
    free(buf);
    out("deserialize -> %s", status_name(s));
}

static void cmd_corrupt(int argc, char **argv) {
    size_t size, offset;
    char *buf;
    need_args(argc, 3, 3, "corrupt FILE OUT OFFSET");
    buf = read_file(argv[1], &size);
    offset = (size_t)parse_ulong(argv[3], ULONG_MAX);
    if (offset >= size) script_error("corrupt: offset %zu beyond the %zu bytes of %s", offset, size, argv[1]);
    buf[offset] = (char)(buf[offset] ^ 0xFF);
    write_file(argv[2], buf, size);
    free(buf);
    out("corrupt -> OK");
}

static void cmd_status_real(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    double v = NAN;
    fmi2Status s;
    need_args(argc, 1, 1, "status_real last_time");
    if (strcmp(argv[1], "last_time") != 0) script_error("status_real: unknown status kind '%s'", argv[1]);
    s = api.GetRealStatus(in->c, fmi2LastSuccessfulTime, &v);
    if (s == fmi2OK || s == fmi2Warning) out("status_real -> %s %.17g", status_name(s), v);
    else out("status_real -> %s", status_name(s));
}

static void cmd_time(int argc, char **argv) {
    Instance *in = cur(argv[0]);
    need_args(argc, 1, 1, "time T");
    in->time = parse_real(argv[1]);
    out("time -> OK");
}

static void cmd_sleep(int argc, char **argv) {
    need_args(argc, 1, 1, "sleep_ms N");
    sleep_ms(parse_ulong(argv[1], ULONG_MAX / 1000));
    out("sleep_ms -> OK");
}

static void cmd_libpython(int argc, char **argv) {
    int mapped;
    (void)argv;
    need_args(argc, 0, 0, "libpython");
    mapped = fm_libpython_mapped();
    out("libpython -> OK mapped=%s", mapped < 0 ? "unknown" : mapped ? "yes" : "no");
}

typedef struct {
    int argc;
    char **argv;
    const char *rest;
} ThreadJob;

#ifdef _WIN32
static DWORD WINAPI thread_main(LPVOID arg) {
    ThreadJob *job = arg;
    execute(job->argc, job->argv, job->rest);
    return 0;
}
#else
static void *thread_main(void *arg) {
    ThreadJob *job = arg;
    execute(job->argc, job->argv, job->rest);
    return NULL;
}
#endif

static void cmd_thread(int argc, char **argv, const char *rest) {
    ThreadJob job;
#ifdef _WIN32
    HANDLE th;
#else
    pthread_t th;
    int err;
#endif
    need_args(argc, 1, -1, "thread CMD ...");
    /* `rest` (for echo) starts after "thread": skip the inner command word too. */
    rest += strspn(rest, " \t");
    rest += strcspn(rest, " \t");
    rest += strspn(rest, " \t");
    job.argc = argc - 1;
    job.argv = argv + 1;
    job.rest = rest;
#ifdef _WIN32
    if ((th = CreateThread(NULL, 0, thread_main, &job, 0, NULL)) == NULL) fail("CreateThread: %s", fm_error());
    if (WaitForSingleObject(th, INFINITE) != WAIT_OBJECT_0) fail("WaitForSingleObject: %s", fm_error());
    CloseHandle(th);
#else
    if ((err = pthread_create(&th, NULL, thread_main, &job)) != 0) fail("pthread_create: %s", strerror(err));
    if ((err = pthread_join(th, NULL)) != 0) fail("pthread_join: %s", strerror(err));
#endif
}

/* argv[0] is the command; rest is the raw text after it (echo keeps its spacing). */
static void execute(int argc, char **argv, const char *rest) {
    const char *c = argv[0];
    if (strcmp(c, "instantiate") == 0) cmd_instantiate(argc, argv);
    else if (strcmp(c, "use") == 0) cmd_use(argc, argv);
    else if (strcmp(c, "setup") == 0) cmd_setup(argc, argv);
    else if (strcmp(c, "enter_init") == 0 || strcmp(c, "exit_init") == 0 || strcmp(c, "terminate") == 0 ||
             strcmp(c, "reset") == 0)
        cmd_simple(argc, argv);
    else if (strcmp(c, "free") == 0) cmd_free(argc, argv);
    else if (strcmp(c, "debug_logging") == 0) cmd_debug_logging(argc, argv);
    else if (strcmp(c, "set") == 0) cmd_set(argc, argv);
    else if (strcmp(c, "get") == 0) cmd_get(argc, argv);
    else if (strcmp(c, "step") == 0) cmd_step(argc, argv);
    else if (strcmp(c, "run") == 0) cmd_run(argc, argv);
    else if (strcmp(c, "getstate") == 0 || strcmp(c, "setstate") == 0 || strcmp(c, "freestate") == 0)
        cmd_state(argc, argv);
    else if (strcmp(c, "serialize") == 0) cmd_serialize(argc, argv);
    else if (strcmp(c, "deserialize") == 0) cmd_deserialize(argc, argv);
    else if (strcmp(c, "corrupt") == 0) cmd_corrupt(argc, argv);
    else if (strcmp(c, "status_real") == 0) cmd_status_real(argc, argv);
    else if (strcmp(c, "time") == 0) cmd_time(argc, argv);
    else if (strcmp(c, "sleep_ms") == 0) cmd_sleep(argc, argv);
    else if (strcmp(c, "libpython") == 0) cmd_libpython(argc, argv);
    else if (strcmp(c, "echo") == 0) out("echo -> OK %s", rest);
    else if (strcmp(c, "thread") == 0) cmd_thread(argc, argv, rest);
    else if (strcmp(c, "exit") == 0) {
        need_args(argc, 1, 1, "exit CODE");
        int code = (int)parse_ulong(argv[1], 255);
        out("exit -> OK");
        exit(code); /* no dlclose, no frees: the FMU library's exit-time teardown runs as is */
    } else
        script_error("unknown command '%s'", c);
}

int main(int argc, char **argv) {
    FILE *script;
    char *line = NULL;
    size_t cap = 0, len;
    static char *tokens[MAX_TOKENS];
    if (argc != 5) {
        fprintf(stderr, "usage: %s <unzipped_fmu_dir> <modelIdentifier> <guid> <script_file|->\n", argv[0]);
        return 2;
    }
    mutex_init();
    for (int i = 0; i < N_SLOTS; i++) slot_time[i] = NAN;
    guid = argv[3];
    resource_uri = make_resource_uri(argv[1]);
    if (strcmp(argv[4], "-") == 0) script = stdin;
    else if ((script = fopen(argv[4], "r")) == NULL) {
        fprintf(stderr, "c_master: cannot open script %s: %s\n", argv[4], strerror(errno));
        return 2;
    }
    load(argv[1], argv[2]);
    while (read_line(script, &line, &cap) != NULL) {
        char *p = line, *rest, *save;
        int n = 0;
        len = strlen(line);
        line_no++;
        while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r' || line[len - 1] == ' ' ||
                           line[len - 1] == '\t'))
            line[--len] = '\0';
        p += strspn(p, " \t");
        if (*p == '\0' || *p == '#') continue;
        /* The raw text after the command word, kept before next_token cuts the line up. */
        rest = p + strcspn(p, " \t");
        rest += strspn(rest, " \t");
        rest = strdup(rest);
        if (rest == NULL) fail("out of memory");
        save = p;
        for (char *tok = next_token(&save, " \t"); tok; tok = next_token(&save, " \t")) {
            if (n == MAX_TOKENS) script_error("more than %d words", MAX_TOKENS);
            tokens[n++] = tok;
        }
        execute(n, tokens, rest);
        free(rest);
    }
    if (script != stdin) fclose(script);
    free(line);
    if (fm_close(lib) != 0) fail("unloading the FMU library: %s", fm_error());
    return 0;
}
