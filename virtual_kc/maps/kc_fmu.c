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
 * (kc_add_load_remainders). Each wheel's quaternion is then normalised. Outside the grid an axis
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

#define KC_N_COMBOS (2 << KC_HAS_RACK)  /* per node: the table, d/d own travel, (d/d rack, d2/d own travel d rack) */
#define KC_WHEEL_VALUES KC_OUTPUTS_PER_WHEEL
#define KC_WHEEL_SLOPES (KC_OUTPUTS_PER_WHEEL * KC_N_LOADS)
#define KC_WHEEL_LOAD_BLOCK (KC_OUTPUTS_PER_WHEEL * 6 * 2 * KC_N_LEVELS)

typedef struct {
    double u[KC_N_INPUTS];
    double y[KC_N_OUTPUTS];
    double acc[KC_NODE_STRIDE];
#if KC_N_LEVELS > 0
    double lacc[KC_N_WHEELS * KC_OUTPUTS_PER_WHEEL * 6 * 4];
#endif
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
 * instantiation and shared by the instances: per node KC_N_COMBOS blocks of the table's stride,
 * block m = the table differentiated along the row's wheel's own travel (bit 0 of m) and the rack
 * (bit 1) by the not-a-knot cubic spline through the nodes of the axis line (KC_SPLINE: per axis
 * the n x n matrix S, f' = S f; virtual_kc/maps/hermite.py) ---- */
static double *kc_ext = NULL;
#if KC_N_LEVELS > 0
static double *kc_lext = NULL;
#endif
static int kc_users = 0;

/* Block mdst of every node = block msrc differentiated along, per row r, the axis row_axis[r]. */
static void kc_derive(double *t, long n_nodes, int stride, int msrc, int mdst, const int *size,
                      const double *spline, const int *spline_offset, const int *row_axis) {
    long astr[KC_N_AXES], n;
    int a, r, j;
    astr[KC_N_AXES - 1] = 1;
    for (a = KC_N_AXES - 2; a >= 0; a--) astr[a] = astr[a + 1] * size[a + 1];
    for (n = 0; n < n_nodes; n++) {
        int idx[KC_N_AXES];
        double *dst = t + (n * KC_N_COMBOS + mdst) * (long)stride;
        for (a = 0; a < KC_N_AXES; a++) idx[a] = (int)((n / astr[a]) % size[a]);
        for (r = 0; r < stride; r++) {
            int ax = row_axis[r], i = idx[ax];
            const double *S = spline + spline_offset[ax] + (long)i * size[ax];
            long base = n - i * astr[ax];
            double v = 0.0;
            for (j = 0; j < size[ax]; j++) v += S[j] * t[((base + j * astr[ax]) * KC_N_COMBOS + msrc) * (long)stride + r];
            dst[r] = v;
        }
    }
}

/* The table src (n_nodes x stride) with its derivative blocks; row_wheel[r]: the wheel whose
 * outputs row r holds. NULL when out of memory. */
static double *kc_extend(const double *src, long n_nodes, int stride, const int *size, const double *spline,
                         const int *spline_offset, const int *row_wheel) {
    double *t = (double *)malloc(sizeof(double) * (size_t)n_nodes * KC_N_COMBOS * (size_t)stride);
    int *rack = (int *)malloc(sizeof(int) * (size_t)stride);
    long n;
    int r;
    if (!t || !rack) { free(t); free(rack); return NULL; }
    for (n = 0; n < n_nodes; n++) memcpy(t + n * KC_N_COMBOS * (long)stride, src + n * (long)stride, sizeof(double) * stride);
    kc_derive(t, n_nodes, stride, 0, 1, size, spline, spline_offset, row_wheel);
#if KC_HAS_RACK
    for (r = 0; r < stride; r++) rack[r] = KC_N_AXES - 1;
    kc_derive(t, n_nodes, stride, 0, 2, size, spline, spline_offset, rack);
    kc_derive(t, n_nodes, stride, 1, 3, size, spline, spline_offset, rack);
#else
    (void)r;
#endif
    free(rack);
    return t;
}

static int kc_build_tables(void) {
    int *rw = (int *)malloc(sizeof(int) * KC_NODE_STRIDE);
    int r;
    if (!rw) return 0;
    for (r = 0; r < KC_NODE_STRIDE; r++)
        rw[r] = r < KC_N_OUTPUTS ? r / KC_OUTPUTS_PER_WHEEL : (r - KC_N_OUTPUTS) / KC_N_LOADS / KC_OUTPUTS_PER_WHEEL;
    kc_ext = kc_extend(KC_NODES, KC_N_NODES, KC_NODE_STRIDE, KC_AXIS_SIZE, KC_SPLINE, KC_SPLINE_OFFSET, rw);
    free(rw);
    if (!kc_ext) return 0;
#if KC_N_LEVELS > 0
    rw = (int *)malloc(sizeof(int) * KC_LOAD_STRIDE);
    if (!rw) { free(kc_ext); kc_ext = NULL; return 0; }
    for (r = 0; r < KC_LOAD_STRIDE; r++) rw[r] = r / KC_WHEEL_LOAD_BLOCK;
    kc_lext = kc_extend(KC_LOAD_NODES, KC_N_LOAD_NODES, KC_LOAD_STRIDE, KC_LOAD_AXIS_SIZE, KC_LOAD_SPLINE,
                        KC_LOAD_SPLINE_OFFSET, rw);
    free(rw);
    if (!kc_lext) { free(kc_ext); kc_ext = NULL; return 0; }
#endif
    return 1;
}

/* The grid cell holding the inputs x (one per axis, each clamped to its end nodes; NaN -> the
 * first node) and, per wheel, the weights of its 2^d corners' KC_N_COMBOS blocks: along the
 * wheel's own travel and the rack the cubic Hermite basis (the blocks' derivatives times the cell
 * width), along the other travels the linear one (virtual_kc/maps/hermite.py's terms). Returns
 * the corners' node numbers (C order) in nodes. */
static void kc_cell(const int *size, const int *offset, const double *values, const double *x,
                    long nodes[], double weights[][1 << KC_N_AXES][KC_N_COMBOS]) {
    int base[KC_N_AXES];
    double frac[KC_N_AXES], width[KC_N_AXES];
    int a, c, k, m;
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
    for (k = 0; k < KC_N_WHEELS; k++)
        for (c = 0; c < (1 << KC_N_AXES); c++)
            for (m = 0; m < KC_N_COMBOS; m++) {
                double w = 1.0;
                for (a = 0; a < KC_N_AXES; a++) {
                    int bit = (c >> a) & 1;
                    double s = frac[a];
                    int cubic_bit = a == k ? 0 : (KC_HAS_RACK && a == KC_N_AXES - 1) ? 1 : -1;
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

/* Every wheel's own outputs' remainder under its load beyond the slopes' part (docs/fmu.md, "The
 * load tables"): the load's channel coordinates a = B^-1 u, per channel the cubic Hermite
 * interpolation of the levels' increments and derivatives (beyond the end levels the end level's
 * tangent line), interpolated over the load grid's cell as the node table is, summed over the
 * channels. */
static void kc_add_load_remainders(Instance *s) {
    long nodes[1 << KC_N_AXES];
    double wts[KC_N_WHEELS][1 << KC_N_AXES][KC_N_COMBOS];
    int seg[KC_N_WHEELS * 6], inside[KC_N_WHEELS * 6];
    double x[KC_N_WHEELS * 6], h[KC_N_WHEELS * 6], t[KC_N_WHEELS * 6];
    int k, i, j, o, c, m;
    kc_cell(KC_LOAD_AXIS_SIZE, KC_LOAD_AXIS_OFFSET, KC_LOAD_AXIS_VALUES, s->u, nodes, wts);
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
    /* the cell's weighted sums of the four numbers each (wheel, output, channel) needs, reading
     * every load node's blocks in order */
    memset(s->lacc, 0, sizeof(s->lacc));
    for (c = 0; c < (1 << KC_N_AXES); c++)
        for (m = 0; m < KC_N_COMBOS; m++) {
            const double *blk = kc_lext + (nodes[c] * KC_N_COMBOS + m) * (long)KC_LOAD_STRIDE;
            for (k = 0; k < KC_N_WHEELS; k++) {
                const double *p = blk + k * (long)KC_WHEEL_LOAD_BLOCK;
                double w = wts[k][c][m];
                double *acc = s->lacc + 4 * 6 * KC_OUTPUTS_PER_WHEEL * k;
                if (w == 0.0) continue;
                for (o = 0; o < KC_OUTPUTS_PER_WHEEL; o++)
                    for (i = 0; i < 6; i++, p += 2 * KC_N_LEVELS, acc += 4) {
                        int q = 6 * k + i, sg = seg[q];
                        acc[0] += w * p[sg];
                        acc[1] += w * p[KC_N_LEVELS + sg];
                        if (inside[q]) {
                            acc[2] += w * p[sg + 1];
                            acc[3] += w * p[KC_N_LEVELS + sg + 1];
                        }
                    }
            }
        }
    for (k = 0; k < KC_N_WHEELS; k++)
        for (o = 0; o < KC_OUTPUTS_PER_WHEEL; o++)
            for (i = 0; i < 6; i++) {
                int q = 6 * k + i;
                const double *acc = s->lacc + 4 * ((k * KC_OUTPUTS_PER_WHEEL + o) * 6 + i);
                const double *lv = KC_LEVELS + i * KC_N_LEVELS;
                if (inside[q]) {
                    double tt = t[q], t2 = tt * tt, t3 = t2 * tt;
                    s->y[k * KC_OUTPUTS_PER_WHEEL + o] +=
                        (2.0 * t3 - 3.0 * t2 + 1.0) * acc[0] + (t3 - 2.0 * t2 + tt) * h[q] * acc[1]
                        + (-2.0 * t3 + 3.0 * t2) * acc[2] + (t3 - t2) * h[q] * acc[3];
                } else {
                    s->y[k * KC_OUTPUTS_PER_WHEEL + o] += acc[0] + acc[1] * (x[q] - lv[seg[q]]);
                }
            }
}
#endif

/* The outputs at the current inputs: the node values and slopes interpolated (cubic along each
 * wheel's own travel and the rack), plus (with load tables) the tables' remainders of every
 * wheel's own load. */
static void kc_evaluate(Instance *s) {
    long nodes[1 << KC_N_AXES];
    double wts[KC_N_WHEELS][1 << KC_N_AXES][KC_N_COMBOS];
    int c, k, j, m;
    kc_cell(KC_AXIS_SIZE, KC_AXIS_OFFSET, KC_AXIS_VALUES, s->u, nodes, wts);
    memset(s->acc, 0, sizeof(s->acc));
    for (c = 0; c < (1 << KC_N_AXES); c++)
        for (m = 0; m < KC_N_COMBOS; m++) {
            const double *p = kc_ext + (nodes[c] * KC_N_COMBOS + m) * (long)KC_NODE_STRIDE;
            for (k = 0; k < KC_N_WHEELS; k++) {
                double w = wts[k][c][m];
                const double *pv = p + k * KC_WHEEL_VALUES, *ps = p + KC_N_OUTPUTS + k * KC_WHEEL_SLOPES;
                double *av = s->acc + k * KC_WHEEL_VALUES, *as = s->acc + KC_N_OUTPUTS + k * KC_WHEEL_SLOPES;
                if (w == 0.0) continue;
                for (j = 0; j < KC_WHEEL_VALUES; j++) av[j] += w * pv[j];
                for (j = 0; j < KC_WHEEL_SLOPES; j++) as[j] += w * ps[j];
            }
        }
    for (k = 0; k < KC_N_OUTPUTS; k++) {
        const double *d = s->acc + KC_N_OUTPUTS + k * KC_N_LOADS;
        double y = s->acc[k];
        for (j = 0; j < KC_N_LOADS; j++) y += d[j] * s->u[KC_N_AXES + j];
        s->y[k] = y;
    }
#if KC_N_LEVELS > 0
    kc_add_load_remainders(s);
#endif
    for (k = 0; k < KC_N_WHEELS; k++) {     /* each wheel's quaternion back to unit length */
        double *q = s->y + k * KC_OUTPUTS_PER_WHEEL + KC_QUAT_OFFSET;
        double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (n > 0) { q[0] /= n; q[1] /= n; q[2] /= n; q[3] /= n; }
    }
    s->dirty = 0;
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
    free(c);
    if (--kc_users == 0) {  /* the last instance: the derivative tables go too */
        free(kc_ext);
        kc_ext = NULL;
#if KC_N_LEVELS > 0
        free(kc_lext);
        kc_lext = NULL;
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
    s->time = 0.0;
    s->dirty = 1;
    return fmi2OK;
}

KC_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!s) return fmi2Error;
    if (s->dirty) kc_evaluate(s);
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= KC_N_VARS) { kc_log(s, fmi2Error, "fmi2GetReal: unknown value reference"); return fmi2Error; }
        value[i] = vr[i] < KC_N_INPUTS ? s->u[vr[i]] : s->y[vr[i] - KC_N_INPUTS];
    }
    return fmi2OK;
}

KC_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!s) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= KC_N_INPUTS) { kc_log(s, fmi2Error, "fmi2SetReal: not an input"); return fmi2Error; }
        s->u[vr[i]] = value[i];
    }
    s->dirty = 1;
    return fmi2OK;
}

static fmi2Status kc_none(fmi2Component c, size_t nvr) {
    if (!c) return fmi2Error;
    if (nvr) { kc_log((Instance *)c, fmi2Error, "this FMU has no Integer, Boolean or String variables"); return fmi2Error; }
    return fmi2OK;
}
KC_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr; (void)value; return kc_none(c, nvr);
}
KC_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)vr; (void)value; return kc_none(c, nvr);
}
KC_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value; return kc_none(c, nvr);
}
KC_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr; (void)value; return kc_none(c, nvr);
}
KC_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr; (void)value; return kc_none(c, nvr);
}
KC_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr; (void)value; return kc_none(c, nvr);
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
    kc_evaluate(s);  /* quasi-static: the outputs are the map's answer to the inputs of this step */
    s->time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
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
