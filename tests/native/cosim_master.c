/*
 * cosim_master: drive one FMI 2.0 Co-Simulation FMU through OSP libcosim's C API (libcosimc).
 *
 *   cosim_master <fmu_path.fmu> <stop_s> <step_s> <csv_out|-> <out_var_names comma-separated>
 *                [--set NAME=VALUE ...] [--threads N] [--override] [--verbose]
 *
 * One execution (fixed-step algorithm, start 0, step = step_s) with the FMU as its only local
 * slave. --set gives initial values of real variables (names are looked up in the slave's
 * variable descriptions). The program steps round(stop_s / step_s) times, one step per
 * cosim_execution_step call, and reads the named real variables from a last-value observer
 * after each step. CSV (csv_out; "-" = write no CSV) has the header "time,<name>,..." and
 * values printed with %.17g; its first row holds the values at t = 0 after initialization
 * (libcosim initializes the slave inside the first step call; a time-series observer records
 * that state as step 0, and is stopped once it has been read).
 *
 * Options:
 *   --set NAME=VALUE  initial value of a real variable (repeatable); constant over the run.
 *   --override        also hold every --set input (causality input) with the override
 *                     manipulator, re-applied by libcosim before each step.
 *   --threads N       size of libcosim's stepping thread pool: N worker threads, 0 = step the
 *                     FMU on the main thread. libcosimc 0.11 has no parameter for this: its
 *                     fixed-step algorithm takes std::thread::hardware_concurrency() - 1
 *                     workers, so this program defines that function (interposing on the one
 *                     in libstdc++) to return N + 1. Default: libcosim's own choice
 *                     (hardware_concurrency() - 1 workers). With one or more workers, libcosim
 *                     makes the FMU's setup/initialization and fmi2DoStep calls on a worker
 *                     thread; fmi2Instantiate, fmi2Terminate and fmi2FreeInstance run on the
 *                     main thread. The worker count actually created is printed on stderr.
 *   --verbose         libcosim log level INFO (default WARNING).
 *
 * Output: one line "cosim_master -> OK steps=<n> us_per_step=<x>" on stdout, where x is the
 * wall time (CLOCK_MONOTONIC) per step of the stepping loop (step + observer read), over
 * steps 2..n; the first step also runs the slave's initialization and is timed on its own
 * (reported on stderr). When n == 1, x is the time of that single step.
 * On a libcosim error: "cosim_master -> ERROR <cosim_last_error_message()>", exit status 1
 * (also when libcosim aborts on an exception that escaped one of its worker threads; see on_abort).
 * Usage errors: exit status 2.
 *
 * Build:
 *   cc -O2 cosim_master.c -o cosim_master -L<dir of libcosimc.so> -lcosimc -Wl,-rpath,<that dir>
 */
#define _GNU_SOURCE
#include "cosim_api.h"
#include "fmu_master.h"

#include <dlfcn.h>
#include <errno.h>
#include <math.h> /* isfinite only (a macro): no libm needed */
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* ------------------------------------------------------------------------------------------ */
/* --threads: libcosim sizes its worker pool from std::thread::hardware_concurrency().       */

static long g_threads = -1; /* -1: leave libcosim's default */

/* std::thread::hardware_concurrency() (a static member function: no implicit argument).
 * libcosimc.so imports it, so the linker exports this definition from the executable and the
 * dynamic loader binds libcosimc's calls to it. Without --threads it forwards to libstdc++. */
unsigned int _ZNSt6thread20hardware_concurrencyEv(void);
unsigned int _ZNSt6thread20hardware_concurrencyEv(void)
{
    if (g_threads >= 0) return (unsigned int)g_threads + 1u;
    static unsigned int (*real)(void);
    if (!real) {
        void* sym = dlsym(RTLD_NEXT, "_ZNSt6thread20hardware_concurrencyEv");
        memcpy(&real, &sym, sizeof real); /* object pointer -> function pointer, the POSIX way */
    }
    if (real) return real();
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (unsigned int)n : 1u;
}

static int process_thread_count(void)
{
    FILE* f = fopen("/proc/self/status", "r");
    if (!f) return -1;
    char line[256];
    int n = -1;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "Threads:", 8) == 0) {
            n = atoi(line + 8);
            break;
        }
    }
    fclose(f);
    return n;
}

/* ------------------------------------------------------------------------------------------ */

static const char* g_prog = "cosim_master";

/* libcosim 0.11 runs the slaves' setup/initialization on its worker threads without catching
 * exceptions there (only fmi2DoStep failures are caught and re-thrown on the calling thread), so
 * an FMU error during initialization ends in std::terminate -> abort() when the pool has workers.
 * Report that as an error like the others (exit status 1); libstdc++ has already printed the
 * exception's what() on stderr. With --threads 0 such errors come back through the C API. */
static void on_abort(int sig)
{
    static const char msg[] =
        "cosim_master -> ERROR abort() inside libcosim or the FMU (an uncaught exception on a libcosim "
        "worker thread, e.g. an FMU error during initialization: see stderr; --threads 0 reports it "
        "through the C API)\n";
    ssize_t w = write(STDOUT_FILENO, msg, sizeof msg - 1);
    (void)w;
    (void)sig;
    _exit(1);
}

static void usage(void)
{
    fprintf(stderr,
            "usage: %s <fmu_path.fmu> <stop_s> <step_s> <csv_out|-> <out_var_names comma-separated>\n"
            "       [--set NAME=VALUE ...] [--threads N] [--override] [--verbose]\n",
            g_prog);
}

static void usage_error(const char* fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "%s: ", g_prog);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    usage();
    exit(2);
}

static double now_ns(void) { return 1e9 * fm_now_s(); }

/* Nearest integer of a non-negative finite x (halves away from zero), without libm. */
static long long round_nonneg(double x)
{
    return (long long)(x + 0.5);
}

static int parse_double(const char* s, double* out)
{
    char* end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

typedef struct {
    char* name;
    double value;
    cosim_value_reference vr;
    int causality;
} set_item;

/* Everything that needs releasing; error paths clean up the same way as the normal path. */
typedef struct {
    cosim_execution* execution;
    cosim_slave* slave;
    cosim_observer* last_values;
    cosim_observer* series;
    cosim_manipulator* overrides;
} handles;

static char g_error[4096];
static const char* g_failed_call = NULL;

/* Record the library's last error (must be read right after the failing call, same thread). */
static void cosim_failed(const char* call)
{
    const char* msg = cosim_last_error_message();
    snprintf(g_error, sizeof g_error, "%s", (msg && *msg) ? msg : "(no message)");
    g_failed_call = call;
}

static void own_error(const char* fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(g_error, sizeof g_error, fmt, ap);
    va_end(ap);
}

static int release(handles* h)
{
    int rc = 0;
    if (h->series && cosim_observer_destroy(h->series) != 0) rc = -1;
    if (h->last_values && cosim_observer_destroy(h->last_values) != 0) rc = -1;
    if (h->overrides && cosim_manipulator_destroy(h->overrides) != 0) rc = -1;
    /* The execution and the slave handle each hold a reference to the slave instance; its
     * destructor calls fmi2Terminate (if initialized) and fmi2FreeInstance when the last one goes,
     * here in cosim_local_slave_destroy, on this (the main) thread. */
    if (h->execution && cosim_execution_destroy(h->execution) != 0) rc = -1;
    if (h->slave && cosim_local_slave_destroy(h->slave) != 0) rc = -1;
    memset(h, 0, sizeof *h);
    return rc;
}

static const cosim_variable_description* find_variable(const cosim_variable_description* vars, int n,
                                                        const char* name)
{
    for (int i = 0; i < n; i++) {
        if (strncmp(vars[i].name, name, CM_NAME_MAX_SIZE) == 0) return &vars[i];
    }
    return NULL;
}

int main(int argc, char** argv)
{
    if (argc > 0 && argv[0]) {
        const char* slash = strrchr(argv[0], '/');
        g_prog = slash ? slash + 1 : argv[0];
    }
    if (argc < 6) usage_error("expected 5 positional arguments");

    const char* fmu_path = argv[1];
    double stop_s, step_s;
    if (parse_double(argv[2], &stop_s) != 0 || stop_s <= 0) usage_error("bad stop time '%s'", argv[2]);
    if (parse_double(argv[3], &step_s) != 0 || step_s <= 0) usage_error("bad step size '%s'", argv[3]);
    const char* csv_path = strcmp(argv[4], "-") == 0 ? NULL : argv[4];

    /* Output names. */
    char* names_buf = strdup(argv[5]);
    int n_out = 0;
    char** out_names = calloc(strlen(argv[5]) + 1, sizeof *out_names);
    if (!names_buf || !out_names) usage_error("out of memory");
    for (char* tok = strtok(names_buf, ","); tok; tok = strtok(NULL, ",")) out_names[n_out++] = tok;
    if (n_out == 0) usage_error("no output variable names");

    /* Options. */
    set_item* sets = calloc((size_t)argc, sizeof *sets);
    int n_sets = 0, use_override = 0, verbose = 0;
    for (int i = 6; i < argc; i++) {
        if (strcmp(argv[i], "--set") == 0) {
            if (++i >= argc) usage_error("--set needs NAME=VALUE");
            char* eq = strchr(argv[i], '=');
            if (!eq || eq == argv[i]) usage_error("--set needs NAME=VALUE, got '%s'", argv[i]);
            *eq = '\0';
            sets[n_sets].name = argv[i];
            if (parse_double(eq + 1, &sets[n_sets].value) != 0) usage_error("bad value in --set %s=%s", argv[i], eq + 1);
            n_sets++;
        } else if (strcmp(argv[i], "--threads") == 0) {
            if (++i >= argc) usage_error("--threads needs N");
            char* end = NULL;
            long n = strtol(argv[i], &end, 10);
            if (end == argv[i] || *end || n < 0 || n > 1024) usage_error("bad --threads '%s'", argv[i]);
            g_threads = n;
        } else if (strcmp(argv[i], "--override") == 0) {
            use_override = 1;
        } else if (strcmp(argv[i], "--verbose") == 0) {
            verbose = 1;
        } else {
            usage_error("unknown argument '%s'", argv[i]);
        }
    }

    if (!(step_s * 1e9 < 9e18)) usage_error("step size too large");
    const cosim_duration step_ns = (cosim_duration)round_nonneg(step_s * 1e9);
    const double n_steps_f = stop_s / step_s;
    if (step_ns <= 0) usage_error("step size below 1 ns");
    if (!(n_steps_f < 1e15) || n_steps_f * (double)step_ns > 9e18) usage_error("too many steps");
    const long long n_steps = round_nonneg(n_steps_f);
    if (n_steps < 1) usage_error("stop time shorter than half a step");

    signal(SIGABRT, on_abort);
    const cosim_version vc = cosim_libcosimc_version();
    const cosim_version vl = cosim_libcosim_version();

    handles h = {0};
    cosim_variable_description* vars = NULL;
    cosim_value_reference* out_vr = calloc((size_t)n_out, sizeof *out_vr);
    double* values = NULL; /* (n_steps + 1) rows of n_out values, or one row without CSV */
    int status = 1;

    if (cosim_log_setup_simple_console_logging() != 0) {
        cosim_failed("cosim_log_setup_simple_console_logging");
        goto fail;
    }
    cosim_log_set_output_level(verbose ? CM_LOG_INFO : CM_LOG_WARNING);

    const int threads_before = process_thread_count();
    h.execution = cosim_execution_create(0, step_ns);
    if (!h.execution) {
        cosim_failed("cosim_execution_create");
        goto fail;
    }
    const int worker_threads = process_thread_count() - threads_before;
    if (g_threads >= 0 && worker_threads != g_threads) {
        fprintf(stderr, "%s: warning: --threads %ld requested but libcosim created %d worker threads\n", g_prog,
                g_threads, worker_threads);
    }

    h.slave = cosim_local_slave_create(fmu_path, "fmu");
    if (!h.slave) {
        cosim_failed("cosim_local_slave_create");
        goto fail;
    }
    const cosim_slave_index slave = cosim_execution_add_slave(h.execution, h.slave);
    if (slave < 0) {
        cosim_failed("cosim_execution_add_slave");
        goto fail;
    }

    /* Variable descriptions: resolve names to value references. */
    const int n_vars = cosim_slave_get_num_variables(h.execution, slave);
    if (n_vars < 0) {
        cosim_failed("cosim_slave_get_num_variables");
        goto fail;
    }
    vars = calloc((size_t)(n_vars > 0 ? n_vars : 1), sizeof *vars);
    if (!vars) {
        own_error("out of memory");
        goto fail;
    }
    const int n_got = cosim_slave_get_variables(h.execution, slave, vars, (size_t)n_vars);
    if (n_got < 0) {
        cosim_failed("cosim_slave_get_variables");
        goto fail;
    }
    for (int k = 0; k < n_out; k++) {
        const cosim_variable_description* v = find_variable(vars, n_got, out_names[k]);
        if (!v || v->type != CM_VARIABLE_TYPE_REAL) {
            own_error("%s variable '%s'", v ? "not a real" : "no", out_names[k]);
            goto fail;
        }
        out_vr[k] = v->reference;
    }
    for (int k = 0; k < n_sets; k++) {
        const cosim_variable_description* v = find_variable(vars, n_got, sets[k].name);
        if (!v || v->type != CM_VARIABLE_TYPE_REAL) {
            own_error("%s variable '%s' (--set)", v ? "not a real" : "no", sets[k].name);
            goto fail;
        }
        sets[k].vr = v->reference;
        sets[k].causality = v->causality;
        if (cosim_execution_set_real_initial_value(h.execution, slave, sets[k].vr, sets[k].value) != 0) {
            cosim_failed("cosim_execution_set_real_initial_value");
            goto fail;
        }
    }

    if (use_override) {
        h.overrides = cosim_override_manipulator_create();
        if (!h.overrides) {
            cosim_failed("cosim_override_manipulator_create");
            goto fail;
        }
        if (cosim_execution_add_manipulator(h.execution, h.overrides) != 0) {
            cosim_failed("cosim_execution_add_manipulator");
            goto fail;
        }
        for (int k = 0; k < n_sets; k++) {
            if (sets[k].causality != CM_CAUSALITY_INPUT) continue; /* parameters: initial value only */
            if (cosim_manipulator_slave_set_real(h.overrides, slave, &sets[k].vr, 1, &sets[k].value) != 0) {
                cosim_failed("cosim_manipulator_slave_set_real");
                goto fail;
            }
        }
    }

    /* Observers: last values after each step; a time series for the initialized state (step 0). */
    h.last_values = cosim_last_value_observer_create();
    if (!h.last_values) {
        cosim_failed("cosim_last_value_observer_create");
        goto fail;
    }
    if (cosim_execution_add_observer(h.execution, h.last_values) != 0) {
        cosim_failed("cosim_execution_add_observer");
        goto fail;
    }
    h.series = cosim_buffered_time_series_observer_create(8);
    if (!h.series) {
        cosim_failed("cosim_buffered_time_series_observer_create");
        goto fail;
    }
    if (cosim_execution_add_observer(h.execution, h.series) != 0) {
        cosim_failed("cosim_execution_add_observer");
        goto fail;
    }
    for (int k = 0; k < n_out; k++) {
        if (cosim_observer_start_observing(h.series, slave, CM_VARIABLE_TYPE_REAL, out_vr[k]) != 0) {
            cosim_failed("cosim_observer_start_observing");
            goto fail;
        }
    }

    const size_t rows = csv_path ? (size_t)n_steps + 1 : 2;
    values = malloc(rows * (size_t)n_out * sizeof *values);
    if (!values) {
        own_error("cannot allocate %zu output rows", rows);
        goto fail;
    }

    /* Step 1: initialization + first step. */
    const double t_first0 = now_ns();
    if (cosim_execution_step(h.execution, 1) != 0) {
        cosim_failed("cosim_execution_step (step 1)");
        goto fail;
    }
    if (cosim_observer_slave_get_real(h.last_values, slave, out_vr, (size_t)n_out, values + n_out) != 0) {
        cosim_failed("cosim_observer_slave_get_real");
        goto fail;
    }
    const double t_first1 = now_ns();

    for (int k = 0; k < n_out; k++) {
        double v = 0.0;
        cosim_step_number sn = -1;
        cosim_time_point tp = -1;
        const int64_t got = cosim_observer_slave_get_real_samples(h.series, slave, out_vr[k], 0, 1, &v, &sn, &tp);
        if (got < 0) {
            cosim_failed("cosim_observer_slave_get_real_samples");
            goto fail;
        }
        if (got != 1 || sn != 0 || tp != 0) {
            own_error("no initial (step 0) sample of '%s' from the time-series observer", out_names[k]);
            goto fail;
        }
        values[k] = v;
        if (cosim_observer_stop_observing(h.series, slave, CM_VARIABLE_TYPE_REAL, out_vr[k]) != 0) {
            cosim_failed("cosim_observer_stop_observing");
            goto fail;
        }
    }

    /* Steps 2..n: the timed loop. */
    const double t_loop0 = now_ns();
    for (long long i = 2; i <= n_steps; i++) {
        if (cosim_execution_step(h.execution, 1) != 0) {
            cosim_failed("cosim_execution_step");
            goto fail;
        }
        double* row = values + (csv_path ? (size_t)i : 1) * (size_t)n_out;
        if (cosim_observer_slave_get_real(h.last_values, slave, out_vr, (size_t)n_out, row) != 0) {
            cosim_failed("cosim_observer_slave_get_real");
            goto fail;
        }
    }
    const double t_loop1 = now_ns();

    const double first_us = (t_first1 - t_first0) / 1e3;
    const double us_per_step = n_steps > 1 ? (t_loop1 - t_loop0) / 1e3 / (double)(n_steps - 1) : first_us;

    if (csv_path) {
        FILE* f = fopen(csv_path, "w");
        if (!f) {
            own_error("cannot open '%s': %s", csv_path, strerror(errno));
            goto fail;
        }
        fputs("time", f);
        for (int k = 0; k < n_out; k++) fprintf(f, ",%s", out_names[k]);
        fputc('\n', f);
        for (long long i = 0; i <= n_steps; i++) {
            /* the time libcosim passes to the FMU: integer nanoseconds / 1e9 */
            fprintf(f, "%.17g", (double)(i * step_ns) / 1e9);
            const double* row = values + (size_t)i * (size_t)n_out;
            for (int k = 0; k < n_out; k++) fprintf(f, ",%.17g", row[k]);
            fputc('\n', f);
        }
        if (fclose(f) != 0) {
            own_error("cannot write '%s': %s", csv_path, strerror(errno));
            goto fail;
        }
    }

    fprintf(stderr,
            "%s: libcosimc %d.%d.%d (libcosim %d.%d.%d); step %lld ns; libcosim worker threads %d%s; "
            "first step (with initialization) %.1f us\n",
            g_prog, vc.major, vc.minor, vc.patch, vl.major, vl.minor, vl.patch, (long long)step_ns, worker_threads,
            g_threads >= 0 ? " (--threads)" : " (libcosim default)", first_us);

    if (release(&h) != 0) {
        cosim_failed("teardown");
        goto fail;
    }
    printf("cosim_master -> OK steps=%lld us_per_step=%.3f\n", n_steps, us_per_step);
    fflush(stdout);
    status = 0;
    goto done;

fail:
    /* g_error was captured right after the failing call; teardown may overwrite the library's. */
    release(&h);
    if (g_failed_call) fprintf(stderr, "%s: failing call: %s\n", g_prog, g_failed_call);
    printf("cosim_master -> ERROR %s\n", g_error);
    fflush(stdout);
    status = 1;

done:
    free(values);
    free(vars);
    free(out_vr);
    free(sets);
    free(out_names);
    free(names_buf);
    return status;
}
