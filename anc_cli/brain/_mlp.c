/* anc_cli.brain.mlp.forward in C doubles, for one input or a batch: the same operations in
 * the same order as the Python path, so the same bits on any CPU. Layer by layer,
 *     z[j] = a[0] * W[0][j], then z[j] = z[j] + a[k] * W[k][j], k = 1, 2, ...  (numerics.matmul)
 *     z[j] = z[j] + b[j]
 *     a'[j] = 1 / (1 + exp(-z[j]))                                             (scipy's expit)
 * with the C library's exp, the one scipy's expit calls (exp(-z) overflowing to inf gives 0,
 * as expit does). Built with -ffp-contract=off: no fused multiply-add. tests/test_mlp.py
 * checks == against the Python path.
 *
 * For the controller's nets (48 -> 8 -> 1, 48 -> 24 -> 16, 16 -> 9 -> 16) the Python path's
 * cost is numpy's per-call overhead (five calls a layer), not the arithmetic.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include "../_doubles.h"
#include <math.h>

#define ON_STACK 512 /* doubles of hidden activations kept on the stack; more on the heap */

/* One layer for one sample: out (n,) = expit(a (k,) @ w (k, n) + b (n,)). */
static void layer(const double *a, const double *w, const double *b, Py_ssize_t k,
                  Py_ssize_t n, double *out)
{
    for (Py_ssize_t j = 0; j < n; j++)
        out[j] = a[0] * w[j];
    for (Py_ssize_t p = 1; p < k; p++) {
        const double factor = a[p], *row = w + p * n;
        for (Py_ssize_t j = 0; j < n; j++)
            out[j] = out[j] + factor * row[j];
    }
    for (Py_ssize_t j = 0; j < n; j++) {
        double z = out[j] + b[j];
        out[j] = 1.0 / (1.0 + exp(-z));
    }
}

/* forward_into(x, weights, biases, out): x (samples, inputs), weights and biases the
 * layers' lists, out (samples, outputs). */
static PyObject *forward_into(PyObject *self, PyObject *args)
{
    PyObject *x_in, *weights_in, *biases_in, *out_in;
    if (!PyArg_ParseTuple(args, "OO!O!O", &x_in, &PyList_Type, &weights_in, &PyList_Type,
                          &biases_in, &out_in))
        return NULL;
    Py_ssize_t layers = PyList_GET_SIZE(weights_in);
    if (layers < 1 || layers > 16 || PyList_GET_SIZE(biases_in) != layers) {
        PyErr_SetString(PyExc_ValueError, "forward_into: 1 to 16 layers, a bias each");
        return NULL;
    }
    Py_buffer x, out, w[16], b[16];
    Py_ssize_t got = 0, widest = 0;
    PyObject *result = NULL;
    double stack[2 * ON_STACK], *scratch = stack;
    if (doubles(x_in, &x, 2, 0, "x") < 0)
        return NULL;
    if (doubles(out_in, &out, 2, 1, "out") < 0) {
        PyBuffer_Release(&x);
        return NULL;
    }
    Py_ssize_t samples = x.shape[0], width = x.shape[1];
    for (; got < layers; got++) {
        if (doubles(PyList_GET_ITEM(weights_in, got), &w[got], 2, 0, "a weight") < 0)
            goto done;
        if (doubles(PyList_GET_ITEM(biases_in, got), &b[got], 1, 0, "a bias") < 0) {
            PyBuffer_Release(&w[got]);
            goto done;
        }
        Py_ssize_t n = w[got].shape[1];
        if (w[got].shape[0] != width || b[got].shape[0] != n || width < 1) {
            PyErr_SetString(PyExc_ValueError, "forward_into: the layers' shapes do not chain");
            got++;
            goto done;
        }
        width = n;
        if (n > widest)
            widest = n;
    }
    if (out.shape[0] != samples || out.shape[1] != width) {
        PyErr_SetString(PyExc_ValueError, "forward_into: out does not fit");
        goto done;
    }
    if (widest > ON_STACK) {
        scratch = PyMem_Malloc(2 * (size_t)widest * sizeof(double));
        if (scratch == NULL) {
            PyErr_NoMemory();
            goto done;
        }
    }
    for (Py_ssize_t s = 0; s < samples; s++) {
        const double *a = (const double *)x.buf + s * x.shape[1];
        double *ping = scratch, *pong = scratch + widest;
        for (Py_ssize_t l = 0; l < layers; l++) {
            double *target = l == layers - 1 ? (double *)out.buf + s * width : ping;
            layer(a, w[l].buf, b[l].buf, w[l].shape[0], w[l].shape[1], target);
            a = target;
            double *swap = ping;
            ping = pong;
            pong = swap;
        }
    }
    result = Py_None;
    Py_INCREF(result);
done:
    if (scratch != stack)
        PyMem_Free(scratch);
    for (Py_ssize_t l = 0; l < got; l++) {
        PyBuffer_Release(&w[l]);
        PyBuffer_Release(&b[l]);
    }
    PyBuffer_Release(&x);
    PyBuffer_Release(&out);
    return result;
}

static PyMethodDef methods[] = {
    {"forward_into", forward_into, METH_VARARGS,
     "forward_into(x, weights, biases, out): out = the sigmoid net's outputs for the rows of "
     "x (anc_cli.brain.mlp.forward, the same bits)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_mlp", "The sigmoid net's forward pass in C (same bits).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__mlp(void)
{
    return PyModule_Create(&module);
}
