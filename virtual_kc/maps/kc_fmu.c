/* virtual_kc K&C map FMU: FMI 2.0 co-simulation (virtual_kc/maps/fmu.py writes kc_data.h and
 * compiles this file with it; docs/fmu.md).
 *
 * Inputs (value references 0 .. KC_N_AXES + KC_N_LOADS - 1): the grid's axes (every wheel's
 * travel, then the rack travel when the model has a rack), then per wheel the wrench at the wheel
 * centre (Fx, Fy, Fz in N, Mx, My, Mz in N*m; vehicle-frame directions).
 * Outputs (the next KC_N_OUTPUTS value references): per wheel the wheel-centre position (mm), the
 * wheel frame's quaternion (x, y, z, w) and the wheel channels (mm, deg).
 *
 *   y = sum over the cell's corners c and blocks m of w_cm (v_cm + D_cm u)
 *
 * with v_c the node's outputs and D_c its d output / d load with the travels held, and the blocks
 * m their derivatives along the wheel's own travel and the rack (the not-a-knot cubic spline's,
 * computed at the first instantiation), w_cm the cubic Hermite weights along those axes and the
 * multilinear ones along the other wheels' travels; with load
 * tables (KC_N_LEVELS > 0) a wheel's own load enters its outputs through the tables instead of D_c
 * (kc_add_load_remainders), and on an axle (KC_COUPLING) the interaction of the wheels' loads
 * through the coupling tables (kc_add_coupling). Each wheel's quaternion is then normalised. Outside the grid an axis
 * is clamped to its end node.
 *
 * Built with -fno-strict-aliasing: the node table is read as doubles from its bytes (kc_data.h).
 * The FMI 2.0 types and function signatures below are written from the FMI 2.0 standard
 * (fmi2TypesPlatform.h, fmi2FunctionTypes.h, fmi2Functions.h as the standard defines them).
 */
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

#include "kc_data.h"
#ifndef KC_EQUATIONS
#define KC_EQUATIONS 0  /* maps of format /1 .. /3 without the model: the maps alone */
#endif
#if KC_EQUATIONS && !defined(KC_EQUATIONS_START)
#error "kc_data.h defines no KC_EQUATIONS_START (use_model_equations' start value, written by virtual_kc/maps/fmu.py)"
#endif

/* ---- FMI 2.0 platform types and enumerations (standard, section 2.1.2 and 2.1.3) ---- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#if defined(_WIN32)
#define KC_EXPORT __declspec(dllexport)
#else
#define KC_EXPORT __attribute__((visibility("default")))
#endif

#define KC_N_INPUTS (KC_N_AXES + KC_N_LOADS)
#define KC_N_VARS (KC_N_INPUTS + KC_N_OUTPUTS)
#define KC_NODE_STRIDE (KC_N_OUTPUTS * (1 + KC_N_LOADS))
#define KC_LOAD_STRIDE (KC_N_WHEELS * KC_OUTPUTS_PER_WHEEL * 6 * 2 * KC_N_LEVELS)

#if defined(__GNUC__) || defined(__clang__)
#define KC_PREFETCH(p) __builtin_prefetch(p)
#else
#define KC_PREFETCH(p) ((void)(p))
#endif
#define KC_NCV (2 << KC_HAS_RACK)  /* blocks of the values: the values, d/d own travel (, d/d rack, d2/d own travel d rack) */
#define KC_NCT 2                   /* blocks of the slopes and the load remainders: the table, d/d own travel */
/* The step works on the KC_S outputs per wheel that the others follow from (KC_STORED: the
 * centre, the quaternion, camber, side view angle and toe); the displacements, track and
 * wheelbase changes are the centre's, offset (KC_DERIVED_*), written out at the end. */
#define KC_S KC_STORED_PER_WHEEL
#define KC_N_STORED (KC_N_WHEELS * KC_S)
#define KC_WHEEL_SLOPES (KC_S * KC_N_LOADS)
#define KC_WHEEL_BLOCK (KC_NCV * KC_S + KC_NCT * KC_WHEEL_SLOPES)
#define KC_SRC_WHEEL_LOAD (KC_OUTPUTS_PER_WHEEL * 6 * 2 * KC_N_LEVELS)   /* kc_data.h's, per wheel */
#define KC_WHEEL_LOAD_BLOCK (KC_S * 6 * 2 * KC_N_LEVELS)
#if KC_COUPLING   /* an axle's coupling tables (kc_add_coupling): per wheel */
#define KC_SRC_WHEEL_COUPLING (KC_N_OTHERS * KC_OUTPUTS_PER_WHEEL * 6 * KC_N_LEVELS)
#define KC_WHEEL_COUPLING_BLOCK (KC_N_OTHERS * KC_S * 6 * KC_N_LEVELS)
#define KC_WHEEL_PSI_BLOCK (KC_N_OTHERS * 6 * 2 * KC_N_LEVELS)
#endif

#if KC_CROSS   /* the cross tables (kc_add_cross): a level's codes, [value, derivative] x the other five channels x KC_S */
#define KC_CROSS_LEVEL (2 * 5 * KC_S)
#endif

#include "kc_solve.h"

typedef struct {
    double u[KC_N_INPUTS];
    double y[KC_N_OUTPUTS];
    double ys[KC_N_STORED];
    double acc[KC_N_STORED * (1 + KC_N_LOADS)];
#if KC_N_LEVELS > 0
    double lacc[KC_N_WHEELS * KC_S * 6 * 4];
#endif
#if KC_CROSS
    double xacc[KC_N_WHEELS * 6 * 2 * KC_CROSS_LEVEL];
#endif
#if KC_COUPLING
    double cacc[KC_N_WHEELS * KC_N_OTHERS * 6 * 2 * KC_S];
    double pacc[KC_N_WHEELS * KC_N_OTHERS * 6 * 4];
#endif
#if KC_EQUATIONS
    kc_solver *eq;         /* the model's equations' state (kc_solve.h) */
#endif
    int use_equations;     /* the parameter use_model_equations */
    int status;            /* solve_status: 1 the equations solved the step, 0 the maps answered, -1 the
                              equations failed and the maps answered */
    int dirty;
    double time;
    fmi2CallbackFunctions cb;
    fmi2ComponentEnvironment env;
    char name[128];
    int logging;
} Instance;

static void kc_log(Instance *s, fmi2Status st, const char *msg) {
    if (s && s->cb.logger) s->cb.logger(s->cb.componentEnvironment, s->name, st, "logStatusError", msg);
}

/* ---- the derivative tables (docs/fmu.md, "What a step computes"), built at the first
 * instantiation and shared by the instances. The tables are differentiated along the row's
 * wheel's own travel and the rack by the not-a-knot cubic spline through the nodes of each axis
 * line (KC_SPLINE: per axis the n x n matrix S, f' = S f; virtual_kc/maps/hermite.py), then
 * stored in the order a step reads them:
 *   kc_ext:  per node and wheel, the wheel's values' KC_NCV blocks, then its slopes' KC_NCT blocks;
 *   kc_lext: per load node, wheel, channel and level, the KC_NCT blocks of [values, derivatives]
 *            of the wheel's outputs;
 *   kc_cext, kc_pext (an axle's coupling): per load node, wheel, other wheel, channel and level,
 *            the wheel's slope change along the other wheel's channel (every output), and the
 *            coupling factor with its derivative. ---- */
static double *kc_ext = NULL;
#if KC_N_LEVELS > 0
static double *kc_lext = NULL;
#endif
#if KC_COUPLING
static double *kc_cext = NULL, *kc_pext = NULL;
#endif

static int kc_users = 0;

/* Block mdst of every node of t (n_nodes x nc blocks x stride) = block msrc differentiated
 * along, per row r, the axis row_axis[r]. */
static void kc_derive(double *t, long n_nodes, int nc, int stride, int msrc, int mdst, const int *size,
                      const double *spline, const int *spline_offset, const int *row_axis) {
    long astr[KC_N_AXES], n;
    int a, r, j;
    astr[KC_N_AXES - 1] = 1;
    for (a = KC_N_AXES - 2; a >= 0; a--) astr[a] = astr[a + 1] * size[a + 1];
    for (n = 0; n < n_nodes; n++) {
        int idx[KC_N_AXES];
        double *dst = t + (n * nc + mdst) * (long)stride;
        for (a = 0; a < KC_N_AXES; a++) idx[a] = (int)((n / astr[a]) % size[a]);
        for (r = 0; r < stride; r++) {
            int ax = row_axis[r], i = idx[ax];
            const double *S = spline + spline_offset[ax] + (long)i * size[ax];
            long base = n - i * astr[ax];
            double v = 0.0;
            for (j = 0; j < size[ax]; j++) v += S[j] * t[((base + j * astr[ax]) * nc + msrc) * (long)stride + r];
            dst[r] = v;
        }
    }
}

/* The table src (n_nodes x stride) with its derivative blocks (nc = 2: along the row's wheel's
 * travel, row_wheel[r]; nc = 4: and along the rack, and both). NULL when out of memory. */
static double *kc_extend(const double *src, long n_nodes, int nc, int stride, const int *size,
                         const double *spline, const int *spline_offset, const int *row_wheel) {
    double *t = (double *)malloc(sizeof(double) * (size_t)n_nodes * nc * (size_t)stride);
    int *rack = (int *)malloc(sizeof(int) * (size_t)stride);
    long n;
    int r;
    if (!t || !rack) { free(t); free(rack); return NULL; }
    for (n = 0; n < n_nodes; n++) memcpy(t + n * nc * (long)stride, src + n * (long)stride, sizeof(double) * stride);
    kc_derive(t, n_nodes, nc, stride, 0, 1, size, spline, spline_offset, row_wheel);
    if (nc == 4) {
        for (r = 0; r < stride; r++) rack[r] = KC_N_AXES - 1;
        kc_derive(t, n_nodes, nc, stride, 0, 2, size, spline, spline_offset, rack);
        kc_derive(t, n_nodes, nc, stride, 1, 3, size, spline, spline_offset, rack);
    }
    free(rack);
    return t;
}

#if KC_COUPLING
/* The coupling tables in the order a step reads them: the slope changes from (node, wheel, other,
 * output, channel, level) to (node, wheel, other, channel, level, output), the factors from
 * (node, wheel, other, channel, [value, derivative], level) to (node, wheel, other, channel,
 * level, [value, derivative]). */
static int kc_build_coupling(void) {
    long n;
    int k, p, o, i, v, l;
    kc_cext = (double *)malloc(sizeof(double) * (size_t)KC_N_LOAD_NODES * KC_N_WHEELS * KC_WHEEL_COUPLING_BLOCK);
    kc_pext = kc_cext ? (double *)malloc(sizeof(double) * (size_t)KC_N_LOAD_NODES * KC_N_WHEELS * KC_WHEEL_PSI_BLOCK) : NULL;
    if (!kc_pext) { free(kc_cext); kc_cext = NULL; return 0; }
    for (n = 0; n < KC_N_LOAD_NODES; n++)
        for (k = 0; k < KC_N_WHEELS; k++) {
            const double *src = KC_COUPLING_NODES + (n * KC_N_WHEELS + k) * (long)KC_SRC_WHEEL_COUPLING;
            const double *psrc = KC_PSI_NODES + (n * KC_N_WHEELS + k) * (long)KC_WHEEL_PSI_BLOCK;
            double *dst = kc_cext + (n * KC_N_WHEELS + k) * (long)KC_WHEEL_COUPLING_BLOCK;
            double *pdst = kc_pext + (n * KC_N_WHEELS + k) * (long)KC_WHEEL_PSI_BLOCK;
            for (p = 0; p < KC_N_OTHERS; p++)
                for (i = 0; i < 6; i++)
                    for (l = 0; l < KC_N_LEVELS; l++) {
                        for (o = 0; o < KC_S; o++)
                            dst[((p * 6 + i) * KC_N_LEVELS + l) * KC_S + o] =
                                src[((p * KC_OUTPUTS_PER_WHEEL + KC_STORED[o]) * 6 + i) * KC_N_LEVELS + l];
                        for (v = 0; v < 2; v++)
                            pdst[((p * 6 + i) * KC_N_LEVELS + l) * 2 + v] = psrc[((p * 6 + i) * 2 + v) * KC_N_LEVELS + l];
                    }
        }
    return 1;
}
#endif

static int kc_build_tables(void) {
    int *rw = (int *)malloc(sizeof(int) * KC_NODE_STRIDE);
    double *ext;
    long n;
    int r, k, m;
    if (!rw) return 0;
    for (r = 0; r < KC_NODE_STRIDE; r++)
        rw[r] = r < KC_N_OUTPUTS ? r / KC_OUTPUTS_PER_WHEEL : (r - KC_N_OUTPUTS) / KC_N_LOADS / KC_OUTPUTS_PER_WHEEL;
    ext = kc_extend(KC_NODES, KC_N_NODES, KC_NCV, KC_NODE_STRIDE, KC_AXIS_SIZE, KC_SPLINE, KC_SPLINE_OFFSET, rw);
    free(rw);
    kc_ext = ext ? (double *)malloc(sizeof(double) * (size_t)KC_N_NODES * KC_N_WHEELS * KC_WHEEL_BLOCK) : NULL;
    if (!kc_ext) { free(ext); return 0; }
    for (n = 0; n < KC_N_NODES; n++)
        for (k = 0; k < KC_N_WHEELS; k++) {
            double *dst = kc_ext + (n * KC_N_WHEELS + k) * (long)KC_WHEEL_BLOCK;
            for (m = 0; m < KC_NCV; m++)
                for (r = 0; r < KC_S; r++)
                    dst[m * KC_S + r] = ext[(n * KC_NCV + m) * (long)KC_NODE_STRIDE + k * KC_OUTPUTS_PER_WHEEL + KC_STORED[r]];
            for (m = 0; m < KC_NCT; m++)
                for (r = 0; r < KC_S; r++)
                    memcpy(dst + KC_NCV * KC_S + m * KC_WHEEL_SLOPES + r * KC_N_LOADS,
                           ext + (n * KC_NCV + m) * (long)KC_NODE_STRIDE + KC_N_OUTPUTS
                               + (k * KC_OUTPUTS_PER_WHEEL + KC_STORED[r]) * (long)KC_N_LOADS,
                           sizeof(double) * KC_N_LOADS);
        }
    free(ext);
#if KC_N_LEVELS > 0
    rw = (int *)malloc(sizeof(int) * KC_LOAD_STRIDE);
    if (!rw) { free(kc_ext); kc_ext = NULL; return 0; }
    for (r = 0; r < KC_LOAD_STRIDE; r++) rw[r] = r / KC_SRC_WHEEL_LOAD;
    ext = kc_extend(KC_LOAD_NODES, KC_N_LOAD_NODES, KC_NCT, KC_LOAD_STRIDE, KC_LOAD_AXIS_SIZE, KC_LOAD_SPLINE,
                    KC_LOAD_SPLINE_OFFSET, rw);
    free(rw);
    kc_lext = ext ? (double *)malloc(sizeof(double) * (size_t)KC_N_LOAD_NODES * KC_NCT * KC_N_WHEELS * KC_WHEEL_LOAD_BLOCK) : NULL;
    if (!kc_lext) { free(ext); free(kc_ext); kc_ext = NULL; return 0; }
    /* from (node, block, wheel, output, channel, [value, derivative], level) to (node, wheel,
     * channel, level, block, [value, derivative], output) */
    for (n = 0; n < KC_N_LOAD_NODES; n++)
        for (m = 0; m < KC_NCT; m++)
            for (k = 0; k < KC_N_WHEELS; k++) {
                const double *src = ext + (n * KC_NCT + m) * (long)KC_LOAD_STRIDE + k * (long)KC_SRC_WHEEL_LOAD;
                double *dst = kc_lext + (n * KC_N_WHEELS + k) * (long)KC_WHEEL_LOAD_BLOCK * KC_NCT;
                int o, i, v, l;
                for (o = 0; o < KC_S; o++)
                    for (i = 0; i < 6; i++)
                        for (v = 0; v < 2; v++)
                            for (l = 0; l < KC_N_LEVELS; l++)
                                dst[(((i * KC_N_LEVELS + l) * KC_NCT + m) * 2 + v) * KC_S + o] =
                                    src[((KC_STORED[o] * 6 + i) * 2 + v) * KC_N_LEVELS + l];
            }
    free(ext);
#endif
#if KC_COUPLING
    if (!kc_build_coupling()) { free(kc_lext); kc_lext = NULL; free(kc_ext); kc_ext = NULL; return 0; }
#endif
    return 1;
}

/* The grid cell holding the inputs x (one per axis, each clamped to its end nodes; NaN -> the
 * first node): its corners' node numbers (C order) in nodes, the cell's fractions and widths. */
static void kc_cell(const int *size, const int *offset, const double *values, const double *x,
                    long nodes[], double frac[], double width[]) {
    int base[KC_N_AXES];
    int a, c;
    for (a = 0; a < KC_N_AXES; a++) {
        const double *v = values + offset[a];
        int n = size[a];
        double xa = x[a];
        int lo = 0, hi = n - 1;
        if (!(xa > v[0])) xa = v[0];
        if (xa > v[n - 1]) xa = v[n - 1];
        while (hi - lo > 1) {               /* the cell [v[lo], v[lo + 1]] holding x */
            int mid = (lo + hi) / 2;
            if (v[mid] <= xa) lo = mid; else hi = mid;
        }
        base[a] = lo;
        width[a] = v[lo + 1] - v[lo];
        frac[a] = (xa - v[lo]) / width[a];
    }
    for (c = 0; c < (1 << KC_N_AXES); c++) {
        long node = 0;
        for (a = 0; a < KC_N_AXES; a++) node = node * size[a] + base[a] + ((c >> a) & 1);
        nodes[c] = node;
    }
}

/* Per wheel the weights of the cell's corners' nc blocks (nc = KC_NCV: cubic along the wheel's
 * own travel and the rack; nc = KC_NCT: along its own travel), the cubic Hermite basis along
 * those axes (a derivative block's times the cell width), the linear one along the others
 * (virtual_kc/maps/hermite.py's terms). */
static void kc_weights(const double *frac, const double *width, int nc, double weights[][1 << KC_N_AXES][KC_NCV]) {
    int a, c, k, m;
    for (k = 0; k < KC_N_WHEELS; k++)
        for (c = 0; c < (1 << KC_N_AXES); c++)
            for (m = 0; m < nc; m++) {
                double w = 1.0;
                for (a = 0; a < KC_N_AXES; a++) {
                    int bit = (c >> a) & 1;
                    double s = frac[a];
                    int cubic_bit = a == k ? 0 : (nc == 4 && a == KC_N_AXES - 1) ? 1 : -1;
                    if (cubic_bit < 0) {
                        w *= bit ? s : 1.0 - s;
                    } else {
                        double s2 = s * s, s3 = s2 * s;
                        if ((m >> cubic_bit) & 1) w *= (bit ? s3 - s2 : s3 - 2.0 * s2 + s) * width[a];
                        else w *= bit ? -2.0 * s3 + 3.0 * s2 : 2.0 * s3 - 3.0 * s2 + 1.0;
                    }
                }
                weights[k][c][m] = w;
            }
}

#if KC_N_LEVELS > 0

/* The cubic Hermite basis at t of a level cell of width h, or beyond the end levels (inside 0)
 * the end level's tangent line at the distance dx: b[0] v0 + b[1] d0 + b[2] v1 + b[3] d1. */
static void kc_level_basis(int inside, double t, double h, double dx, double b[4]) {
    if (inside) {
        double t2 = t * t, t3 = t2 * t;
        b[0] = 2.0 * t3 - 3.0 * t2 + 1.0; b[1] = (t3 - 2.0 * t2 + t) * h;
        b[2] = -2.0 * t3 + 3.0 * t2; b[3] = (t3 - t2) * h;
    } else {
        b[0] = 1.0; b[1] = dx; b[2] = b[3] = 0.0;
    }
}

#if KC_COUPLING
/* An axle's coupling (docs/fmu.md, "The load tables"): per wheel k, other wheel o and channel i,
 * (G0 + dG(a_k,i)) psi(a_o,i) - G0 a_o,i, with G0 wheel k's slope along o's channel i (the
 * interpolated slopes in s->acc times B), dG the change of that slope at k's own levels (linear
 * between them, held beyond) and psi the coupling factor at o's levels (cubic Hermite, beyond the
 * end levels the tangent line), both multilinear over the load grid's cell. */
static void kc_add_coupling(Instance *s, const long nodes[], const double wc[], const int seg[],
                            const int inside[], const double x[], const double h[], const double t[]) {
    int c, k, p, i, o;
    const int cl = KC_S;   /* a level's rows in kc_cext */
    memset(s->cacc, 0, sizeof(s->cacc));
    memset(s->pacc, 0, sizeof(s->pacc));
    for (c = 0; c < (1 << KC_N_AXES); c++) {
        double w = wc[c];
        if (w == 0.0) continue;
        for (k = 0; k < KC_N_WHEELS; k++) {
            const double *cb = kc_cext + (nodes[c] * KC_N_WHEELS + k) * (long)KC_WHEEL_COUPLING_BLOCK;
            const double *pb = kc_pext + (nodes[c] * KC_N_WHEELS + k) * (long)KC_WHEEL_PSI_BLOCK;
            for (p = 0; p < KC_N_OTHERS; p++) {
                int ow = p < k ? p : p + 1;
                for (i = 0; i < 6; i++) {
                    int q = 6 * k + i, qo = 6 * ow + i, r = (k * KC_N_OTHERS + p) * 6 + i;
                    const double *cp = cb + ((p * 6 + i) * KC_N_LEVELS + seg[q]) * (long)cl;
                    const double *pp = pb + ((p * 6 + i) * KC_N_LEVELS + seg[qo]) * 2;
                    double *ca = s->cacc + r * 2 * KC_S, *pa = s->pacc + r * 4;
                    int nl = inside[q] ? 2 : 1;
                    for (o = 0; o < nl * KC_S; o++) ca[o] += w * cp[o];
                    pa[0] += w * pp[0];
                    pa[1] += w * pp[1];
                    if (inside[qo]) { pa[2] += w * pp[2]; pa[3] += w * pp[3]; }
                }
            }
        }
    }
    for (k = 0; k < KC_N_WHEELS; k++)
        for (p = 0; p < KC_N_OTHERS; p++) {
            int ow = p < k ? p : p + 1;
            double *y = s->ys + k * KC_S;
            for (i = 0; i < 6; i++) {
                int q = 6 * k + i, qo = 6 * ow + i, r = (k * KC_N_OTHERS + p) * 6 + i;
                const double *ca = s->cacc + r * 2 * KC_S, *pa = s->pacc + r * 4;
                const double *B = KC_B + 36 * ow;
                double bp[4], psi, s0 = inside[q] ? 1.0 - t[q] : 1.0, s1 = inside[q] ? t[q] : 0.0;
                kc_level_basis(inside[qo], t[qo], h[qo], x[qo] - KC_LEVELS[i * KC_N_LEVELS + seg[qo]], bp);
                psi = bp[0] * pa[0] + bp[1] * pa[1] + bp[2] * pa[2] + bp[3] * pa[3];
                for (o = 0; o < KC_S; o++) {
                    const double *d = s->acc + KC_N_STORED + (k * KC_S + o) * KC_N_LOADS + 6 * ow;
                    double g0 = 0.0, dg = s0 * ca[o] + s1 * ca[KC_S + o];
                    int j;
                    for (j = 0; j < 6; j++) g0 += d[j] * B[6 * j + i];
                    y[o] += (g0 + dg) * psi - g0 * x[qo];
                }
            }
        }
}
#endif

#if KC_CROSS
/* Several channels of a wheel at once (docs/fmu.md, "Combined loads: the cross tables"): per
 * wheel and channel i, sum over the other channels j of X_ij(a_i) a_j, X the cubic Hermite
 * interpolation over i's levels of the cross table (16-bit codes times a power of two per node,
 * wheel, channel and level: the effects at full amplitudes, in the outputs' units times
 * KC_CROSS_UNIT's inverse; the value and its derivative along i times i's amplitude),
 * multilinear over the load grid's cell. */
/* acc[e] += ws * p[e], the cross table's largest loop (a function of its own, built for AVX2 as
 * kc_evaluate is, below, since it is not inlined) */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && defined(__GLIBC__)
__attribute__((target_clones("avx2", "default")))
#endif
static void kc_cross_accumulate(double *acc, const short *p, double ws) {
    int e;
    for (e = 0; e < KC_CROSS_LEVEL; e++) acc[e] += ws * (double)p[e];
}

static void kc_add_cross(Instance *s, const long nodes[], const double wc[], const int seg[],
                         const int inside[], const double x[], const double h[], const double t[]) {
    int c, k, i, j, o, e, lv;
    memset(s->xacc, 0, sizeof(s->xacc));
    for (c = 0; c < (1 << KC_N_AXES); c++) {
        double w = wc[c];
        if (w == 0.0) continue;
        for (k = 0; k < KC_N_WHEELS; k++)
            for (i = 0; i < 6; i++) {
                int q = 6 * k + i, nl = inside[q] ? 2 : 1;
                long row = ((nodes[c] * KC_N_WHEELS + k) * 6 + i) * (long)KC_N_LEVELS + seg[q];
                for (lv = 0; lv < nl; lv++) {
                    kc_cross_accumulate(s->xacc + ((long)q * 2 + lv) * KC_CROSS_LEVEL, KC_CROSS_CODES + (row + lv) * KC_CROSS_LEVEL,
                                        w * KC_CROSS_SCALE[row + lv]);
                }
            }
    }
    for (k = 0; k < KC_N_WHEELS; k++)
        for (i = 0; i < 6; i++) {
            int q = 6 * k + i;
            const double *acc = s->xacc + (long)q * 2 * KC_CROSS_LEVEL;
            double b[4], aj[5], *y = s->ys + k * KC_S;
            kc_level_basis(inside[q], t[q], h[q], x[q] - KC_LEVELS[i * KC_N_LEVELS + seg[q]], b);
            b[1] /= KC_AMPLITUDES[i];
            b[3] /= KC_AMPLITUDES[i];
            for (j = 0, e = 0; j < 6; j++) if (j != i) aj[e++] = x[6 * k + j] / KC_AMPLITUDES[j];
            for (o = 0; o < KC_S; o++) {
                double v = 0.0;
                for (j = 0; j < 5; j++) {
                    double g = b[0] * acc[j * KC_S + o] + b[1] * acc[(5 + j) * KC_S + o];
                    if (inside[q]) g += b[2] * acc[KC_CROSS_LEVEL + j * KC_S + o] + b[3] * acc[KC_CROSS_LEVEL + (5 + j) * KC_S + o];
                    v += g * aj[j];
                }
                y[o] += v * KC_CROSS_UNIT[o];
            }
        }
}
#endif

/* Every wheel's own outputs' remainder under its load beyond the slopes' part (docs/fmu.md, "The
 * load tables"): the load's channel coordinates a = B^-1 u, per channel the cubic Hermite
 * interpolation of the levels' increments and derivatives (beyond the end levels the end level's
 * tangent line), interpolated over the load grid's cell as the node table is, summed over the
 * channels. */
static void kc_add_load_remainders(Instance *s) {
    long nodes[1 << KC_N_AXES];
    double frac[KC_N_AXES], width[KC_N_AXES], wts[KC_N_WHEELS][1 << KC_N_AXES][KC_NCV];
    int seg[KC_N_WHEELS * 6], inside[KC_N_WHEELS * 6];
    double x[KC_N_WHEELS * 6], h[KC_N_WHEELS * 6], t[KC_N_WHEELS * 6];
    int k, i, j, o, c;
    kc_cell(KC_LOAD_AXIS_SIZE, KC_LOAD_AXIS_OFFSET, KC_LOAD_AXIS_VALUES, s->u, nodes, frac, width);
    kc_weights(frac, width, KC_NCT, wts);
    /* each wheel's channel coordinates and the level segment holding each */
    for (k = 0; k < KC_N_WHEELS; k++) {
        const double *binv = KC_BINV + 36 * k;
        const double *uk = s->u + KC_N_AXES + 6 * k;
        for (i = 0; i < 6; i++) {
            const double *lv = KC_LEVELS + i * KC_N_LEVELS;
            int q = 6 * k + i;
            double a = 0.0;
            for (j = 0; j < 6; j++) a += binv[6 * i + j] * uk[j];
            x[q] = a;
            seg[q] = 0;
            inside[q] = 0;
            h[q] = t[q] = 0.0;
            if (a <= lv[0]) {
                seg[q] = 0;
            } else if (a >= lv[KC_N_LEVELS - 1]) {
                seg[q] = KC_N_LEVELS - 1;
            } else {
                while (seg[q] < KC_N_LEVELS - 2 && a >= lv[seg[q] + 1]) seg[q]++;
                inside[q] = 1;
                h[q] = lv[seg[q] + 1] - lv[seg[q]];
                t[q] = (a - lv[seg[q]]) / h[q];
            }
        }
    }
    for (c = 0; c < (1 << KC_N_AXES); c++)  /* the rows read below, requested at once */
        for (k = 0; k < KC_N_WHEELS; k++)
            for (i = 0; i < 6; i++) {
                const char *p = (const char *)(kc_lext + (nodes[c] * KC_N_WHEELS + k) * (long)KC_WHEEL_LOAD_BLOCK * KC_NCT
                                               + (i * KC_N_LEVELS + seg[6 * k + i]) * (2 * KC_NCT * KC_S));
                int l;
                for (l = 0; l < (int)(4 * KC_NCT * KC_S * sizeof(double)); l += 64) KC_PREFETCH(p + l);
#if KC_CROSS
                p = (const char *)(KC_CROSS_CODES + (((nodes[c] * KC_N_WHEELS + k) * 6 + i) * (long)KC_N_LEVELS
                                                     + seg[6 * k + i]) * KC_CROSS_LEVEL);
                for (l = 0; l < (int)(2 * KC_CROSS_LEVEL * sizeof(short)); l += 64) KC_PREFETCH(p + l);
#endif
#if KC_COUPLING
                {
                    int pp;
                    for (pp = 0; pp < KC_N_OTHERS; pp++) {
                        p = (const char *)(kc_cext + (nodes[c] * KC_N_WHEELS + k) * (long)KC_WHEEL_COUPLING_BLOCK
                                           + ((pp * 6 + i) * KC_N_LEVELS + seg[6 * k + i]) * (long)KC_S);
                        for (l = 0; l < (int)(2 * KC_S * sizeof(double)); l += 64) KC_PREFETCH(p + l);
                    }
                }
#endif
            }
    /* the cell's weighted sums of the four rows each (wheel, channel) needs: the values and
     * derivatives of its two levels around the coordinate, every output (kc_lext's order) */
    memset(s->lacc, 0, sizeof(s->lacc));
    for (c = 0; c < (1 << KC_N_AXES); c++)
        for (k = 0; k < KC_N_WHEELS; k++) {
            double w0 = wts[k][c][0], w1 = wts[k][c][1];
            const double *blk = kc_lext + (nodes[c] * KC_N_WHEELS + k) * (long)KC_WHEEL_LOAD_BLOCK * KC_NCT;
            if (w0 == 0.0 && w1 == 0.0) continue;
            for (i = 0; i < 6; i++) {
                int q = 6 * k + i;
                const double *p = blk + (i * KC_N_LEVELS + seg[q]) * (2 * KC_NCT * KC_S);
                double *acc = s->lacc + 4 * KC_S * q;
                int lv, nl = inside[q] ? 2 : 1;   /* level seg (and seg + 1) */
                for (lv = 0; lv < nl; lv++, p += 2 * KC_NCT * KC_S, acc += 2 * KC_S)
                    for (o = 0; o < 2 * KC_S; o++)   /* [values, derivatives] */
                        acc[o] += w0 * p[o] + w1 * p[2 * KC_S + o];
            }
        }
    for (k = 0; k < KC_N_WHEELS; k++)
        for (i = 0; i < 6; i++) {
            int q = 6 * k + i;
            const double *acc = s->lacc + 4 * KC_S * q;
            const double *v0 = acc, *d0 = acc + KC_S;
            const double *v1 = acc + 2 * KC_S, *d1 = acc + 3 * KC_S;
            double *y = s->ys + k * KC_S;
            double b[4];
            kc_level_basis(inside[q], t[q], h[q], x[q] - KC_LEVELS[i * KC_N_LEVELS + seg[q]], b);
            if (inside[q])
                for (o = 0; o < KC_S; o++) y[o] += b[0] * v0[o] + b[1] * d0[o] + b[2] * v1[o] + b[3] * d1[o];
            else
                for (o = 0; o < KC_S; o++) y[o] += v0[o] + d0[o] * b[1];
        }
#if KC_CROSS || KC_COUPLING
    {
        double wc[1 << KC_N_AXES];   /* the load cell's corners' multilinear weights */
        int a;
        for (c = 0; c < (1 << KC_N_AXES); c++)
            for (wc[c] = 1.0, a = 0; a < KC_N_AXES; a++) wc[c] *= ((c >> a) & 1) ? frac[a] : 1.0 - frac[a];
#if KC_CROSS
        kc_add_cross(s, nodes, wc, seg, inside, x, h, t);
#endif
#if KC_COUPLING
        kc_add_coupling(s, nodes, wc, seg, inside, x, h, t);
#endif
    }
#endif
}
#endif

/* The outputs at the current inputs: the node values and slopes interpolated (cubic along each
 * wheel's own travel and the rack), plus (with load tables) the tables' remainders of every
 * wheel's own load. */
/* Built for AVX2 as well where gcc can (x86-64 Linux: chosen at load time): the same IEEE
 * operations in the same order (no contraction into FMA in ISO C mode, no reassociation), so
 * the same results, several elements at a time. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && defined(__GLIBC__)
__attribute__((target_clones("avx2", "default")))
#endif
static void kc_evaluate_maps(Instance *s) {
    long nodes[1 << KC_N_AXES];
    double frac[KC_N_AXES], width[KC_N_AXES];
    double wv[KC_N_WHEELS][1 << KC_N_AXES][KC_NCV], wt[KC_N_WHEELS][1 << KC_N_AXES][KC_NCV];
    int c, k, j, m;
    kc_cell(KC_AXIS_SIZE, KC_AXIS_OFFSET, KC_AXIS_VALUES, s->u, nodes, frac, width);
    kc_weights(frac, width, KC_NCV, wv);
    kc_weights(frac, width, KC_NCT, wt);
    for (c = 0; c < (1 << KC_N_AXES); c++)  /* the blocks a step reads, requested at once: the cost is their latency */
        for (k = 0; k < KC_N_WHEELS; k++) {
            const char *p = (const char *)(kc_ext + (nodes[c] * KC_N_WHEELS + k) * (long)KC_WHEEL_BLOCK);
            int l;
            for (l = 0; l < (int)(KC_WHEEL_BLOCK * sizeof(double)); l += 64) KC_PREFETCH(p + l);
        }
    memset(s->acc, 0, sizeof(s->acc));
    for (c = 0; c < (1 << KC_N_AXES); c++)
        for (k = 0; k < KC_N_WHEELS; k++) {
            const double *p = kc_ext + (nodes[c] * KC_N_WHEELS + k) * (long)KC_WHEEL_BLOCK;
            double *av = s->acc + k * KC_S, *as = s->acc + KC_N_STORED + k * KC_WHEEL_SLOPES;
            for (m = 0; m < KC_NCV; m++, p += KC_S) {
                double w = wv[k][c][m];
                if (w != 0.0) for (j = 0; j < KC_S; j++) av[j] += w * p[j];
            }
            if (wt[k][c][0] != 0.0 || wt[k][c][1] != 0.0) {
                double w0 = wt[k][c][0], w1 = wt[k][c][1];
                for (j = 0; j < KC_WHEEL_SLOPES; j++) as[j] += w0 * p[j] + w1 * p[KC_WHEEL_SLOPES + j];
            }
        }
    for (k = 0; k < KC_N_STORED; k++) {
        const double *d = s->acc + KC_N_STORED + k * KC_N_LOADS;
        double y = s->acc[k];
        for (j = 0; j < KC_N_LOADS; j++) y += d[j] * s->u[KC_N_AXES + j];
        s->ys[k] = y;
    }
#if KC_N_LEVELS > 0
    kc_add_load_remainders(s);
#endif
    for (k = 0; k < KC_N_WHEELS; k++) {     /* every output: the stored ones, then those that follow from them */
        double *y = s->y + k * KC_OUTPUTS_PER_WHEEL;
        const double *ys = s->ys + k * KC_S;
        for (j = 0; j < KC_S; j++) y[KC_STORED[j]] = ys[j];
        for (j = 0; j < KC_N_DERIVED; j++)
            y[KC_DERIVED_OUT[j]] = KC_DERIVED_SCALE[k * KC_N_DERIVED + j] * ys[KC_DERIVED_SRC[j]]
                                   + KC_DERIVED_OFFSET[k * KC_N_DERIVED + j];
    }
    for (k = 0; k < KC_N_WHEELS; k++) {     /* each wheel's quaternion back to unit length */
        double *q = s->y + k * KC_OUTPUTS_PER_WHEEL + KC_QUAT_OFFSET;
        double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (n > 0) { q[0] /= n; q[1] /= n; q[2] /= n; q[3] /= n; }
    }
    s->dirty = 0;
}

/* The outputs at the current inputs: the model's equations solved (kc_solve.h) when the FMU has
 * them and use_model_equations is true, the maps otherwise and when the solve fails. */
static void kc_evaluate(Instance *s) {
#if KC_EQUATIONS
    if (s->use_equations) {
        if (kc_solve(s->eq, s->u)) {
            kc_outputs_of(s->eq, s->y);
            s->status = 1;
            s->dirty = 0;
            return;
        }
        if (s->status != -1)  /* once per run of failed steps */
            kc_log(s, fmi2Warning, "the model's equations did not converge at this step's inputs: the outputs are the "
                               "maps' (solve_status -1); the next step starts from the last inputs solved");
        s->status = -1;
        kc_evaluate_maps(s);
        return;
    }
#endif
    s->status = 0;
    kc_evaluate_maps(s);
}

/* ---- FMI 2.0 common functions ---- */
KC_EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
KC_EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

KC_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                         const fmi2String categories[]) {
    (void)nCategories; (void)categories;
    if (!c) return fmi2Error;
    ((Instance *)c)->logging = loggingOn;
    return fmi2OK;
}

KC_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                        fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                        fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *s;
    int k;
    (void)fmuResourceLocation; (void)visible;
    if (fmuType != fmi2CoSimulation) return NULL;
    if (!fmuGUID || strcmp(fmuGUID, KC_GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2Error,
                              "logStatusError", "fmi2Instantiate: the GUID is not this FMU's");
        return NULL;
    }
    if (KC_NODES[0] != KC_NODES_FIRST
#if KC_N_LEVELS > 0
        || KC_LOAD_NODES[0] != KC_LOAD_NODES_FIRST
#endif
#if KC_CROSS
        || KC_CROSS_CODES[0] != KC_CROSS_CODES_FIRST || KC_CROSS_SCALE[0] != KC_CROSS_SCALE_FIRST
#endif
#if KC_COUPLING
        || KC_COUPLING_NODES[0] != KC_COUPLING_NODES_FIRST || KC_PSI_NODES[0] != KC_PSI_NODES_FIRST
#endif
        ) {  /* a host that does not read the table's bytes as written */
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2Error,
                              "logStatusError", "fmi2Instantiate: this host does not read the node table's doubles");
        return NULL;
    }
    if (!kc_ext && !kc_build_tables()) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2Error,
                              "logStatusError", "fmi2Instantiate: out of memory for the derivative tables");
        return NULL;
    }
    s = (Instance *)calloc(1, sizeof(Instance));
    if (!s) return NULL;
#if KC_EQUATIONS
    s->eq = (kc_solver *)calloc(1, sizeof(kc_solver));
    if (!s->eq) { free(s); return NULL; }
    kc_solver_reset(s->eq);
    s->use_equations = KC_EQUATIONS_START;  /* the parameter's start value (kc_data.h, as the XML's) */
#endif
    kc_users++;
    if (functions) memcpy((void *)&s->cb, functions, sizeof(fmi2CallbackFunctions));
    strncpy(s->name, instanceName ? instanceName : "kc", sizeof(s->name) - 1);
    s->logging = loggingOn;
    for (k = 0; k < KC_N_INPUTS; k++) s->u[k] = KC_INPUT_START[k];
    s->dirty = 1;
    return (fmi2Component)s;
}

KC_EXPORT void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
#if KC_EQUATIONS
    free(((Instance *)c)->eq);
#endif
    free(c);
    if (--kc_users == 0) {  /* the last instance: the derivative tables go too */
        free(kc_ext);
        kc_ext = NULL;
#if KC_N_LEVELS > 0
        free(kc_lext);
        kc_lext = NULL;
#endif
#if KC_COUPLING
        free(kc_cext);
        free(kc_pext);
        kc_cext = kc_pext = NULL;
#endif

    }
}

KC_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                         fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!c) return fmi2Error;
    ((Instance *)c)->time = startTime;
    return fmi2OK;
}

KC_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
KC_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!c) return fmi2Error;
    kc_evaluate((Instance *)c);
    return fmi2OK;
}
KC_EXPORT fmi2Status fmi2Terminate(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
KC_EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Instance *s = (Instance *)c;
    int k;
    if (!s) return fmi2Error;
    for (k = 0; k < KC_N_INPUTS; k++) s->u[k] = KC_INPUT_START[k];
#if KC_EQUATIONS
    kc_solver_reset(s->eq);
    s->use_equations = KC_EQUATIONS_START;  /* the parameter's start value (kc_data.h, as the XML's) */
#endif
    s->time = 0.0;
    s->dirty = 1;
    return fmi2OK;
}

/* 1 when every value reference is below n; else 0, logging what (the caller then returns fmi2Error). */
static int kc_known(Instance *s, const fmi2ValueReference vr[], size_t nvr, unsigned n, const char *what) {
    size_t i;
    for (i = 0; i < nvr; i++)
        if (vr[i] >= n) { kc_log(s, fmi2Error, what); return 0; }
    return 1;
}

KC_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!s) return fmi2Error;
    if (!kc_known(s, vr, nvr, KC_N_VARS, "fmi2GetReal: unknown value reference")) return fmi2Error;
    if (s->dirty) kc_evaluate(s);
    for (i = 0; i < nvr; i++) value[i] = vr[i] < KC_N_INPUTS ? s->u[vr[i]] : s->y[vr[i] - KC_N_INPUTS];
    return fmi2OK;
}

KC_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!s) return fmi2Error;
    if (!kc_known(s, vr, nvr, KC_N_INPUTS, "fmi2SetReal: not an input")) return fmi2Error;
    for (i = 0; i < nvr; i++) s->u[vr[i]] = value[i];
    s->dirty = 1;
    return fmi2OK;
}

static fmi2Status kc_none(fmi2Component c, size_t nvr, const char *what) {
    if (!c) return fmi2Error;
    if (nvr) { kc_log((Instance *)c, fmi2Error, what); return fmi2Error; }
    return fmi2OK;
}
#if KC_EQUATIONS
/* Integer outputs: solve_status (0), solve_iterations (1); Boolean parameter: use_model_equations (0) */
KC_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!s) return fmi2Error;
    if (!kc_known(s, vr, nvr, 2, "fmi2GetInteger: unknown value reference")) return fmi2Error;
    if (s->dirty) kc_evaluate(s);
    for (i = 0; i < nvr; i++) value[i] = vr[i] == 0 ? s->status : s->status == 0 ? 0 : (fmi2Integer)s->eq->iterations;
    return fmi2OK;
}
KC_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr; (void)value; return kc_none(c, nvr, "fmi2SetInteger: the Integer variables are outputs");
}
KC_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!s) return fmi2Error;
    if (!kc_known(s, vr, nvr, 1, "fmi2GetBoolean: unknown value reference")) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = s->use_equations ? fmi2True : fmi2False;
    return fmi2OK;
}
KC_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!s) return fmi2Error;
    if (!kc_known(s, vr, nvr, 1, "fmi2SetBoolean: unknown value reference")) return fmi2Error;
    for (i = 0; i < nvr; i++) s->use_equations = value[i] ? 1 : 0;
    s->dirty = 1;
    return fmi2OK;
}
#else
KC_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr; (void)value; return kc_none(c, nvr, "this FMU has no Integer variables");
}
KC_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr; (void)value; return kc_none(c, nvr, "this FMU has no Integer variables");
}
KC_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)vr; (void)value; return kc_none(c, nvr, "this FMU has no Boolean variables");
}
KC_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr; (void)value; return kc_none(c, nvr, "this FMU has no Boolean variables");
}
#endif
KC_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value; return kc_none(c, nvr, "this FMU has no String variables");
}
KC_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr; (void)value; return kc_none(c, nvr, "this FMU has no String variables");
}

/* canGetAndSetFMUstate, canSerializeFMUstate and providesDirectionalDerivative are false */
KC_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) { (void)c; (void)state; return fmi2Error; }
KC_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) { (void)c; (void)state; return fmi2Error; }
KC_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { (void)c; (void)state; return fmi2Error; }
KC_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c; (void)state; (void)size; return fmi2Error;
}
KC_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size) {
    (void)c; (void)state; (void)serializedState; (void)size; return fmi2Error;
}
KC_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                             fmi2FMUstate *state) {
    (void)c; (void)serializedState; (void)size; (void)state; return fmi2Error;
}
KC_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                                  const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                                  const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)c; (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return fmi2Error;
}

/* ---- FMI 2.0 co-simulation functions ---- */
KC_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                 const fmi2Integer order[], const fmi2Real value[]) {
    (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error;
}
KC_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                  const fmi2Integer order[], fmi2Real value[]) {
    (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error;
}

KC_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                                fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *s = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!s) return fmi2Error;
    kc_evaluate(s);  /* quasi-static: the outputs are the answer to the inputs of this step */
    s->time = currentCommunicationPoint + communicationStepSize;
    return s->status < 0 ? fmi2Warning : fmi2OK;
}
KC_EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

KC_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    if (!c) return fmi2Error;
    *value = fmi2OK;
    return fmi2OK;
}
KC_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (!c) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = ((Instance *)c)->time; return fmi2OK; }
    return fmi2Discard;
}
KC_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value; return fmi2Discard;
}
KC_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!c) return fmi2Error;
    if (s == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    return fmi2Discard;
}
KC_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value; return fmi2Discard;
}
