/*
 * cosim_ssp_master: run an SSP system (an .ssp archive or an unpacked folder) through OSP libcosim's C API,
 * in a process with no Python: the system's FMUs must be self-contained.
 *
 *   cosim_ssp_master <ssp> <step_s> <n_steps> <csv_out> <comp.var,comp.var,...> [--set comp.var=VALUE ...]
 *
 * One fixed-step execution (cosim_ssp_fixed_step_execution_create, the SSD's connections and parameter
 * bindings), --set start values on top, n_steps calls of cosim_execution_step(1) (the first also initializes),
 * and after each step the named real variables from a last-value observer: CSV "time,<names>" (%.17g), one row
 * per step, time = k·step in integer nanoseconds like libcosim's.
 *
 * Output on stdout: "cosim_ssp_master -> OK steps=<n> libpython=<no|yes>" (Linux: /proc/self/maps is read
 * after the run, so the line proves no libpython was ever mapped), or "cosim_ssp_master -> ERROR <message>"
 * with exit status 1. Usage errors: exit status 2.
 *
 * Build: cc -O2 cosim_ssp_master.c -o cosim_ssp_master -L<dir of libcosimc.so> -lcosimc -Wl,-rpath,<dir>
 */
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cosim_api.h"
#include "fmu_master.h"

/* What cosim_api.h does not declare (libcosimc 0.11). */
typedef struct {
    char name[CM_NAME_MAX_SIZE];
    int index;
} cosim_slave_info;
cosim_execution *cosim_ssp_fixed_step_execution_create(const char *ssp_dir, bool start_time_defined,
                                                       cosim_time_point start_time, cosim_duration step_size);
int cosim_execution_get_num_slaves(cosim_execution *execution);
int cosim_execution_get_slave_infos(cosim_execution *execution, cosim_slave_info infos[], size_t num_slaves);

#define MAX_VARS 64

typedef struct {
    int slave;
    cosim_value_reference vr;
    char name[256];
} Var;

static int fail(const char *what) {
    const char *msg = cosim_last_error_message();
    printf("cosim_ssp_master -> ERROR %s: %s\n", what, msg ? msg : "(no message)");
    return 1;
}

/* comp.var -> (slave index, value reference); 0 if not found. */
static int lookup(cosim_execution *ex, const cosim_slave_info *infos, int n_slaves, const char *qualified, Var *out) {
    const char *dot = strchr(qualified, '.');
    if (dot == NULL || strlen(qualified) >= sizeof out->name) return 0;
    for (int s = 0; s < n_slaves; s++) {
        if (strlen(infos[s].name) != (size_t)(dot - qualified) || strncmp(infos[s].name, qualified, dot - qualified))
            continue;
        int nv = cosim_slave_get_num_variables(ex, infos[s].index);
        if (nv <= 0) return 0;
        cosim_variable_description *vars = calloc((size_t)nv, sizeof *vars);
        if (vars == NULL) return 0;
        int got = cosim_slave_get_variables(ex, infos[s].index, vars, (size_t)nv), ok = 0;
        for (int i = 0; i < got && !ok; i++)
            if (strcmp(vars[i].name, dot + 1) == 0) {
                out->slave = infos[s].index;
                out->vr = vars[i].reference;
                ok = 1;
            }
        free(vars);
        if (ok) snprintf(out->name, sizeof out->name, "%s", qualified);
        return ok;
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s <ssp> <step_s> <n_steps> <csv_out> <comp.var,...> [--set comp.var=VALUE ...]\n",
                argv[0]);
        return 2;
    }
    double step_s = atof(argv[2]);
    long n_steps = atol(argv[3]);
    if (!(step_s > 0.0) || n_steps < 1) {
        fprintf(stderr, "step_s must be > 0 and n_steps >= 1\n");
        return 2;
    }
    cosim_duration step_ns = (cosim_duration)(step_s * 1e9 + 0.5);
    cosim_log_setup_simple_console_logging();
    cosim_log_set_output_level(CM_LOG_ERROR);
    cosim_execution *ex = cosim_ssp_fixed_step_execution_create(argv[1], true, 0, step_ns);
    if (ex == NULL) return fail("loading the SSP");
    int n_slaves = cosim_execution_get_num_slaves(ex);
    cosim_slave_info *infos = calloc((size_t)(n_slaves > 0 ? n_slaves : 1), sizeof *infos);
    if (infos == NULL || cosim_execution_get_slave_infos(ex, infos, (size_t)n_slaves) < 0) return fail("slave infos");

    Var vars[MAX_VARS];
    int nv = 0;
    char *list = argv[5];
    for (char *tok = strtok(list, ","); tok != NULL; tok = strtok(NULL, ",")) {
        if (nv == MAX_VARS || !lookup(ex, infos, n_slaves, tok, &vars[nv])) {
            fprintf(stderr, "unknown variable %s\n", tok);
            return 2;
        }
        nv++;
    }
    for (int a = 6; a < argc; a++) {
        if (strcmp(argv[a], "--set") != 0 || a + 1 >= argc) {
            fprintf(stderr, "unknown option %s\n", argv[a]);
            return 2;
        }
        char *eq = strchr(argv[++a], '=');
        Var v;
        if (eq == NULL) return 2;
        *eq = '\0';
        if (!lookup(ex, infos, n_slaves, argv[a], &v)) {
            fprintf(stderr, "unknown variable %s\n", argv[a]);
            return 2;
        }
        if (cosim_execution_set_real_initial_value(ex, v.slave, v.vr, atof(eq + 1)) != 0) return fail("--set");
    }
    cosim_observer *obs = cosim_last_value_observer_create();
    if (obs == NULL || cosim_execution_add_observer(ex, obs) != 0) return fail("observer");
    FILE *csv = strcmp(argv[4], "-") == 0 ? NULL : fopen(argv[4], "wb");
    if (csv != NULL) {
        fputs("time", csv);
        for (int i = 0; i < nv; i++) fprintf(csv, ",%s", vars[i].name);
        fputc('\n', csv);
    }
    for (long k = 0; k < n_steps; k++) {
        if (cosim_execution_step(ex, 1) != 0) return fail("cosim_execution_step");
        if (csv == NULL) continue;
        fprintf(csv, "%.17g", (double)((k + 1) * step_ns) / 1e9);
        for (int i = 0; i < nv; i++) {
            double x = 0.0;
            if (cosim_observer_slave_get_real(obs, vars[i].slave, &vars[i].vr, 1, &x) != 0) return fail("observer read");
            fprintf(csv, ",%.17g", x);
        }
        fputc('\n', csv);
    }
    if (csv != NULL) fclose(csv);
    int mapped = fm_libpython_mapped();
    printf("cosim_ssp_master -> OK steps=%ld libpython=%s\n", n_steps, mapped < 0 ? "unknown" : mapped ? "yes" : "no");
    fflush(stdout);
    cosim_execution_destroy(ex);
    cosim_observer_destroy(obs);
    free(infos);
    return 0;
}
