/* The C twins' one way to take a numpy array: a C-contiguous float64 buffer of ``ndim``
 * dimensions (writable if asked), or ValueError naming ``what``. Included by each extension
 * (anc_cli/_numerics.c, brain/_mlp.c, sim/_sensors.c); static, so each has its own copy. */
#ifndef ANC_DOUBLES_H
#define ANC_DOUBLES_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

static int doubles(PyObject *obj, Py_buffer *view, int ndim, int writable, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0)
        return -1;
    if (view->ndim != ndim || view->itemsize != 8 || view->format == NULL ||
        strcmp(view->format, "d") != 0) {
        PyErr_Format(PyExc_ValueError, "%s: a C-contiguous %d-d float64 array", what, ndim);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

#endif
