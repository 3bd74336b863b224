/*
 * Shared by the signal kernels' fused Gaussian log-likelihood (``loglike``): given the
 * foreground T_fg (computed by eorinfer.inference.model.ForegroundBasis, so that it is the
 * numpy path's to the bit), add the 21 cm term 1e-3 dT_b in place and return
 * ln L = c0 - 0.5 sum ((d - T) / sigma)^2: the signal, the residual and the chi^2 of the
 * one-vector path of eorinfer.inference.likelihood.GaussianLikelihood in one call.
 *
 * Arguments, in this order from args[first]: t_fg (n_freq,) writable C-contiguous (the model
 * temperature on return), data (n_freq,), inv_sigma (n_freq,), theta (>= n_signal,) any
 * stride (its first n_signal entries are the signal's), c0 (float).
 */
#ifndef EORINFER_LOGLIKE_H
#define EORINFER_LOGLIKE_H

#include "eorinfer_buffer.h"

#include <math.h>

typedef struct {
    Py_buffer t, data, inv, theta;
    Py_ssize_t nf, stride;
    double c0;
} Fused;

static void
fused_release(Fused *fu, int n_held)
{
    Py_buffer *views[4] = {&fu->t, &fu->data, &fu->inv, &fu->theta};
    int i;
    for (i = 0; i < n_held; i++) {
        PyBuffer_Release(views[i]);
    }
}

/* Acquire and check the arguments: 0 on success (call fused_release(fu, 4) or
 * fused_finish later), -1 with an exception set. */
static int
fused_acquire(PyObject *const *args, Py_ssize_t first, Py_ssize_t n_signal, Fused *fu)
{
    if (get_f64(args[first], &fu->t, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE, "t_fg") < 0) {
        return -1;
    }
    if (get_f64(args[first + 1], &fu->data, PyBUF_C_CONTIGUOUS, "data") < 0) {
        fused_release(fu, 1);
        return -1;
    }
    if (get_f64(args[first + 2], &fu->inv, PyBUF_C_CONTIGUOUS, "inv_sigma") < 0) {
        fused_release(fu, 2);
        return -1;
    }
    if (get_f64(args[first + 3], &fu->theta, PyBUF_STRIDES, "theta") < 0) {
        fused_release(fu, 3);
        return -1;
    }
    fu->c0 = PyFloat_AsDouble(args[first + 4]);
    if (fu->c0 == -1.0 && PyErr_Occurred()) {
        fused_release(fu, 4);
        return -1;
    }
    fu->nf = fu->data.len / 8;
    if (fu->nf < 1 || fu->inv.len != fu->data.len || fu->t.len != fu->data.len
        || fu->theta.ndim != 1 || fu->theta.shape[0] < n_signal) {
        PyErr_SetString(PyExc_ValueError, "loglike: t_fg, data and inv_sigma (n_freq,), "
                        "theta (>= n_signal,)");
        fused_release(fu, 4);
        return -1;
    }
    fu->stride = fu->theta.strides[0];
    return 0;
}

/* theta[i] of the signal part */
static inline double
fused_theta(const Fused *fu, Py_ssize_t i)
{
    return *(const double *)((const char *)fu->theta.buf + i * fu->stride);
}

/* ln L of the model temperature in fu->t; releases fu; -inf where not finite */
static PyObject *
fused_finish(Fused *fu)
{
    const double *d = (const double *)fu->data.buf, *w = (const double *)fu->inv.buf;
    const double *t = (const double *)fu->t.buf;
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
