/* The data image: its sections, its checks, and the model instance's memory (docs/runtime.md).
 *
 * Layer: the model run time (model/): the rig's physics, the bottom of the C run time. May use: the C library
 * (libm, stdio.h, string.h) and b2b_internal.h (b2b_model.h); nothing FMI and nothing of the run time's other
 * parts.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "b2b_internal.h"

#define IMAGE_VERSION 2u
#define HEADER_BYTES 16u
#define SECTION_BYTES 56u
#define KIND_F64 1u
#define KIND_I64 2u
#define KIND_BYTES 3u

static uint32_t rd_u32(const unsigned char *p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint64_t rd_u64(const unsigned char *p) { return (uint64_t)rd_u32(p) | ((uint64_t)rd_u32(p + 4) << 32); }

/* CRC-32 (IEEE 802.3, zlib's), bitwise: run once per image, at instantiation. */
static uint32_t crc32_of(const unsigned char *p, size_t n) {
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return ~c;
}

typedef struct {
    const unsigned char *base;
    size_t size;
    uint32_t n_sections;
    char *err;
    size_t err_size;
    int failed;
} Reader;

static void fail(Reader *r, const char *what, const char *name) {
    if (!r->failed && r->err != NULL && r->err_size > 0)
        snprintf(r->err, r->err_size, "model data image: %s%s%s", what, name ? " " : "", name ? name : "");
    r->failed = 1;
}

/* Section ``name`` of ``kind``: exactly ``count`` elements, or any number when count < 0 (then in *got). */
static const void *section(Reader *r, const char *name, uint32_t kind, int64_t count, int64_t *got) {
    if (r->failed) return NULL;
    for (uint32_t i = 0; i < r->n_sections; i++) {
        const unsigned char *h = r->base + HEADER_BYTES + (size_t)i * SECTION_BYTES;
        if (strncmp((const char *)h, name, 32) != 0) continue;
        uint64_t n = rd_u64(h + 40), off = rd_u64(h + 48);
        size_t elem = kind == KIND_BYTES ? 1u : 8u;
        if (rd_u32(h + 32) != kind) {
            fail(r, "wrong kind of section", name);
            return NULL;
        }
        if (off % 8u != 0 || off > r->size - 8u || n > (r->size - 8u - off) / elem) {
            fail(r, "section out of bounds:", name);
            return NULL;
        }
        if (count >= 0 && n != (uint64_t)count) {
            fail(r, "section has the wrong size:", name);
            return NULL;
        }
        if (got != NULL) *got = (int64_t)n;
        return r->base + off;
    }
    fail(r, "missing section", name);
    return NULL;
}

static const double *f64(Reader *r, const char *name, int64_t count) {
    return (const double *)section(r, name, KIND_F64, count, NULL);
}

static const int64_t *i64(Reader *r, const char *name, int64_t count) {
    return (const int64_t *)section(r, name, KIND_I64, count, NULL);
}

static int index_ok(const int64_t *a, int64_t count, int64_t bound) {
    for (int64_t i = 0; i < count; i++)
        if (a[i] < 0 || a[i] >= bound) return 0;
    return 1;
}

/* Whether the leaves, the core and the prescribed coordinate hold every coordinate exactly once (indices checked
 * in range before; n <= 6·(3 + 64) by the size checks). */
static int partition_ok(const B2BData *d) {
    unsigned char seen[6 * (3 + 64)];
    if (d->n > (int64_t)sizeof seen) return 0;
    memset(seen, 0, sizeof seen);
    seen[d->motor_dof] = 1;
    for (int64_t i = 0; i < d->n_leaves; i++) {
        if (d->leaves[i] < 0 || d->leaves[i] >= d->n || seen[d->leaves[i]]) return 0;
        seen[d->leaves[i]] = 1;
    }
    for (int64_t i = 0; i < d->n_core; i++) {
        if (d->core[i] < 0 || d->core[i] >= d->n || seen[d->core[i]]) return 0;
        seen[d->core[i]] = 1;
    }
    return 1;
}

/* The i-th NUL-terminated string of the text (NULL past its end). */
static const char *text_at(const B2BData *d, int64_t i) {
    const char *p = d->text, *end = d->text + d->text_size;
    for (; i > 0 && p < end; i--) p += strlen(p) + 1;
    return p < end ? p : NULL;
}

/* The header: alignment, magic, version, checksum, the section table's bounds. */
static int header_ok(Reader *r, const void *image, size_t size) {
    if (image == NULL || size < HEADER_BYTES + 8u || ((uintptr_t)image % 8u) != 0) {
        fail(r, "too short or misaligned", NULL);
        return 0;
    }
    if (memcmp(r->base, "B2BMODEL", 8) != 0) {
        fail(r, "not a b2b model image (bad magic)", NULL);
        return 0;
    }
    if (rd_u32(r->base + 8) != IMAGE_VERSION) {
        fail(r, "unsupported format version", NULL);
        return 0;
    }
    if (rd_u64(r->base + size - 8) != (uint64_t)crc32_of(r->base, size - 8)) {
        fail(r, "checksum mismatch: the file is corrupt", NULL);
        return 0;
    }
    r->n_sections = rd_u32(r->base + 12);
    if (r->n_sections > (size - HEADER_BYTES - 8u) / SECTION_BYTES) {
        fail(r, "section table out of bounds", NULL);
        return 0;
    }
    return 1;
}

/* The "sizes" and "structure" sections and their consistency (every array's length follows from them). */
static int shape_ok(Reader *r, B2BData *d) {
    const int64_t *sz = i64(r, "sizes", 10);
    if (r->failed) return 0;
    d->n = sz[0];
    d->n_meshes = sz[1];
    d->n_planets = sz[2];
    d->n_phase = sz[3];
    d->n_delta = sz[4];
    d->nnz = sz[5];
    d->n_leaves = sz[6];
    d->n_core = sz[7];
    d->motor_dof = sz[8];
    d->hung_dof = sz[9];
    int64_t n = d->n, m = d->n_meshes;
    const int64_t *st = i64(r, "structure", 11);
    if (r->failed) return 0;
    d->mesh_width = st[0];
    d->leaf_block = st[1];
    d->lateral = st[2];
    d->sensor_window = st[3];
    for (int q = 0; q < 4; q++) d->ring_xy[q] = st[4 + q];
    d->n_sets = st[8];
    d->load_dof = st[10];
    if (!(d->lateral == 0 || d->lateral == 1) || !(d->sensor_window == 0 || d->sensor_window == 1) ||
        (d->sensor_window && !d->lateral) || d->mesh_width != (d->lateral ? 6 : 3) ||
        d->leaf_block != (d->lateral ? 3 : 1) || !(d->n_sets == 1 || d->n_sets == 2) || st[9] != d->motor_dof ||
        d->n_planets < 1 || d->n_planets > 64) {
        fail(r, "inconsistent structure", NULL);
        return 0;
    }
    int64_t n_rot = d->n_sets * (3 + d->n_planets); /* the rotations come first; then the translations */
    int64_t n_expected = (d->lateral ? 3 : 1) * n_rot;
    int ring_ok = 1;
    for (int q = 0; q < 4; q++) /* a ring's x, y: translations (the torsional model: unused, 0) */
        ring_ok &= d->lateral ? (d->ring_xy[q] >= n_rot && d->ring_xy[q] < n_expected) : d->ring_xy[q] == 0;
    if (!ring_ok || d->load_dof < 0 || d->load_dof >= n_rot || d->motor_dof >= n_rot) {
        fail(r, "inconsistent structure", NULL);
        return 0;
    }
    if (n != n_expected || m != 2 * d->n_sets * d->n_planets ||
        d->n_phase < 2 || d->n_phase > 1000000 || d->n_delta < 2 || d->n_delta > 1000000 || d->nnz < n ||
        d->nnz > n * n || d->n_leaves + d->n_core != n - 1 || d->n_leaves != d->n_sets * d->n_planets * d->leaf_block || d->n_core < 1 || d->motor_dof < 0 ||
        d->motor_dof >= n || d->hung_dof < 0 || d->hung_dof >= n) {
        fail(r, "inconsistent sizes", NULL);
        return 0;
    }
    return 1;
}

/* Every array section, of the length the sizes give; then the constants and the interface's indices. */
static int arrays_ok(Reader *r, B2BData *d) {
    int64_t n = d->n, m = d->n_meshes, np_ = d->n_phase, nd = d->n_delta, w = d->mesh_width;
    d->mass = f64(r, "mass", n);
    d->stiffness = f64(r, "stiffness", n * n);
    d->mesh_dofs = i64(r, "mesh_dofs", w * m);
    d->mesh_coefs = f64(r, "mesh_coefs", w * m);
    d->support_damping = f64(r, "support_damping", n * n);
    d->mesh_type = i64(r, "mesh_type", m);
    d->phase_dofs = i64(r, "phase_dofs", 2 * m);
    d->phase_coefs = f64(r, "phase_coefs", 2 * m);
    d->phase_offsets = f64(r, "phase_offsets", m);
    d->radii = f64(r, "radii", n);
    d->inv_radii = f64(r, "inv_radii", n);
    d->rigid = f64(r, "rigid", n);
    d->force_per_torque = f64(r, "force_per_torque", n);
    d->force_table = f64(r, "force_table", 2 * np_ * nd);
    d->delta_max = f64(r, "delta_max", 2);
    d->slope_table = f64(r, "slope_table", 2 * np_ * (nd - 1));
    d->delta_nodes = f64(r, "delta_nodes", 2 * nd);
    d->leaves = i64(r, "leaves", d->n_leaves);
    d->core = i64(r, "core", d->n_core);
    d->nz_rows = i64(r, "nz_rows", d->nnz);
    d->nz_cols = i64(r, "nz_cols", d->nnz);
    d->error_coefs = f64(r, "error_coefs", B2B_N_COEFS * m);
    d->error_dofs = i64(r, "error_dofs", 3 * m);
    d->planet_angles = f64(r, "planet_angles", d->n_sets * d->n_planets);
    const double *c = f64(r, "constants", 6);
    const int64_t *msp = i64(r, "mean_stiffness_phases", 1);
    d->var_causality = (const int64_t *)section(r, "var_causality", KIND_I64, -1, &d->n_vars);
    int64_t nv = d->n_vars;
    d->var_start = f64(r, "var_start", nv);
    d->var_lo = f64(r, "var_lo", nv);
    d->var_hi = f64(r, "var_hi", nv);
    const int64_t *vi = i64(r, "var_index", 4);
    d->text = (const char *)section(r, "text", KIND_BYTES, -1, &d->text_size);
    if (r->failed) return 0;
    d->gravity = c[0];
    d->rb_ring = c[1];
    d->iso_limit = c[2];
    d->damping_reference_torque = c[3];
    d->mesh_damping_ratio = c[4];
    d->sensor_radius = c[5];
    d->mean_stiffness_phases = msp[0];
    d->vr_motor_speed = vi[0];
    d->vr_arm_torque = vi[1];
    d->vr_first_param = vi[2];
    d->vr_first_output = vi[3];
    return 1;
}

/* The values: the partition, every index in range, the constants, the interface table, the text. */
static int values_ok(Reader *r, B2BData *d) {
    int64_t n = d->n, m = d->n_meshes, w = d->mesh_width, nv = d->n_vars;
    if (!partition_ok(d)) {
        fail(r, "leaves, core and the prescribed coordinate must hold every coordinate once", NULL);
        return 0;
    }
    if (!index_ok(d->mesh_dofs, w * m, n) || !index_ok(d->phase_dofs, 2 * m, n) || !index_ok(d->error_dofs, 3 * m, n) ||
        !index_ok(d->leaves, d->n_leaves, n) || !index_ok(d->core, d->n_core, n) || !index_ok(d->nz_rows, d->nnz, n) ||
        !index_ok(d->nz_cols, d->nnz, n) || !index_ok(d->mesh_type, m, 2)) {
        fail(r, "an index is out of range", NULL);
        return 0;
    }
    if (d->mean_stiffness_phases < 1 || d->mean_stiffness_phases > 100000 || !(d->rb_ring > 0.0) ||
        !(d->sensor_radius >= 0.0 && d->sensor_radius < 1e3) ||
        !(d->mesh_damping_ratio >= 0.0 && d->mesh_damping_ratio <= 1.0) ||
        !(d->gravity > 0.0) || !(d->delta_max[0] > 0.0) || !(d->delta_max[1] > 0.0)) {
        fail(r, "a constant is out of range", NULL);
        return 0;
    }
    if (nv < 2 + B2B_N_PARAMS || d->vr_motor_speed < 0 || d->vr_motor_speed >= nv || d->vr_arm_torque < 0 ||
        d->vr_arm_torque >= nv || d->vr_first_param < 0 || d->vr_first_param + B2B_N_PARAMS > nv ||
        d->vr_first_output < 0 || d->vr_first_output + b2b_n_outputs(d) != nv) {
        fail(r, "inconsistent interface table", NULL);
        return 0;
    }
    if (d->text_size < 1 || d->text[d->text_size - 1] != '\0') {
        fail(r, "text section not terminated", NULL);
        return 0;
    }
    d->guid = text_at(d, 3 * nv + n);
    d->model_identifier = text_at(d, 3 * nv + n + 1);
    if (d->guid == NULL || d->model_identifier == NULL) {
        fail(r, "text section too short", NULL);
        return 0;
    }
    return 1;
}

int b2b_data_parse(B2BData *d, const void *image, size_t size, char *err, size_t err_size) {
    Reader r = {(const unsigned char *)image, size, 0, err, err_size, 0};
    memset(d, 0, sizeof *d);
    return header_ok(&r, image, size) && shape_ok(&r, d) && arrays_ok(&r, d) && values_ok(&r, d) ? 0 : 1;
}

static const char *text_or_empty(const B2BData *d, int64_t i, int64_t bound, int64_t base) {
    if (i < 0 || i >= bound) return "";
    const char *s = text_at(d, base + i);
    return s ? s : "";
}

const char *b2b_data_var_name(const B2BData *d, int64_t vr) { return text_or_empty(d, vr, d->n_vars, 0); }
const char *b2b_data_var_unit(const B2BData *d, int64_t vr) { return text_or_empty(d, vr, d->n_vars, d->n_vars); }
const char *b2b_data_var_reason(const B2BData *d, int64_t vr) {
    return text_or_empty(d, vr, d->n_vars, 2 * d->n_vars);
}
const char *b2b_data_coordinate_name(const B2BData *d, int64_t i) { return text_or_empty(d, i, d->n, 3 * d->n_vars); }

size_t b2b_data_bytes(void) { return sizeof(B2BData); }
/* The state (b2b_model.h): the base block, the grid flag, the grid state, the output filter's block. */
int64_t b2b_base_size(const B2BData *d) { return B2B_I_U + 3 * d->n + 1; }
int64_t b2b_flag_offset(const B2BData *d) { return b2b_base_size(d); }
int64_t b2b_grid_offset(const B2BData *d) { return b2b_base_size(d) + 1; }
int64_t b2b_filter_offset(const B2BData *d) { return 2 * b2b_base_size(d) + 1; }
int64_t b2b_state_size(const B2BData *d) { return b2b_filter_offset(d) + 1 + 2 * B2B_MAX_ACCEL_OUTPUTS; }
int64_t b2b_n_outputs(const B2BData *d) { return B2B_OUT_MESH + 3 * d->n_meshes + (d->lateral ? 2 * d->n_sets : 0); }

/* ---------------------------------------------------------------------------------------- */
/* The instance's memory: the struct, then every array, each 16-byte aligned.                 */

static size_t align16(size_t x) { return (x + 15u) & ~(size_t)15u; }

typedef struct {
    unsigned char *p; /* NULL: only count */
    size_t used;
} Carver;

static void *carve(Carver *c, size_t bytes) {
    void *out = c->p ? c->p + c->used : NULL;
    c->used += align16(bytes);
    return out;
}

static void layout(Carver *c, const B2BData *d, B2BModel *m) {
    size_t n = (size_t)d->n, nm = (size_t)d->n_meshes, nc = (size_t)d->n_core, ms = (size_t)d->mean_stiffness_phases;
    size_t v = sizeof(double);
    B2BModel tmp;
    B2BModel *t = m ? m : &tmp;
    t->mass_per_torque = carve(c, n * v);
    t->damping = carve(c, n * n * v);
    t->linear = carve(c, n * n * v);
    t->jacobian = carve(c, n * n * v);
    t->core_matrix = carve(c, nc * nc * v);
    t->u = carve(c, n * v);
    t->u_prev = carve(c, n * v);
    t->v_prev = carve(c, n * v);
    t->a_prev = carve(c, n * v);
    t->rhs_fixed = carve(c, n * v);
    t->rhs = carve(c, n * v);
    t->solution = carve(c, n * v);
    t->damped = carve(c, n * v);
    t->core_rhs = carve(c, n * v);
    t->phases = carve(c, nm * v);
    t->force_offset = carve(c, nm * v);
    t->tangent = carve(c, nm * v);
    t->mesh_error = carve(c, nm * v);
    t->mesh_force = carve(c, nm * v);
    t->mesh_stiffness = carve(c, nm * v);
    t->mesh_deflection = carve(c, nm * v);
    t->mesh_phase = carve(c, nm * v);
    t->backup = carve(c, (size_t)b2b_state_size(d) * v);
    t->provisional = carve(c, (size_t)b2b_base_size(d) * v);
    t->out_scratch = carve(c, (size_t)b2b_n_outputs(d) * v);
    t->leaf_work = carve(c, (size_t)d->leaf_block * (nc + 1) * v);
    size_t blocks = d->leaf_block > 0 ? (size_t)(d->n_leaves / d->leaf_block) : 0;
    t->leaf_cols = carve(c, blocks * nc * sizeof(int64_t));
    t->leaf_ncols = carve(c, blocks * sizeof(int64_t));
    t->cells = carve(c, nm * sizeof(int64_t));
    t->st_jac = carve(c, n * n * v);
    t->st_rhs = carve(c, n * v);
    t->st_k = carve(c, nm * v);
    t->st_f = carve(c, nm * v);
    t->st_kmean = carve(c, nm * v);
    t->ms_lo = carve(c, ms * v);
    t->ms_hi = carve(c, ms * v);
    t->ms_k = carve(c, ms * v);
    t->st_free = carve(c, n * sizeof(int64_t));
}

size_t b2b_model_bytes(const B2BData *d) {
    Carver c = {NULL, align16(sizeof(B2BModel))};
    layout(&c, d, NULL);
    return c.used;
}

/* Each planet block's coupled core positions: those (p, core[j]) among the structural non-zeros, for any
 * coordinate p of the block (the Jacobian has no other entries). */
static void leaf_couplings(B2BModel *m) {
    const B2BData *d = &m->d;
    int64_t nb = d->leaf_block, nc = d->n_core;
    for (int64_t b = 0; b * nb < d->n_leaves; b++) {
        const int64_t *p = d->leaves + b * nb;
        int64_t k = 0;
        for (int64_t j = 0; j < nc; j++) {
            int coupled = 0;
            for (int64_t q = 0; q < d->nnz && !coupled; q++)
                if (d->nz_cols[q] == d->core[j])
                    for (int64_t a = 0; a < nb; a++) coupled |= d->nz_rows[q] == p[a];
            if (coupled) m->leaf_cols[b * nc + k++] = j;
        }
        m->leaf_ncols[b] = k;
    }
}

B2BModel *b2b_model_init(void *mem, const B2BData *d) {
    if (mem == NULL || ((uintptr_t)mem % 16u) != 0) return NULL;
    size_t bytes = b2b_model_bytes(d);
    memset(mem, 0, bytes);
    B2BModel *m = (B2BModel *)mem;
    Carver c = {(unsigned char *)mem, align16(sizeof(B2BModel))};
    layout(&c, d, m);
    m->d = *d;
    leaf_couplings(m);
    B2BParams p;
    for (int k = 0; k < B2B_N_PARAMS; k++) p.value[k] = d->var_start[d->vr_first_param + k];
    p.tol = 1e-10;
    p.max_iter = 30;
    b2b_model_set_params(m, &p);
    return m;
}

const B2BData *b2b_model_data(const B2BModel *m) { return &m->d; }

void b2b_model_set_params(B2BModel *m, const B2BParams *p) {
    const B2BData *d = &m->d;
    m->p = *p;
    if (m->p.max_iter < 1) m->p.max_iter = 1;
    for (int64_t i = 0; i < d->n; i++) m->mass_per_torque[i] = 0.0;
    /* m = T/(g·L) at radius L: in x = r_br·theta a mass T·L/(g·r_br²); the rig's arm only (a stage has none) */
    if (p->value[B2B_P_HUNG_MASS] != 0.0 && d->n_sets == 2)
        m->mass_per_torque[d->hung_dof] = p->value[B2B_P_ARM_LENGTH] / (d->gravity * (d->rb_ring * d->rb_ring));
    m->damping_torque = NAN;
    double rho = p->value[B2B_P_RHO_INF];
    m->ga_on = rho < 1.0; /* rho_inf = 1: Newmark's average acceleration itself, bit for bit */
    m->ga_am = (2.0 * rho - 1.0) / (rho + 1.0);
    m->ga_af = rho / (rho + 1.0);
    m->ga_gamma = 0.5 - m->ga_am + m->ga_af;
    m->ga_beta = 0.25 * (1.0 - m->ga_am + m->ga_af) * (1.0 - m->ga_am + m->ga_af);
}

void b2b_model_get_params(const B2BModel *m, B2BParams *p) { *p = m->p; }
