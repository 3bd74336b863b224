/*
 * Optional compiled kernel of the physical model's fast integrator
 * (eorinfer/signal/physical/solver.py).
 *
 * It runs, parameter vector by parameter vector, exactly the arithmetic of the Python-float
 * path of solver.py (_integrate with _Scalar, _advance_scalar, _coefficients, _expstep):
 * the same exponential predictor-corrector on the same grid, the same local-error test and
 * the same recursive halving of a step, decided for each vector on its own.  Expressions are
 * written in the same order as the Python ones, and setup.py builds it without fused
 * multiply-add contraction, so it agrees with the Python path to the last bits of libm's
 * exp/pow.  Only the CPython C API and the buffer protocol are used (no numpy headers).
 *
 * Speed: within one vector every step waits on the previous one (a chain of libm calls), so
 * both kernels run LANES vectors side by side, stage by stage: each vector still does exactly
 * its own scalar arithmetic (bit for bit the one-vector numbers, tested), but the processor
 * overlaps one vector's exp/log/pow latency with the others' work.
 *
 * integrate(nodes, dt, src, out, params)
 *   nodes   float64, C-contiguous, shape (5, n + 1): rows H [s^-1], n_H [cm^-3],
 *           T_gamma [K], Compton prefactor [s^-1], bubble recombination rate [s^-1]
 *   dt      float64, C-contiguous, shape (n,): proper time of each step [s]
 *   src     float64, C-contiguous, shape (3, B, n + 1): ion_x, heat_x, k_cgm per vector
 *   out     writable float64, C-contiguous, shape (3, B, n + 1): Q, x_HII, T_K
 *   params  tuple of floats (q0, x0, t0, delta, y_he, q_max, fixed_deposition,
 *           helium_particles, bubble_neutral, t_hot, substep_tol, max_depth,
 *           ionisations per photon (fixed deposition), f_heat (fixed deposition),
 *           secondary ionisations per unit f_ion, 2 / (3 k_B))
 *           (the flags are 0.0 / 1.0; every constant comes from solver.py)
 *
 * node_rates(spl_x, spl_c, zrows, vrows, consts, out)
 *   The source terms of sources.SourceModel.rates / dfcoll_dt / hmf.HMFTables.dfcoll_dz on a
 *   redshift grid for a batch, with the same expressions in the same order (only the piece
 *   search of the ln sigma spline differs: a bisection started at the previous redshift's
 *   piece, which finds the same piece as numpy.searchsorted).
 *   spl_x   float64 (n,): knots of ln sigma(ln M); spl_c float64 C-contiguous (4, n - 1)
 *   zrows   float64 C-contiguous (10, nz): ln M_min(1 K), d ln M_min/dz, ln D, d ln D/dz,
 *           ln T_floor, 1 + z, H(z), (1 + z)^3, E_X n_H [erg cm^-3], 3 k_B n_H
 *   vrows   float64 C-contiguous (3, B): ln T_min, band C_X xi_X, 0.8188 (1 + y) xi_UV
 *   consts  tuple (weight, delta_c, hmf_model: 0 ST / 1 PS, ST_A, ST_a, ST_p,
 *           sqrt(2 ST_a / pi) ST_A or sqrt(2 / pi), rho_b0, yr / M_sun)
 *   out     writable float64 C-contiguous (4, B, nz): ion_x, heat_x, k_cgm, dF/dt
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "eorinfer_buffer.h"

#include <math.h>
#include <string.h>

enum { N_NODE_ROWS = 5, N_PARAMS = 16, LANES = 4 };

#define LN10 2.302585092994045684  /* ln 10, math.log(10.0) in solver.py */

typedef struct {
    double y_he, q_max, t_hot, tol, delta, nion, fheat, two_thirds_k, sec_fac;
    int fixed_deposition, helium_particles, bubble_neutral, max_depth;
} Conv;

/* hub, n_h, t_gamma, compton, r_bubble, ion, heat, k_cgm */
typedef struct {
    double v[8];
} Node;

typedef struct {
    double c[6];  /* kq, b_q, a_x, b_x, a_t, b_t */
} Coef;

typedef struct {
    double q, x, t;  /* Q, x_HII, T_K */
} State;


/* the n floats of a Python sequence into out; -1 with an exception set on failure */
static int
read_floats(PyObject *obj, Py_ssize_t n, double *out, const char *name)
{
    PyObject *seq = PySequence_Fast(obj, name);
    Py_ssize_t i;

    if (seq == NULL) {
        return -1;
    }
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s must hold %zd floats", name, n);
        Py_DECREF(seq);
        return -1;
    }
    for (i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
    }
    Py_DECREF(seq);
    return 0;
}

static inline double
clip(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* _expstep: exact step of dy/dt = a - b y with frozen a, b */
static inline double
expstep(double y, double a, double b, double h)
{
    double u = b * h, e;
    if (-1e-8 < u && u < 1e-8) {
        return y + (a - b * y) * h;
    }
    e = exp(-u);
    return y * e + a * (1.0 - e) / b;
}

/* expstep, with the last exp(-u) kept in *memo: the lanes of the consistent convention share
 * the bubbles' b (a grid quantity), so their Q steps need one exp, not one per lane (exp is a
 * pure function, so the numbers are those of expstep) */
typedef struct {
    double u, e;
} Memo;

static inline double
expstep_memo(double y, double a, double b, double h, Memo *memo)
{
    double u = b * h;
    if (-1e-8 < u && u < 1e-8) {
        return y + (a - b * y) * h;
    }
    if (u != memo->u) {
        memo->u = u;
        memo->e = exp(-u);
    }
    return y * memo->e + a * (1.0 - memo->e) / b;
}

/* _coefficients with the _Scalar ops, for nl independent vectors ("lanes") side by side:
 * lane l has the node nd[l] and the state (x[l], T[l]).  Every lane runs exactly the scalar
 * expressions, in the same order; the lanes only interleave, stage by stage, so that the
 * processor overlaps the latency of one lane's exp/log/pow with the others' (the chain of
 * libm calls within one vector is serial).  nl = 1 is the one-vector case. */
static inline __attribute__((always_inline)) void
coefficients(const Conv *cv, const Node *nd, const double *x, const double *T, Coef *out,
             int nl)
{
    double xe[LANES], lt4[LANES], alpha[LANES], lnx[LANES], e1[LANES], e2[LANES];
    double g[LANES], fh[LANES];
    int l;

    for (l = 0; l < nl; l++) {
        xe[l] = x[l] + cv->delta;
        /* ln(T / 1e4): alpha, and the hot terms' powers of T, from one log (as solver.py) */
        lt4[l] = log(T[l] * 1e-4);
    }
    if (!cv->fixed_deposition) {
        /* xx^0.4092 and xx^0.2663 through one shared ln xx (as solver.py) */
        for (l = 0; l < nl; l++) {
            lnx[l] = log(clip(xe[l], 1e-4, 1.0));
        }
    }
    for (l = 0; l < nl; l++) {
        alpha[l] = 2.6e-13 * exp(-0.85 * lt4[l]);
    }
    if (cv->fixed_deposition) {
        for (l = 0; l < nl; l++) {
            g[l] = nd[l].v[5] * cv->nion;
            fh[l] = cv->fheat;
        }
    }
    else {
        for (l = 0; l < nl; l++) {
            e1[l] = exp(0.4092 * lnx[l]);
            e2[l] = exp(0.2663 * lnx[l]);
        }
        for (l = 0; l < nl; l++) {
            g[l] = nd[l].v[5] * (1.0 + 0.3908 * pow(1.0 - e1[l], 1.7592) * cv->sec_fac);
            fh[l] = 0.9971 * (1.0 - pow(1.0 - e2[l], 1.3163));
        }
    }
    for (l = 0; l < nl; l++) {
        const double hub = nd[l].v[0], nh = nd[l].v[1], tg = nd[l].v[2], c0 = nd[l].v[3];
        const double rq = nd[l].v[4], heat = nd[l].v[6], kq = nd[l].v[7];
        const double Tl = T[l], xl = x[l], xel = xe[l];
        const double ne = nh * xel;
        const int hot = Tl > cv->t_hot;
        const double sqt = hot ? sqrt(Tl) : 0.0;  /* only the hot terms use it */
        double sq5 = 0.0, beta, a_x, b_x, dxdt, ntf, comp, b_t, a_t;

        if (hot) {
            sq5 = 1.0 + sqrt(Tl * 1e-5);
            beta = 5.85e-11 * sqt / sq5 * exp(-1.578e5 / Tl);
        }
        else {
            beta = 0.0;
        }
        a_x = g[l] + beta * ne;
        b_x = (beta + alpha[l]) * ne;
        dxdt = a_x - b_x * xl;
        ntf = cv->helium_particles ? (1.0 + cv->y_he + xel) : (1.0 + xel);
        comp = c0 * xel / ntf;
        b_t = 2.0 * hub + comp + dxdt / ntf;
        if (hot) {
            const double zeta = 1.27e-21 * sqt / sq5 * exp(-1.58e5 / Tl);
            const double psi = 7.5e-19 / sq5 * exp(-1.18e5 / Tl);
            const double eta = 6.5e-27 * sqt * exp(-0.2 * (lt4[l] + LN10))
                               / (1.0 + exp(0.7 * (lt4[l] - 2.0 * LN10)));
            const double cool = cv->two_thirds_k * xel * ((1.0 - xl) * (zeta + psi) + xl * eta)
                                * nh / ntf;
            b_t = b_t + cool / Tl;
        }
        a_t = comp * tg + heat * fh[l] / ntf;
        out[l].c[0] = kq;
        out[l].c[1] = cv->bubble_neutral ? kq + rq : rq;
        out[l].c[2] = a_x;
        out[l].c[3] = b_x;
        out[l].c[4] = a_t;
        out[l].c[5] = b_t;
    }
}

/* _advance_scalar for nl lanes: one step from node a to b for each lane.  A lane whose step
 * is not resolved is halved recursively on its own (as one lane), so every lane takes
 * exactly the steps of the one-vector integration. */
static void advance_one(const Conv *cv, const Node *na, const Node *nb, Coef *c, State *st,
                        double h, int depth);

static inline __attribute__((always_inline)) void
advance(const Conv *cv, const Node *na, const Node *nb, Coef *c, State *st, double h,
        int depth, int nl)
{
    double xp[LANES] = {0.0}, tp[LANES] = {0.0}, xn[LANES], tn[LANES];
    Coef c1[LANES];
    Memo memo = {0.0, 1.0};  /* exp(-0) */
    int l;

    for (l = 0; l < nl; l++) {
        xp[l] = clip(expstep(st[l].x, c[l].c[2], c[l].c[3], h), 0.0, 1.0);
        tp[l] = expstep(st[l].t, c[l].c[4], c[l].c[5], h);
    }
    coefficients(cv, nb, xp, tp, c1, nl);
    for (l = 0; l < nl; l++) {
        xn[l] = clip(expstep(st[l].x, 0.5 * (c[l].c[2] + c1[l].c[2]),
                             0.5 * (c[l].c[3] + c1[l].c[3]), h), 0.0, 1.0);
        tn[l] = expstep(st[l].t, 0.5 * (c[l].c[4] + c1[l].c[4]),
                        0.5 * (c[l].c[5] + c1[l].c[5]), h);
    }
    for (l = 0; l < nl; l++) {
        if (depth < cv->max_depth
            && fabs((tn[l] - tp[l]) / tn[l]) + fabs((xn[l] - xp[l]) / (xn[l] + 1e-2))
               > cv->tol) {
            Node nm;
            int k;
            for (k = 0; k < 8; k++) {
                nm.v[k] = 0.5 * (na[l].v[k] + nb[l].v[k]);
            }
            advance_one(cv, &na[l], &nm, &c[l], &st[l], 0.5 * h, depth + 1);
            advance_one(cv, &nm, &nb[l], &c[l], &st[l], 0.5 * h, depth + 1);
            continue;
        }
        st[l].q = clip(expstep_memo(st[l].q, 0.5 * (c[l].c[0] + c1[l].c[0]),
                                    0.5 * (c[l].c[1] + c1[l].c[1]), h, &memo), 0.0,
                       cv->q_max);
        st[l].x = xn[l];
        st[l].t = tn[l];
        c[l] = c1[l];
    }
}

/* advance() compiled for one lane and for LANES lanes (constant trip counts: the one-vector
 * path pays nothing for the lanes); other widths (a batch's remainder) take the generic one */
static void
advance_one(const Conv *cv, const Node *na, const Node *nb, Coef *c, State *st, double h,
            int depth)
{
    advance(cv, na, nb, c, st, h, depth, 1);
}

static void
advance_full(const Conv *cv, const Node *na, const Node *nb, Coef *c, State *st, double h)
{
    advance(cv, na, nb, c, st, h, 0, LANES);
}

static void
advance_some(const Conv *cv, const Node *na, const Node *nb, Coef *c, State *st, double h,
             int nl)
{
    advance(cv, na, nb, c, st, h, 0, nl);
}

/* Vectors b0 .. b0 + nl - 1 of the batch, side by side (src and out as in integrate()). */
static void
integrate_lanes(const Conv *cv, const double *nodes, const double *dt, Py_ssize_t n,
                Py_ssize_t nb, Py_ssize_t b0, int nl, const double *src, double *out,
                double q0, double x0, double t0)
{
    const Py_ssize_t m = n + 1;
    Node na[LANES], nn[LANES];
    Coef c[LANES];
    State st[LANES];
    double xs[LANES], ts[LANES];
    Py_ssize_t j, r;
    int k, l;

    for (l = 0; l < nl; l++) {
        for (k = 0; k < N_NODE_ROWS; k++) {
            na[l].v[k] = nodes[k * m];
        }
        for (r = 0; r < 3; r++) {  /* ion, heat, k_cgm */
            na[l].v[5 + r] = src[(r * nb + b0 + l) * m];
            out[(r * nb + b0 + l) * m] = r == 0 ? q0 : (r == 1 ? x0 : t0);
        }
        st[l].q = q0;
        st[l].x = x0;
        st[l].t = t0;
        xs[l] = x0;
        ts[l] = t0;
    }
    coefficients(cv, na, xs, ts, c, nl);
    for (j = 0; j < n; j++) {
        for (l = 0; l < nl; l++) {
            for (k = 0; k < N_NODE_ROWS; k++) {
                nn[l].v[k] = nodes[k * m + j + 1];
            }
            for (r = 0; r < 3; r++) {
                nn[l].v[5 + r] = src[(r * nb + b0 + l) * m + j + 1];
            }
        }
        if (nl == LANES) {
            advance_full(cv, na, nn, c, st, dt[j]);
        }
        else if (nl == 1) {
            advance_one(cv, na, nn, c, st, dt[j], 0);
        }
        else {
            advance_some(cv, na, nn, c, st, dt[j], nl);
        }
        for (l = 0; l < nl; l++) {
            out[(b0 + l) * m + j + 1] = st[l].q;
            out[(nb + b0 + l) * m + j + 1] = st[l].x;
            out[(2 * nb + b0 + l) * m + j + 1] = st[l].t;
            na[l] = nn[l];
        }
    }
}

static PyObject *
physical_integrate(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer nodes, dt, src, out;
    double p[N_PARAMS];
    Conv cv;
    Py_ssize_t n, m, nb, b;
    PyObject *result = NULL;

    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "integrate(nodes, dt, src, out, params)");
        return NULL;
    }
    if (read_floats(args[4], N_PARAMS, p, "params") < 0) {
        return NULL;
    }
    if (get_f64(args[0], &nodes, PyBUF_C_CONTIGUOUS, "nodes") < 0) {
        return NULL;
    }
    if (get_f64(args[1], &dt, PyBUF_C_CONTIGUOUS, "dt") < 0) {
        goto release_nodes;
    }
    if (get_f64(args[2], &src, PyBUF_C_CONTIGUOUS, "src") < 0) {
        goto release_dt;
    }
    if (get_f64(args[3], &out, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE, "out") < 0) {
        goto release_src;
    }
    n = dt.len / 8;
    m = n + 1;
    if (n < 1 || nodes.len != 8 * N_NODE_ROWS * m) {
        PyErr_SetString(PyExc_ValueError, "nodes must hold 5 rows of len(dt) + 1 values");
        goto release_out;
    }
    nb = src.len / 8 / (3 * m);
    if (src.len != 8 * 3 * m * nb || out.len != src.len) {
        PyErr_SetString(PyExc_ValueError,
                        "src and out must both hold 3 x n_batch x (len(dt) + 1) values");
        goto release_out;
    }
    cv.delta = p[3];
    cv.y_he = p[4];
    cv.q_max = p[5];
    cv.fixed_deposition = p[6] != 0.0;
    cv.helium_particles = p[7] != 0.0;
    cv.bubble_neutral = p[8] != 0.0;
    cv.t_hot = p[9];
    cv.tol = p[10];
    cv.max_depth = (int)p[11];
    cv.nion = p[12];
    cv.fheat = p[13];
    cv.sec_fac = p[14];
    cv.two_thirds_k = p[15];

    Py_BEGIN_ALLOW_THREADS
    for (b = 0; b < nb; b += LANES) {
        integrate_lanes(&cv, (const double *)nodes.buf, (const double *)dt.buf, n, nb, b,
                        nb - b < LANES ? (int)(nb - b) : LANES, (const double *)src.buf,
                        (double *)out.buf, p[0], p[1], p[2]);
    }
    Py_END_ALLOW_THREADS
    Py_INCREF(Py_None);
    result = Py_None;

release_out:
    PyBuffer_Release(&out);
release_src:
    PyBuffer_Release(&src);
release_dt:
    PyBuffer_Release(&dt);
release_nodes:
    PyBuffer_Release(&nodes);
    return result;
}

/* numpy.searchsorted(x[1:n-1], u, side="right") for the n - 1 pieces, starting at *hint */
static inline Py_ssize_t
piece(const double *x, Py_ssize_t n, double u, Py_ssize_t hint)
{
    Py_ssize_t lo, hi;
    if (!(u == u)) {
        return n - 2;  /* NaN sorts last */
    }
    if ((hint == 0 || x[hint] <= u) && (hint == n - 2 || u < x[hint + 1])) {
        return hint;
    }
    if (hint + 1 <= n - 2 && x[hint + 1] <= u && (hint + 1 == n - 2 || u < x[hint + 2])) {
        return hint + 1;
    }
    if (hint >= 1 && u < x[hint] && (hint - 1 == 0 || x[hint - 1] <= u)) {
        return hint - 1;
    }
    /* largest k in [0, n - 2] with k == 0 or x[k] <= u */
    lo = 0;
    hi = n - 1;
    while (hi - lo > 1) {
        Py_ssize_t mid = (lo + hi) / 2;
        if (x[mid] <= u) {
            lo = mid;
        }
        else {
            hi = mid;
        }
    }
    return lo;
}

enum { ZR_LNM1, ZR_DLNM, ZR_LND, ZR_DLND, ZR_LNTF, ZR_ZP1, ZR_HUB, ZR_ZP1_3, ZR_IONDEN,
       ZR_HEATDEN, N_ZROWS };
enum { N_CONSTS = 9 };

/* node_rates for the vectors b0 .. b0 + nl - 1, side by side (as the integrator's lanes: the
 * chain spline -> exp -> multiplicity of one redshift is serial, the lanes overlap it). */
static void
rates_lanes(const double *k, const double *x, Py_ssize_t n, const double *c, const double *zr,
            Py_ssize_t nz, const double *vr, Py_ssize_t nb, Py_ssize_t b0, int nl, double *o)
{
    const double weight = k[0], delta_c = k[1], st_a = k[4], st_p = k[5];
    const double mult0 = k[6], rho_b0 = k[7], ym = k[8];
    const int ps = k[2] != 0.0;
    const Py_ssize_t m = n - 1;
    Py_ssize_t hint[LANES], j;
    double lns[LANES], nu[LANES], dnu[LANES], mult[LANES];
    int l;

    for (l = 0; l < nl; l++) {
        hint[l] = 0;
    }
    for (j = 0; j < nz; j++) {
        for (l = 0; l < nl; l++) {
            const double lntf = zr[ZR_LNTF * nz + j], lnt_b = vr[b0 + l];
            const double lt = lnt_b > lntf ? lnt_b : lntf;
            const double lnm = zr[ZR_LNM1 * nz + j] + 1.5 * lt;
            const Py_ssize_t h = piece(x, n, lnm, hint[l]);
            const double t = lnm - x[h];
            const double c0 = c[h], c1 = c[m + h], c2 = c[2 * m + h], c3 = c[3 * m + h];
            const double lnsig = ((c0 * t + c1) * t + c2) * t + c3;
            hint[l] = h;
            lns[l] = lnsig + zr[ZR_LND * nz + j];
            /* d ln sigma / d ln M, kept in dnu until nu is known */
            dnu[l] = (3.0 * c0 * t + 2.0 * c1) * t + c2;
        }
        for (l = 0; l < nl; l++) {
            nu[l] = delta_c / exp(lns[l]);
        }
        for (l = 0; l < nl; l++) {
            dnu[l] = nu[l] * (-zr[ZR_DLND * nz + j] - weight * dnu[l] * zr[ZR_DLNM * nz + j]);
            if (ps) {
                mult[l] = mult0 * exp(-0.5 * nu[l] * nu[l]);
            }
            else {
                const double anu2 = st_a * nu[l] * nu[l];
                mult[l] = mult0 * (1.0 + pow(anu2, -st_p)) * exp(-0.5 * anu2);
            }
        }
        for (l = 0; l < nl; l++) {
            const Py_ssize_t bl = b0 + l;
            double f = mult[l] * dnu[l], eps;  /* -dF/dz */
            if (!(f >= 0.0) && f == f) {
                f = 0.0;
            }
            f = f * zr[ZR_ZP1 * nz + j] * zr[ZR_HUB * nz + j];
            eps = vr[nb + bl] * (rho_b0 * f) * ym * zr[ZR_ZP1_3 * nz + j];
            o[bl * nz + j] = eps / zr[ZR_IONDEN * nz + j];
            o[(nb + bl) * nz + j] = 2.0 * eps / zr[ZR_HEATDEN * nz + j];
            o[(2 * nb + bl) * nz + j] = vr[2 * nb + bl] * f;
            o[(3 * nb + bl) * nz + j] = f;
        }
    }
}

static PyObject *
physical_node_rates(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer bx, bc, bz, bv, bo;
    double k[N_CONSTS];
    Py_ssize_t n, nz, nb, b;
    PyObject *result = NULL;

    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "node_rates(spl_x, spl_c, zrows, vrows, consts, out)");
        return NULL;
    }
    if (read_floats(args[4], N_CONSTS, k, "consts") < 0) {
        return NULL;
    }
    if (get_f64(args[0], &bx, PyBUF_C_CONTIGUOUS, "spl_x") < 0) {
        return NULL;
    }
    if (get_f64(args[1], &bc, PyBUF_C_CONTIGUOUS, "spl_c") < 0) {
        goto release_x;
    }
    if (get_f64(args[2], &bz, PyBUF_C_CONTIGUOUS, "zrows") < 0) {
        goto release_c;
    }
    if (get_f64(args[3], &bv, PyBUF_C_CONTIGUOUS, "vrows") < 0) {
        goto release_z;
    }
    if (get_f64(args[5], &bo, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE, "out") < 0) {
        goto release_v;
    }
    n = bx.len / 8;
    nz = bz.len / 8 / N_ZROWS;
    nb = bv.len / 8 / 3;
    if (n < 2 || bc.len != 8 * 4 * (n - 1) || bz.len != 8 * N_ZROWS * nz
        || bv.len != 8 * 3 * nb || bo.len != 8 * 4 * nb * nz) {
        PyErr_SetString(PyExc_ValueError, "node_rates: inconsistent buffer sizes");
        goto release_o;
    }

    Py_BEGIN_ALLOW_THREADS
    for (b = 0; b < nb; b += LANES) {
        rates_lanes(k, (const double *)bx.buf, n, (const double *)bc.buf,
                    (const double *)bz.buf, nz, (const double *)bv.buf, nb, b,
                    nb - b < LANES ? (int)(nb - b) : LANES, (double *)bo.buf);
    }
    Py_END_ALLOW_THREADS
    Py_INCREF(Py_None);
    result = Py_None;

release_o:
    PyBuffer_Release(&bo);
release_v:
    PyBuffer_Release(&bv);
release_z:
    PyBuffer_Release(&bz);
release_c:
    PyBuffer_Release(&bc);
release_x:
    PyBuffer_Release(&bx);
    return result;
}

static PyMethodDef physical_c_methods[] = {
    {"integrate", (PyCFunction)(void (*)(void))physical_integrate, METH_FASTCALL,
     "integrate(nodes, dt, src, out, params) -> None\n\n"
     "Fast two-zone integration of a batch into ``out`` (Q, x_HII, T_K); see\n"
     "eorinfer/signal/physical/solver.py for the layouts."},
    {"node_rates", (PyCFunction)(void (*)(void))physical_node_rates, METH_FASTCALL,
     "node_rates(spl_x, spl_c, zrows, vrows, consts, out) -> None\n\n"
     "Source terms (ion_x, heat_x, k_cgm, dF/dt) of a batch on a redshift grid into\n"
     "``out``; see eorinfer/signal/physical/sources.py for the layouts."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef physical_c_module = {
    PyModuleDef_HEAD_INIT,
    "_physical_c",
    "Compiled fast integrator of the physical 21 cm model (optional; "
    "eorinfer.signal.physical.solver falls back to Python/numpy).",
    0,
    physical_c_methods,
    NULL,
    NULL,
    NULL,
    NULL,
};

PyMODINIT_FUNC
PyInit__physical_c(void)
{
    return PyModule_Create(&physical_c_module);
}
