/* anc_cli.numerics.matmul in C doubles: the same operations in the same order as its Python
 * loop, so the same bits on any CPU. Each output
 *     out[i][j] = a[i][0] * b[0][j], then out[i][j] = out[i][j] + a[i][k] * b[k][j], k = 1, 2, ...
 * (a product and a sum, each rounded: built with -ffp-contract=off, no fused multiply-add).
 * The loop over j runs innermost, so a compiler may vectorise across outputs, never within
 * one output's sum. tests/test_numerics.py checks == against the Python loop.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include "_doubles.h"

/* matmul_into(a, b, out): out (m, n) = a (m, k) @ b (k, n), summed over k in order. */
static PyObject *matmul_into(PyObject *self, PyObject *args)
{
    PyObject *a_in, *b_in, *out_in;
    if (!PyArg_ParseTuple(args, "OOO", &a_in, &b_in, &out_in))
        return NULL;
    Py_buffer a, b, out;
    if (doubles(a_in, &a, 2, 0, "a") < 0)
        return NULL;
    if (doubles(b_in, &b, 2, 0, "b") < 0) {
        PyBuffer_Release(&a);
        return NULL;
    }
    if (doubles(out_in, &out, 2, 1, "out") < 0) {
        PyBuffer_Release(&a);
        PyBuffer_Release(&b);
        return NULL;
    }
    Py_ssize_t m = a.shape[0], k = a.shape[1], n = b.shape[1];
    if (b.shape[0] != k || out.shape[0] != m || out.shape[1] != n || k < 1) {
        PyErr_SetString(PyExc_ValueError, "matmul_into: the shapes do not match");
    } else {
        const double *x = a.buf, *y = b.buf;
        double *z = out.buf;
        for (Py_ssize_t i = 0; i < m; i++) {
            const double *row = x + i * k;
            double *target = z + i * n;
            for (Py_ssize_t j = 0; j < n; j++)
                target[j] = row[0] * y[j];
            for (Py_ssize_t p = 1; p < k; p++) {
                const double factor = row[p], *column = y + p * n;
                for (Py_ssize_t j = 0; j < n; j++)
                    target[j] = target[j] + factor * column[j];
            }
        }
    }
    PyBuffer_Release(&a);
    PyBuffer_Release(&b);
    PyBuffer_Release(&out);
    if (PyErr_Occurred())
        return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"matmul_into", matmul_into, METH_VARARGS,
     "matmul_into(a, b, out): out = a @ b for C-contiguous float64 2-d arrays, each output "
     "summed over k in order (anc_cli.numerics.matmul, the same bits)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_numerics", "anc_cli.numerics' products in C (same bits).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__numerics(void)
{
    return PyModule_Create(&module);
}
