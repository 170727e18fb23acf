/*
 * fmi2_fuzz: a call-sequence fuzzer for an FMI 2.0 Co-Simulation FMU, for tests (tests/test_fmu_fuzz.py).
 *
 *   fmi2_fuzz <resource_uri> <guid> <vars_file> <seed> <n_sequences> [max_calls] [-v]
 *
 * Runs n_sequences random, reproducible (seeded) sequences of valid and invalid FMI calls on one or two
 * instances: instantiate (also with a bad GUID, no resources, a bad folder, the wrong type, no callbacks),
 * setup, enter/exit initialization in and out of order, fmi2SetReal with value references in and out of
 * range and values in and out of range (NaN, inf, huge, denormal), fmi2GetReal, fmi2DoStep with random h
 * (0, negative, NaN, inf, tiny, long) and wrong times, FMU states (get/set/free, also across the two
 * instances, NULL and foreign pointers), serialization (intact, flipped bytes with and without a fixed
 * checksum, truncated, extended, garbage), reset, terminate, free, debug logging, status inquiries and
 * the non-Real accessors.
 *
 * Checks (a violation prints the sequence, the call and the recent calls, and the exit code is 3):
 *   - every status is a valid fmi2Status (fmi2OK .. fmi2Pending) and never fmi2Pending;
 *   - the error state: after an fmi2Error the fuzzer asks fmi2GetRealStatus(fmi2LastSuccessfulTime); if
 *     that also answers fmi2Error the error is latched, and then every call but fmi2Reset,
 *     fmi2FreeInstance, fmi2SetFMUstate and fmi2FreeFMUstate must answer fmi2Error until a reset or a
 *     state restore succeeds. Which errors latch is the run time's contract (build_fmu.py's documentation):
 *     bad start time, inputs, parameters, h, step time, a corrupt/foreign state always latch (checked, with
 *     the phase followed by the fuzzer); a call in the wrong phase and the inquiries do not;
 *   - calls that must succeed do: fmi2Reset, enter initialization when instantiated, terminate in step
 *     mode, fmi2GetFMUstate (outside the error state), instantiate with the right GUID and resources
 *     (and the wrong ones give NULL);
 *   - an intact serialized state deserializes (fmi2OK) in an instance not in the error state; flipped,
 *     truncated, extended or NULL bytes are refused;
 *   - fmi2Discard from fmi2DoStep leaves the FMU's time where it was;
 *   - replay: get state, step, set state, same step again gives the same outputs, bit for bit.
 * Crashes, memory errors and leaks are for the sanitizers (build with -fsanitize=address,undefined).
 *
 * The vars file has one line per variable: "<valueReference> <causality> <min> <max> <start>" (causality
 * input, parameter, output, ...; nan where the model description gives none).
 *
 * Built together with the FMU's sources (the fmi2* functions linked in), or with -DFUZZ_DLOPEN=<path of
 * the binary> to dlopen a built FMU binary instead (fmu_master.h: the loading and the table of fmi2*
 * functions, shared with c_master.c).
 *
 * Last line on stdout: "fuzz -> OK seed=S sequences=N calls=C OK=.. Warning=.. Discard=.. Error=.. Fatal=..
 * latched=.. must_latch=.. unlatched=.. instantiate_null=.. replays=.. logs=.. violations=V".
 */
#define _GNU_SOURCE

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#include "fmu_master.h"

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/common_interface_defs.h>
#define HAVE_DEATH_CALLBACK 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#include <sanitizer/common_interface_defs.h>
#define HAVE_DEATH_CALLBACK 1
#endif
#endif

#define N_INST 2
#define N_SLOTS 4
#define MAX_VARS 4096
#define TRACE 24

/* ---------------------------------------------------------------- the FMU's functions */

static FmFmi2 api; /* every function of FM_FMI2_FUNCTIONS */

#ifdef FUZZ_DLOPEN
#define STR2(x) #x
#define STR(x) STR2(x)
static FmLibrary lib;
static void *sym(const char *name) {
    void *f = fm_symbol(lib, name);
    if (f == NULL) {
        fprintf(stderr, "fmi2_fuzz: %s missing: %s\n", name, fm_error());
        exit(1);
    }
    return f;
}
#define BIND(name) api.name = (fmi2##name##TYPE *)sym("fmi2" #name);
static void bind_api(void) {
    lib = fm_open(STR(FUZZ_DLOPEN));
    if (lib == NULL) {
        fprintf(stderr, "fmi2_fuzz: dlopen: %s\n", fm_error());
        exit(1);
    }
#else
#define BIND(name) api.name = fmi2##name;
static void bind_api(void) {
#endif
    FM_FMI2_FUNCTIONS(BIND)
}

/* ---------------------------------------------------------------- random numbers */

static uint64_t rng;

static uint64_t next_u64(void) { /* splitmix64 */
    uint64_t z = (rng += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static unsigned below(unsigned n) { return n ? (unsigned)(next_u64() % n) : 0; }
static double uniform(void) { return (double)(next_u64() >> 11) * 0x1.0p-53; }
static int chance(double p) { return uniform() < p; }

/* ---------------------------------------------------------------- the model's variables */

typedef struct {
    fmi2ValueReference vr;
    int causality; /* 0 input, 1 parameter, 2 output, 3 other */
    double lo, hi, start;
} Var;

static Var vars[MAX_VARS];
static int n_vars;
static fmi2ValueReference max_vr;

static void read_vars(const char *path) {
    FILE *f = fopen(path, "r");
    char caus[64], lo[64], hi[64], st[64];
    unsigned long vr;
    if (f == NULL) {
        fprintf(stderr, "fmi2_fuzz: cannot open %s\n", path);
        exit(2);
    }
    while (n_vars < MAX_VARS && fscanf(f, "%lu %63s %63s %63s %63s", &vr, caus, lo, hi, st) == 5) {
        Var *v = &vars[n_vars++];
        v->vr = (fmi2ValueReference)vr;
        v->causality = strcmp(caus, "input") == 0 ? 0 : strcmp(caus, "parameter") == 0 ? 1
                     : strcmp(caus, "output") == 0  ? 2
                                                    : 3;
        v->lo = strtod(lo, NULL);
        v->hi = strtod(hi, NULL);
        v->start = strtod(st, NULL);
        if (v->vr > max_vr) max_vr = v->vr;
    }
    fclose(f);
    if (n_vars == 0) {
        fprintf(stderr, "fmi2_fuzz: no variables in %s\n", path);
        exit(2);
    }
}

static const Var *var_of(int causality) {
    for (int tries = 0; tries < 64; tries++) {
        const Var *v = &vars[below((unsigned)n_vars)];
        if (causality < 0 || v->causality == causality) return v;
    }
    return &vars[0];
}

static fmi2ValueReference random_vr(void) {
    switch (below(10)) {
    case 0: return max_vr + 1 + below(5);
    case 1: return 0xFFFFFFFFu - below(3);
    case 2: return (fmi2ValueReference)next_u64();
    default: return vars[below((unsigned)n_vars)].vr;
    }
}

static double in_range(const Var *v) {
    double lo = v->lo, hi = v->hi;
    if (isfinite(lo) && isfinite(hi)) return lo + uniform() * (hi - lo);
    if (isfinite(v->start)) return v->start * (0.5 + uniform());
    return uniform() * 100.0;
}

static double random_value(const Var *v) {
    switch (below(16)) {
    case 0: return NAN;
    case 1: return INFINITY;
    case 2: return -INFINITY;
    case 3: return 1e308;
    case 4: return -1e308;
    case 5: return 4.9e-324;
    case 6: return -0.0;
    case 7: return isfinite(v->hi) ? v->hi * (1.0 + 1e-12) + 1e-300 : 1e30;
    case 8: return isfinite(v->lo) ? v->lo - fabs(v->lo) * 1e-12 - 1e-300 : -1e30;
    case 9: return (uniform() - 0.5) * 1e6;
    case 10: return isfinite(v->start) ? v->start : 0.0;
    default: return in_range(v);
    }
}

/* ---------------------------------------------------------------- bookkeeping and checks */

typedef struct {
    fmi2Component c;
    int latched;
    int fatal;
    int phase; /* 0 instantiated, 1 initialization, 2 step mode, 3 terminated; -1 unknown */
    fmi2CallbackFunctions cb;
} Inst;

static Inst inst[N_INST];
static fmi2FMUstate slots[N_SLOTS];
static int slot_phase[N_SLOTS]; /* the phase saved in each slot's state; -1 unknown */
static unsigned char *ser; /* the last serialized state */
static size_t ser_size;
static int ser_phase = -1;
/* Set by the callers of the state functions for checked(): the slot involved (-1 none), whether the
 * bytes to deserialize are intact, the phase of the state handed to fmi2SetFMUstate. */
static int cur_slot = -1, cur_intact, cur_state_phase = -1;
static unsigned long long n_must_latch;
static const char *resource_uri, *guid;
static unsigned long long n_calls, counts[6], n_latched, n_unlatched, n_null, n_replays, n_logs, n_violations;
static unsigned long long seq_index, base_seed;
static int verbose;
static char trace[TRACE][160];
static unsigned trace_pos;

static const char *status_name(int s) {
    static const char *const names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    return s >= 0 && s < 6 ? names[s] : "INVALID";
}

static void note(const char *fmt, ...) {
    va_list ap;
    char *line = trace[trace_pos++ % TRACE];
    va_start(ap, fmt);
    vsnprintf(line, sizeof trace[0], fmt, ap);
    va_end(ap);
    if (verbose) fprintf(stderr, "[%llu] %s\n", seq_index, line);
}

static void dump_trace(void) {
    unsigned start = trace_pos > TRACE ? trace_pos - TRACE : 0;
    fprintf(stderr, "fmi2_fuzz: seed %llu, sequence %llu; the last calls:\n", base_seed, seq_index);
    for (unsigned i = start; i < trace_pos; i++) fprintf(stderr, "    %s\n", trace[i % TRACE]);
}

#ifdef HAVE_DEATH_CALLBACK
static void on_death(void) { dump_trace(); }
#endif

static void violation(const char *fmt, ...) {
    va_list ap;
    n_violations++;
    fprintf(stderr, "fmi2_fuzz: VIOLATION: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    dump_trace();
    if (n_violations > 20) {
        fprintf(stderr, "fmi2_fuzz: too many violations, stopping\n");
        exit(3);
    }
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char buf[4096];
    va_list ap;
    (void)env;
    n_logs++;
    if ((unsigned)status > fmi2Pending) violation("logger called with status %d", (int)status);
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message ? message : "", ap);
    va_end(ap);
    if (verbose) fprintf(stderr, "    LOG %s %s %s %s\n", name ? name : "(null)", status_name(status),
                         category ? category : "(null)", buf);
}

/* Recovery calls: allowed to succeed in the error state. */
enum { ORDINARY = 0, RECOVERY = 1 };

static int starts(const char *s, const char *prefix) { return strncmp(s, prefix, strlen(prefix)) == 0; }

/* Must an fmi2Error of ``call`` in phase ``ph`` latch the error state? The run time's contract
 * (build_fmu.py's documentation): bad inputs, parameters, start time, h, step time, a corrupt or foreign
 * state latch; a call in the wrong phase and the inquiries (getters, sizes, status kinds) do not. */
static int must_latch(const char *call, int ph) {
    if (starts(call, "fmi2DeSerializeFMUstate") || starts(call, "fmi2SetFMUstate")) return 1;
    if (ph < 0) return 0;
    if (starts(call, "fmi2SetupExperiment")) return ph == 0;
    if (starts(call, "fmi2ExitInitializationMode")) return ph == 1;
    if (starts(call, "fmi2SetReal") || starts(call, "fmi2DoStep")) return ph <= 2;
    return 0;
}

/* Must ``call`` succeed (fmi2OK) in phase ``ph``, the error state ``latched``? Reset always; enter
 * initialization in the instantiated state, terminate in step mode, get state into a slot otherwise. */
static int must_succeed(const char *call, int ph, int latched) {
    if (strcmp(call, "fmi2Reset") == 0) return 1;
    if (latched || ph < 0) return 0;
    if (starts(call, "fmi2EnterInitializationMode")) return ph == 0;
    if (starts(call, "fmi2Terminate")) return ph == 2;
    return strcmp(call, "fmi2GetFMUstate") == 0 || strcmp(call, "fmi2GetFMUstate (replay)") == 0;
}

/* The phase model after a call that answered ``s``. */
static void follow_phase(Inst *in, const char *call, fmi2Status s) {
    int ok = s <= fmi2Warning;
    if (starts(call, "fmi2SetFMUstate")) {
        in->phase = ok ? cur_state_phase : -1; /* a failed restore may have changed the phase */
    } else if (!ok) {
        return;
    } else if (starts(call, "fmi2EnterInitializationMode")) {
        in->phase = 1;
    } else if (starts(call, "fmi2ExitInitializationMode")) {
        in->phase = 2;
    } else if (starts(call, "fmi2Terminate")) {
        in->phase = 3;
    } else if (starts(call, "fmi2Reset")) {
        in->phase = 0;
    } else if (starts(call, "fmi2GetFMUstate") && cur_slot >= 0) {
        slot_phase[cur_slot] = in->phase;
    } else if (starts(call, "fmi2DeSerializeFMUstate") && cur_slot >= 0) {
        slot_phase[cur_slot] = cur_intact ? ser_phase : -1;
    }
}

/* Check the status of a call on instance k and update the error-state model. */
static fmi2Status checked(int k, const char *call, fmi2Status s, int kind) {
    Inst *in = &inst[k];
    int latch_expected = must_latch(call, in->phase);
    int success_expected = must_succeed(call, in->phase, in->latched);
    n_calls++;
    note("inst %d %s -> %s", k, call, status_name((int)s));
    if ((unsigned)s > fmi2Pending) {
        violation("%s returned %d, not an fmi2Status", call, (int)s);
        return s;
    }
    counts[s]++;
    if (success_expected && s != fmi2OK)
        violation("%s answered %s in phase %d (expected fmi2OK)", call, status_name((int)s), in->phase);
    if (s == fmi2Pending) violation("%s returned fmi2Pending (the FMU is synchronous)", call);
    if (s == fmi2Fatal) {
        in->fatal = 1;
        return s;
    }
    if (in->latched && kind == ORDINARY && s != fmi2Error)
        violation("%s answered %s in the error state (only reset/free/setFMUstate may succeed)", call,
                  status_name((int)s));
    if (s == fmi2Error) {
        double t = NAN;
        fmi2Status p = api.GetRealStatus(in->c, fmi2LastSuccessfulTime, &t);
        n_calls++;
        if ((unsigned)p > fmi2Pending) violation("fmi2GetRealStatus (probe) returned %d", (int)p);
        else counts[p]++;
        if (p == fmi2Error) {
            if (!in->latched) n_latched++;
            if (latch_expected) n_must_latch++;
            in->latched = 1;
        } else {
            if (in->latched && kind == ORDINARY)
                violation("the error state ended without reset/setFMUstate (after %s)", call);
            if (latch_expected)
                violation("%s answered fmi2Error in phase %d but did not latch the error state", call, in->phase);
            if (kind == ORDINARY) n_unlatched++;
            in->latched = 0;
        }
    } else if (kind == RECOVERY && s <= fmi2Warning && !starts(call, "fmi2FreeFMUstate")) {
        in->latched = 0;
    }
    follow_phase(in, call, s);
    return s;
}

/* ---------------------------------------------------------------- calls */

static const char *BAD_GUID = "{00000000-0000-0000-0000-000000000000}";

static void do_instantiate(int k) {
    Inst *in = &inst[k];
    const char *name = k ? "fuzz1" : "fuzz0", *g = guid, *res = resource_uri, *what = "ok";
    fmi2Type type = fmi2CoSimulation;
    fmi2CallbackFunctions *cb = &in->cb;
    char longname[600];
    int v = chance(0.7) ? 0 : (int)below(11);
    if (in->c != NULL) {
        api.FreeInstance(in->c);
        note("inst %d fmi2FreeInstance (before instantiate)", k);
        in->c = NULL;
    }
    memset(cb, 0, sizeof *cb);
    cb->logger = logger;
    cb->allocateMemory = calloc;
    cb->freeMemory = free;
    switch (v) {
    case 1: g = BAD_GUID, what = "bad GUID"; break;
    case 2: g = NULL, what = "NULL GUID"; break;
    case 3: res = NULL, what = "NULL resources"; break;
    case 4: res = "", what = "empty resources"; break;
    case 5: res = "file:///nonexistent/folder/resources", what = "missing folder"; break;
    case 6: type = fmi2ModelExchange, what = "ModelExchange"; break;
    case 7: cb = NULL, what = "NULL callbacks"; break;
    case 8: cb->logger = NULL, what = "no logger"; break;
    case 9: name = NULL, what = "NULL name"; break;
    case 10:
        memset(longname, 'x', sizeof longname - 1);
        longname[sizeof longname - 1] = '\0';
        name = longname, what = "long name";
        break;
    default: break;
    }
    in->c = api.Instantiate(name, type, g, res, cb, fmi2False, chance(0.5) ? fmi2True : fmi2False);
    n_calls++;
    in->latched = in->fatal = 0;
    in->phase = 0;
    note("inst %d fmi2Instantiate (%s) -> %s", k, what, in->c ? "instance" : "NULL");
    if (in->c == NULL) {
        n_null++;
        if (v == 0) violation("fmi2Instantiate with the right GUID and resources returned NULL");
    } else if (v >= 1 && v <= 6) {
        violation("fmi2Instantiate (%s) returned an instance", what);
    }
}

static double real_status_time(int k) {
    double t = NAN;
    if (api.GetRealStatus(inst[k].c, fmi2LastSuccessfulTime, &t) != fmi2OK) return NAN;
    return t;
}

static double random_h(void) {
    switch (below(20)) {
    case 0: return 0.0;
    case 1: return -1e-4;
    case 2: return NAN;
    case 3: return INFINITY;
    case 4: return -INFINITY;
    case 5: return 4.9e-324;
    case 6: return 1e-12;
    case 10: return 1e300; /* beyond the internal-step cap: refused */
    case 7: return 2e-3; /* a long step (many internal steps) */
    case 8: return 1.2345e-4;
    case 9: return 1e-5;
    default: return 1e-4;
    }
}

static double random_t(double t) {
    switch (below(12)) {
    case 0: return t + 1.0;
    case 1: return t - 1e-3;
    case 2: return NAN;
    case 3: return INFINITY;
    case 4: return t + 1e-12; /* within the tolerance */
    default: return isnan(t) ? 0.0 : t;
    }
}

static void do_set_real(int k) {
    fmi2ValueReference vr[4];
    double val[4];
    size_t n = below(5);
    char desc[128];
    int o = 0;
    for (size_t i = 0; i < n; i++) {
        const Var *v = chance(0.8) ? var_of(chance(0.6) ? 0 : 1) : var_of(-1);
        vr[i] = chance(0.85) ? v->vr : random_vr();
        val[i] = chance(0.7) ? in_range(v) : random_value(v);
        o += snprintf(desc + o, sizeof desc - (size_t)o, " %u=%.3g", vr[i], val[i]);
        if (o >= (int)sizeof desc) o = (int)sizeof desc - 1;
    }
    if (n && chance(0.03)) {
        checked(k, "fmi2SetReal (NULL arrays)", api.SetReal(inst[k].c, NULL, n, NULL), ORDINARY);
        return;
    }
    note("set%s", desc);
    checked(k, "fmi2SetReal", api.SetReal(inst[k].c, vr, n, val), ORDINARY);
}

static void do_get_real(int k) {
    fmi2ValueReference vr[8];
    double val[8];
    size_t n = below(9);
    for (size_t i = 0; i < n; i++) vr[i] = chance(0.9) ? var_of(-1)->vr : random_vr();
    if (n && chance(0.03)) {
        checked(k, "fmi2GetReal (NULL values)", api.GetReal(inst[k].c, vr, n, NULL), ORDINARY);
        return;
    }
    checked(k, "fmi2GetReal", api.GetReal(inst[k].c, vr, n, val), ORDINARY);
}

static void do_step(int k) {
    double t = real_status_time(k), h = random_h();
    double tt = random_t(t);
    char what[96];
    fmi2Status r;
    snprintf(what, sizeof what, "fmi2DoStep(%.17g, %.17g)", tt, h);
    r = checked(k, what, api.DoStep(inst[k].c, tt, h, chance(0.5) ? fmi2True : fmi2False), ORDINARY);
    if (r == fmi2Discard && !inst[k].latched) {
        double after = real_status_time(k);
        if (!(after == t)) violation("fmi2DoStep answered fmi2Discard but the time moved from %.17g to %.17g", t, after);
    }
}

/* A few valid steps with valid inputs, to get into the dynamics. */
static void do_steps(int k) {
    const Var *w = var_of(0);
    unsigned n = 2 + below(8);
    for (unsigned i = 0; i < n && inst[k].c && !inst[k].fatal; i++) {
        double t = real_status_time(k), v = in_range(w);
        if (isnan(t)) t = 0.0;
        if (checked(k, "fmi2SetReal (run)", api.SetReal(inst[k].c, &w->vr, 1, &v), ORDINARY) > fmi2Warning) break;
        if (checked(k, "fmi2DoStep (run)", api.DoStep(inst[k].c, t, 1e-4, fmi2True), ORDINARY) > fmi2Warning) break;
    }
}

static fmi2FMUstate fake_state(void) {
    static uint64_t fake[16]; /* zeroed: not a state of any FMU */
    return (fmi2FMUstate)fake;
}

static void do_get_state(int k) {
    int s = (int)below(N_SLOTS);
    if (chance(0.02)) {
        checked(k, "fmi2GetFMUstate (NULL)", api.GetFMUstate(inst[k].c, NULL), ORDINARY);
        return;
    }
    cur_slot = s;
    checked(k, "fmi2GetFMUstate", api.GetFMUstate(inst[k].c, &slots[s]), ORDINARY);
    cur_slot = -1;
}

static void do_set_state(int k) {
    int s = (int)below(N_SLOTS);
    fmi2FMUstate st = slots[s];
    const char *what = "fmi2SetFMUstate";
    cur_state_phase = slot_phase[s];
    if (chance(0.05)) st = NULL, what = "fmi2SetFMUstate (NULL)";
    else if (chance(0.05)) st = fake_state(), what = "fmi2SetFMUstate (foreign pointer)";
    checked(k, what, api.SetFMUstate(inst[k].c, st), RECOVERY);
}

static void do_free_state(int k) {
    int s = (int)below(N_SLOTS);
    fmi2Status r;
    if (chance(0.05)) {
        fmi2FMUstate f = fake_state();
        checked(k, "fmi2FreeFMUstate (foreign pointer)", api.FreeFMUstate(inst[k].c, &f), RECOVERY);
        return;
    }
    r = checked(k, "fmi2FreeFMUstate", api.FreeFMUstate(inst[k].c, &slots[s]), RECOVERY);
    if (r <= fmi2Warning && slots[s] != NULL) {
        violation("fmi2FreeFMUstate returned %s but left the pointer set", status_name((int)r));
        slots[s] = NULL; /* do not pass it on */
    }
}

static void do_serialize(int k) {
    int s = (int)below(N_SLOTS);
    size_t size = 0;
    unsigned char *buf;
    fmi2Status r;
    fmi2FMUstate st = chance(0.05) ? fake_state() : slots[s];
    r = checked(k, "fmi2SerializedFMUstateSize", api.SerializedFMUstateSize(inst[k].c, st, &size), ORDINARY);
    if (r > fmi2Warning) return;
    if (size > (1u << 26)) {
        violation("fmi2SerializedFMUstateSize says %zu bytes", size);
        return;
    }
    buf = malloc(size + 16);
    if (buf == NULL) exit(1);
    if (chance(0.05)) {
        r = checked(k, "fmi2SerializeFMUstate (short buffer)", api.SerializeFMUstate(inst[k].c, st, (fmi2Byte *)buf,
                                                                                      size ? size - 1 : 0),
                    ORDINARY);
        if (r != fmi2Error) violation("fmi2SerializeFMUstate into a short buffer answered %s", status_name((int)r));
        free(buf);
        return;
    }
    r = checked(k, "fmi2SerializeFMUstate", api.SerializeFMUstate(inst[k].c, st, (fmi2Byte *)buf, size), ORDINARY);
    if (r <= fmi2Warning) {
        free(ser);
        ser = buf;
        ser_size = size;
        ser_phase = st == slots[s] ? slot_phase[s] : -1;
    } else {
        free(buf);
    }
}

static uint64_t fnv1a(const unsigned char *p, size_t n) {
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

static void do_deserialize(int k) {
    int s = (int)below(N_SLOTS), v = (int)below(8);
    size_t size = ser_size;
    unsigned char *buf;
    const char *what = "intact";
    fmi2Status r;
    int was_latched = inst[k].latched;
    if (ser == NULL && v != 6 && v != 7) v = 6;
    buf = malloc(size + 256); /* room for "extended" and "garbage" */
    if (buf == NULL) exit(1);
    if (ser) memcpy(buf, ser, size);
    switch (v) {
    case 1: /* one byte flipped: the checksum catches it */
        if (size) buf[below((unsigned)size)] ^= (unsigned char)(1u << below(8));
        what = "flipped byte";
        break;
    case 2: /* flipped, checksum fixed: the structure checks and the model's part must cope */
        if (size > 8) {
            buf[below((unsigned)(size - 8))] ^= (unsigned char)(1u + below(255));
            uint64_t h = fnv1a(buf, size - 8);
            memcpy(buf + size - 8, &h, 8);
        }
        what = "flipped byte, checksum fixed";
        break;
    case 3:
        size = below((unsigned)size);
        what = "truncated";
        break;
    case 4:
        memset(buf + size, 0xAB, 64);
        size += 1 + below(64);
        what = "extended";
        break;
    case 5: { /* a double of the model's part replaced by NaN/inf/huge, checksum fixed */
        static const double bad[] = {NAN, INFINITY, -INFINITY, 1e308, -1e308, 0.0};
        if (size >= 24) {
            size_t words = (size - 8) / 8, w = words / 2 + below((unsigned)(words - words / 2));
            memcpy(buf + 8 * w, &bad[below(6)], 8);
            uint64_t h = fnv1a(buf, size - 8);
            memcpy(buf + size - 8, &h, 8);
        }
        what = "bad double, checksum fixed";
        break;
    }
    case 6:
        size = below(200);
        for (size_t i = 0; i < size; i++) buf[i] = (unsigned char)next_u64();
        if (size >= 8 && chance(0.5)) memcpy(buf, "B2BFMUST", 8);
        what = "garbage";
        break;
    case 7:
        free(buf);
        buf = NULL;
        size = below(2) ? 0 : 16;
        what = "NULL buffer";
        break;
    default: break;
    }
    char call[80];
    snprintf(call, sizeof call, "fmi2DeSerializeFMUstate (%s, %zu bytes)", what, size);
    cur_slot = s;
    cur_intact = v == 0;
    r = checked(k, call, api.DeSerializeFMUstate(inst[k].c, (const fmi2Byte *)buf, size, &slots[s]), ORDINARY);
    cur_slot = -1;
    if (v == 0 && !was_latched && r != fmi2OK) violation("an intact serialized state did not deserialize");
    if ((v == 1 || v == 3 || v == 4 || v == 7) && r != fmi2Error)
        violation("a %s serialized state deserialized (%s)", what, status_name((int)r));
    free(buf);
}

static void do_logging(int k) {
    static const char *const cats[] = {"logAll", "logStatusError", "logStatusWarning", "logStatusDiscard",
                                       "logStatusFatal", "noSuchCategory", NULL};
    const char *pick[4];
    size_t n = below(4);
    for (size_t i = 0; i < n; i++) pick[i] = cats[below(7)];
    if (n && chance(0.05)) {
        checked(k, "fmi2SetDebugLogging (NULL array)", api.SetDebugLogging(inst[k].c, fmi2True, n, NULL), ORDINARY);
        return;
    }
    checked(k, "fmi2SetDebugLogging", api.SetDebugLogging(inst[k].c, chance(0.5), n, pick), ORDINARY);
}

static void do_status(int k) {
    fmi2StatusKind kind = (fmi2StatusKind)(chance(0.9) ? below(4) : 77);
    fmi2Status st;
    fmi2Real r;
    fmi2Integer i;
    fmi2Boolean b;
    fmi2String str;
    switch (below(5)) {
    case 0: checked(k, "fmi2GetStatus", api.GetStatus(inst[k].c, kind, &st), ORDINARY); break;
    case 1: checked(k, "fmi2GetRealStatus", api.GetRealStatus(inst[k].c, kind, &r), ORDINARY); break;
    case 2: checked(k, "fmi2GetIntegerStatus", api.GetIntegerStatus(inst[k].c, kind, &i), ORDINARY); break;
    case 3: checked(k, "fmi2GetBooleanStatus", api.GetBooleanStatus(inst[k].c, kind, &b), ORDINARY); break;
    default: checked(k, "fmi2GetStringStatus", api.GetStringStatus(inst[k].c, kind, &str), ORDINARY); break;
    }
}

static void do_non_real(int k) {
    fmi2ValueReference vr[2] = {random_vr(), random_vr()};
    fmi2Integer iv[2] = {1, 2};
    fmi2Boolean bv[2] = {fmi2True, fmi2False};
    fmi2String sv[2] = {"a", NULL};
    size_t n = below(3);
    switch (below(7)) {
    case 0: checked(k, "fmi2GetInteger", api.GetInteger(inst[k].c, vr, n, iv), ORDINARY); break;
    case 1: checked(k, "fmi2SetInteger", api.SetInteger(inst[k].c, vr, n, iv), ORDINARY); break;
    case 2: checked(k, "fmi2GetBoolean", api.GetBoolean(inst[k].c, vr, n, bv), ORDINARY); break;
    case 3: checked(k, "fmi2SetBoolean", api.SetBoolean(inst[k].c, vr, n, bv), ORDINARY); break;
    case 4: checked(k, "fmi2GetString", api.GetString(inst[k].c, vr, n, sv), ORDINARY); break;
    case 5: checked(k, "fmi2SetString", api.SetString(inst[k].c, vr, n, sv), ORDINARY); break;
    default: checked(k, "fmi2CancelStep", api.CancelStep(inst[k].c), ORDINARY); break;
    }
}

/* Get state, step, restore, the same step again: the same outputs, bit for bit. */
static void do_replay(int k) {
    fmi2FMUstate st = NULL;
    fmi2ValueReference vr[MAX_VARS > 64 ? 64 : MAX_VARS];
    double a[64], b[64];
    size_t n = 0;
    double t = real_status_time(k), h = chance(0.5) ? 1e-4 : 3.3e-4;
    fmi2Status s1, s2;
    if (isnan(t) || inst[k].latched) return;
    for (int i = 0; i < n_vars && n < 64; i++)
        if (vars[i].causality == 2) vr[n++] = vars[i].vr;
    if (checked(k, "fmi2GetFMUstate (replay)", api.GetFMUstate(inst[k].c, &st), ORDINARY) != fmi2OK) return;
    s1 = checked(k, "fmi2DoStep (replay 1)", api.DoStep(inst[k].c, t, h, fmi2False), ORDINARY);
    if (s1 <= fmi2Warning) s1 = checked(k, "fmi2GetReal (replay 1)", api.GetReal(inst[k].c, vr, n, a), ORDINARY);
    cur_state_phase = inst[k].phase;
    if (!inst[k].fatal && checked(k, "fmi2SetFMUstate (replay)", api.SetFMUstate(inst[k].c, st), RECOVERY) == fmi2OK) {
        s2 = checked(k, "fmi2DoStep (replay 2)", api.DoStep(inst[k].c, t, h, fmi2False), ORDINARY);
        if (s2 <= fmi2Warning) s2 = checked(k, "fmi2GetReal (replay 2)", api.GetReal(inst[k].c, vr, n, b), ORDINARY);
        if (s1 != s2) violation("replay: the step answered %s, then %s", status_name((int)s1), status_name((int)s2));
        else if (s1 <= fmi2Warning && memcmp(a, b, n * sizeof a[0]) != 0)
            violation("replay: the same step from the same state gave other outputs");
        else n_replays++;
    }
    if (!inst[k].fatal) checked(k, "fmi2FreeFMUstate (replay)", api.FreeFMUstate(inst[k].c, &st), RECOVERY);
}

/* ---------------------------------------------------------------- sequences */

static void warm_start(int k);

static void one_call(void) {
    int k = (int)below(N_INST);
    Inst *in = &inst[k];
    unsigned op;
    if (in->c == NULL || in->fatal) {
        if (in->fatal) {
            api.FreeInstance(in->c);
            note("inst %d fmi2FreeInstance (after fmi2Fatal)", k);
            in->c = NULL;
        }
        do_instantiate(k);
        return;
    }
    if (in->latched && chance(0.5)) { /* the way back, so that more calls reach step mode */
        if (chance(0.5)) checked(k, "fmi2Reset", api.Reset(in->c), RECOVERY);
        else do_set_state(k);
        if (!in->latched && chance(0.7)) warm_start(k);
        return;
    }
    op = below(100);
    if (op < 4) do_instantiate(k);
    else if (op < 10) checked(k, "fmi2SetupExperiment",
                              api.SetupExperiment(in->c, chance(0.3), 1e-6, chance(0.85) ? 0.0 : random_value(&vars[0]),
                                                  chance(0.5), chance(0.5) ? 1.0 : -1.0),
                              ORDINARY);
    else if (op < 16) checked(k, "fmi2EnterInitializationMode", api.EnterInitializationMode(in->c), ORDINARY);
    else if (op < 22) checked(k, "fmi2ExitInitializationMode", api.ExitInitializationMode(in->c), ORDINARY);
    else if (op < 32) do_set_real(k);
    else if (op < 38) do_get_real(k);
    else if (op < 50) do_step(k);
    else if (op < 56) do_steps(k);
    else if (op < 61) do_get_state(k);
    else if (op < 66) do_set_state(k);
    else if (op < 69) do_free_state(k);
    else if (op < 73) do_serialize(k);
    else if (op < 79) do_deserialize(k);
    else if (op < 83) checked(k, "fmi2Reset", api.Reset(in->c), RECOVERY);
    else if (op < 86) checked(k, "fmi2Terminate", api.Terminate(in->c), ORDINARY);
    else if (op < 88) {
        api.FreeInstance(in->c);
        n_calls++;
        note("inst %d fmi2FreeInstance", k);
        in->c = NULL;
    } else if (op < 90) do_logging(k);
    else if (op < 93) do_status(k);
    else if (op < 96) do_non_real(k);
    else do_replay(k);
}

/* A valid start most of the time, so that the sequences reach step mode. */
static void warm_start(int k) {
    Inst *in = &inst[k];
    if (in->c == NULL || chance(0.3)) return;
    checked(k, "fmi2SetupExperiment", api.SetupExperiment(in->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), ORDINARY);
    checked(k, "fmi2EnterInitializationMode", api.EnterInitializationMode(in->c), ORDINARY);
    if (chance(0.5)) do_set_real(k);
    checked(k, "fmi2ExitInitializationMode", api.ExitInitializationMode(in->c), ORDINARY);
}

static void run_sequence(unsigned max_calls) {
    unsigned n = 1 + below(max_calls);
    for (int s = 0; s < N_SLOTS; s++) slot_phase[s] = -1;
    ser_phase = -1;
    for (int k = 0; k < N_INST; k++) {
        memset(&inst[k], 0, sizeof inst[k]);
        if (k == 0 || chance(0.4)) {
            do_instantiate(k);
            warm_start(k);
        }
    }
    for (unsigned i = 0; i < n; i++) one_call();
    /* Clean up: every state through a live instance (states outlive the instance that made them). */
    int live = -1;
    for (int k = 0; k < N_INST; k++)
        if (inst[k].c != NULL && !inst[k].fatal) live = k;
    for (int s = 0; s < N_SLOTS; s++) {
        if (slots[s] == NULL) continue;
        if (live < 0) {
            inst[0].c = api.Instantiate("cleanup", fmi2CoSimulation, guid, resource_uri, &inst[0].cb, fmi2False,
                                        fmi2False);
            if (inst[0].c == NULL) {
                violation("cannot instantiate to free the states");
                break;
            }
            inst[0].latched = inst[0].fatal = 0;
            inst[0].phase = 0;
            live = 0;
        }
        checked(live, "fmi2FreeFMUstate (cleanup)", api.FreeFMUstate(inst[live].c, &slots[s]), RECOVERY);
        if (slots[s] != NULL) {
            violation("fmi2FreeFMUstate left state %d set", s);
            slots[s] = NULL;
        }
    }
    for (int k = 0; k < N_INST; k++) {
        if (inst[k].c != NULL) api.FreeInstance(inst[k].c);
        inst[k].c = NULL;
    }
    free(ser);
    ser = NULL;
    ser_size = 0;
}

int main(int argc, char **argv) {
    unsigned long long n_seq;
    unsigned max_calls = 30;
    if (argc < 6) {
        fprintf(stderr, "usage: %s <resource_uri> <guid> <vars_file> <seed> <n_sequences> [max_calls] [-v]\n", argv[0]);
        return 2;
    }
    resource_uri = argv[1];
    guid = argv[2];
    read_vars(argv[3]);
    base_seed = strtoull(argv[4], NULL, 10);
    n_seq = strtoull(argv[5], NULL, 10);
    for (int i = 6; i < argc; i++) {
        if (strcmp(argv[i], "-v") == 0) verbose = 1;
        else max_calls = (unsigned)strtoul(argv[i], NULL, 10);
    }
    if (max_calls == 0) max_calls = 1;
#ifdef HAVE_DEATH_CALLBACK
    __sanitizer_set_death_callback(on_death);
#endif
    bind_api();
    printf("fuzz seed=%llu sequences=%llu max_calls=%u types=%s version=%s\n", base_seed, n_seq, max_calls,
           api.GetTypesPlatform(), api.GetVersion());
    fflush(stdout);
    for (seq_index = 0; seq_index < n_seq; seq_index++) {
        rng = base_seed * 0x2545F4914F6CDD1Dull + seq_index; /* each sequence reproducible on its own */
        next_u64();
        run_sequence(max_calls);
    }
#ifdef FUZZ_DLOPEN
    fm_close(lib);
#endif
    printf("fuzz -> %s seed=%llu sequences=%llu calls=%llu OK=%llu Warning=%llu Discard=%llu Error=%llu Fatal=%llu "
           "latched=%llu must_latch=%llu unlatched=%llu instantiate_null=%llu replays=%llu logs=%llu violations=%llu\n",
           n_violations ? "FAILED" : "OK", base_seed, n_seq, n_calls, counts[0], counts[1], counts[2], counts[3],
           counts[4], n_latched, n_must_latch, n_unlatched, n_null, n_replays, n_logs, n_violations);
    return n_violations ? 3 : 0;
}
