/*
 * The model's run time: the back-to-back planetary rig as the FMU and the library run it.
 *
 * Plain C99 with libm only: no FMI, no files, no allocation. The caller gives the memory
 * (b2b_model_bytes) and the model data (a byte image written by b2b_planetary/runtime/runtime_data.py, the
 * FMU's resources/b2b_model.bin; see docs/runtime.md for its layout). Where each part lives:
 *
 *   b2b_data.c     the data image: sections, checks, the views the rest reads
 *   b2b_mesh.c     the mesh law (the LTCA force tables), mesh phases, manufacturing errors,
 *                  the phase-averaged mesh stiffness
 *   b2b_statics.c  static equilibrium, the Rayleigh damping matrix, the hung mass
 *   b2b_newmark.c  the integrator: Newmark (average acceleration) with Newton on the table cells,
 *                  planets eliminated first (Schur), Cholesky on the rest
 *   b2b_sensors.c  the outputs: accelerometers, tachometer, motor torque, mesh states
 *
 * The solver state is one array of doubles (b2b_planetary/runtime/newmark.py gives the same layout):
 *   [0] t (s) [1] motor angle (rad) [2] motor speed (rad/s) [3] arm torque (N·m)
 *   [4] motor angular acceleration over the last step (rad/s²)
 *   [5 : 5+n] u (m), [5+n : 5+2n] du/dt, [5+2n : 5+3n] d²u/dt², [5+3n] the arm torque (N·m) at which
 *   the damping matrix was taken.
 * That base block (B = 6 + 3n values) is the state at the communication time. Then:
 *   [B] 1 if the communication time lies between two points of the run time's grid (dense output), else 0;
 *   [B+1 : 2B+1] the grid state before it (base layout; meaningful when [B] is 1);
 *   [2B+1] 1 if the "mean" output filter's values follow, [2B+2 : 2B+8] the acceleration outputs' means
 *   over the last communication step (b2b_accel_outputs' order), [2B+8 : 2B+14] reserved (zeros).
 * A state whose blocks after the base are zeros is a state on the grid (what b2b_initial_state writes).
 *
 * Layer: the model run time (model/): the rig's physics, the bottom of the C run time; this is its interface, used
 * by the gearbox FMU's glue (glue/b2b_fmu.c) and by b2b_planetary through ctypes (the B2B_API entry points). May
 * use: the C library (stddef.h, stdint.h) only; nothing FMI and nothing of the run time's other parts (cosim/,
 * fmi2/, fmi3/, companions/).
 */
#ifndef B2B_MODEL_H
#define B2B_MODEL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The library entry points (ctypes loads them from the FMU's own binary); the FMU exports fmi2* too. */
#ifndef B2B_API
#if defined(_WIN32)
#define B2B_API __declspec(dllexport)
#elif defined(__GNUC__)
#define B2B_API __attribute__((visibility("default")))
#else
#define B2B_API
#endif
#endif

/* Status codes of the solver (the same numbers as b2b_planetary/runtime/newmark.py). */
#define B2B_OK 0
#define B2B_NEWTON_FAILED 1
#define B2B_NOT_FINITE 2
#define B2B_STATICS_FAILED 3
#define B2B_BAD_INPUT 4

/* State layout. */
#define B2B_I_T 0
#define B2B_I_S 1
#define B2B_I_W 2
#define B2B_I_TQ 3
#define B2B_I_SDD 4
#define B2B_I_U 5

/* Outputs: 4 scalars, then the mesh force, stiffness and transmission error of each mesh, then (the
 * lateral-torsional model) the housing accelerations: test ring radial, tangential, reaction ring radial,
 * tangential. */
#define B2B_OUT_TEST_RING_ACCEL 0
#define B2B_OUT_REACTION_RING_ACCEL 1
#define B2B_OUT_CARRIER_SPEED 2
#define B2B_OUT_MOTOR_TORQUE 3
#define B2B_OUT_MESH 4

/* Internal steps one call may take at most (~30 s of work): a bound for real-time hosts and against a
 * communication step that would never end (h = 1e6 s at 2e-5 s is 5e10 steps). */
#define B2B_MAX_INTERNAL_STEPS 10000000

/* The acceleration outputs (the rings' accelerometers, the housing's radial and tangential) at most. */
#define B2B_MAX_ACCEL_OUTPUTS 6

/* A relative displacement beyond this (m) is a diverged state. */
#define B2B_U_LIMIT 1e-2

/* Variable causalities of the data image's interface table. */
#define B2B_CAUSALITY_INPUT 0
#define B2B_CAUSALITY_PARAMETER 1
#define B2B_CAUSALITY_OUTPUT 2

/* The parameters, in this order in B2BParams.value and in the interface table's parameter block. */
enum {
    B2B_P_INTERNAL_STEP,
    B2B_P_RAYLEIGH_STIFFNESS,
    B2B_P_RAYLEIGH_MASS,
    B2B_P_SENSOR_ANGLE,
    B2B_P_SENSOR_WINDOW_WIDTH,
    B2B_P_SENSOR_EFFECTIVE_MASS,
    B2B_P_ARM_LENGTH,
    B2B_P_HUNG_MASS,
    B2B_P_RHO_INF,       /* spectral radius at infinite frequency: 1 Newmark, < 1 generalized-alpha */
    B2B_P_OUTPUT_FILTER, /* 0 sample, 1 mean: accelerations averaged over the communication step */
    B2B_N_PARAMS
};

/* The model data: views into the byte image (read only, shared by every instance). */
typedef struct {
    int64_t n;         /* coordinates, 2·(3 + N); lateral-torsional 6·(3 + N) */
    int64_t n_meshes;  /* 4·N */
    int64_t n_planets; /* N per set */
    int64_t n_phase, n_delta, nnz, n_leaves, n_core;
    int64_t motor_dof, hung_dof;
    /* The model's structure: a mesh row's width (3 torsional, 6 lateral-torsional), a planet's block of
     * leaves (1, 3), the lateral-torsional flag, whether its accelerometers read the window, and the
     * (x, y) coordinates of the test ring then the reaction ring. */
    int64_t mesh_width, leaf_block, lateral, sensor_window;
    int64_t ring_xy[4];
    /* The layout: 2 sets (the back-to-back rig) or 1 (a single stage), and the stage's loaded (output)
     * coordinate. A stage's outputs: ring accelerometer, output speed, input torque, carrier speed, the mesh
     * blocks, (LT) the ring's housing radial and tangential accelerations. */
    int64_t n_sets, load_dof;
    const double *support_damping;  /* (n, n) N·s/m, bearings' and pins' dashpots (0: torsional) */
    double sensor_radius;           /* m, the housing accelerometers' radius */
    const double *mass;             /* (n) kg, diagonal of M without the hung mass */
    const double *stiffness;        /* (n, n) N/m, shafts and ring supports */
    const int64_t *mesh_dofs;       /* (meshes, mesh_width) */
    const double *mesh_coefs;       /* (meshes, mesh_width) */
    const int64_t *mesh_type;       /* (meshes) 0 sun-planet, 1 ring-planet */
    const int64_t *phase_dofs;      /* (meshes, 2) */
    const double *phase_coefs;      /* (meshes, 2) mesh cycles per rad */
    const double *phase_offsets;    /* (meshes) cycles */
    const double *radii;            /* (n) m */
    const double *inv_radii;        /* (n) 1/m */
    const double *rigid;            /* (n) m per rad of motor rotation */
    const double *force_per_torque; /* (n) N per N·m */
    const double *force_table;      /* (2, n_phase, n_delta) N */
    const double *delta_max;        /* (2) m */
    const double *slope_table;      /* (2, n_phase, n_delta - 1) N/m */
    const double *delta_nodes;      /* (2, n_delta) m */
    const int64_t *leaves;          /* (n_leaves) the planets, eliminated first, leaf_block at a time */
    const int64_t *core;            /* (n_core) the rest without the motor */
    const int64_t *nz_rows;         /* (nnz) structural non-zeros of M, C, K and the meshes */
    const int64_t *nz_cols;
    const double *error_coefs;      /* (meshes, 8) manufacturing errors (b2b_planetary/mesh/mesh_errors.py) */
    const int64_t *error_dofs;      /* (meshes, 3) */
    const double *planet_angles;    /* (n_sets, N) rad, per set */
    double gravity;                 /* m/s² */
    double rb_ring;                 /* m, radius of the mesh load: T/(N·rb_ring) per mesh (a stage: its output's lever) */
    double iso_limit;               /* N·m, the ISO 6336 torque limit of the gears (a warning above) */
    double damping_reference_torque; /* N·m, floor of the torque of the damping's mean stiffness */
    double mesh_damping_ratio;      /* viscous damping ratio of every mesh (0: Rayleigh only) */
    int64_t mean_stiffness_phases;  /* phases averaged for the mean mesh stiffness */
    /* The FMU's interface table (value reference = index). */
    int64_t n_vars;
    const int64_t *var_causality; /* B2B_CAUSALITY_* */
    const double *var_start;      /* start values; outputs 0 */
    const double *var_lo;         /* ranges; NaN for outputs */
    const double *var_hi;
    int64_t vr_motor_speed, vr_arm_torque, vr_first_param, vr_first_output;
    const char *text;             /* NUL-separated strings, see b2b_data_* getters */
    int64_t text_size;
    const char *guid;
    const char *model_identifier;
} B2BData;

/* Parse a data image of ``size`` bytes (kept alive by the caller); 0 on success, else a message in ``err``. */
B2B_API int b2b_data_parse(B2BData *d, const void *image, size_t size, char *err, size_t err_size);
/* Names from the image's text: a variable's name, unit and range reason ("" if none); a coordinate's name. */
B2B_API const char *b2b_data_var_name(const B2BData *d, int64_t vr);
B2B_API const char *b2b_data_var_unit(const B2BData *d, int64_t vr);
B2B_API const char *b2b_data_var_reason(const B2BData *d, int64_t vr);
B2B_API const char *b2b_data_coordinate_name(const B2BData *d, int64_t i);
B2B_API int64_t b2b_state_size(const B2BData *d);
/* The base block's length (the state at the communication time, 6 + 3n values). */
B2B_API int64_t b2b_base_size(const B2BData *d);
/* sizeof(B2BData), for callers that cannot read this header (ctypes). */
B2B_API size_t b2b_data_bytes(void);
B2B_API int64_t b2b_n_outputs(const B2BData *d);

/* Parameters of a run (the FMU's parameters; the library passes its Rig's). */
typedef struct {
    double value[B2B_N_PARAMS];
    double tol;       /* Newton's relative tolerance on the update */
    int64_t max_iter; /* Newton iterations per internal step at most */
} B2BParams;

/* What the solver reports: status, and where it stopped. */
typedef struct {
    int64_t status;     /* B2B_OK, ... */
    double time;        /* s */
    int64_t coordinate; /* index of the failing coordinate, or -1 */
    int64_t iterations; /* Newton iterations in the call */
} B2BInfo;

/* One model instance: the data, its parameters and its scratch (all inside one caller-given block). */
typedef struct B2BModel B2BModel;

/* Bytes of the memory block that b2b_model_init takes (the model struct included), 16-byte aligned. */
B2B_API size_t b2b_model_bytes(const B2BData *d);
/* The model in ``mem`` (b2b_model_bytes(d) bytes, 16-byte aligned), with the image's default parameters. */
B2B_API B2BModel *b2b_model_init(void *mem, const B2BData *d);
B2B_API const B2BData *b2b_model_data(const B2BModel *m);
/* Set the parameters (checked by the caller against the interface ranges); drops the damping. */
B2B_API void b2b_model_set_params(B2BModel *m, const B2BParams *p);
B2B_API void b2b_model_get_params(const B2BModel *m, B2BParams *p);

/* Make the damping matrix the one of arm torque ``tq`` (N·m); no work if it already is. */
B2B_API void b2b_model_use_damping(B2BModel *m, double tq);
/* The damping matrix in use (n·n, row major) and its torque (NaN: none yet). */
B2B_API const double *b2b_model_damping(const B2BModel *m, double *tq);
/* Mean (phase-averaged) tangent mesh stiffness (N/m) of mesh type ``mt`` at quasi-static load ``load`` (N). */
B2B_API double b2b_mean_mesh_stiffness(const B2BModel *m, int64_t mt, double load);

/* The static equilibrium u (n values) under ``tq`` with the rig turned by ``motor_angle``. */
B2B_API int b2b_static_equilibrium(B2BModel *m, double tq, double motor_angle, double *u, B2BInfo *info);
/* The state at t = 0 under (w rad/s, tq N·m): statics, damping at tq. */
B2B_API int b2b_initial_state(B2BModel *m, double w, double tq, double *state, B2BInfo *info);

/* Advance ``state`` in place to ``t1`` with inputs reached at t1 by a linear ramp (no outputs).
 * The damping is made the state's first. On failure the state is partly written (see b2b_step). */
B2B_API int b2b_advance(B2BModel *m, double *state, double w, double tq, double t1, B2BInfo *info);
/* Outputs of ``state`` into ``out`` (b2b_n_outputs values). */
B2B_API void b2b_outputs(B2BModel *m, const double *state, double *out);
/* The co-simulation step: advance then outputs. On failure the state is left as it was and the
 * outputs are not written. Allocates nothing; Newton is bounded by max_iter per internal step. */
B2B_API int b2b_step(B2BModel *m, double *state, double w, double tq, double t1, double *out, B2BInfo *info);
/* A whole run on a grid (k = 0..n_grid-1) from ``state`` (initial), inputs sampled at each step's
 * start: out row k (b2b_n_outputs values) after step k. Returns the rows written (n_grid on success). */
B2B_API int64_t b2b_run(B2BModel *m, double *state, const double *w, const double *tq, const double *t_grid,
                int64_t n_grid, double *out, B2BInfo *info);

#ifdef __cplusplus
}
#endif
#endif
