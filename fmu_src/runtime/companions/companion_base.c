/*
 * Layer: a companion FMU's model glue, the hooks of fmu_model.h (companion.h), under the FMI 2.0 layer
 * (fmi2_cs.c) through the Co-Simulation core, as the gearbox's b2b_fmu.c: the variable table from
 * resources/companion.bin, range checks and messages of b2b_export/companions.py problem(),
 * outputs in initialization mode that follow the inputs (the model's initialize at every fmi2GetReal before
 * fmi2ExitInitializationMode), the step and the model's part of FMU states.
 * May use: the C library, companion.h (the physics: COMPANION_MODEL) and fmu_model.h.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "companion.h"

#define TABLE_FILE "companion.bin"
#define MAGIC "B2BCOMP1"

/* A little-endian reader over the table file. */
typedef struct {
    const unsigned char *p;
    size_t n, off;
    int bad;
} Reader;

static uint32_t rd_u32(Reader *r) {
    uint32_t v = 0;
    int i;
    if (r->off + 4 > r->n) {
        r->bad = 1;
        return 0;
    }
    for (i = 3; i >= 0; i--) v = (v << 8) | r->p[r->off + (size_t)i];
    r->off += 4;
    return v;
}

static double rd_f64(Reader *r) {
    uint64_t v = 0;
    double d;
    int i;
    if (r->off + 8 > r->n) {
        r->bad = 1;
        return NAN;
    }
    for (i = 7; i >= 0; i--) v = (v << 8) | r->p[r->off + (size_t)i];
    r->off += 8;
    memcpy(&d, &v, sizeof d);
    return d;
}

/* ``len`` bytes into buf (NUL-terminated, at most size - 1). */
static void rd_str(Reader *r, char *buf, size_t size) {
    uint32_t len = rd_u32(r);
    if (r->bad || len >= size || r->off + len > r->n) {
        r->bad = 1;
        buf[0] = '\0';
        return;
    }
    memcpy(buf, r->p + r->off, len);
    buf[len] = '\0';
    r->off += len;
}

static void release(FmuContext *c, Companion *m) {
    if (m == NULL) return;
    fmu_free(c, m->vars);
    fmu_free(c, m->value);
    fmu_free(c, m->priv);
    fmu_free(c, m);
}

static void start_values(Companion *m) {
    int i;
    for (i = 0; i < m->n; i++) m->value[i] = m->vars[i].start;
    memset(m->priv, 0, COMPANION_MODEL.state_size);
}

/* The variables of the table (at ``r``) into m->vars; 0 after logging a variable the glue does not expect
 * (a truncated table sets r->bad). */
static int read_vars(FmuContext *c, Companion *m, Reader *r, const char *path) {
    const CompanionModel *cm = &COMPANION_MODEL;
    int i;
    for (i = 0; i < m->n && !r->bad; i++) {
        CompanionVar *v = &m->vars[i];
        v->causality = (int)rd_u32(r);
        rd_str(r, v->name, sizeof v->name);
        rd_str(r, v->unit, sizeof v->unit);
        v->start = rd_f64(r);
        v->lo = rd_f64(r);
        v->hi = rd_f64(r);
        if (!r->bad && (strcmp(v->name, cm->names[i]) != 0 || v->causality < 0 || v->causality > 2 ||
                        (v->causality == COMPANION_OUTPUT) != (isnan(v->lo) || isnan(v->hi)))) {
            fmu_log(c, fmi2Error, "fmi2Instantiate: %s: variable %d is %s, %s expects %s", path, i, v->name,
                    cm->model_identifier, cm->names[i]);
            return 0;
        }
    }
    return 1;
}

void *fmu_model_instantiate(FmuContext *c, const char *guid, const char *resource_dir) {
    const CompanionModel *cm = &COMPANION_MODEL;
    char path[4096], file_guid[128];
    unsigned char *buf;
    Reader r;
    size_t len;
    Companion *m;
    int why = 0;
    if (snprintf(path, sizeof path, "%s/%s", resource_dir, TABLE_FILE) >= (int)sizeof path) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: the resource path is too long");
        return NULL;
    }
    buf = fmu_read_file(c, path, 1, &len, &why);
    if (buf == NULL) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: cannot %s the variable table %s",
                why == FMU_FILE_UNOPENED ? "open" : "read", path);
        return NULL;
    }
    r.p = buf;
    r.n = len;
    r.off = 8;
    r.bad = r.n < 8 || memcmp(buf, MAGIC, 8) != 0;
    if (!r.bad && rd_u32(&r) != 1u) r.bad = 1;
    m = fmu_alloc(c, sizeof *m);
    if (m == NULL) {
        fmu_free(c, buf);
        fmu_log(c, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    m->n = r.bad ? 0 : (int)rd_u32(&r);
    rd_str(&r, file_guid, sizeof file_guid);
    if (r.bad || m->n != cm->n_vars) {
        fmu_free(c, buf);
        release(c, m);
        fmu_log(c, fmi2Error, "fmi2Instantiate: %s is not a variable table of %s (%d variables)", path,
                cm->model_identifier, cm->n_vars);
        return NULL;
    }
    if (guid == NULL || strcmp(guid, file_guid) != 0) {
        fmu_free(c, buf);
        release(c, m);
        fmu_log(c, fmi2Error, "fmi2Instantiate: GUID mismatch: the master gives %s, this FMU's variable table is %s",
                guid ? guid : "(null)", file_guid);
        return NULL;
    }
    m->vars = fmu_alloc(c, (size_t)m->n * sizeof *m->vars);
    m->value = fmu_alloc(c, (size_t)m->n * sizeof *m->value);
    m->priv = fmu_alloc(c, cm->state_size ? cm->state_size : 1);
    if (m->vars == NULL || m->value == NULL || m->priv == NULL) {
        fmu_free(c, buf);
        release(c, m);
        fmu_log(c, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    if (!read_vars(c, m, &r, path)) {
        fmu_free(c, buf);
        release(c, m);
        return NULL;
    }
    fmu_free(c, buf);
    if (r.bad) {
        release(c, m);
        fmu_log(c, fmi2Error, "fmi2Instantiate: %s is truncated", path);
        return NULL;
    }
    start_values(m);
    return m;
}

void fmu_model_free(FmuContext *c, void *model) { release(c, (Companion *)model); }

fmi2Status fmu_model_reset(FmuContext *c, void *model) {
    (void)c;
    start_values((Companion *)model);
    return fmi2OK;
}

/* Why ``value`` is not acceptable for ``v`` (companions.problem); 0 if it is. */
static int problem(const CompanionVar *v, double value, char *buf, size_t size) {
    char r[32], allowed[128];
    if (v->causality == COMPANION_OUTPUT) {
        snprintf(buf, size, "%s is an output and cannot be set", v->name);
        return 1;
    }
    snprintf(allowed, sizeof allowed, "[%.10g, %.10g] %s", v->lo, v->hi, v->unit);
    fmu_repr_double(value, r, sizeof r);
    if (!isfinite(value)) {
        snprintf(buf, size, "%s = %s %s is not a finite number (allowed range %s)", v->name, r, v->unit, allowed);
        return 1;
    }
    if (!(v->lo <= value && value <= v->hi)) {
        snprintf(buf, size, "%s = %s %s is outside the allowed range %s", v->name, r, v->unit, allowed);
        return 1;
    }
    return 0;
}

fmi2Status fmu_model_set_real(FmuContext *c, void *model, fmi2ValueReference vr, fmi2Real value) {
    Companion *m = (Companion *)model;
    const CompanionVar *v;
    char why[COMPANION_WHY], r[32];
    if (vr >= (fmi2ValueReference)m->n || m->vars[vr].causality == COMPANION_OUTPUT)
        return fmu_fail(c, "fmi2SetReal: valueReference %lu cannot be set (not an input or parameter)",
                        (unsigned long)vr);
    v = &m->vars[vr];
    if (v->causality == COMPANION_PARAMETER && fmu_phase(c) >= FMU_STEPPING)
        return fmu_fail(c, "fmi2SetReal(%s = %s): parameter %s is fixed after initialization", v->name,
                        fmu_repr_double(value, r, sizeof r), v->name);
    if (problem(v, value, why, sizeof why)) return fmu_fail(c, "fmi2SetReal: %s", why);
    m->value[vr] = value;
    return fmi2OK;
}

/* The initial outputs from the current inputs and parameters. */
static fmi2Status refresh_initial(FmuContext *c, Companion *m, double start_time) {
    char why[COMPANION_WHY];
    why[0] = '\0';
    if (COMPANION_MODEL.initialize(m, start_time, why, sizeof why)) return fmu_fail(c, "%s", why);
    return fmi2OK;
}

fmi2Status fmu_model_enter_init(FmuContext *c, void *model, double start_time) {
    return refresh_initial(c, (Companion *)model, start_time);
}

fmi2Status fmu_model_get_real(FmuContext *c, void *model, const fmi2ValueReference vr[], size_t nvr,
                              fmi2Real value[]) {
    Companion *m = (Companion *)model;
    size_t i;
    if (fmu_phase(c) < FMU_STEPPING && refresh_initial(c, m, fmu_start_time(c)) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = vr[i] < (fmi2ValueReference)m->n ? m->value[vr[i]] : NAN;
    return fmi2OK;
}

fmi2Status fmu_model_exit_init(FmuContext *c, void *model, double start_time) {
    return refresh_initial(c, (Companion *)model, start_time);
}

fmi2Status fmu_model_do_step(FmuContext *c, void *model, double t, double h) {
    (void)c;
    COMPANION_MODEL.advance((Companion *)model, t, h);
    return fmi2OK;
}

size_t fmu_model_state_size(const void *model) {
    const Companion *m = (const Companion *)model;
    return (size_t)m->n * sizeof(double) + COMPANION_MODEL.state_size;
}

void fmu_model_state_save(const void *model, void *bytes) {
    const Companion *m = (const Companion *)model;
    unsigned char *p = (unsigned char *)bytes;
    memcpy(p, m->value, (size_t)m->n * sizeof(double));
    memcpy(p + (size_t)m->n * sizeof(double), m->priv, COMPANION_MODEL.state_size);
}

fmi2Status fmu_model_state_restore(FmuContext *c, void *model, const void *bytes) {
    Companion *m = (Companion *)model;
    const unsigned char *p = (const unsigned char *)bytes;
    (void)c;
    memcpy(m->value, p, (size_t)m->n * sizeof(double));
    memcpy(m->priv, p + (size_t)m->n * sizeof(double), COMPANION_MODEL.state_size);
    return fmi2OK;
}
