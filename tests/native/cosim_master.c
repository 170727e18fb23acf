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

/* ------------------------------------------------------------------------------------------ */
/* The command line.                                                                          */

typedef struct {
    const char* fmu_path;
    const char* csv_path; /* NULL: write no CSV */
    char* names_buf;      /* a copy of the names argument, cut up into out_names */
    char** out_names;
    int n_out;
    set_item* sets; /* room for argc of them */
    int n_sets, use_override, verbose;
    cosim_duration step_ns;
    long long n_steps;
} options;

/* The comma-separated output names (usage error when there are none). */
static void parse_out_names(const char* arg, options* o)
{
    o->names_buf = strdup(arg);
    o->n_out = 0;
    o->out_names = calloc(strlen(arg) + 1, sizeof *o->out_names);
    if (!o->names_buf || !o->out_names) usage_error("out of memory");
    for (char* tok = strtok(o->names_buf, ","); tok; tok = strtok(NULL, ",")) o->out_names[o->n_out++] = tok;
    if (o->n_out == 0) usage_error("no output variable names");
}

/* The options after the positional arguments (--threads sets g_threads). */
static void parse_flags(int argc, char** argv, options* o)
{
    o->sets = calloc((size_t)argc, sizeof *o->sets);
    o->n_sets = o->use_override = o->verbose = 0;
    for (int i = 6; i < argc; i++) {
        if (strcmp(argv[i], "--set") == 0) {
            if (++i >= argc) usage_error("--set needs NAME=VALUE");
            char* eq = strchr(argv[i], '=');
            if (!eq || eq == argv[i]) usage_error("--set needs NAME=VALUE, got '%s'", argv[i]);
            *eq = '\0';
            o->sets[o->n_sets].name = argv[i];
            if (parse_double(eq + 1, &o->sets[o->n_sets].value) != 0)
                usage_error("bad value in --set %s=%s", argv[i], eq + 1);
            o->n_sets++;
        } else if (strcmp(argv[i], "--threads") == 0) {
            if (++i >= argc) usage_error("--threads needs N");
            char* end = NULL;
            long n = strtol(argv[i], &end, 10);
            if (end == argv[i] || *end || n < 0 || n > 1024) usage_error("bad --threads '%s'", argv[i]);
            g_threads = n;
        } else if (strcmp(argv[i], "--override") == 0) {
            o->use_override = 1;
        } else if (strcmp(argv[i], "--verbose") == 0) {
            o->verbose = 1;
        } else {
            usage_error("unknown argument '%s'", argv[i]);
        }
    }
}

/* The step in integer nanoseconds and round(stop_s / step_s) steps (usage errors out of range). */
static void plan_steps(double stop_s, double step_s, options* o)
{
    if (!(step_s * 1e9 < 9e18)) usage_error("step size too large");
    o->step_ns = (cosim_duration)round_nonneg(step_s * 1e9);
    const double n_steps_f = stop_s / step_s;
    if (o->step_ns <= 0) usage_error("step size below 1 ns");
    if (!(n_steps_f < 1e15) || n_steps_f * (double)o->step_ns > 9e18) usage_error("too many steps");
    o->n_steps = round_nonneg(n_steps_f);
    if (o->n_steps < 1) usage_error("stop time shorter than half a step");
}

/* The whole command line, or exit 2 with the usage. */
static void parse_command_line(int argc, char** argv, options* o)
{
    if (argc > 0 && argv[0]) {
        const char* slash = strrchr(argv[0], '/');
        g_prog = slash ? slash + 1 : argv[0];
    }
    if (argc < 6) usage_error("expected 5 positional arguments");

    o->fmu_path = argv[1];
    double stop_s, step_s;
    if (parse_double(argv[2], &stop_s) != 0 || stop_s <= 0) usage_error("bad stop time '%s'", argv[2]);
    if (parse_double(argv[3], &step_s) != 0 || step_s <= 0) usage_error("bad step size '%s'", argv[3]);
    o->csv_path = strcmp(argv[4], "-") == 0 ? NULL : argv[4];
    parse_out_names(argv[5], o);
    parse_flags(argc, argv, o);
    plan_steps(stop_s, step_s, o);
}

/* ------------------------------------------------------------------------------------------ */
/* The run. Each step returns 0, or -1 with g_error (and g_failed_call for a libcosim call) set. */

typedef struct {
    handles h;
    cosim_slave_index slave;
    cosim_variable_description* vars;
    int n_vars; /* in vars */
    cosim_value_reference* out_vr;
    double* values; /* (n_steps + 1) rows of n_out values, or one row without CSV */
    int worker_threads;
    double first_us, us_per_step;
} session;

/* Console logging, the execution (counting the worker threads it starts) and the FMU as its slave. */
static int create_execution(const options* o, session* s)
{
    if (cosim_log_setup_simple_console_logging() != 0) {
        cosim_failed("cosim_log_setup_simple_console_logging");
        return -1;
    }
    cosim_log_set_output_level(o->verbose ? CM_LOG_INFO : CM_LOG_WARNING);

    const int threads_before = process_thread_count();
    s->h.execution = cosim_execution_create(0, o->step_ns);
    if (!s->h.execution) {
        cosim_failed("cosim_execution_create");
        return -1;
    }
    s->worker_threads = process_thread_count() - threads_before;
    if (g_threads >= 0 && s->worker_threads != g_threads) {
        fprintf(stderr, "%s: warning: --threads %ld requested but libcosim created %d worker threads\n", g_prog,
                g_threads, s->worker_threads);
    }

    s->h.slave = cosim_local_slave_create(o->fmu_path, "fmu");
    if (!s->h.slave) {
        cosim_failed("cosim_local_slave_create");
        return -1;
    }
    s->slave = cosim_execution_add_slave(s->h.execution, s->h.slave);
    if (s->slave < 0) {
        cosim_failed("cosim_execution_add_slave");
        return -1;
    }
    return 0;
}

/* The slave's variable descriptions. */
static int read_variables(session* s)
{
    const int n_vars = cosim_slave_get_num_variables(s->h.execution, s->slave);
    if (n_vars < 0) {
        cosim_failed("cosim_slave_get_num_variables");
        return -1;
    }
    s->vars = calloc((size_t)(n_vars > 0 ? n_vars : 1), sizeof *s->vars);
    if (!s->vars) {
        own_error("out of memory");
        return -1;
    }
    s->n_vars = cosim_slave_get_variables(s->h.execution, s->slave, s->vars, (size_t)n_vars);
    if (s->n_vars < 0) {
        cosim_failed("cosim_slave_get_variables");
        return -1;
    }
    return 0;
}

/* Names to value references: the outputs, then the --set variables (each given its initial value). */
static int resolve_variables(options* o, session* s)
{
    for (int k = 0; k < o->n_out; k++) {
        const cosim_variable_description* v = find_variable(s->vars, s->n_vars, o->out_names[k]);
        if (!v || v->type != CM_VARIABLE_TYPE_REAL) {
            own_error("%s variable '%s'", v ? "not a real" : "no", o->out_names[k]);
            return -1;
        }
        s->out_vr[k] = v->reference;
    }
    for (int k = 0; k < o->n_sets; k++) {
        set_item* set = &o->sets[k];
        const cosim_variable_description* v = find_variable(s->vars, s->n_vars, set->name);
        if (!v || v->type != CM_VARIABLE_TYPE_REAL) {
            own_error("%s variable '%s' (--set)", v ? "not a real" : "no", set->name);
            return -1;
        }
        set->vr = v->reference;
        set->causality = v->causality;
        if (cosim_execution_set_real_initial_value(s->h.execution, s->slave, set->vr, set->value) != 0) {
            cosim_failed("cosim_execution_set_real_initial_value");
            return -1;
        }
    }
    return 0;
}

/* --override: an override manipulator holding every --set input. */
static int add_overrides(const options* o, session* s)
{
    s->h.overrides = cosim_override_manipulator_create();
    if (!s->h.overrides) {
        cosim_failed("cosim_override_manipulator_create");
        return -1;
    }
    if (cosim_execution_add_manipulator(s->h.execution, s->h.overrides) != 0) {
        cosim_failed("cosim_execution_add_manipulator");
        return -1;
    }
    for (int k = 0; k < o->n_sets; k++) {
        if (o->sets[k].causality != CM_CAUSALITY_INPUT) continue; /* parameters: initial value only */
        if (cosim_manipulator_slave_set_real(s->h.overrides, s->slave, &o->sets[k].vr, 1, &o->sets[k].value) != 0) {
            cosim_failed("cosim_manipulator_slave_set_real");
            return -1;
        }
    }
    return 0;
}

/* Observers: last values after each step; a time series for the initialized state (step 0). */
static int add_observers(const options* o, session* s)
{
    s->h.last_values = cosim_last_value_observer_create();
    if (!s->h.last_values) {
        cosim_failed("cosim_last_value_observer_create");
        return -1;
    }
    if (cosim_execution_add_observer(s->h.execution, s->h.last_values) != 0) {
        cosim_failed("cosim_execution_add_observer");
        return -1;
    }
    s->h.series = cosim_buffered_time_series_observer_create(8);
    if (!s->h.series) {
        cosim_failed("cosim_buffered_time_series_observer_create");
        return -1;
    }
    if (cosim_execution_add_observer(s->h.execution, s->h.series) != 0) {
        cosim_failed("cosim_execution_add_observer");
        return -1;
    }
    for (int k = 0; k < o->n_out; k++) {
        if (cosim_observer_start_observing(s->h.series, s->slave, CM_VARIABLE_TYPE_REAL, s->out_vr[k]) != 0) {
            cosim_failed("cosim_observer_start_observing");
            return -1;
        }
    }
    return 0;
}

/* Step 1 (initialization + first step, timed on its own): its values into row 1. */
static int first_step(const options* o, session* s)
{
    const double t_first0 = now_ns();
    if (cosim_execution_step(s->h.execution, 1) != 0) {
        cosim_failed("cosim_execution_step (step 1)");
        return -1;
    }
    if (cosim_observer_slave_get_real(s->h.last_values, s->slave, s->out_vr, (size_t)o->n_out, s->values + o->n_out)
        != 0) {
        cosim_failed("cosim_observer_slave_get_real");
        return -1;
    }
    const double t_first1 = now_ns();
    s->first_us = (t_first1 - t_first0) / 1e3;
    return 0;
}

/* Row 0, the initialized state: the time series' step-0 samples (then it stops observing). */
static int read_initial_values(const options* o, session* s)
{
    for (int k = 0; k < o->n_out; k++) {
        double v = 0.0;
        cosim_step_number sn = -1;
        cosim_time_point tp = -1;
        const int64_t got =
            cosim_observer_slave_get_real_samples(s->h.series, s->slave, s->out_vr[k], 0, 1, &v, &sn, &tp);
        if (got < 0) {
            cosim_failed("cosim_observer_slave_get_real_samples");
            return -1;
        }
        if (got != 1 || sn != 0 || tp != 0) {
            own_error("no initial (step 0) sample of '%s' from the time-series observer", o->out_names[k]);
            return -1;
        }
        s->values[k] = v;
        if (cosim_observer_stop_observing(s->h.series, s->slave, CM_VARIABLE_TYPE_REAL, s->out_vr[k]) != 0) {
            cosim_failed("cosim_observer_stop_observing");
            return -1;
        }
    }
    return 0;
}

/* Steps 2..n: the timed loop (us_per_step; with one step, that of step 1). */
static int step_loop(const options* o, session* s)
{
    const double t_loop0 = now_ns();
    for (long long i = 2; i <= o->n_steps; i++) {
        if (cosim_execution_step(s->h.execution, 1) != 0) {
            cosim_failed("cosim_execution_step");
            return -1;
        }
        double* row = s->values + (o->csv_path ? (size_t)i : 1) * (size_t)o->n_out;
        if (cosim_observer_slave_get_real(s->h.last_values, s->slave, s->out_vr, (size_t)o->n_out, row) != 0) {
            cosim_failed("cosim_observer_slave_get_real");
            return -1;
        }
    }
    const double t_loop1 = now_ns();
    s->us_per_step = o->n_steps > 1 ? (t_loop1 - t_loop0) / 1e3 / (double)(o->n_steps - 1) : s->first_us;
    return 0;
}

/* Set up the execution, then steps 0..n with the values in s->values. */
static int simulate(options* o, session* s)
{
    if (create_execution(o, s) != 0 || read_variables(s) != 0 || resolve_variables(o, s) != 0) return -1;
    if (o->use_override && add_overrides(o, s) != 0) return -1;
    if (add_observers(o, s) != 0) return -1;
    const size_t rows = o->csv_path ? (size_t)o->n_steps + 1 : 2;
    s->values = malloc(rows * (size_t)o->n_out * sizeof *s->values);
    if (!s->values) {
        own_error("cannot allocate %zu output rows", rows);
        return -1;
    }
    if (first_step(o, s) != 0 || read_initial_values(o, s) != 0) return -1;
    return step_loop(o, s);
}

/* "time,<name>,..." and one row per communication point. */
static int write_csv(const options* o, const session* s)
{
    FILE* f = fopen(o->csv_path, "w");
    if (!f) {
        own_error("cannot open '%s': %s", o->csv_path, strerror(errno));
        return -1;
    }
    fputs("time", f);
    for (int k = 0; k < o->n_out; k++) fprintf(f, ",%s", o->out_names[k]);
    fputc('\n', f);
    for (long long i = 0; i <= o->n_steps; i++) {
        /* the time libcosim passes to the FMU: integer nanoseconds / 1e9 */
        fprintf(f, "%.17g", (double)(i * o->step_ns) / 1e9);
        const double* row = s->values + (size_t)i * (size_t)o->n_out;
        for (int k = 0; k < o->n_out; k++) fprintf(f, ",%.17g", row[k]);
        fputc('\n', f);
    }
    if (fclose(f) != 0) {
        own_error("cannot write '%s': %s", o->csv_path, strerror(errno));
        return -1;
    }
    return 0;
}

/* The stderr line on the setup: library versions, step, worker threads, the first step's time. */
static void print_setup(const options* o, const session* s, cosim_version vc, cosim_version vl)
{
    fprintf(stderr,
            "%s: libcosimc %d.%d.%d (libcosim %d.%d.%d); step %lld ns; libcosim worker threads %d%s; "
            "first step (with initialization) %.1f us\n",
            g_prog, vc.major, vc.minor, vc.patch, vl.major, vl.minor, vl.patch, (long long)o->step_ns,
            s->worker_threads, g_threads >= 0 ? " (--threads)" : " (libcosim default)", s->first_us);
}

/* The ERROR line (after the failing call's name on stderr, if a libcosim call); exit status 1. */
static int report_failure(session* s)
{
    /* g_error was captured right after the failing call; teardown may overwrite the library's. */
    release(&s->h);
    if (g_failed_call) fprintf(stderr, "%s: failing call: %s\n", g_prog, g_failed_call);
    printf("cosim_master -> ERROR %s\n", g_error);
    fflush(stdout);
    return 1;
}

int main(int argc, char** argv)
{
    options o;
    session s = {0};
    int status;
    parse_command_line(argc, argv, &o);

    signal(SIGABRT, on_abort);
    const cosim_version vc = cosim_libcosimc_version();
    const cosim_version vl = cosim_libcosim_version();
    s.out_vr = calloc((size_t)o.n_out, sizeof *s.out_vr);

    int failed = simulate(&o, &s) != 0 || (o.csv_path && write_csv(&o, &s) != 0);
    if (!failed) {
        print_setup(&o, &s, vc, vl);
        if (release(&s.h) != 0) {
            cosim_failed("teardown");
            failed = 1;
        }
    }
    if (failed) {
        status = report_failure(&s);
    } else {
        printf("cosim_master -> OK steps=%lld us_per_step=%.3f\n", o.n_steps, s.us_per_step);
        fflush(stdout);
        status = 0;
    }
    free(s.values);
    free(s.vars);
    free(s.out_vr);
    free(o.sets);
    free(o.out_names);
    free(o.names_buf);
    return status;
}
