/*
 * Layer: the version-independent Co-Simulation core (cosim.h), its FMU states. A state is its own serialized
 * form, so get/set/serialize/deserialize share one validation; the model's part is opaque bytes of
 * fmu_model_state_size. May use: the C library, cosim.c (cosim.h) and fmu_model.h.
 *
 * Serialized FMU state (native byte order, 8-byte aligned fields; version 1), the layer naming the magic
 * (FMI 2.0 "B2BFMUST", FMI 3.0 "B2BFMU3S") and whether the kept values are in it (FMI 3.0):
 *   0  magic (8 bytes)
 *   8  uint32 version (1), uint32 G = bytes of the GUID / instantiation token
 *   16 uint64 total size (bytes, the checksum included)
 *   24 the GUID (G bytes, no NUL), zero-padded to 8
 *   .. int32 phase, int32 error flag, int32 last step status, uint32 L = bytes of the error message
 *   .. float64 start time, float64 FMU time (the last successful time)
 *   .. the error message (L bytes, no NUL), zero-padded to 8
 *   .. (kept values only) uint64 P = values kept, then P float64 (FMI 3.0: the inputs at the FMU's time)
 *   .. uint64 K = bytes of the model's part, then the model's part, zero-padded to 8
 *   end-8 uint64 FNV-1a (64-bit) of every byte before it (the same hash as the data image's)
 */
#include <stdint.h>
#include <string.h>

#include "cosim.h"

#define STATE_VERSION 1u
#define PAD8(n) (((n) + 7u) & ~(size_t)7u)
#define HEAD_BYTES 24u

typedef struct {
    uint64_t tag; /* the layer's state_tag while alive */
    uint64_t size; /* bytes of data */
    unsigned char data[];
} FmuState;

static size_t msg_len(const FmuContext *c) { return c->error ? strlen(c->error_msg) : 0; }

/* Bytes of the kept-values block (0: the layer keeps none in its states). */
static size_t kept_bytes(const FmuContext *c) { return c->layer->state_keeps_values ? 8 + 8 * c->n_kept : 0; }

static size_t state_bytes(const FmuContext *c) {
    return HEAD_BYTES + PAD8(strlen(c->token)) + 16 + 16 + PAD8(msg_len(c)) + kept_bytes(c) + 8 +
           PAD8(fmu_model_state_size(c->model)) + 8;
}

static void put(unsigned char **p, const void *v, size_t n) {
    memcpy(*p, v, n);
    *p += n;
}

/* The instance as a serialized state into ``out`` (state_bytes(c) bytes, zeroed). */
static void save(const FmuContext *c, unsigned char *out, size_t size) {
    unsigned char *p = out;
    uint32_t version = STATE_VERSION, g = (uint32_t)strlen(c->token), l = (uint32_t)msg_len(c);
    uint64_t total = size, k = fmu_model_state_size(c->model), np = c->n_kept, sum;
    int32_t phase = (int32_t)c->phase, error = c->error, last = (int32_t)c->last_step_status;
    put(&p, c->layer->state_magic, 8);
    put(&p, &version, 4);
    put(&p, &g, 4);
    put(&p, &total, 8);
    put(&p, c->token, g);
    p = out + HEAD_BYTES + PAD8(g);
    put(&p, &phase, 4);
    put(&p, &error, 4);
    put(&p, &last, 4);
    put(&p, &l, 4);
    put(&p, &c->start_time, 8);
    put(&p, &c->time, 8);
    put(&p, c->error_msg, l);
    p += PAD8(l) - l;
    if (c->layer->state_keeps_values) {
        put(&p, &np, 8);
        put(&p, c->kept, 8 * c->n_kept);
    }
    put(&p, &k, 8);
    fmu_model_state_save(c->model, p);
    p += PAD8(k);
    sum = fmu_fnv1a(out, (size_t)(p - out));
    put(&p, &sum, 8);
}

/* The header of ``data``: magic, version, size, checksum and GUID; 0 after latching why not. */
static int check_head(FmuContext *c, const char *fn, const unsigned char *data, size_t size) {
    uint32_t version, g;
    uint64_t total, sum;
    if (data == NULL || size < HEAD_BYTES + 8 || memcmp(data, c->layer->state_magic, 8) != 0) {
        fmu_fail(c, "%s: not a serialized FMU state of this FMU (%lu bytes, no %.8s header)", fn, (unsigned long)size,
                 c->layer->state_magic);
        return 0;
    }
    memcpy(&version, data + 8, 4);
    memcpy(&g, data + 12, 4);
    memcpy(&total, data + 16, 8);
    if (version != STATE_VERSION) {
        fmu_fail(c, "%s: serialized FMU state version %lu, this FMU reads version %u", fn, (unsigned long)version,
                 STATE_VERSION);
        return 0;
    }
    if (total != size) {
        fmu_fail(c, "%s: serialized FMU state size mismatch (%lu bytes given, its header says %lu): the data is "
                 "truncated or corrupt", fn, (unsigned long)size, (unsigned long)total);
        return 0;
    }
    memcpy(&sum, data + size - 8, 8);
    if (sum != fmu_fnv1a(data, size - 8)) {
        fmu_fail(c, "%s: serialized FMU state checksum mismatch (%lu bytes): the data is corrupt", fn,
                 (unsigned long)size);
        return 0;
    }
    if (g != strlen(c->token) || HEAD_BYTES + (size_t)g > size || memcmp(data + HEAD_BYTES, c->token, g) != 0) {
        char other[128];
        size_t n = g < size - HEAD_BYTES ? g : size - HEAD_BYTES;
        if (n > sizeof other - 1) n = sizeof other - 1;
        memcpy(other, data + HEAD_BYTES, n);
        other[n] = '\0';
        fmu_fail(c, "%s: the state was saved by another model (%s %s, this FMU %s)", fn, c->layer->token_name, other,
                 c->token);
        return 0;
    }
    return 1;
}

/* Is ``data`` (``size`` bytes) a usable serialized state for ``c``? Latches the error (named after ``fn``) if
 * not. */
static int check(FmuContext *c, const char *fn, const unsigned char *data, size_t size) {
    uint32_t g, l;
    uint64_t k, np;
    int32_t phase;
    size_t off;
    if (!check_head(c, fn, data, size)) return 0;
    memcpy(&g, data + 12, 4);
    off = HEAD_BYTES + PAD8(g);
    if (off + 40 > size) goto bad;
    memcpy(&phase, data + off, 4);
    memcpy(&l, data + off + 12, 4);
    if (phase < FMU_INSTANTIATED || phase > FMU_TERMINATED || l >= COSIM_MAX_ERROR) goto bad;
    off += 32 + PAD8(l);
    if (c->layer->state_keeps_values) {
        if (off + 8 > size) goto bad;
        memcpy(&np, data + off, 8);
        if (np != c->n_kept) goto bad;
        off += 8 + 8 * (size_t)np;
    }
    if (off + 8 > size) goto bad;
    memcpy(&k, data + off, 8);
    if (k != fmu_model_state_size(c->model) || off + 8 + PAD8(k) + 8 != size) {
        fmu_fail(c, "%s: the state holds %lu bytes of model data, this FMU %lu", fn, (unsigned long)k,
                 (unsigned long)fmu_model_state_size(c->model));
        return 0;
    }
    return 1;
bad:
    fmu_fail(c, "%s: the serialized FMU state is malformed (%lu bytes)", fn, (unsigned long)size);
    return 0;
}

/* Restore a checked state. */
static fmi2Status restore(FmuContext *c, const unsigned char *data) {
    uint32_t g, l;
    int32_t phase, error, last;
    const unsigned char *p;
    memcpy(&g, data + 12, 4);
    p = data + HEAD_BYTES + PAD8(g);
    memcpy(&phase, p, 4);
    memcpy(&error, p + 4, 4);
    memcpy(&last, p + 8, 4);
    memcpy(&l, p + 12, 4);
    memcpy(&c->start_time, p + 16, 8);
    memcpy(&c->time, p + 24, 8);
    c->phase = (FmuPhase)phase;
    c->error = error != 0;
    memcpy(c->error_msg, p + 32, l);
    c->error_msg[l] = '\0';
    c->last_step_status = (fmi2Status)last;
    p += 32 + PAD8(l);
    if (c->layer->state_keeps_values) {
        memcpy(c->kept, p + 8, 8 * c->n_kept);
        p += 8 + 8 * c->n_kept;
    }
    p += 8;
    return cosim_settle(c, fmu_model_state_restore(c, c->model, p));
}

static FmuState *as_state(const FmuContext *c, void *s) {
    FmuState *st = (FmuState *)s;
    return st != NULL && st->tag == c->layer->state_tag ? st : NULL;
}

/* A state of ``size`` bytes: ``*slot``'s if it has that size, else a new one (the old one freed). */
static FmuState *state_of_size(FmuContext *c, void **slot, size_t size) {
    FmuState *st = as_state(c, *slot);
    if (st != NULL && st->size == size) return st;
    if (st != NULL) {
        st->tag = 0;
        cosim_release(c, st);
    }
    *slot = NULL;
    st = cosim_alloc(c, sizeof(FmuState) + size);
    if (st == NULL) return NULL;
    st->tag = c->layer->state_tag;
    st->size = size;
    *slot = st;
    return st;
}

fmi2Status cosim_get_state(FmuContext *c, const char *fn, void **slot) {
    FmuState *st;
    size_t size;
    if (!cosim_allowed(c, fn, COSIM_IN_ANY)) return fmi2Error;
    if (slot == NULL) {
        fmu_log(c, fmi2Error, "%s: %s is NULL", fn, c->layer->state_arg);
        return fmi2Error;
    }
    size = state_bytes(c);
    st = state_of_size(c, slot, size);
    if (st == NULL) return fmu_fail(c, "%s: out of memory (%lu bytes)", fn, (unsigned long)size);
    memset(st->data, 0, size);
    save(c, st->data, size);
    return fmi2OK;
}

fmi2Status cosim_set_state(FmuContext *c, const char *fn, void *state) {
    FmuState *st; /* allowed in the error state: the standard's way back */
    if (c == NULL) return fmi2Error;
    if (c->busy) {
        fmu_log(c, fmi2Error, "%s %s", fn, c->layer->busy_why);
        return fmi2Error;
    }
    st = as_state(c, state);
    if (st == NULL) return fmu_fail(c, "%s: not a state of this FMU", fn);
    if (c->error) { /* the state decides: clear, then restore (a check failure latches again) */
        c->error = 0;
        c->error_msg[0] = '\0';
    }
    if (!check(c, fn, st->data, (size_t)st->size)) return fmi2Error;
    return restore(c, st->data);
}

fmi2Status cosim_free_state(FmuContext *c, const char *fn, void **slot) {
    FmuState *st;
    if (c == NULL || slot == NULL || *slot == NULL) return fmi2OK;
    st = as_state(c, *slot);
    if (st == NULL) {
        fmu_log(c, fmi2Error, "%s: not a state of this FMU", fn);
        return fmi2Error;
    }
    st->tag = 0;
    cosim_release(c, st);
    *slot = NULL;
    return fmi2OK;
}

fmi2Status cosim_serialized_size(FmuContext *c, const char *fn, void *state, size_t *size) {
    FmuState *st;
    if (!cosim_allowed(c, fn, COSIM_IN_ANY)) return fmi2Error;
    st = as_state(c, state);
    if (st == NULL || size == NULL) {
        fmu_log(c, fmi2Error, "%s: not a state of this FMU", fn);
        return fmi2Error;
    }
    *size = (size_t)st->size;
    return fmi2OK;
}

fmi2Status cosim_serialize(FmuContext *c, const char *fn, void *state, unsigned char *out, size_t size) {
    FmuState *st;
    if (!cosim_allowed(c, fn, COSIM_IN_ANY)) return fmi2Error;
    st = as_state(c, state);
    if (st == NULL) {
        fmu_log(c, fmi2Error, "%s: not a state of this FMU", fn);
        return fmi2Error;
    }
    if (out == NULL || size < st->size) {
        fmu_log(c, fmi2Error, "%s: size %lu given, the state needs %lu bytes", fn, (unsigned long)size,
                (unsigned long)st->size);
        return fmi2Error;
    }
    memcpy(out, st->data, (size_t)st->size);
    return fmi2OK;
}

fmi2Status cosim_deserialize(FmuContext *c, const char *fn, const unsigned char *data, size_t size, void **slot) {
    FmuState *st;
    if (!cosim_allowed(c, fn, COSIM_IN_ANY)) return fmi2Error;
    if (slot == NULL) {
        fmu_log(c, fmi2Error, "%s: %s is NULL", fn, c->layer->state_arg);
        return fmi2Error;
    }
    if (!check(c, fn, data, size)) return fmi2Error;
    st = state_of_size(c, slot, size);
    if (st == NULL) return fmu_fail(c, "%s: out of memory (%lu bytes)", fn, (unsigned long)size);
    memcpy(st->data, data, size);
    return fmi2OK;
}
