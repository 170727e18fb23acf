/*
 * Layer: the version-independent Co-Simulation core (cosim.h): the instance and its memory, logging and the
 * latched error state, the state machine, the start time and the step's checks, the answers to what is not
 * provided. FMU states are in cosim_state.c. May use: the C library and fmu_model.h (the glue's hooks,
 * fmu_common.c); the FMI layers reach it through cosim.h, the glue through fmu_model.h.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cosim.h"

/* The log categories (SetDebugLogging); their bit in FmuContext.categories. */
static const char *const CATEGORIES[] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                         "logStatusFatal", "logAll"};
#define N_CATEGORIES 5
#define CATEGORY_ALL 4

/* ------------------------------------------------------------------------------------------- */
/* Memory.                                                                                      */

void *cosim_alloc(const FmuContext *c, size_t bytes) {
    void *p;
    if (bytes == 0) bytes = 1;
    p = c->allocate != NULL ? c->allocate(1, bytes) : calloc(1, bytes);
    if (p != NULL) memset(p, 0, bytes); /* a master's allocateMemory may not zero (the standard says it does) */
    return p;
}

void cosim_release(const FmuContext *c, void *p) {
    if (p == NULL) return;
    if (c->release != NULL)
        c->release(p);
    else
        free(p);
}

void *fmu_alloc(FmuContext *c, size_t bytes) { return cosim_alloc(c, bytes); }
void fmu_free(FmuContext *c, void *p) { cosim_release(c, p); }

static char *dup_str(const FmuContext *c, const char *s) {
    size_t n = strlen(s);
    char *out = cosim_alloc(c, n + 1);
    if (out != NULL) memcpy(out, s, n);
    return out;
}

/* ------------------------------------------------------------------------------------------- */
/* Logging and the error state.                                                                 */

static const char *category_of(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return CATEGORIES[0];
    case fmi2Discard: return CATEGORIES[1];
    case fmi2Error: return CATEGORIES[2];
    case fmi2Fatal: return CATEGORIES[3];
    default: return CATEGORIES[CATEGORY_ALL];
    }
}

void cosim_emit(const FmuContext *c, fmi2Status status, const char *msg) {
    c->layer->emit(c, status, category_of(status), msg);
}

static int quiet(const FmuContext *c, fmi2Status status) {
    if (status != fmi2OK && status != fmi2Pending) return 0;
    if (!c->logging_on) return 1;
    return c->categories != 0 && !(c->categories & (1u << CATEGORY_ALL));
}

/* The message of ``fmt`` as the master reads it (the layer's rewrite) into ``out``. */
static void format(const FmuContext *c, char *out, const char *fmt, va_list ap) {
    char msg[COSIM_MAX_MESSAGE];
    if (c->layer->rewrite == NULL) {
        vsnprintf(out, COSIM_MAX_MESSAGE, fmt, ap);
        return;
    }
    vsnprintf(msg, sizeof msg, fmt, ap);
    c->layer->rewrite(msg, out, COSIM_MAX_MESSAGE);
}

void fmu_log(FmuContext *c, fmi2Status status, const char *fmt, ...) {
    char msg[COSIM_MAX_MESSAGE];
    va_list ap;
    if (quiet(c, status)) return;
    va_start(ap, fmt);
    format(c, msg, fmt, ap);
    va_end(ap);
    cosim_emit(c, status, msg);
}

fmi2Status fmu_fail(FmuContext *c, const char *fmt, ...) {
    char msg[COSIM_MAX_MESSAGE];
    va_list ap;
    va_start(ap, fmt);
    format(c, msg, fmt, ap);
    va_end(ap);
    cosim_emit(c, fmi2Error, msg);
    if (!c->error) {
        c->error = 1;
        size_t n = strlen(msg);
        if (n >= sizeof c->error_msg) n = sizeof c->error_msg - 1;
        memcpy(c->error_msg, msg, n);
        c->error_msg[n] = '\0';
    }
    return fmi2Error;
}

int fmu_in_error(const FmuContext *c) { return c->error; }
FmuPhase fmu_phase(const FmuContext *c) { return c->phase; }
double fmu_start_time(const FmuContext *c) { return c->start_time; }

int cosim_allowed(FmuContext *c, const char *fn, unsigned phases) {
    if (c == NULL) return 0;
    if (c->error) {
        fmu_log(c, fmi2Error, "%s refused: the instance is in the error state; call %s", fn, c->layer->reset_call);
        return 0;
    }
    if (c->busy) {
        fmu_log(c, fmi2Error, "%s %s", fn, c->layer->busy_why);
        return 0;
    }
    if (!(phases & (1u << c->phase))) {
        fmu_log(c, fmi2Error, "%s must not be called in %s", fn, c->layer->phase_names[c->phase]);
        return 0;
    }
    return 1;
}

fmi2Status cosim_settle(const FmuContext *c, fmi2Status s) { return c->error ? fmi2Error : s; }

fmi2Status cosim_set_debug_logging(FmuContext *c, const char *fn, int logging_on, size_t n,
                                   const char *const categories[]) {
    unsigned mask = 0;
    size_t i;
    if (!cosim_allowed(c, fn, COSIM_IN_ANY)) return fmi2Error;
    if (n > 0 && categories == NULL) {
        fmu_log(c, fmi2Error, "%s: %lu categories but no array", fn, (unsigned long)n);
        return fmi2Error;
    }
    for (i = 0; i < n; i++) {
        int k, found = -1;
        for (k = 0; k < N_CATEGORIES; k++)
            if (categories[i] != NULL && strcmp(categories[i], CATEGORIES[k]) == 0) found = k;
        if (found < 0) {
            fmu_log(c, fmi2Error,
                    "%s: unknown log category '%s'; this FMU has logAll, logStatusDiscard, logStatusError, "
                    "logStatusFatal, logStatusWarning",
                    fn, categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        mask |= 1u << found;
    }
    c->logging_on = logging_on != 0;
    c->categories = mask;
    return fmi2OK;
}

fmi2Status cosim_unsupported(FmuContext *c, const char *fn, const char *why) {
    if (!cosim_allowed(c, fn, COSIM_IN_ANY)) return fmi2Error;
    fmu_log(c, fmi2Error, "%s: %s", fn, why);
    return fmi2Error;
}

/* "[1, 2, 3]" (at most the first 16) */
static void vr_list(const fmi2ValueReference vr[], size_t nvr, char *buf, size_t size) {
    size_t i, o = 0;
    buf[o++] = '[';
    for (i = 0; i < nvr && vr != NULL && o + 24 < size; i++) {
        if (i == 16) {
            o += (size_t)snprintf(buf + o, size - o, ", ...");
            break;
        }
        o += (size_t)snprintf(buf + o, size - o, "%s%lu", i ? ", " : "", (unsigned long)vr[i]);
    }
    snprintf(buf + o, size - o, "]");
}

fmi2Status cosim_not_of_type(FmuContext *c, const char *fn, int setter, const fmi2ValueReference vr[], size_t nvr,
                             const char *type) {
    char list[256];
    if (!cosim_allowed(c, fn, setter ? COSIM_SETTERS : COSIM_GETTERS)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    vr_list(vr, nvr, list, sizeof list);
    if (setter) return fmu_fail(c, "%s: this FMU has only %s variables (valueReferences %s)", fn, type, list);
    fmu_log(c, fmi2Error, "%s: this FMU has only %s variables (valueReferences %s)", fn, type, list);
    return fmi2Error;
}

/* ------------------------------------------------------------------------------------------- */
/* The instance.                                                                                */

FmuContext *cosim_new(FmuContext *proto, const char *name, const char *token) {
    const CosimLayer *layer = proto->layer;
    FmuContext *c;
    proto->name = (char *)name; /* the name of the messages until the instance has its own */
    c = cosim_alloc(proto, layer->instance_bytes);
    if (c == NULL) {
        char msg[128];
        snprintf(msg, sizeof msg, "%s: out of memory", layer->instantiate_call);
        cosim_emit(proto, fmi2Error, msg);
        return NULL;
    }
    memcpy(c, proto, layer->instance_bytes);
    c->phase = FMU_INSTANTIATED;
    c->last_step_status = fmi2OK;
    c->name = dup_str(c, name);
    c->token = dup_str(c, token);
    if (c->name == NULL || c->token == NULL) {
        char msg[128];
        snprintf(msg, sizeof msg, "%s: out of memory", layer->instantiate_call);
        cosim_emit(proto, fmi2Error, msg);
        c->model = NULL;
        cosim_destroy(c);
        return NULL;
    }
    return c;
}

/* The resource folder of ``location`` (fmu_resource_path: a file URI percent-decoded, a plain path as it is,
 * trailing separators dropped), in memory of the callbacks; NULL if empty. */
static char *resource_dir(const FmuContext *c, const char *location) {
    char *out;
    if (location == NULL || *location == '\0') return NULL;
    out = cosim_alloc(c, strlen(location) + 3);
    if (out == NULL) return NULL;
    if (fmu_resource_path(location, out) == 0) {
        cosim_release(c, out);
        return NULL;
    }
    return out;
}

int cosim_attach_model(FmuContext *c, const char *location, const char *arg,
                       int (*prepare)(FmuContext *c, const char *resource_dir)) {
    char *res = resource_dir(c, location);
    if (res == NULL) {
        char msg[256];
        snprintf(msg, sizeof msg, "%s: no %s given (the FMU's resources folder)", c->layer->instantiate_call, arg);
        cosim_emit(c, fmi2Error, msg);
    } else if (prepare == NULL || prepare(c, res)) {
        c->model = fmu_model_instantiate(c, c->token, res);
    }
    cosim_release(c, res);
    return c->model != NULL;
}

void cosim_destroy(FmuContext *c) {
    if (c == NULL) return;
    if (c->model != NULL) fmu_model_free(c, c->model);
    c->model = NULL;
    if (c->layer->cleanup != NULL) c->layer->cleanup(c);
    cosim_release(c, c->name);
    cosim_release(c, c->token);
    {
        FmuContext host = *c; /* the callbacks, to free the instance itself */
        cosim_release(&host, c);
    }
}

/* ------------------------------------------------------------------------------------------- */
/* Life cycle and time.                                                                         */

fmi2Status cosim_set_start_time(FmuContext *c, const char *fn, double start_time) {
    char b[32];
    if (!(isfinite(start_time) && start_time >= 0.0))
        return fmu_fail(c, "%s: startTime = %s s must be finite and >= 0", fn,
                        fmu_repr_double(start_time, b, sizeof b));
    c->start_time = start_time;
    c->time = start_time;
    return fmi2OK;
}

fmi2Status cosim_enter_init(FmuContext *c) {
    c->phase = FMU_INITIALIZATION;
    return cosim_settle(c, fmu_model_enter_init(c, c->model, c->start_time));
}

fmi2Status cosim_exit_init(FmuContext *c) {
    fmi2Status s = cosim_settle(c, fmu_model_exit_init(c, c->model, c->start_time));
    if (s <= fmi2Warning) {
        c->phase = FMU_STEPPING;
        c->time = c->start_time;
    }
    return s;
}

fmi2Status cosim_terminate(FmuContext *c, const char *fn) {
    /* any phase: masters end an instance whose initialization failed or never ran the same way (the
     * former Python slave allowed it too) */
    if (!cosim_allowed(c, fn, COSIM_IN_ANY)) return fmi2Error;
    c->phase = FMU_TERMINATED;
    return fmi2OK;
}

fmi2Status cosim_reset(FmuContext *c) {
    size_t i;
    if (c == NULL) return fmi2Error;
    if (c->busy) {
        fmu_log(c, fmi2Error, "%s %s", c->layer->reset_call, c->layer->busy_why);
        return fmi2Error;
    }
    c->error = 0;
    c->error_msg[0] = '\0';
    c->phase = FMU_INSTANTIATED;
    c->start_time = 0.0;
    c->time = 0.0;
    c->last_step_status = fmi2OK;
    for (i = 0; i < c->n_kept; i++) c->kept[i] = 0.0;
    return cosim_settle(c, fmu_model_reset(c, c->model));
}

fmi2Status cosim_do_step(FmuContext *c, const char *fn, double t, double h, CosimStepper step) {
    char bt[32], bh[32];
    fmi2Status s;
    if (c == NULL) return fmi2Error;
    if (c->error || c->busy) {
        cosim_allowed(c, fn, COSIM_IN_ANY); /* logs the refusal */
        return fmi2Error;
    }
    if (c->phase == FMU_INSTANTIATED || c->phase == FMU_INITIALIZATION)
        return fmu_fail(c, "%s called before %s", fn, c->layer->exit_init_call);
    if (!cosim_allowed(c, fn, COSIM_IN_STEPPING)) return fmi2Error;
    if (!(isfinite(h) && h > 0.0))
        return fmu_fail(c,
                        "%s: communication step size h = %s s must be finite and > 0 (allowed range (0, inf) s); step "
                        "refused",
                        fn, fmu_repr_double(h, bh, sizeof bh));
    if (!(fabs(c->time - t) <= 1e-9 * fmax(1.0, fabs(t))))
        return fmu_fail(c, "%s: currentCommunicationPoint = %s s does not match the FMU's time %s s", fn,
                        fmu_repr_double(t, bt, sizeof bt), fmu_repr_double(c->time, bh, sizeof bh));
    s = step != NULL ? step(c, t, h) : cosim_settle(c, fmu_model_do_step(c, c->model, t, h));
    if (s <= fmi2Warning) c->time = t + h;
    c->last_step_status = s;
    return s;
}
