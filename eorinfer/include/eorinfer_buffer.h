/*
 * Shared by eorinfer's optional compiled kernels (setup.py adds this folder to the include
 * path): acquire a float64 buffer through the buffer protocol, with no numpy headers.
 */
#ifndef EORINFER_BUFFER_H
#define EORINFER_BUFFER_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <string.h>

/* Buffer of obj with the given flags (plus PyBUF_FORMAT), which must be native float64.
 * 0 on success (release the view with PyBuffer_Release), -1 with a TypeError set. */
static int
get_f64(PyObject *obj, Py_buffer *view, int flags, const char *name)
{
    if (PyObject_GetBuffer(obj, view, flags | PyBUF_FORMAT) < 0) {
        return -1;
    }
    if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0) {
        PyErr_Format(PyExc_TypeError, "%s must be a native float64 buffer", name);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* The optional trailing arguments (scale=1.0, accumulate=False) at args[first], args[first+1]
 * where given. 0 on success, -1 with an exception set. */
static inline int
scale_accumulate(PyObject *const *args, Py_ssize_t nargs, Py_ssize_t first, double *scale,
                 int *accumulate)
{
    *scale = 1.0;
    *accumulate = 0;
    if (nargs > first) {
        *scale = PyFloat_AsDouble(args[first]);
        if (*scale == -1.0 && PyErr_Occurred()) {
            return -1;
        }
    }
    if (nargs > first + 1) {
        *accumulate = PyObject_IsTrue(args[first + 1]);
        if (*accumulate < 0) {
            return -1;
        }
    }
    return 0;
}

/* Layout of a parameter buffer theta, (P,) or (B, P), any strides: the number of rows, the
 * byte strides between rows and between parameters. P must be at least min_param (exactly,
 * when exact; ``what`` names them in the message) and out_len (bytes) must hold B * n_out
 * float64 values. 0 on success, -1 with a ValueError set. */
static inline int
theta_rows(const Py_buffer *theta, Py_ssize_t min_param, int exact, const char *what,
           Py_ssize_t out_len, Py_ssize_t n_out, Py_ssize_t *n_batch, Py_ssize_t *s_row,
           Py_ssize_t *s_col)
{
    Py_ssize_t n_param;
    if (theta->ndim == 1) {
        *n_batch = 1;
        n_param = theta->shape[0];
        *s_row = 0;
        *s_col = theta->strides[0];
    }
    else if (theta->ndim == 2) {
        *n_batch = theta->shape[0];
        n_param = theta->shape[1];
        *s_row = theta->strides[0];
        *s_col = theta->strides[1];
    }
    else {
        PyErr_Format(PyExc_ValueError, "theta must be 1-D or 2-D, got %d dimensions",
                     theta->ndim);
        return -1;
    }
    if (exact ? n_param != min_param : n_param < min_param) {
        PyErr_Format(PyExc_ValueError, "theta must hold %s in its last axis, got %zd", what,
                     n_param);
        return -1;
    }
    if (out_len != 8 * *n_batch * n_out) {
        PyErr_Format(PyExc_ValueError, "out must hold n_batch * n_freq = %zd values, got %zd",
                     *n_batch * n_out, out_len / 8);
        return -1;
    }
    return 0;
}

#endif
