/*
 * Shared by the signal kernels' fused Gaussian log-likelihood (``loglike_fg``): the foreground
 * T_fg = B^T a (or exp(B^T a) for the log-polynomial) from its precomputed basis, the 21 cm
 * term 1e-3 dT_b added by the signal kernel, and ln L = c0 - 0.5 sum ((d - T) / sigma)^2:
 * the one-vector path of eorinfer.inference.likelihood.GaussianLikelihood in one call.
 * The foreground sum runs over the coefficients in order (a_0 B_0 + a_1 B_1 + ...), so it
 * agrees with numpy's np.dot to rounding, not to the bit (the summation order differs).
 *
 * Arguments, in this order from args[first]: basis_t (n_coef, n_freq) C-contiguous (the
 * transposed basis matrix), log_fg (bool: T_fg = exp(B^T a)), data (n_freq,), inv_sigma
 * (n_freq,), c0 (float), theta (n_signal + n_coef,) any stride (the signal's parameters
 * first, then the foreground coefficients).
 */
#ifndef EORINFER_LOGLIKE_H
#define EORINFER_LOGLIKE_H

#include "eorinfer_buffer.h"

#include <math.h>

/* model temperatures of up to this many channels live on the stack */
#define FUSED_STACK 512

typedef struct {
    Py_buffer views[4]; /* basis_t, data, inv_sigma, theta */
    Py_ssize_t nf, n_coef, stride;
    double c0;
    double *t; /* the model temperature (n_freq,) */
    double stack[FUSED_STACK];
} Fused;

static void
fused_release(Fused *fu, int n_held)
{
    int i;
    for (i = 0; i < n_held; i++) {
        PyBuffer_Release(&fu->views[i]);
    }
    if (n_held == 4 && fu->t != NULL && fu->t != fu->stack) {
        PyMem_Free(fu->t);
    }
    fu->t = NULL;
}

/* theta[i] (signal parameters first, then the foreground coefficients) */
static inline double
fused_theta(const Fused *fu, Py_ssize_t i)
{
    return *(const double *)((const char *)fu->views[3].buf + i * fu->stride);
}

/* T_fg into fu->t: sum_k a_k B_k[f], then exp where log_fg */
static void
fused_foreground(Fused *fu, Py_ssize_t n_signal, int log_fg)
{
    const double *basis = (const double *)fu->views[0].buf;
    double *t = fu->t;
    const Py_ssize_t nf = fu->nf;
    Py_ssize_t f, k;
    double a = fused_theta(fu, n_signal);
    for (f = 0; f < nf; f++) {
        t[f] = a * basis[f];
    }
    for (k = 1; k < fu->n_coef; k++) {
        const double *row = basis + k * nf;
        a = fused_theta(fu, n_signal + k);
        for (f = 0; f < nf; f++) {
            t[f] += a * row[f];
        }
    }
    if (log_fg) {
        for (f = 0; f < nf; f++) {
            t[f] = exp(t[f]);
        }
    }
}

/* Acquire and check the arguments and compute T_fg into fu->t: 0 on success (call
 * fused_release(fu, 4) or fused_finish later), -1 with an exception set. */
static int
fused_acquire(PyObject *const *args, Py_ssize_t first, Py_ssize_t n_signal, Fused *fu)
{
    static const char *names[4] = {"basis_t", "data", "inv_sigma", "theta"};
    static const Py_ssize_t offset[4] = {0, 2, 3, 5};
    const int flags[4] = {PyBUF_C_CONTIGUOUS, PyBUF_C_CONTIGUOUS, PyBUF_C_CONTIGUOUS,
                          PyBUF_STRIDES};
    int i, log_fg;

    fu->t = NULL;
    for (i = 0; i < 4; i++) {
        if (get_f64(args[first + offset[i]], &fu->views[i], flags[i], names[i]) < 0) {
            fused_release(fu, i);
            return -1;
        }
    }
    log_fg = PyObject_IsTrue(args[first + 1]);
    fu->c0 = PyFloat_AsDouble(args[first + 4]);
    if (log_fg < 0 || (fu->c0 == -1.0 && PyErr_Occurred())) {
        fused_release(fu, 4);
        return -1;
    }
    fu->nf = fu->views[1].len / 8;
    fu->n_coef = fu->nf > 0 ? fu->views[0].len / 8 / fu->nf : 0;
    if (fu->nf < 1 || fu->n_coef < 1 || fu->views[0].len != 8 * fu->n_coef * fu->nf
        || fu->views[2].len != fu->views[1].len || fu->views[3].ndim != 1
        || fu->views[3].shape[0] != n_signal + fu->n_coef) {
        PyErr_SetString(PyExc_ValueError, "loglike_fg: basis_t (n_coef, n_freq), data and "
                        "inv_sigma (n_freq,), theta (n_signal + n_coef,)");
        fused_release(fu, 4);
        return -1;
    }
    fu->stride = fu->views[3].strides[0];
    fu->t = fu->nf <= FUSED_STACK ? fu->stack : PyMem_Malloc(sizeof(double) * fu->nf);
    if (fu->t == NULL) {
        fused_release(fu, 4);
        PyErr_NoMemory();
        return -1;
    }
    fused_foreground(fu, n_signal, log_fg);
    return 0;
}

/* ln L of the model temperature in fu->t; releases fu; -inf where not finite */
static PyObject *
fused_finish(Fused *fu)
{
    const double *d = (const double *)fu->views[1].buf, *w = (const double *)fu->views[2].buf;
    const double *t = fu->t;
    double chi2 = 0.0, v;
    Py_ssize_t f;
    for (f = 0; f < fu->nf; f++) {
        const double z = (d[f] - t[f]) * w[f];
        chi2 += z * z;
    }
    v = fu->c0 - 0.5 * chi2;
    fused_release(fu, 4);
    return PyFloat_FromDouble(isfinite(v) ? v : -INFINITY);
}

#endif
