/* virtual_kc K&C map FMU: FMI 2.0 co-simulation (virtual_kc/maps/fmu.py writes kc_data.h and
 * compiles this file with it; docs/fmu.md).
 *
 * Inputs (value references 0 .. KC_N_AXES + KC_N_LOADS - 1): the grid's axes (every wheel's
 * travel, then the rack travel when the model has a rack), then per wheel the wrench at the wheel
 * centre (Fx, Fy, Fz in N, Mx, My, Mz in N*m; vehicle-frame directions).
 * Outputs (the next KC_N_OUTPUTS value references): per wheel the wheel-centre position (mm), the
 * wheel frame's quaternion (x, y, z, w) and the wheel channels (mm, deg).
 *
 *   y = sum over the cell's corners c of w_c (v_c + D_c u)      (multilinear weights w_c)
 *
 * with v_c the node's outputs and D_c its d output / d load with the travels held; with load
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

/* The grid cell holding the inputs x (one per axis, each clamped to its end nodes; NaN -> the
 * first node): its corners' node numbers (C order) and multilinear weights, corners of weight
 * zero left out. Returns their count. */
static int kc_cell(const int *size, const int *offset, const double *values, const double *x,
                   long nodes[], double weights[]) {
    int base[KC_N_AXES];
    double frac[KC_N_AXES];
    int a, c, m = 0;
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
        frac[a] = (xa - v[lo]) / (v[lo + 1] - v[lo]);
    }
    for (c = 0; c < (1 << KC_N_AXES); c++) {
        double w = 1.0;
        long node = 0;
        for (a = 0; a < KC_N_AXES; a++) {
            int bit = (c >> a) & 1;
            w *= bit ? frac[a] : 1.0 - frac[a];
            node = node * size[a] + base[a] + bit;
        }
        if (w == 0.0) continue;
        nodes[m] = node;
        weights[m] = w;
        m++;
    }
    return m;
}

#if KC_N_LEVELS > 0

/* Every wheel's own outputs' remainder under its load beyond the slopes' part (docs/fmu.md, "The
 * load tables"): the load's
 * channel coordinates a = B^-1 u, per channel the cubic Hermite interpolation of the levels'
 * increments and derivatives (beyond the end levels the end level's tangent line), multilinear
 * over the load grid's cell, summed over the channels. */
static void kc_add_load_remainders(Instance *s) {
    long nodes[1 << KC_N_AXES];
    double wts[1 << KC_N_AXES];
    int m = kc_cell(KC_LOAD_AXIS_SIZE, KC_LOAD_AXIS_OFFSET, KC_LOAD_AXIS_VALUES, s->u, nodes, wts);
    int seg[KC_N_WHEELS * 6], inside[KC_N_WHEELS * 6];
    double x[KC_N_WHEELS * 6], h[KC_N_WHEELS * 6], t[KC_N_WHEELS * 6];
    int k, i, j, o, c;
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
     * every load node's block in order */
    memset(s->lacc, 0, sizeof(s->lacc));
    for (c = 0; c < m; c++) {
        const double *p = KC_LOAD_NODES + nodes[c] * (long)KC_LOAD_STRIDE;
        double w = wts[c];
        double *acc = s->lacc;
        for (k = 0; k < KC_N_WHEELS; k++)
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

/* The outputs at the current inputs: multilinear interpolation of node values and slopes, plus
 * (with load tables) the tables' remainders of every wheel's own load. */
static void kc_evaluate(Instance *s) {
    long nodes[1 << KC_N_AXES];
    double wts[1 << KC_N_AXES];
    int m = kc_cell(KC_AXIS_SIZE, KC_AXIS_OFFSET, KC_AXIS_VALUES, s->u, nodes, wts);
    int c, k, j;
    memset(s->acc, 0, sizeof(s->acc));
    for (c = 0; c < m; c++) {
        const double *p = KC_NODES + nodes[c] * (long)KC_NODE_STRIDE;
        for (k = 0; k < KC_NODE_STRIDE; k++) s->acc[k] += wts[c] * p[k];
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
    s = (Instance *)calloc(1, sizeof(Instance));
    if (!s) return NULL;
    if (functions) memcpy((void *)&s->cb, functions, sizeof(fmi2CallbackFunctions));
    strncpy(s->name, instanceName ? instanceName : "kc", sizeof(s->name) - 1);
    s->logging = loggingOn;
    for (k = 0; k < KC_N_INPUTS; k++) s->u[k] = KC_INPUT_START[k];
    s->dirty = 1;
    return (fmi2Component)s;
}

KC_EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }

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
