/*
 * Optional compiled kernel of the log-polynomial marginal likelihood's fast path
 * (eorinfer/inference/marginal.py, MarginalLikelihood._logpoly_fast) for one vector.
 *
 * Fixed-Hessian Newton steps for the foreground coefficients c (orthonormal basis Q):
 *
 *   grad_0 = (y - T0) G0 + g0                      (the gradient at c0, a linear map)
 *   step   = grad H,   c <- c + step,   t = exp(Q c)
 *   grad   = ((y - t) t N) Q - c Cinv + Cinv mu_c  (then the same step)
 *
 * stopping when the decrease dec = step . grad of the step just taken is below 1e-3 and
 * 1e3 dec^2 < tol prev (the extrapolated decrease left), or dec < 1e-15; then
 *
 *   ln Z = const - (chi^2 + (c - mu_c) Cinv (c - mu_c)) / 2 - (ln det H0 + (t^2 - T0^2) lev) / 2.
 *
 * It evaluates exactly the algebra of the numpy path; only the summation order differs.
 * Only the CPython C API and the buffer protocol are used (no numpy headers).
 *
 * newton(y, q, t0, ninv, lev, g0map, g0c, c0, h, cinv, cmu, muc, c_out, const, logdet_h0,
 *        tol, max_steps) -> (ln_z, ok)
 *   y, t0, ninv, lev : float64 (F,)         q, g0map : float64 C-contiguous (F, m)
 *   g0c, c0, cmu, muc : float64 (m,)        h, cinv : float64 C-contiguous (m, m)
 *   c_out : writable float64 (m,), receives the coefficients at the optimum
 *   ok is True when the iteration converged and the model stayed within 1 % of T0.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "eorinfer_buffer.h"

#include <math.h>
#include <string.h>

#define M_MAX 32


static void
model(const double *q, const double *c, Py_ssize_t nf, Py_ssize_t m, double *t)
{
    for (Py_ssize_t f = 0; f < nf; f++) {
        double s = 0.0;
        const double *row = q + f * m;
        for (Py_ssize_t j = 0; j < m; j++) {
            s += row[j] * c[j];
        }
        t[f] = exp(s);
    }
}

/* step = grad H (H row-major m x m); returns step . grad */
static double
newton_step(const double *grad, const double *h, Py_ssize_t m, double *step)
{
    double dec = 0.0;
    for (Py_ssize_t j = 0; j < m; j++) {
        double s = 0.0;
        for (Py_ssize_t i = 0; i < m; i++) {
            s += grad[i] * h[i * m + j];
        }
        step[j] = s;
    }
    for (Py_ssize_t j = 0; j < m; j++) {
        dec += step[j] * grad[j];
    }
    return dec;
}

static PyObject *
newton(PyObject *self, PyObject *args)
{
    PyObject *o[13];
    double cst, logdet_h0, tol;
    int max_steps;
    const char *names[13] = {"y", "q", "t0", "ninv", "lev", "g0map", "g0c", "c0", "h",
                             "cinv", "cmu", "muc", "c_out"};
    Py_buffer v[13];
    int got = 0;
    PyObject *result = NULL;

    (void)self;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOOOOdddi", &o[0], &o[1], &o[2], &o[3], &o[4],
                          &o[5], &o[6], &o[7], &o[8], &o[9], &o[10], &o[11], &o[12], &cst,
                          &logdet_h0, &tol, &max_steps)) {
        return NULL;
    }
    for (got = 0; got < 13; got++) {
        if (get_f64(o[got], &v[got], PyBUF_C_CONTIGUOUS | (got == 12 ? PyBUF_WRITABLE : 0),
                    names[got]) < 0) {
            goto done;
        }
    }
    {
        const Py_ssize_t nf = v[0].len / 8;
        const Py_ssize_t m = v[6].len / 8;
        const double *y = v[0].buf, *q = v[1].buf, *t0 = v[2].buf, *ninv = v[3].buf;
        const double *lev = v[4].buf, *g0map = v[5].buf, *g0c = v[6].buf, *c0 = v[7].buf;
        const double *h = v[8].buf, *cinv = v[9].buf, *cmu = v[10].buf, *muc = v[11].buf;
        double *c = v[12].buf;
        double grad[M_MAX], step[M_MAX], d[M_MAX];
        double *t = NULL;
        double prev, dec, quad = 0.0, ldet = 0.0;
        int ok = 0;

        if (m > M_MAX || v[1].len != nf * m * 8 || v[5].len != nf * m * 8
            || v[2].len != nf * 8 || v[3].len != nf * 8 || v[4].len != nf * 8
            || v[7].len != m * 8 || v[8].len != m * m * 8 || v[9].len != m * m * 8
            || v[10].len != m * 8 || v[11].len != m * 8 || v[12].len != m * 8) {
            PyErr_SetString(PyExc_ValueError, "newton: inconsistent buffer sizes");
            goto done;
        }
        t = PyMem_Malloc((size_t)nf * sizeof(double));
        if (t == NULL) {
            PyErr_NoMemory();
            goto done;
        }
        for (Py_ssize_t j = 0; j < m; j++) {
            grad[j] = g0c[j];
        }
        for (Py_ssize_t f = 0; f < nf; f++) {
            const double r = y[f] - t0[f];
            const double *row = g0map + f * m;
            for (Py_ssize_t j = 0; j < m; j++) {
                grad[j] += r * row[j];
            }
        }
        prev = newton_step(grad, h, m, step);
        for (Py_ssize_t j = 0; j < m; j++) {
            c[j] = c0[j] + step[j];
        }
        model(q, c, nf, m, t);
        for (int k = 0; k < max_steps - 1; k++) {
            for (Py_ssize_t j = 0; j < m; j++) {
                double s = cmu[j];
                for (Py_ssize_t i = 0; i < m; i++) {
                    s -= c[i] * cinv[i * m + j];
                }
                grad[j] = s;
            }
            for (Py_ssize_t f = 0; f < nf; f++) {
                const double r = (y[f] - t[f]) * t[f] * ninv[f];
                const double *row = q + f * m;
                for (Py_ssize_t j = 0; j < m; j++) {
                    grad[j] += r * row[j];
                }
            }
            dec = newton_step(grad, h, m, step);
            for (Py_ssize_t j = 0; j < m; j++) {
                c[j] += step[j];
            }
            model(q, c, nf, m, t);
            if ((dec < 1e-3 && 1e3 * dec * dec < tol * prev) || dec < 1e-15) {
                ok = 1;
                break;
            }
            prev = dec;
        }
        for (Py_ssize_t f = 0; f < nf; f++) {
            const double r = y[f] - t[f];
            if (fabs(t[f] / t0[f] - 1.0) >= 1e-2) {
                ok = 0;
            }
            quad += r * r * ninv[f];
            ldet += (t[f] * t[f] - t0[f] * t0[f]) * lev[f];
        }
        for (Py_ssize_t j = 0; j < m; j++) {
            d[j] = c[j] - muc[j];
        }
        for (Py_ssize_t i = 0; i < m; i++) {
            double s = 0.0;
            for (Py_ssize_t j = 0; j < m; j++) {
                s += cinv[i * m + j] * d[j];
            }
            quad += d[i] * s;
        }
        PyMem_Free(t);
        result = Py_BuildValue("(dO)", cst - 0.5 * quad - 0.5 * (logdet_h0 + ldet),
                               ok ? Py_True : Py_False);
    }
done:
    for (int i = 0; i < got; i++) {
        PyBuffer_Release(&v[i]);
    }
    return result;
}

static PyMethodDef methods[] = {
    {"newton", newton, METH_VARARGS,
     "Fixed-Hessian Newton fast path of the log-polynomial marginal for one vector."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_marginal_c",
    "Optional compiled kernel of eorinfer.inference.marginal (one-vector fast path).", -1,
    methods,
};

PyMODINIT_FUNC
PyInit__marginal_c(void)
{
    return PyModule_Create(&module);
}
