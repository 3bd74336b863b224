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

#endif
