/*
 * Optional compiled kernel of the tanh global 21 cm model (eorinfer/signal/tanh.py).
 *
 * It evaluates, channel by channel, exactly the algebra of the numpy kernel
 * (tanh._dtb_single / tanh._dtb_on_grid):
 *
 *   S_i   = A_i / (1 + exp(min(k_i z + c_i, 700))),  k_i = 2 / dz_i, c_i = -z_i k_i
 *           (i = J_alpha, T_K, x_i; A_i = J0, T0, -x0)
 *   T_K   = S_T + T_gas,  1 - x_i = S_x + 1
 *   x_c   = a_HH kappa_HH(T_K) + a_eH kappa_eH(T_K)           (np.interp semantics)
 *   x_tot = x_c + c_alpha S_J
 *   dT_b  = (amp - amp T_gamma / T_K) (1 - x_i) x_tot / (1 + x_tot)     [mK]
 *
 * with the kappa tables resampled on the union of their temperature grids (each held
 * constant beyond its own ends), so that one linear interpolation with np.interp's clamping
 * gives both rates.  Only the CPython C API and the buffer protocol are used (no numpy
 * headers): the per-grid arrays, the table, theta and the output are float64 buffers
 * prepared by tanh.py.
 *
 * dtb(grid, table, theta, out, scale, accumulate)
 *   grid   float64, C-contiguous, shape (7, F): rows z, T_gas, a_HH, a_eH, c_alpha, amp,
 *          amp T_gamma (see tanh._Grid.packed)
 *   table  float64, C-contiguous, shape (5, N): rows T [K], kappa_HH, kappa_eH [cm^3 s^-1]
 *          and the slopes of the two rates on each interval (last column unused)
 *   theta  float64, shape (P,) or (B, P) with P >= 9, any strides
 *   out    writable float64, C-contiguous, B * F items
 *   scale  float: out = scale * dT_b, or out += scale * dT_b when accumulate is true
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "eorinfer_buffer.h"
#include "eorinfer_loglike.h"

#include <math.h>
#include <string.h>

enum { ROW_Z, ROW_TGAS, ROW_AHH, ROW_AEH, ROW_CALPHA, ROW_AMP, ROW_AMPTG, N_GRID_ROWS };
enum { TAB_T, TAB_HH, TAB_EH, TAB_SHH, TAB_SEH, N_TABLE_ROWS };

#define EXP_CLIP 700.0


/*
 * np.interp(t, T, fp) for the two rates at once: clamped at both ends, exact at the knots.
 * *j is the interval of the previous channel (T_K varies smoothly along the band): it is
 * tried first, then its right neighbour, before a bisection; all three give the same interval.
 */
static inline void
kappa(double t, const double *tab, Py_ssize_t n, Py_ssize_t *j, double *hh, double *eh)
{
    const double *T = tab + TAB_T * n;
    const double *fh = tab + TAB_HH * n;
    const double *fe = tab + TAB_EH * n;
    Py_ssize_t lo = *j, hi;

    if (t != t) {
        *hh = *eh = t;
        return;
    }
    if (t < T[0]) {
        *hh = fh[0];
        *eh = fe[0];
        return;
    }
    if (t >= T[n - 1]) {
        *hh = fh[n - 1];
        *eh = fe[n - 1];
        return;
    }
    /* find lo with T[lo] <= t < T[lo + 1] (0 <= lo <= n - 2) */
    if (!(T[lo] <= t && t < T[lo + 1])) {
        if (lo + 2 < n && T[lo + 1] <= t && t < T[lo + 2]) {
            lo = lo + 1;
        }
        else {
            lo = 0;
            hi = n - 1;
            while (hi - lo > 1) {
                Py_ssize_t mid = (lo + hi) / 2;
                if (T[mid] <= t) {
                    lo = mid;
                }
                else {
                    hi = mid;
                }
            }
        }
        *j = lo;
    }
    if (T[lo] == t) {
        *hh = fh[lo];
        *eh = fe[lo];
        return;
    }
    *hh = tab[TAB_SHH * n + lo] * (t - T[lo]) + fh[lo];
    *eh = tab[TAB_SEH * n + lo] * (t - T[lo]) + fe[lo];
}

static inline double
step(double z, double k, double c, double amplitude)
{
    double arg = z * k + c;
    if (arg > EXP_CLIP) {  /* written so that a NaN propagates, as with np.minimum */
        arg = EXP_CLIP;
    }
    return amplitude / (exp(arg) + 1.0);
}

static void
dtb_row(const double *g, Py_ssize_t nf, const double *tab, Py_ssize_t nt,
        const double th[9], double *out, double scale, int accumulate)
{
    const double kj = 2.0 / th[2], kt = 2.0 / th[5], kx = 2.0 / th[8];
    const double cj = -th[1] * kj, ct = -th[4] * kt, cx = -th[7] * kx;
    Py_ssize_t f, j = 0;

    for (f = 0; f < nf; f++) {
        const double z = g[ROW_Z * nf + f];
        const double s_j = step(z, kj, cj, th[0]);
        const double t_k = step(z, kt, ct, th[3]) + g[ROW_TGAS * nf + f];
        const double q = step(z, kx, cx, -th[6]) + 1.0;  /* 1 - x_i */
        double hh, eh, x_tot, v;

        kappa(t_k, tab, nt, &j, &hh, &eh);
        x_tot = (g[ROW_AHH * nf + f] * hh + g[ROW_AEH * nf + f] * eh)
                + g[ROW_CALPHA * nf + f] * s_j;
        v = (g[ROW_AMP * nf + f] - g[ROW_AMPTG * nf + f] / t_k) * q * (x_tot / (1.0 + x_tot));
        if (accumulate) {
            out[f] += scale * v;
        }
        else {
            out[f] = scale * v;
        }
    }
}

static PyObject *
tanh_dtb(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer grid, table, theta, out;
    double scale;
    int accumulate;
    Py_ssize_t nf, nt, n_batch, s_row, s_col, b;
    PyObject *result = NULL;

    if (nargs < 4 || nargs > 6) {
        PyErr_SetString(PyExc_TypeError,
                        "dtb(grid, table, theta, out, scale=1.0, accumulate=False)");
        return NULL;
    }
    if (scale_accumulate(args, nargs, 4, &scale, &accumulate) < 0) {
        return NULL;
    }
    if (get_f64(args[0], &grid, PyBUF_C_CONTIGUOUS, "grid") < 0) {
        return NULL;
    }
    if (get_f64(args[1], &table, PyBUF_C_CONTIGUOUS, "table") < 0) {
        goto release_grid;
    }
    if (get_f64(args[2], &theta, PyBUF_STRIDES, "theta") < 0) {
        goto release_table;
    }
    if (get_f64(args[3], &out, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE, "out") < 0) {
        goto release_theta;
    }

    nf = grid.len / 8 / N_GRID_ROWS;
    nt = table.len / 8 / N_TABLE_ROWS;
    if (grid.len != (Py_ssize_t)(8 * N_GRID_ROWS) * nf || nf < 1) {
        PyErr_SetString(PyExc_ValueError, "grid must hold 7 rows of n_freq >= 1 values");
        goto release_out;
    }
    if (table.len != (Py_ssize_t)(8 * N_TABLE_ROWS) * nt || nt < 2) {
        PyErr_SetString(PyExc_ValueError, "table must hold 5 rows of >= 2 values");
        goto release_out;
    }
    if (theta_rows(&theta, 9, 0, "the 9 tanh parameters", out.len, nf, &n_batch, &s_row,
                   &s_col) < 0) {
        goto release_out;
    }

    for (b = 0; b < n_batch; b++) {
        const char *row = (const char *)theta.buf + b * s_row;
        double th[9];
        int i;
        for (i = 0; i < 9; i++) {
            th[i] = *(const double *)(row + i * s_col);
        }
        dtb_row((const double *)grid.buf, nf, (const double *)table.buf, nt, th,
                (double *)out.buf + b * nf, scale, accumulate);
    }
    Py_INCREF(Py_None);
    result = Py_None;

release_out:
    PyBuffer_Release(&out);
release_theta:
    PyBuffer_Release(&theta);
release_table:
    PyBuffer_Release(&table);
release_grid:
    PyBuffer_Release(&grid);
    return result;
}

/* loglike_fg(grid, table, basis_t, log_fg, data, inv_sigma, c0, theta): the Gaussian ln L of
 * the foreground + 1e-3 dT_b (theta: the 9 tanh parameters first; eorinfer_loglike.h) */
static PyObject *
tanh_loglike(PyObject *Py_UNUSED(module), PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer grid, table;
    Fused fu;
    double th[9];
    Py_ssize_t nf, nt;
    int i;

    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError,
                        "loglike_fg(grid, table, basis_t, log_fg, data, inv_sigma, c0, theta)");
        return NULL;
    }
    if (get_f64(args[0], &grid, PyBUF_C_CONTIGUOUS, "grid") < 0) {
        return NULL;
    }
    if (get_f64(args[1], &table, PyBUF_C_CONTIGUOUS, "table") < 0) {
        PyBuffer_Release(&grid);
        return NULL;
    }
    if (fused_acquire(args, 2, 9, &fu) < 0) {
        goto fail;
    }
    nf = grid.len / 8 / N_GRID_ROWS;
    nt = table.len / 8 / N_TABLE_ROWS;
    if (nf != fu.nf || grid.len != (Py_ssize_t)(8 * N_GRID_ROWS) * nf
        || table.len != (Py_ssize_t)(8 * N_TABLE_ROWS) * nt || nt < 2) {
        PyErr_SetString(PyExc_ValueError, "grid (7, n_freq) and table (5, >= 2) expected");
        fused_release(&fu, 4);
        goto fail;
    }
    for (i = 0; i < 9; i++) {
        th[i] = fused_theta(&fu, i);
    }
    dtb_row((const double *)grid.buf, nf, (const double *)table.buf, nt, th,
            fu.t, 1e-3, 1);
    PyBuffer_Release(&table);
    PyBuffer_Release(&grid);
    return fused_finish(&fu);
fail:
    PyBuffer_Release(&table);
    PyBuffer_Release(&grid);
    return NULL;
}

static PyMethodDef tanh_c_methods[] = {
    {"dtb", (PyCFunction)(void (*)(void))tanh_dtb, METH_FASTCALL,
     "dtb(grid, table, theta, out, scale=1.0, accumulate=False) -> None\n\n"
     "delta T_b of the tanh model (mK) into ``out`` (times ``scale``; added when\n"
     "``accumulate``). See eorinfer/signal/tanh.py for the layout of grid and table."},
    {"loglike_fg", (PyCFunction)(void (*)(void))tanh_loglike, METH_FASTCALL,
     "loglike_fg(grid, table, basis_t, log_fg, data, inv_sigma, c0, theta) -> float\n\n"
     "Gaussian ln L of the foreground basis_t^T a (exp of it where log_fg) plus 1e-3 x\n"
     "the tanh dT_b (eorinfer_loglike.h)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef tanh_c_module = {
    PyModuleDef_HEAD_INIT,
    "_tanh_c",
    "Compiled kernel of the tanh 21 cm model (optional; eorinfer.signal.tanh falls back to "
    "numpy).",
    0,
    tanh_c_methods,
    NULL,
    NULL,
    NULL,
    NULL,
};

PyMODINIT_FUNC
PyInit__tanh_c(void)
{
    return PyModule_Create(&tanh_c_module);
}
