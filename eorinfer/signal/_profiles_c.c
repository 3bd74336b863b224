/*
 * Optional compiled kernel of the closed-form absorption profiles: the Gaussian trough
 * (eorinfer/signal/gaussian.py) and the flattened Gaussian of Bowman et al. 2018
 * (eorinfer/signal/flattened.py).  The arithmetic is that of the numpy one-vector paths,
 * in the same order; libm's exp / expm1 / log / log1p against numpy's may differ in the
 * last bit (the tests compare the two to 1e-13).  Only the CPython C API and the buffer
 * protocol are used (no numpy headers).
 */
#include "eorinfer_buffer.h"
#include "eorinfer_loglike.h"

#include <math.h>

typedef void (*row_fn)(const double *freq, Py_ssize_t nf, const double th[4], double *out,
                       double scale, int accumulate);

/* A exp[-(nu - nu0)^2 / (2 sigma^2)] + b */
static void
gaussian_row(const double *freq, Py_ssize_t nf, const double th[4], double *out, double scale,
             int accumulate)
{
    const double a = th[0], nu0 = th[1], k = sqrt(0.5) / th[2], b = th[3];
    Py_ssize_t f;
    for (f = 0; f < nf; f++) {
        const double u = (freq[f] - nu0) * k;
        const double v = a * exp(-(u * u)) + b;
        out[f] = accumulate ? out[f] + scale * v : scale * v;
    }
}

/* -A (1 - exp(-tau e^B)) / (1 - exp(-tau)), B = 4 (nu - nu0)^2 / w^2 ln[-ln((1+e^-tau)/2)/tau] */
static void
flattened_row(const double *freq, Py_ssize_t nf, const double th[4], double *out,
              double scale, int accumulate)
{
    const double a = th[0], nu0 = th[1], w = th[2], tau = th[3];
    const double c = 4.0 * log(-log1p(0.5 * expm1(-tau)) / tau) / (w * w);
    const double amp = scale * a / -expm1(-tau);
    Py_ssize_t f;
    for (f = 0; f < nf; f++) {
        const double d = freq[f] - nu0;
        const double v = expm1(-tau * exp(d * d * c)) * amp;
        out[f] = accumulate ? out[f] + v : v;
    }
}

/* fn(freq, theta, out, scale=1.0, accumulate=False): theta (4,) or (B, 4), out (B * n) */
static PyObject *
run_profile(row_fn row, PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer freq, theta, out;
    double scale;
    int accumulate;
    Py_ssize_t nf, n_batch, s_row, s_col, b;
    PyObject *result = NULL;

    if (nargs < 3 || nargs > 5) {
        PyErr_SetString(PyExc_TypeError, "(freq, theta, out, scale=1.0, accumulate=False)");
        return NULL;
    }
    if (scale_accumulate(args, nargs, 3, &scale, &accumulate) < 0) {
        return NULL;
    }
    if (get_f64(args[0], &freq, PyBUF_C_CONTIGUOUS, "freq") < 0) {
        return NULL;
    }
    if (get_f64(args[1], &theta, PyBUF_STRIDES, "theta") < 0) {
        goto release_freq;
    }
    if (get_f64(args[2], &out, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE, "out") < 0) {
        goto release_theta;
    }
    nf = freq.len / 8;
    if (theta_rows(&theta, 4, 1, "4 parameters", out.len, nf, &n_batch, &s_row,
                   &s_col) < 0) {
        goto release_out;
    }
    for (b = 0; b < n_batch; b++) {
        const char *r = (const char *)theta.buf + b * s_row;
        double th[4];
        int i;
        for (i = 0; i < 4; i++) {
            th[i] = *(const double *)(r + i * s_col);
        }
        row((const double *)freq.buf, nf, th, (double *)out.buf + b * nf, scale, accumulate);
    }
    Py_INCREF(Py_None);
    result = Py_None;

release_out:
    PyBuffer_Release(&out);
release_theta:
    PyBuffer_Release(&theta);
release_freq:
    PyBuffer_Release(&freq);
    return result;
}

/* NAME_loglike_fg(freq, basis_t, log_fg, data, inv_sigma, c0, theta): see eorinfer_loglike.h */
static PyObject *
run_loglike(row_fn row, PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer freq;
    Fused fu;
    double th[4];
    int i;

    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError,
                        "(freq, basis_t, log_fg, data, inv_sigma, c0, theta)");
        return NULL;
    }
    if (get_f64(args[0], &freq, PyBUF_C_CONTIGUOUS, "freq") < 0) {
        return NULL;
    }
    if (fused_acquire(args, 1, 4, &fu) < 0) {
        PyBuffer_Release(&freq);
        return NULL;
    }
    if (freq.len != 8 * fu.nf) {
        PyErr_SetString(PyExc_ValueError, "freq and data must have the same length");
        fused_release(&fu, 4);
        PyBuffer_Release(&freq);
        return NULL;
    }
    for (i = 0; i < 4; i++) {
        th[i] = fused_theta(&fu, i);
    }
    row((const double *)freq.buf, fu.nf, th, fu.t, 1e-3, 1);
    PyBuffer_Release(&freq);
    return fused_finish(&fu);
}

/* the module's functions: name(args) = runner(row, args) */
#define PROFILE_FUNCTION(name, runner, row)                                               \
    static PyObject *name(PyObject *Py_UNUSED(module), PyObject *const *args,            \
                          Py_ssize_t nargs)                                              \
    {                                                                                    \
        return runner(row, args, nargs);                                                 \
    }

PROFILE_FUNCTION(gaussian, run_profile, gaussian_row)
PROFILE_FUNCTION(flattened, run_profile, flattened_row)
PROFILE_FUNCTION(gaussian_loglike_fg, run_loglike, gaussian_row)
PROFILE_FUNCTION(flattened_loglike_fg, run_loglike, flattened_row)

static PyMethodDef profiles_c_methods[] = {
    {"gaussian", (PyCFunction)(void (*)(void))gaussian, METH_FASTCALL,
     "gaussian(freq, theta, out, scale=1.0, accumulate=False) -> None\n\n"
     "The Gaussian trough (mK) for theta (A, nu0, sigma, b), (4,) or (B, 4), into ``out``\n"
     "(B * n_freq values; times ``scale``; added when ``accumulate``)."},
    {"flattened", (PyCFunction)(void (*)(void))flattened, METH_FASTCALL,
     "flattened(freq, theta, out, scale=1.0, accumulate=False) -> None\n\n"
     "The flattened Gaussian (mK) for theta (A, nu0, w, tau), as ``gaussian``."},
    {"gaussian_loglike_fg", (PyCFunction)(void (*)(void))gaussian_loglike_fg, METH_FASTCALL,
     "gaussian_loglike_fg(freq, basis_t, log_fg, data, inv_sigma, c0, theta) -> float\n\n"
     "Gaussian ln L of the foreground basis_t^T a (exp of it where log_fg) + 1e-3 x the\n"
     "Gaussian trough (eorinfer_loglike.h)."},
    {"flattened_loglike_fg", (PyCFunction)(void (*)(void))flattened_loglike_fg, METH_FASTCALL,
     "flattened_loglike_fg(freq, basis_t, log_fg, data, inv_sigma, c0, theta) -> float\n\n"
     "As gaussian_loglike_fg, with the flattened Gaussian."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef profiles_c_module = {
    PyModuleDef_HEAD_INIT,
    "_profiles_c",
    "Compiled kernel of the Gaussian and flattened-Gaussian 21 cm profiles (optional; the "
    "models fall back to numpy).",
    0,
    profiles_c_methods,
    NULL,
    NULL,
    NULL,
    NULL,
};

PyMODINIT_FUNC
PyInit__profiles_c(void)
{
    return PyModule_Create(&profiles_c_module);
}
