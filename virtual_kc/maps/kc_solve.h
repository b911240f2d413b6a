/* The model's own equations in the FMU (docs/fmu.md, "The model's equations"): included by
 * kc_fmu.c when kc_data.h defines KC_EQUATIONS (virtual_kc/maps/equations.py writes the model's
 * arrays there). With them, a step solves the model's equilibrium for the step's inputs instead
 * of interpolating the maps: the same residual as the library's solver
 * (virtual_kc/solver/kernel.py, residual_kernel: every element a bushing between two entities,
 * spring rods' axial deformations as unknowns, the wheel pads and the wheel-centre loads), the
 * same convergence test (every force and axial balance within KC_TOL_N, every moment balance
 * within KC_TOL_NMM), so the same answer to the solver's tolerance, for any combination of loads.
 *
 * Newton's method from the last solved states extrapolated to the step's inputs (kc_predictor):
 * chord steps with the last factorised Jacobian while they converge fast enough to be cheaper than
 * a fresh one; otherwise a fresh Jacobian (in closed form: the library kernel's body columns,
 * written with the entities' global rotation axes, and the spring rods' arm-scale columns),
 * factorised over its sparsity pattern (kc_sparse_lu; dense LU with partial pivoting when a pivot
 * is too small); the trust region on rotations (KC_MAX_ROT rad per step) and a backtracking line
 * search, as the library's kernel does. When that fails, the step from the last solved inputs to
 * the new ones is split (continuation in the inputs, halved down to KC_MIN_STAGE), and then
 * solved from rest (kc_solve); when that fails too, the step returns the maps' values and
 * status -1. */
#if KC_EQUATIONS

#define KC_NT (KC_NE + 2)
#define KC_DEG 57.29577951308232  /* 180 / pi */
#define KC_NX (6 * KC_NE + KC_NR)
#define KC_NACTION (6 * KC_NL + KC_NA + 1)   /* load forces, load moments, pad targets, rack travel */
#define KC_CHORD 0.05
#define KC_MAX_ROT 0.1
#define KC_MAX_IT 40
#define KC_FRESH_STEPS 4  /* steps that start with a fresh Jacobian after a chord attempt failed */
#define KC_MIN_STAGE (1.0 / 256.0)
#define KC_MIN_STAGE_FAILING (1.0 / 4.0)  /* after a step that failed: the cost of each failing step bounded */
#define KC_MIN_STAGE_REST (1.0 / 1024.0)  /* the solve from rest when the continuation fails */
#define KC_RESTART_EVERY 8                 /* in a run of failed steps, every 8th also tries from rest */
#define KC_HIST 4                          /* the predictor's history: a quartic through the last five solved states */

typedef struct {           /* an angle whose sine and cosine libm computed: kc_sincos_near */
    double x, s, c;
} kc_anchor;

typedef struct {
    double trans[KC_NT][3];
    double R[KC_NT][3][3];
    double sa[KC_NE > 0 ? KC_NE : 1], ca[KC_NE > 0 ? KC_NE : 1];  /* each entity's first angle's (a) sine, cosine */
    kc_anchor an[KC_NE > 0 ? KC_NE : 1][3];  /* each entity's angles where libm last evaluated them */
} kc_poses;

typedef struct {           /* a bushing's state (kc_bushing_state), kept by the residual for the Jacobian */
    double scale[2], arms[2][3], d[3], E[3][3], EB[3][3], Rr[3][3], q[6];
} kc_bstate;

typedef struct {           /* the solver's state of one instance */
    double x[KC_NX];       /* the last solved state */
    double u[KC_N_INPUTS]; /* the inputs it solves */
    double lu[KC_NX * KC_NX];   /* the Jacobian (dense rows), or its dense LU factors */
    double cv[KC_S_NV];         /* its sparse LU factors (compressed: equations.compact_lu_layout) */
    double rowsize[KC_NX];      /* the Jacobian's diagonal's sizes, for the sparse pivots' test */
    int piv[KC_NX];
    int have_lu, sparse;
    int fresh_steps;       /* steps that start with a fresh Jacobian: after a chord attempt failed */
    long failed_steps;     /* in the current run of failed steps */
    int status;            /* 1 solved, -1 failed (the maps' values given) */
    long iterations;       /* Newton iterations of the last evaluation */
    /* work space */
    double xh[KC_HIST][KC_NX];     /* the states solved before it, the latest first, for the predictor */
    double uh[KC_HIST][KC_N_INPUTS];
    int have_prev;                 /* how many of them there are: 0 to KC_HIST */
    double f[KC_NX], f1[KC_NX], x1[KC_NX], dx[KC_NX], xg[KC_NX], xs[KC_NX];
    double act[KC_NACTION];
    kc_poses P;
    kc_bstate bs[KC_NBU > 0 ? KC_NBU : 1];
} kc_solver;

/* The sine and cosine of x: from the anchor A (an angle libm evaluated) by the angle sum, the
 * difference's sine and cosine by their series (to d^7 and d^6: below 1e-21 for |d| < 0.01 rad);
 * libm, and x the new anchor, when x is not within 0.01 rad of it. A Newton iteration's and a
 * 1 kHz step's angles move by far less, so libm runs about once per hundred residuals. */
static void kc_sincos_near(double x, kc_anchor *A, double *s, double *c) {
    double d = x - A->x, d2, sd, cd;
    if (!(fabs(d) < 0.01)) {  /* also the first call (the anchor's NaN) and a NaN x */
        A->x = x;
        A->s = sin(x);
        A->c = cos(x);
        *s = A->s;
        *c = A->c;
        return;
    }
    d2 = d * d;
    sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0))));
    cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0)));
    *s = A->s * cd + A->c * sd;
    *c = A->c * cd - A->s * sd;
}

static void kc_rot(double a, double b, double c, kc_anchor an[3], double out[3][3], double *sin_a, double *cos_a) {
    double ca, sa, cb, sb, cc, sc;
    kc_sincos_near(a, &an[0], &sa, &ca);
    kc_sincos_near(b, &an[1], &sb, &cb);
    kc_sincos_near(c, &an[2], &sc, &cc);
    *sin_a = sa;
    *cos_a = ca;
    out[0][0] = cc * cb;
    out[0][1] = -sc;
    out[0][2] = cc * sb;
    out[1][0] = ca * sc * cb + sa * sb;
    out[1][1] = ca * cc;
    out[1][2] = ca * sc * sb - sa * cb;
    out[2][0] = sa * sc * cb - ca * sb;
    out[2][1] = sa * cc;
    out[2][2] = sa * sc * sb + ca * cb;
}

/* One piecewise quintic of a curve table (kernel.curve_force): channel ch's segment holding u, its
 * value and, when slope is not NULL, its derivative there (kernel._curve_slope), by Horner's rule
 * from the segment's highest non-zero coefficient (degree, equations.py): the terms above it are
 * zeros, so the same value (a linear bushing's two terms instead of six). */
static double kc_curve_slope(double u, int ch, int nk, const double *knots, const double *origins,
                             const double *coeffs, const int *degree, double *slope) {
    int seg = 0, j, d;
    const double *c;
    double xx, out;
    for (j = 0; j < nk; j++)
        if (u >= knots[ch * nk + j]) seg++;
    xx = u - origins[ch * (nk + 1) + seg];
    c = coeffs + ((long)ch * (nk + 1) + seg) * 6;
    d = degree[ch * (nk + 1) + seg];
    if (slope) {
        double dv = d * c[d];
        for (j = d - 1; j > 0; j--) dv = dv * xx + j * c[j];
        *slope = dv;
    }
    if (d == 0) return c[0];
    out = c[d] * xx;
    for (j = d - 1; j > 0; j--) out = (out + c[j]) * xx;
    return out + c[0];
}

static double kc_curve(double u, int ch, int nk, const double *knots, const double *origins, const double *coeffs,
                       const int *degree) {
    return kc_curve_slope(u, ch, nk, knots, origins, coeffs, degree, NULL);
}

static void kc_entity_pose(const double *x, int e, kc_poses *P) {
    int i;
    for (i = 0; i < 3; i++) P->trans[e][i] = x[6 * e + i];
    kc_rot(x[6 * e + 3], x[6 * e + 4], x[6 * e + 5], P->an[e], P->R[e], &P->sa[e], &P->ca[e]);
}

static void kc_all_poses(const double *x, double rack_mm, kc_poses *P) {
    int e, i, j;
    for (e = 0; e < KC_NE; e++) kc_entity_pose(x, e, P);
    for (e = KC_NE; e < KC_NT; e++)
        for (i = 0; i < 3; i++) {
            P->trans[e][i] = 0.0;
            for (j = 0; j < 3; j++) P->R[e][i][j] = i == j ? 1.0 : 0.0;
        }
    for (i = 0; i < 3; i++) P->trans[KC_NE + 1][i] = rack_mm * KC_M_RACK_AXIS[i];
}

/* Bushing k at the poses P (kernel.bushing_kinematics): each side's spring-rod scale and arm
 * from its entity's centre, the separation d (side B - side A), the frames E (side A) and EB
 * (side B), the relative rotation Rr = E^T EB and the local deflections q (E^T d in mm, then the
 * X1Z2Y3 angles of Rr in deg, less the steering gear's offset). The residual and the Jacobian read
 * the bushing through this one function. */
static void kc_bushing_state(const double *x, const kc_poses *P, int k, double rack_mm, double scale[2],
                             double arms[2][3], double d[3], double E[3][3], double EB[3][3], double Rr[3][3],
                             double q[6]) {
    double xs[2][3];
    int s, i, j, m, eA, eB;
    for (s = 0; s < 2; s++) {
        int e = KC_M_SIDE_ENTITY[2 * k + s], iu = KC_M_SIDE_UA[2 * k + s];
        double ua = iu < KC_NR ? x[6 * KC_NE + iu] : 0.0;
        scale[s] = 1.0 - ua * KC_M_SIDE_INV_LEN[2 * k + s];
        for (i = 0; i < 3; i++) {
            double acc = 0.0;
            for (j = 0; j < 3; j++) acc += P->R[e][i][j] * KC_M_REL[(2 * k + s) * 3 + j];
            arms[s][i] = scale[s] * acc;
            xs[s][i] = KC_M_REF[3 * e + i] + P->trans[e][i] + arms[s][i];
        }
    }
    eA = KC_M_SIDE_ENTITY[2 * k];
    eB = KC_M_SIDE_ENTITY[2 * k + 1];
    for (i = 0; i < 3; i++) {
        d[i] = xs[1][i] - xs[0][i];
        for (j = 0; j < 3; j++) {
            double a1 = 0.0, a2 = 0.0;
            for (m = 0; m < 3; m++) {
                a1 += P->R[eA][i][m] * KC_M_RB[9 * k + 3 * m + j];
                a2 += P->R[eB][i][m] * KC_M_RB[9 * k + 3 * m + j];
            }
            E[i][j] = a1;
            EB[i][j] = a2;
        }
    }
    for (i = 0; i < 3; i++) {
        double acc = 0.0;
        for (m = 0; m < 3; m++) acc += E[m][i] * d[m];
        q[i] = acc;
        for (j = 0; j < 3; j++) {
            acc = 0.0;
            for (m = 0; m < 3; m++) acc += E[m][i] * EB[m][j];
            Rr[i][j] = acc;
        }
    }
    q[5] = asin(-Rr[0][1]) * KC_DEG;
    q[3] = atan(Rr[2][1] / Rr[1][1]) * KC_DEG;
    q[4] = atan(Rr[0][2] / Rr[0][0]) * KC_DEG;
#if KC_HAS_SHIFT
    for (i = 0; i < 6; i++) q[i] -= rack_mm * KC_M_SHIFT[6 * k + i];
#else
    (void)rack_mm;
#endif
}

/* Bushing k's wrench on its entities (kernel._core): added to W (per entity, force then moment
 * about its centre); its global force into Fk. */
static void kc_bushing(const double *x, const kc_poses *P, int k, double rack_mm, double W[][6], double Fk[3],
                       kc_bstate *keep) {
    kc_bstate local, *b = keep ? keep : &local;
    double (*arms)[3] = b->arms, *d = b->d, (*E)[3] = b->E, *q = b->q, Fl[3], Ml[3], Mg[3];
    int i, m, eA = KC_M_SIDE_ENTITY[2 * k], eB = KC_M_SIDE_ENTITY[2 * k + 1];
    kc_bushing_state(x, P, k, rack_mm, b->scale, b->arms, b->d, b->E, b->EB, b->Rr, b->q);
    for (i = 0; i < 3; i++) {
        Fl[i] = kc_curve(q[i], 6 * k + i, KC_M_NK, KC_M_KNOTS, KC_M_ORIGINS, KC_M_COEFFS, KC_M_DEGREE);
        Ml[i] = kc_curve(q[3 + i], 6 * k + 3 + i, KC_M_NK, KC_M_KNOTS, KC_M_ORIGINS, KC_M_COEFFS, KC_M_DEGREE);
    }
    for (i = 0; i < 3; i++) {
        double a1 = 0.0, a2 = 0.0;
        for (m = 0; m < 3; m++) {
            a1 += E[i][m] * Fl[m];
            a2 += E[i][m] * Ml[m];
        }
        Fk[i] = a1;
        Mg[i] = a2;
    }
    {   /* side A: +F at xA, +M + d x F; side B: -F at xB, -M; moments about the entity centres */
        const double *aA = arms[0], *aB = arms[1], *F = Fk;
        W[eA][0] += F[0];
        W[eA][1] += F[1];
        W[eA][2] += F[2];
        W[eA][3] += Mg[0] + (d[1] + aA[1]) * F[2] - (d[2] + aA[2]) * F[1];
        W[eA][4] += Mg[1] + (d[2] + aA[2]) * F[0] - (d[0] + aA[0]) * F[2];
        W[eA][5] += Mg[2] + (d[0] + aA[0]) * F[1] - (d[1] + aA[1]) * F[0];
        W[eB][0] -= F[0];
        W[eB][1] -= F[1];
        W[eB][2] -= F[2];
        W[eB][3] -= Mg[0] + aB[1] * F[2] - aB[2] * F[1];
        W[eB][4] -= Mg[1] + aB[2] * F[0] - aB[0] * F[2];
        W[eB][5] -= Mg[2] + aB[0] * F[1] - aB[1] * F[0];
    }
}

/* The residual at x for the poses P and the action act (kernel._core): every bushing's wrench,
 * the loads, the wheel pads, the spring rods' axial balances. */
static void kc_residual_at(const double *x, const kc_poses *P, const double *act, double *out, kc_bstate *keep) {
    double W[KC_NT][6], Fall[KC_NBU > 0 ? KC_NBU : 1][3];
    const double *load_F = act, *load_M = act + 3 * KC_NL, *target = act + 6 * KC_NL;
    double rack_mm = act[6 * KC_NL + KC_NA];
    int e, i, j, l, r, c;
    memset(W, 0, sizeof(W));
    for (c = 0; c < KC_NBU; c++) kc_bushing(x, P, c, rack_mm, W, Fall[c], keep ? keep + c : NULL);
    for (l = 0; l < KC_NL; l++) {
        double a[3];
        e = KC_M_LOAD_ENTITY[l];
        for (i = 0; i < 3; i++) {
            a[i] = 0.0;
            for (j = 0; j < 3; j++) a[i] += P->R[e][i][j] * KC_M_LOAD_REL[3 * l + j];
        }
        {
            const double *F = load_F + 3 * l, *M = load_M + 3 * l;
            W[e][0] += F[0];
            W[e][1] += F[1];
            W[e][2] += F[2];
            W[e][3] += M[0] + a[1] * F[2] - a[2] * F[1];
            W[e][4] += M[1] + a[2] * F[0] - a[0] * F[2];
            W[e][5] += M[2] + a[0] * F[1] - a[1] * F[0];
        }
    }
    for (l = 0; l < KC_NA; l++) {  /* the wheel pads (kernel._pad_force) */
        double a[3], disp = 0.0, fm, F[3];
        e = KC_M_ACT_ENTITY[l];
        for (i = 0; i < 3; i++) {
            a[i] = 0.0;
            for (j = 0; j < 3; j++) a[i] += P->R[e][i][j] * KC_M_ACT_REL[3 * l + j];
            disp += (P->trans[e][i] + a[i] - KC_M_ACT_REL[3 * l + i]) * KC_M_ACT_DIR[3 * l + i];
        }
        fm = KC_M_ACT_RATE[l] * (target[l] - disp);
        for (i = 0; i < 3; i++) F[i] = fm * KC_M_ACT_DIR[3 * l + i];
        W[e][0] += F[0];
        W[e][1] += F[1];
        W[e][2] += F[2];
        W[e][3] += a[1] * F[2] - a[2] * F[1];
        W[e][4] += a[2] * F[0] - a[0] * F[2];
        W[e][5] += a[0] * F[1] - a[1] * F[0];
    }
    for (e = 0; e < KC_NE; e++)
        for (i = 0; i < 6; i++) out[6 * e + i] = W[e][i];
    for (r = 0; r < KC_NR; r++) {
        int b = KC_M_ROD_END2[r], er = KC_M_ROD_ENTITY[r];
        double dot = 0.0, ua = x[6 * KC_NE + r];
        const double *ax = KC_M_ROD_AXIS + 3 * r;
        double L = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
        for (i = 0; i < 3; i++) {
            double acc = 0.0;
            for (j = 0; j < 3; j++) acc += P->R[er][i][j] * ax[j];
            dot += KC_M_ROD_SIGN[r] * Fall[b][i] * (-acc / L);
        }
        out[6 * KC_NE + r] = dot - (kc_curve(ua, r, KC_M_NRK, KC_M_RKNOTS, KC_M_RORIGINS, KC_M_RCOEFFS, KC_M_RDEGREE)
                                    + KC_M_PRELOAD * KC_M_ROD_PRELOAD[r]);
    }
}

static void kc_residual(kc_solver *S, const double *x, double *out) {
    kc_all_poses(x, S->act[6 * KC_NL + KC_NA], &S->P);
    kc_residual_at(x, &S->P, S->act, out, NULL);
}

static void kc_cross(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* The spring rods reading the change dF of bushing k's force (kernel._add_rod_readings): each
 * rod r whose second end is k reads sign_r dF . rodv[r] (rodv: minus its unit axis, turned). */
static void kc_rod_readings(double *J, int c, int k, const double dF[3], double rodv[][3]) {
    int r;
    for (r = 0; r < KC_NR; r++)
        if (KC_M_ROD_END2[r] == k)
            J[(long)(6 * KC_NE + r) * KC_NX + c] += KC_M_ROD_SIGN[r] * (dF[0] * rodv[r][0] + dF[1] * rodv[r][1]
                                                                         + dF[2] * rodv[r][2]);
}

/* f and the Jacobian (row-major) at x (kernel.jacobian_kernel): the bodies' columns in closed
 * form (kernel._body_columns: per bushing its chain once, then differentiated for each coordinate
 * of each side's entity, and for the spring rod whose axial deformation scales a side's arm). */
static void kc_jacobian(kc_solver *S, double *x, double *J, int whole) {
    static const double deg = KC_DEG;
    double Fall[KC_NBU > 0 ? KC_NBU : 1][3], Wax[KC_NE > 0 ? KC_NE : 1][3][3], rodv[KC_NR > 0 ? KC_NR : 1][3];
    double rack_mm = S->act[6 * KC_NL + KC_NA];
    const kc_poses *P = &S->P;
    int e, c, i, j, k, m, l, r, s_;
    kc_all_poses(x, rack_mm, &S->P);  /* f at x, the poses in S->P and every bushing's state in S->bs */
    kc_residual_at(x, &S->P, S->act, S->f, S->bs);
    if (whole)  /* every entry (for the dense factorisation) */
        memset(J, 0, sizeof(double) * KC_NX * KC_NX);
    else  /* the pattern's only (the sparse factorisation reads nothing else) */
        for (k = 0; k < KC_NX; k++) {
            int p = KC_S_ORDER[k], a;
            const int *rows = KC_S_ROWS + KC_S_START[k];
            J[(long)p * KC_NX + p] = 0.0;
            for (a = 0; a < KC_S_START[k + 1] - KC_S_START[k]; a++) {
                J[(long)p * KC_NX + rows[a]] = 0.0;
                J[(long)rows[a] * KC_NX + p] = 0.0;
            }
        }
    for (r = 0; r < KC_NR; r++) {  /* each rod's reading direction: minus its unit axis, turned with it */
        int er = KC_M_ROD_ENTITY[r];
        const double *ax = KC_M_ROD_AXIS + 3 * r;
        double L = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
        for (i = 0; i < 3; i++)
            rodv[r][i] = -(P->R[er][i][0] * ax[0] + P->R[er][i][1] * ax[1] + P->R[er][i][2] * ax[2]) / L;
    }
    for (e = 0; e < KC_NE; e++) {
        /* the global axes of the angles: R = Rx(a) Rz(c) Ry(b), so dR/da = [e_x]x R,
           dR/db = [R e_y]x R, dR/dc = [Rx(a) e_z]x R */
        Wax[e][0][0] = 1.0; Wax[e][0][1] = 0.0; Wax[e][0][2] = 0.0;
        for (i = 0; i < 3; i++) Wax[e][1][i] = P->R[e][i][1];
        Wax[e][2][0] = 0.0; Wax[e][2][1] = -P->sa[e]; Wax[e][2][2] = P->ca[e];  /* kc_all_poses' at x */
    }
    for (k = 0; k < KC_NBU; k++) {
        const kc_bstate *b = &S->bs[k];  /* the bushing's state, as the residual left it */
        const double (*arms)[3] = b->arms, *d = b->d, (*E)[3] = b->E, (*EB)[3] = b->EB, (*Rr)[3] = b->Rr;
        const double *q = b->q;
        double gq[6], slope[6], Fg[3], Mg[3], Qa[6][3], Qb[3][3], K[3][3];
        int eA = KC_M_SIDE_ENTITY[2 * k], eB = KC_M_SIDE_ENTITY[2 * k + 1];
        for (i = 0; i < 3; i++) Fall[k][i] = 0.0;
        int has_ua = KC_M_SIDE_UA[2 * k] < KC_NR || KC_M_SIDE_UA[2 * k + 1] < KC_NR, read = 0;
        for (r = 0; r < KC_NR; r++) read |= KC_M_ROD_END2[r] == k;
        if (((eA >= KC_NE && eB >= KC_NE) || eA == eB) && !has_ua) continue;  /* nothing moves it, or it moves rigidly */
        for (i = 0; i < 6; i++)
            gq[i] = kc_curve_slope(q[i], 6 * k + i, KC_M_NK, KC_M_KNOTS, KC_M_ORIGINS, KC_M_COEFFS, KC_M_DEGREE, &slope[i]);
        for (i = 0; i < 3; i++) {
            Fg[i] = E[i][0] * gq[0] + E[i][1] * gq[1] + E[i][2] * gq[2];
            Mg[i] = E[i][0] * gq[3] + E[i][1] * gq[4] + E[i][2] * gq[5];
            Fall[k][i] = Fg[i];
            for (j = 0; j <= i; j++)
                K[i][j] = K[j][i] = E[i][0] * slope[0] * E[j][0] + E[i][1] * slope[1] * E[j][1]
                                    + E[i][2] * slope[2] * E[j][2];
        }
        {   /* the deflection angles' rates per global rotation of side A (side B: the opposite):
               dR_rel[m][n] = w . (E_m x EB_n) (E_m, EB_n the frames' columns) */
            double C00[3], C01[3], C02[3], C11[3], C21[3], Em[3][3], EBn[3][3];
            double r5 = -deg / sqrt(1.0 - Rr[0][1] * Rr[0][1]);
            double r3 = deg / (Rr[1][1] * Rr[1][1] + Rr[2][1] * Rr[2][1]);
            double r4 = deg / (Rr[0][0] * Rr[0][0] + Rr[0][2] * Rr[0][2]);
            for (m = 0; m < 3; m++)
                for (i = 0; i < 3; i++) { Em[m][i] = E[i][m]; EBn[m][i] = EB[i][m]; }
            kc_cross(Em[0], EBn[0], C00); kc_cross(Em[0], EBn[1], C01); kc_cross(Em[0], EBn[2], C02);
            kc_cross(Em[1], EBn[1], C11); kc_cross(Em[2], EBn[1], C21);
            for (i = 0; i < 3; i++) {
                Qa[5][i] = r5 * C01[i];
                Qa[3][i] = r3 * (C21[i] * Rr[1][1] - Rr[2][1] * C11[i]);
                Qa[4][i] = r4 * (C02[i] * Rr[0][0] - Rr[0][2] * C00[i]);
            }
            /* the local translations' rates: side A E_i x (d + a_A), side B a_B x E_i */
            {
                double la[3] = {d[0] + arms[0][0], d[1] + arms[0][1], d[2] + arms[0][2]};
                for (i = 0; i < 3; i++) {
                    kc_cross(Em[i], la, Qa[i]);
                    kc_cross(arms[1], Em[i], Qb[i]);
                }
            }
        }
        for (s_ = 0; s_ < 2; s_++) {
            int es = KC_M_SIDE_ENTITY[2 * k + s_], iu = KC_M_SIDE_UA[2 * k + s_];
            double sigma = s_ == 1 ? 1.0 : -1.0;
            /* the side's entity's six columns (unless it is fixed, or both sides' entity), then the
               column of the spring rod whose axial deformation scales the side's arm */
            for (j = (es < KC_NE && eA != eB) ? 0 : 6; j < (iu < KC_NR ? 7 : 6); j++) {
                double dd[3], darms[2][3] = {{0, 0, 0}, {0, 0, 0}}, dq[6], dgl[6];
                double dFg[3], dMg[3];
                const double *wj = NULL;
                int rotA = 0, trans = 0;
                c = j < 6 ? 6 * es + j : 6 * KC_NE + iu;
                if (j == 6) {  /* the rod's axial deformation ua: the arm scale (1 - ua / L) R rel */
                    double il = KC_M_SIDE_INV_LEN[2 * k + s_];
                    for (i = 0; i < 3; i++) {
                        double raw = 0.0;
                        for (m = 0; m < 3; m++) raw += P->R[es][i][m] * KC_M_REL[(2 * k + s_) * 3 + m];
                        darms[s_][i] = -il * raw;
                        dd[i] = sigma * darms[s_][i];
                    }
                    for (i = 0; i < 3; i++) {
                        dq[i] = E[0][i] * dd[0] + E[1][i] * dd[1] + E[2][i] * dd[2];
                        dq[3 + i] = 0.0;
                    }
                } else if (j < 3) {  /* translation along axis j: d moves by sigma u_j, nothing turns:
                                        dF = sigma K e_j, K = E diag(g') E^T, no moment */
                    for (i = 0; i < 3; i++) dd[i] = i == j ? sigma : 0.0;
                    trans = 1;
                } else {  /* rotation about angle j - 3, i.e. about the entity's axis w_j (dR = [w_j]x R):
                             the side's arm and (side A) frame turn */
                    const double *w = Wax[es][j - 3];
                    double sg = s_ == 0 ? 1.0 : -1.0;
                    kc_cross(w, arms[s_], darms[s_]);
                    for (i = 0; i < 3; i++) dd[i] = sigma * darms[s_][i];
                    for (i = 0; i < 3; i++) {
                        const double *V = s_ == 0 ? Qa[i] : Qb[i];
                        dq[i] = w[0] * V[0] + w[1] * V[1] + w[2] * V[2];
                        dq[3 + i] = sg * (w[0] * Qa[3 + i][0] + w[1] * Qa[3 + i][1] + w[2] * Qa[3 + i][2]);
                    }
                    rotA = s_ == 0;
                    wj = w;
                }
                if (trans)
                    for (i = 0; i < 3; i++) {
                        dFg[i] = sigma * K[i][j];
                        dMg[i] = 0.0;
                    }
                else {
                    for (i = 0; i < 6; i++) dgl[i] = slope[i] * dq[i];
                    for (i = 0; i < 3; i++) {
                        dFg[i] = E[i][0] * dgl[0] + E[i][1] * dgl[1] + E[i][2] * dgl[2];
                        dMg[i] = E[i][0] * dgl[3] + E[i][1] * dgl[4] + E[i][2] * dgl[5];
                    }
                }
                if (rotA) {  /* side A's frame turns: dE g = w x (E g) */
                    double t[3];
                    kc_cross(wj, Fg, t);
                    dFg[0] += t[0]; dFg[1] += t[1]; dFg[2] += t[2];
                    kc_cross(wj, Mg, t);
                    dMg[0] += t[0]; dMg[1] += t[1]; dMg[2] += t[2];
                }
                if (eA < KC_NE) {  /* d[M + (d + a_A) x F] = dM + (dd + da_A) x F + (d + a_A) x dF */
                    long rA = 6 * eA;
                    double lx = d[0] + arms[0][0], ly = d[1] + arms[0][1], lz = d[2] + arms[0][2];
                    double dlx = dd[0] + darms[0][0], dly = dd[1] + darms[0][1], dlz = dd[2] + darms[0][2];
                    J[(rA + 0) * KC_NX + c] += dFg[0];
                    J[(rA + 1) * KC_NX + c] += dFg[1];
                    J[(rA + 2) * KC_NX + c] += dFg[2];
                    J[(rA + 3) * KC_NX + c] += dMg[0] + dly * Fg[2] - dlz * Fg[1] + ly * dFg[2] - lz * dFg[1];
                    J[(rA + 4) * KC_NX + c] += dMg[1] + dlz * Fg[0] - dlx * Fg[2] + lz * dFg[0] - lx * dFg[2];
                    J[(rA + 5) * KC_NX + c] += dMg[2] + dlx * Fg[1] - dly * Fg[0] + lx * dFg[1] - ly * dFg[0];
                }
                if (eB < KC_NE) {
                    long rB = 6 * eB;
                    double bx = arms[1][0], by = arms[1][1], bz = arms[1][2];
                    double dbx = darms[1][0], dby = darms[1][1], dbz = darms[1][2];
                    J[(rB + 0) * KC_NX + c] -= dFg[0];
                    J[(rB + 1) * KC_NX + c] -= dFg[1];
                    J[(rB + 2) * KC_NX + c] -= dFg[2];
                    J[(rB + 3) * KC_NX + c] -= dMg[0] + dby * Fg[2] - dbz * Fg[1] + by * dFg[2] - bz * dFg[1];
                    J[(rB + 4) * KC_NX + c] -= dMg[1] + dbz * Fg[0] - dbx * Fg[2] + bz * dFg[0] - bx * dFg[2];
                    J[(rB + 5) * KC_NX + c] -= dMg[2] + dbx * Fg[1] - dby * Fg[0] + bx * dFg[1] - by * dFg[0];
                }
                if (read) kc_rod_readings(J, c, k, dFg, rodv);
            }
        }
    }
    for (r = 0; r < KC_NR; r++) {  /* a spring rod's axis turns with the rod: its reading of the bushing force */
        int er = KC_M_ROD_ENTITY[r], b = KC_M_ROD_END2[r];
        if (er >= KC_NE) continue;
        for (j = 0; j < 3; j++) {  /* the reading direction turns: d rodv = w_j x rodv */
            double t[3];
            kc_cross(Wax[er][j], rodv[r], t);
            J[(long)(6 * KC_NE + r) * KC_NX + 6 * er + 3 + j] +=
                KC_M_ROD_SIGN[r] * (Fall[b][0] * t[0] + Fall[b][1] * t[1] + Fall[b][2] * t[2]);
        }
    }
    for (l = 0; l < KC_NL; l++) {  /* loads: the application point turns with the entity */
        const double *F = S->act + 3 * l;
        e = KC_M_LOAD_ENTITY[l];
        if (e >= KC_NE) continue;
        for (j = 0; j < 3; j++) {
            double a[3];
            c = 6 * e + 3 + j;
            double arm[3];
            for (i = 0; i < 3; i++)
                arm[i] = P->R[e][i][0] * KC_M_LOAD_REL[3 * l] + P->R[e][i][1] * KC_M_LOAD_REL[3 * l + 1]
                         + P->R[e][i][2] * KC_M_LOAD_REL[3 * l + 2];
            kc_cross(Wax[e][j], arm, a);
            J[(long)(6 * e + 3) * KC_NX + c] += a[1] * F[2] - a[2] * F[1];
            J[(long)(6 * e + 4) * KC_NX + c] += a[2] * F[0] - a[0] * F[2];
            J[(long)(6 * e + 5) * KC_NX + c] += a[0] * F[1] - a[1] * F[0];
        }
    }
    for (l = 0; l < KC_NA; l++) {  /* wheel pads: the contact point moves with the entity and turns with it */
        double a[3], disp = 0.0, fm, F[3];
        const double *dir = KC_M_ACT_DIR + 3 * l, *rel = KC_M_ACT_REL + 3 * l;
        e = KC_M_ACT_ENTITY[l];
        if (e >= KC_NE) continue;
        for (i = 0; i < 3; i++) {
            a[i] = 0.0;
            for (j = 0; j < 3; j++) a[i] += P->R[e][i][j] * rel[j];
            disp += (P->trans[e][i] + a[i] - rel[i]) * dir[i];
        }
        fm = KC_M_ACT_RATE[l] * (S->act[6 * KC_NL + l] - disp);
        for (i = 0; i < 3; i++) F[i] = fm * dir[i];
        for (j = 0; j < 6; j++) {
            double da[3], ddisp = 0.0, dfm, d0, d1, d2;
            c = 6 * e + j;
            if (j < 3) {
                da[0] = da[1] = da[2] = 0.0;
                ddisp = dir[j];
            } else {  /* the arm turns: da = w_j x a */
                kc_cross(Wax[e][j - 3], a, da);
                ddisp = da[0] * dir[0] + da[1] * dir[1] + da[2] * dir[2];
            }
            dfm = -KC_M_ACT_RATE[l] * ddisp;
            d0 = dfm * dir[0]; d1 = dfm * dir[1]; d2 = dfm * dir[2];
            J[(long)(6 * e + 0) * KC_NX + c] += d0;
            J[(long)(6 * e + 1) * KC_NX + c] += d1;
            J[(long)(6 * e + 2) * KC_NX + c] += d2;
            J[(long)(6 * e + 3) * KC_NX + c] += da[1] * F[2] - da[2] * F[1] + a[1] * d2 - a[2] * d1;
            J[(long)(6 * e + 4) * KC_NX + c] += da[2] * F[0] - da[0] * F[2] + a[2] * d0 - a[0] * d2;
            J[(long)(6 * e + 5) * KC_NX + c] += da[0] * F[1] - da[1] * F[0] + a[0] * d1 - a[1] * d0;
        }
    }
    for (r = 0; r < KC_NR; r++) {  /* a rod's own balance: - its axial curve */
        double dv;
        kc_curve_slope(x[6 * KC_NE + r], r, KC_M_NRK, KC_M_RKNOTS, KC_M_RORIGINS, KC_M_RCOEFFS, KC_M_RDEGREE, &dv);
        J[(long)(6 * KC_NE + r) * KC_NX + 6 * KC_NE + r] -= dv;
    }
    (void)rack_mm;
}

/* LU factorisation with partial pivoting, in place (row-major). Returns 0 when singular. */
static int kc_lu(double *A, int *piv) {
    int n = KC_NX, i, j, k;
    for (k = 0; k < n; k++) {
        int p = k;
        double big = fabs(A[(long)k * n + k]);
        for (i = k + 1; i < n; i++)
            if (fabs(A[(long)i * n + k]) > big) { big = fabs(A[(long)i * n + k]); p = i; }
        if (!(big > 0.0)) return 0;
        piv[k] = p;
        if (p != k)
            for (j = 0; j < n; j++) { double t = A[(long)k * n + j]; A[(long)k * n + j] = A[(long)p * n + j]; A[(long)p * n + j] = t; }
        {
            double inv = 1.0 / A[(long)k * n + k];
            const double *rk = A + (long)k * n;
            for (i = k + 1; i < n; i++) {
                double *ri = A + (long)i * n, m = ri[k] * inv;
                if (m == 0.0) continue;
                ri[k] = m;
                for (j = k + 1; j < n; j++) ri[j] -= m * rk[j];
            }
        }
    }
    return 1;
}

static void kc_lu_solve(const double *A, const int *piv, double *b) {
    int n = KC_NX, i, j;
    for (i = 0; i < n; i++) {
        if (piv[i] != i) { double t = b[i]; b[i] = b[piv[i]]; b[piv[i]] = t; }
    }
    for (i = 1; i < n; i++) {
        const double *ri = A + (long)i * n;
        double acc = b[i];
        for (j = 0; j < i; j++) acc -= ri[j] * b[j];
        b[i] = acc;
    }
    for (i = n - 1; i >= 0; i--) {
        const double *ri = A + (long)i * n;
        double acc = b[i];
        for (j = i + 1; j < n; j++) acc -= ri[j] * b[j];
        b[i] = acc / ri[i];
    }
}

/* (finite, converged, merit): the balances against the tolerances (kernel.stats_kernel). */
static double kc_merit(const double *f, int *finite, int *converged) {
    double s2 = 0.0, fN = 0.0, fM = 0.0;
    int i;
    *finite = 1;
    for (i = 0; i < KC_NX; i++) {
        double v = f[i], a = fabs(v);
        if (!isfinite(v)) *finite = 0;
        if (KC_M_MOMENT_ROW[i]) { if (a > fM) fM = a; s2 += (v / KC_TOL_NMM) * (v / KC_TOL_NMM); }
        else { if (a > fN) fN = a; s2 += (v / KC_TOL_N) * (v / KC_TOL_N); }
    }
    *converged = *finite && fN <= KC_TOL_N && fM <= KC_TOL_NMM;
    return *finite ? sqrt(s2) : INFINITY;
}

/* LU factorisation without pivoting in the order KC_S_ORDER, over the pattern KC_S_ROWS (the
 * Jacobian's block pattern with its fill, equations.sparse_lu_pattern), of the dense row-major
 * Jacobian A, in the compressed storage V (equations.compact_lu_layout: per pivot k at
 * k + 2 KC_S_START[k] its diagonal entry, its row's entries at the columns of its pattern (U),
 * its column's at those rows (L); KC_S_UPD the entries each update reaches): A's pattern gathered,
 * then the dense elimination's operations in its order. Returns 0 when a pivot is not finite or
 * below 1e-12 of its diagonal entry in the Jacobian, rowsize (then kc_lu, with partial pivoting,
 * factorises instead). */
static int kc_sparse_lu(const double *A, double *V, const double *rowsize) {
    int k, a, b, i;
    for (i = 0; i < KC_S_NV; i++) V[i] = A[KC_S_GATHER[i]];
    for (k = 0; k < KC_NX; k++) {
        int n = KC_S_START[k + 1] - KC_S_START[k], v0 = k + 2 * KC_S_START[k];
        const double *U = V + v0 + 1;
        double *Lc = V + v0 + 1 + n, piv = V[v0], inv;
        const int *upd = KC_S_UPD + KC_S_USTART[k];
        if (!isfinite(piv) || !(fabs(piv) > 1e-12 * rowsize[KC_S_ORDER[k]])) return 0;
        inv = 1.0 / piv;
        for (a = 0; a < n; a++) {
            const int *t = upd + a * n;
            double l = Lc[a] * inv;
            Lc[a] = l;
            if (l == 0.0) continue;
            for (b = 0; b < n; b++) V[t[b]] -= l * U[b];
        }
    }
    return 1;
}

static void kc_sparse_solve(const double *V, double *x) {
    int k, a;
    for (k = 0; k < KC_NX; k++) {  /* L y = b, unit diagonal */
        int p = KC_S_ORDER[k];
        const int *rows = KC_S_ROWS + KC_S_START[k];
        int n = KC_S_START[k + 1] - KC_S_START[k];
        const double *Lc = V + k + 2 * KC_S_START[k] + 1 + n;
        double v = x[p];
        if (v != 0.0)
            for (a = 0; a < n; a++) x[rows[a]] -= Lc[a] * v;
    }
    for (k = KC_NX - 1; k >= 0; k--) {  /* U x = y */
        int p = KC_S_ORDER[k];
        const int *rows = KC_S_ROWS + KC_S_START[k];
        int n = KC_S_START[k + 1] - KC_S_START[k];
        const double *D = V + k + 2 * KC_S_START[k];
        double acc = x[p];
        for (a = 0; a < n; a++) acc -= D[1 + a] * x[rows[a]];
        x[p] = acc / D[0];
    }
}

static int kc_tangent(kc_solver *S, double *x) {
    int k;
    kc_jacobian(S, x, S->lu, 0);
    for (k = 0; k < KC_NX; k++) S->rowsize[k] = fabs(S->lu[(long)k * KC_NX + k]);  /* for the pivots' test */
    S->sparse = kc_sparse_lu(S->lu, S->cv, S->rowsize);
    if (!S->sparse) {  /* a pivot the order cannot take: the whole Jacobian again, dense LU with partial pivoting */
        kc_jacobian(S, x, S->lu, 1);
        S->have_lu = kc_lu(S->lu, S->piv);
    } else
        S->have_lu = 1;
    return S->have_lu;
}

static void kc_step_solve(const kc_solver *S, double *b) {
    if (S->sparse) kc_sparse_solve(S->cv, b);
    else kc_lu_solve(S->lu, S->piv, b);
}

/* Newton's method for the action S->act from S->x (kernel.newton_kernel without its watchdog),
 * at most max_it iterations: 1 converged (S->x the solution), 0 not. */
static int kc_newton(kc_solver *S, int max_it) {
    int finite, conv, fresh, i, it = 0;
    double merit0;
    if (!S->have_lu) {
        if (!kc_tangent(S, S->x)) return 0;
        fresh = 1;
    } else {
        kc_residual(S, S->x, S->f);
        fresh = 0;
    }
    merit0 = kc_merit(S->f, &finite, &conv);
    for (;;) {
        double alpha = 1.0, rot = 0.0, merit1;
        int finite1, conv1;
        if (!finite) return 0;
        if (conv) { S->iterations += it; return 1; }
        if (it >= max_it) { S->iterations += it; return 0; }
        for (i = 0; i < KC_NX; i++) S->dx[i] = -S->f[i];
        kc_step_solve(S, S->dx);
        for (i = 0; i < KC_NX; i++) {
            if (!isfinite(S->dx[i])) return 0;
            if (KC_M_MOMENT_ROW[i] && fabs(S->dx[i]) > rot) rot = fabs(S->dx[i]);
        }
        if (rot > KC_MAX_ROT) alpha = KC_MAX_ROT / rot;
        for (i = 0; i < KC_NX; i++) S->x1[i] = S->x[i] + alpha * S->dx[i];
        kc_residual(S, S->x1, S->f1);
        merit1 = kc_merit(S->f1, &finite1, &conv1);
        if (!fresh && !conv1 && !(merit1 < KC_CHORD * merit0)
            && !(merit1 < 0.5 * merit0 && merit1 * (merit1 / merit0) * (merit1 / merit0) < 0.5)) {
            /* the old tangent no longer serves: it contracts too slowly to be cheaper than a fresh one
               (two more chord steps at this rate would not converge); the next steps start with a
               fresh one, and then try the chord again */
            S->fresh_steps = KC_FRESH_STEPS;
            if (!kc_tangent(S, S->x)) return 0;
            fresh = 1;
            continue;
        }
        while (!(merit1 < merit0)) {
            alpha *= 0.5;
            if (alpha < 1.0 / 64) { S->iterations += it + 1; return 0; }
            for (i = 0; i < KC_NX; i++) S->x1[i] = S->x[i] + alpha * S->dx[i];
            kc_residual(S, S->x1, S->f1);
            merit1 = kc_merit(S->f1, &finite1, &conv1);
        }
        it++;
        {
            double contraction = merit0 > 0 ? merit1 / merit0 : 0.0;
            memcpy(S->x, S->x1, sizeof(S->x));
            memcpy(S->f, S->f1, sizeof(S->f));
            merit0 = merit1;
            finite = finite1;
            conv = conv1;
            if (conv) { S->iterations += it; return 1; }
            if (fresh) {
                if (contraction < 0.1) fresh = 0;  /* converging fast: keep the tangent */
                else {
                    if (!kc_tangent(S, S->x)) return 0;
                    merit0 = kc_merit(S->f, &finite, &conv);
                }
            }
        }
    }
}

/* The action (virtual_kc.model.equations.Action, flattened) of the inputs u: each component its
 * base value plus its gain times its input (KC_M_ACTION_*, written by equations.py). */
static void kc_action_of(const double *u, double *act) {
    int c;
    for (c = 0; c < KC_NACTION; c++) {
        int k = KC_M_ACTION_INPUT[c];
        act[c] = KC_M_ACTION_BASE[c] + (k >= 0 ? KC_M_ACTION_GAIN[c] * u[k] : 0.0);
    }
}

/* The outputs (kc_fmu.c's layout per wheel: centre, quaternion, dX dY dZ, dCamber dSWA dToe,
 * dTrack dWheelbase) of the solved state (virtual_kc.solver.result: wheel_states, kc_channels). */
static void kc_outputs_of(kc_solver *S, double *y) {
    int k, i, j, m;
    kc_all_poses(S->x, S->act[6 * KC_NL + KC_NA], &S->P);
    for (k = 0; k < KC_N_WHEELS; k++) {
        int e = KC_M_WHEEL_ENTITY[k];
        double s = KC_M_WHEEL_SIDE[k], A[3][3], c[3], d[3], q[4], n, camber, swa, toe;
        const double *W0 = KC_M_WHEEL_FRAME + 9 * k;
        double *o = y + k * KC_OUTPUTS_PER_WHEEL;
        for (i = 0; i < 3; i++) {
            double acc = 0.0;
            for (j = 0; j < 3; j++) acc += S->P.R[e][i][j] * KC_M_WHEEL_CENTRE_REL[3 * k + j];
            c[i] = KC_M_REF[3 * e + i] + S->P.trans[e][i] + acc;
            d[i] = c[i] - KC_M_WHEEL_CENTRE[3 * k + i];
            for (j = 0; j < 3; j++) {
                acc = 0.0;
                for (m = 0; m < 3; m++) acc += S->P.R[e][i][m] * W0[3 * m + j];
                A[i][j] = acc;
            }
        }
        {   /* the quaternion (x, y, z, w) of A (model.quaternions.quat_from_matrix), w >= 0 */
            double a = A[0][0], b = A[0][1], cc = A[0][2], dd = A[1][0], ee = A[1][1], ff = A[1][2];
            double g = A[2][0], h = A[2][1], ii = A[2][2], tr = a + ee + ii;
            if (a >= ee && a >= ii && a >= tr) { q[0] = 1.0 - tr + 2.0 * a; q[1] = dd + b; q[2] = g + cc; q[3] = h - ff; }
            else if (ee >= ii && ee >= tr) { q[0] = dd + b; q[1] = 1.0 - tr + 2.0 * ee; q[2] = h + ff; q[3] = cc - g; }
            else if (ii >= tr) { q[0] = g + cc; q[1] = h + ff; q[2] = 1.0 - tr + 2.0 * ii; q[3] = dd - b; }
            else { q[0] = h - ff; q[1] = cc - g; q[2] = dd - b; q[3] = 1.0 + tr; }
            n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            if (q[3] < 0) n = -n;
            for (i = 0; i < 4; i++) q[i] /= n;
        }
        if (KC_M_WHEEL_SPIN[k]) {  /* the declared spin axis: ISO camber and toe (model.wheel_axes) */
            double phi = atan2(A[2][1], hypot(A[0][1], A[1][1])), psi = atan2(-A[0][1], A[1][1]);
            double theta = atan2(-A[2][0], A[2][2]);
            camber = -s * phi * KC_DEG - KC_M_WHEEL_STATIC[2 * k];
            swa = -theta * KC_DEG;
            toe = -s * psi * KC_DEG - KC_M_WHEEL_STATIC[2 * k + 1];
        } else {  /* the carrier's X1Z2Y3 angles (paper Eq. 27) */
            const double (*R)[3] = (const double (*)[3])S->P.R[e];
            double rx = atan(R[2][1] / R[1][1]), ry = atan(R[0][2] / R[0][0]), rz = asin(-R[0][1]);
            camber = -s * rx * KC_DEG;
            swa = -ry * KC_DEG;
            toe = -s * rz * KC_DEG;
        }
        o[0] = c[0]; o[1] = c[1]; o[2] = c[2];
        o[3] = q[0]; o[4] = q[1]; o[5] = q[2]; o[6] = q[3];
        o[7] = d[0]; o[8] = d[1]; o[9] = d[2];
        o[10] = camber; o[11] = swa; o[12] = toe;
        o[13] = s * d[1]; o[14] = d[0];
    }
}

static void kc_solver_reset(kc_solver *S) {
    int e, k;
    for (e = 0; e < KC_NE; e++)  /* no anchor yet: libm evaluates each angle's first sine and cosine */
        for (k = 0; k < 3; k++) S->P.an[e][k].x = NAN;
    memcpy(S->x, KC_M_X0, sizeof(S->x));
    memcpy(S->u, KC_INPUT_START, sizeof(S->u));
    S->have_lu = 0;
    S->have_prev = 0;
    S->fresh_steps = 0;
    S->status = 1;
    S->iterations = 0;
}

/* The predictor: weights (of x_last, then the history S->xh) of the extrapolation of the last solved
 * states to the inputs u, along the inputs' path (each input over its scale, KC_M_INPUT_SCALE): the
 * polynomial by the path's length through the last solved states (up to KC_HIST + 1) whose steps go
 * the same way as the new one (each step within 0.9 of the next's direction and within a factor two
 * of its length, the new one at most twice the last: the inputs of a smooth trajectory; through
 * five, the quartic: 5, -10, 10, -5, 1 at a constant step), when at least three do; else a line
 * through the last two by the new step's projection on the last; (1), x_last itself, when neither
 * is a step forward of at most twice the last. Returns how many weights (the others are not set). */
static int kc_predictor(const kc_solver *S, const double *u, double w[KC_HIST + 1]) {
    double d[KC_HIST + 1], c[KC_HIST], t[KC_HIST + 1], tn, beta;
    const double *ua[KC_HIST + 2];
    int i, k, m, n;
    w[0] = 1.0;
    if (S->have_prev < 1) return 1;
    ua[0] = u;
    ua[1] = S->u;
    for (k = 0; k < S->have_prev; k++) ua[k + 2] = S->uh[k];
    for (k = 0; k <= S->have_prev; k++) {  /* step k: ua[k + 1] -> ua[k]; d its length squared, c the next's product */
        d[k] = 0.0;
        if (k < S->have_prev) c[k] = 0.0;
        for (i = 0; i < KC_N_INPUTS; i++) {
            double sc = KC_M_INPUT_SCALE[i], a = (ua[k][i] - ua[k + 1][i]) / sc;
            d[k] += a * a;
            if (k < S->have_prev) c[k] += a * (ua[k + 1][i] - ua[k + 2][i]) / sc;
        }
    }
    if (!(d[1] > 0.0) || !(d[0] > 0.0)) return 1;
    for (n = 0; n < S->have_prev; n++)  /* steps 0 .. n go the same way */
        if (!(d[n + 1] > 0.0 && c[n] > 0.9 * sqrt(d[n] * d[n + 1]) && d[n] <= 4.0 * d[n + 1]
              && (n == 0 || d[n + 1] <= 4.0 * d[n])))
            break;
    if (n >= 2) {  /* the polynomial through the last n + 1 states (the latest's t the largest) */
        t[n] = 0.0;
        for (k = n - 1; k >= 0; k--) t[k] = t[k + 1] + sqrt(d[k + 1]);
        tn = t[0] + sqrt(d[0]);
        for (k = 0; k <= n; k++) {
            w[k] = 1.0;
            for (m = 0; m <= n; m++)
                if (m != k) w[k] *= (tn - t[m]) / (t[k] - t[m]);
        }
        return n + 1;
    }
    beta = c[0] / d[1];
    if (beta > 0.0 && beta <= 2.0) {
        w[0] = 1.0 + beta;
        w[1] = -beta;
        return 2;
    }
    return 1;
}

/* The continuation from S->x (solved at S->u) to the inputs u: the whole change first, then split,
 * stage by stage, down to min_stage. Returns 1 when solved (S->x, S->u the new state), 0 when not
 * (S->x, S->u the last stage solved). */
static int kc_continue(kc_solver *S, const double *u, double min_stage) {
    double done = 0.0, stage = 1.0, ua[KC_N_INPUTS], u0[KC_N_INPUTS];
    int i;
    memcpy(u0, S->u, sizeof(u0));
    memcpy(S->xg, S->x, sizeof(S->xg));
    while (done < 1.0) {
        double lam = done + stage > 1.0 ? 1.0 : done + stage;
        for (i = 0; i < KC_N_INPUTS; i++) ua[i] = lam == 1.0 ? u[i] : (1.0 - lam) * u0[i] + lam * u[i];
        kc_action_of(ua, S->act);
        if (kc_newton(S, KC_MAX_IT)) {
            done = lam;
            memcpy(S->xg, S->x, sizeof(S->xg));
            memcpy(S->u, ua, sizeof(S->u));
        } else {
            memcpy(S->x, S->xg, sizeof(S->x));
            S->have_lu = 0;
            stage *= 0.5;
            if (stage < min_stage) return 0;
        }
    }
    return 1;
}

/* Solve for the inputs u: from the last solved states extrapolated to u (kc_predictor), by the
 * continuation from the last solved state; when that fails, from the start state (the inputs'
 * start values, as the library's solve starts from rest) on the first failed step of a run and
 * every KC_RESTART_EVERY-th after. Returns 1 when solved, 0 when not (S->x, S->u then the last
 * stage solved). */
static int kc_solve_inputs(kc_solver *S, const double *u);

/* kc_solve_inputs, its outcome kept in S->status (1 solved, -1 not): what the next solve reads. */
static int kc_solve(kc_solver *S, const double *u) {
    int ok = kc_solve_inputs(S, u);
    S->status = ok ? 1 : -1;
    return ok;
}

static int kc_solve_inputs(kc_solver *S, const double *u) {
    double w[KC_HIST + 1], u_start[KC_N_INPUTS];
    int i, k, nw, same = 1, failing = S->status == -1;
    S->iterations = 0;
    for (i = 0; i < KC_N_INPUTS; i++) if (u[i] != S->u[i]) same = 0;
    if (same && S->status == 1) return 1;
    nw = kc_predictor(S, u, w);
    if (S->fresh_steps > 0) {
        S->fresh_steps--;
        S->have_lu = 0;
    }
    memcpy(u_start, S->u, sizeof(u_start));
    memcpy(S->xs, S->x, sizeof(S->xs));
    if (nw > 1)
        for (i = 0; i < KC_NX; i++) {
            double acc = w[0] * S->xs[i];
            for (k = 1; k < nw; k++) acc += w[k] * S->xh[k - 1][i];
            S->x[i] = acc;
        }
    if (!kc_continue(S, u, failing ? KC_MIN_STAGE_FAILING : KC_MIN_STAGE)) {
        S->have_prev = 0;  /* the history no longer leads here */
        if (failing && ++S->failed_steps % KC_RESTART_EVERY != 0) return 0;
        if (!failing) S->failed_steps = 0;
        memcpy(S->x, KC_M_X0, sizeof(S->x));  /* from rest */
        memcpy(S->u, KC_INPUT_START, sizeof(S->u));
        S->have_lu = 0;
        if (!kc_continue(S, u, KC_MIN_STAGE_REST)) return 0;
        memcpy(S->xs, S->x, sizeof(S->xs));  /* no history: the next step extrapolates from here */
        return 1;
    }
    for (k = KC_HIST - 1; k > 0; k--) {  /* the history shifts by one */
        memcpy(S->xh[k], S->xh[k - 1], sizeof(S->xh[k]));
        memcpy(S->uh[k], S->uh[k - 1], sizeof(S->uh[k]));
    }
    memcpy(S->xh[0], S->xs, sizeof(S->xh[0]));
    memcpy(S->uh[0], u_start, sizeof(S->uh[0]));
    if (S->have_prev < KC_HIST) S->have_prev++;
    return 1;
}

#endif /* KC_EQUATIONS */
