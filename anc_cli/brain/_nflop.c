/* The n-flop's Euler substeps (anc_cli.brain.nflop._substeps) in C doubles.
 *
 * The same operations in the same order as the Python loop, so the same bits: per substep
 * the total of the outputs left to right, then for each neuron
 *     x = minus_gain * (((excitation_i + kick_i) + y_i) - total)
 *     y_i = y_i + rate * (1 / (1 + exp(x)) - y_i)
 * with the C library's exp, the one Python's math.exp calls. Where exp(x) overflows, C gives
 * inf and the sigmoid 0, as scipy's expit does (Python raises there, and the Python loop
 * falls back to expit). Built with -ffp-contract=off: no fused multiply-add, which would round
 * once where Python rounds twice. tests/test_nflop.py checks == against the Python loop.
 *
 * For 3 or 5 neurons, this is what a tick of the n-flops costs in Python (about 15 us of a
 * 240-us tick) that numpy cannot batch: each substep reads the last one.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#define ON_STACK 1024 /* doubles: a 5-flop's tick needs 60; more go on the heap */

static int read_doubles(PyObject *seq, double *out, Py_ssize_t count, const char *what)
{
    PyObject *fast = PySequence_Fast(seq, what);
    if (fast == NULL)
        return -1;
    if (PySequence_Fast_GET_SIZE(fast) != count) {
        PyErr_Format(PyExc_ValueError, "%s: %zd numbers, expected %zd", what,
                     PySequence_Fast_GET_SIZE(fast), count);
        Py_DECREF(fast);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; i < count; i++) {
        out[i] = PyFloat_AsDouble(items[i]);
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    return 0;
}

/* The Euler substeps, in place on values (n), one substep per n kicks. */
static void run_substeps(double *values, const double *excitations, const double *kicks,
                         Py_ssize_t n, Py_ssize_t kick_count, double rate, double minus_gain)
{
    for (Py_ssize_t start = 0; start < kick_count; start += n) {
        double total = values[0]; /* left to right, as numpy sums fewer than 8 numbers */
        for (Py_ssize_t i = 1; i < n; i++)
            total += values[i];
        for (Py_ssize_t i = 0; i < n; i++) {
            double y = values[i];
            double x = minus_gain * (((excitations[i] + kicks[start + i]) + y) - total);
            double target = 1.0 / (1.0 + exp(x));
            values[i] = y + rate * (target - y);
        }
    }
}

/* A new list of the n doubles as Python floats (NULL and an error if one cannot be made). */
static PyObject *as_list(const double *values, Py_ssize_t n)
{
    PyObject *out = PyList_New(n);
    for (Py_ssize_t i = 0; out != NULL && i < n; i++) {
        PyObject *value = PyFloat_FromDouble(values[i]);
        if (value == NULL)
            Py_CLEAR(out);
        else
            PyList_SET_ITEM(out, i, value);
    }
    return out;
}

/* substeps(values, excitations, kicks, rate, minus_gain) -> list of the new values.
 * values, excitations: n floats (K + drive_i); kicks: a multiple of n, substep by substep. */
static PyObject *substeps(PyObject *self, PyObject *args)
{
    PyObject *values_in, *excitations_in, *kicks_in;
    double rate, minus_gain;
    if (!PyArg_ParseTuple(args, "OOOdd", &values_in, &excitations_in, &kicks_in, &rate,
                          &minus_gain))
        return NULL;
    Py_ssize_t n = PyObject_Length(values_in);
    Py_ssize_t kick_count = PyObject_Length(kicks_in);
    if (n < 0 || kick_count < 0)
        return NULL;
    if (n < 1 || kick_count % n != 0) {
        PyErr_Format(PyExc_ValueError, "%zd neurons and %zd kicks", n, kick_count);
        return NULL;
    }
    double stack[ON_STACK];
    Py_ssize_t needed = 2 * n + kick_count;
    double *buffer = needed <= ON_STACK ? stack : PyMem_Malloc((size_t)needed * sizeof(double));
    if (buffer == NULL)
        return PyErr_NoMemory();
    double *values = buffer, *excitations = buffer + n, *kicks = buffer + 2 * n;
    if (read_doubles(values_in, values, n, "values") < 0 ||
        read_doubles(excitations_in, excitations, n, "excitations") < 0 ||
        read_doubles(kicks_in, kicks, kick_count, "kicks") < 0) {
        if (buffer != stack)
            PyMem_Free(buffer);
        return NULL;
    }
    run_substeps(values, excitations, kicks, n, kick_count, rate, minus_gain);
    PyObject *out = as_list(values, n);
    if (buffer != stack)
        PyMem_Free(buffer);
    return out;
}

/* tick(values, k, inputs, weights, kicks, rate, minus_gain) -> list of the new values: one
 * control tick of an n-flop driven by outside inputs (anc_cli.brain.nflop.NFlop.advance):
 * the drive inputs (m,) @ weights (m, n) summed over the inputs in order
 * (anc_cli.numerics.matmul's order), each excitation K + drive_i, then the substeps. */
static PyObject *tick(PyObject *self, PyObject *args)
{
    PyObject *values_in, *inputs_in, *weights_in, *kicks_in;
    double k, rate, minus_gain;
    if (!PyArg_ParseTuple(args, "OdOOOdd", &values_in, &k, &inputs_in, &weights_in, &kicks_in,
                          &rate, &minus_gain))
        return NULL;
    Py_buffer inputs, weights;
    if (PyObject_GetBuffer(inputs_in, &inputs, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return NULL;
    if (PyObject_GetBuffer(weights_in, &weights, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyBuffer_Release(&inputs);
        return NULL;
    }
    PyObject *out = NULL;
    double stack[ON_STACK], *buffer = stack;
    Py_ssize_t n = PyObject_Length(values_in), kick_count = PyObject_Length(kicks_in);
    if (n < 0 || kick_count < 0)
        goto done;
    if (inputs.ndim != 1 || weights.ndim != 2 || inputs.itemsize != 8 ||
        weights.itemsize != 8 || strcmp(inputs.format, "d") != 0 ||
        strcmp(weights.format, "d") != 0 || inputs.shape[0] != weights.shape[0] ||
        weights.shape[1] != n || inputs.shape[0] < 1 || n < 1 || kick_count % n != 0) {
        PyErr_SetString(PyExc_ValueError, "tick: inputs (m,) float64, weights (m, n) float64, "
                                          "n values and a multiple of n kicks");
        goto done;
    }
    Py_ssize_t needed = 2 * n + kick_count;
    if (needed > ON_STACK) {
        buffer = PyMem_Malloc((size_t)needed * sizeof(double));
        if (buffer == NULL) {
            PyErr_NoMemory();
            goto done;
        }
    }
    double *values = buffer, *excitations = buffer + n, *kicks = buffer + 2 * n;
    if (read_doubles(values_in, values, n, "values") < 0 ||
        read_doubles(kicks_in, kicks, kick_count, "kicks") < 0)
        goto done;
    const double *x = inputs.buf, *w = weights.buf;
    Py_ssize_t m = inputs.shape[0];
    for (Py_ssize_t j = 0; j < n; j++)
        excitations[j] = x[0] * w[j];
    for (Py_ssize_t p = 1; p < m; p++)
        for (Py_ssize_t j = 0; j < n; j++)
            excitations[j] = excitations[j] + x[p] * w[p * n + j];
    for (Py_ssize_t j = 0; j < n; j++)
        excitations[j] = k + excitations[j];
    run_substeps(values, excitations, kicks, n, kick_count, rate, minus_gain);
    out = as_list(values, n);
done:
    if (buffer != stack)
        PyMem_Free(buffer);
    PyBuffer_Release(&inputs);
    PyBuffer_Release(&weights);
    return out;
}

static PyMethodDef methods[] = {
    {"substeps", substeps, METH_VARARGS,
     "substeps(values, excitations, kicks, rate, minus_gain) -> list: the n-flop's Euler "
     "substeps (anc_cli.brain.nflop._substeps), the same bits."},
    {"tick", tick, METH_VARARGS,
     "tick(values, k, inputs, weights, kicks, rate, minus_gain) -> list: one tick of an "
     "n-flop driven by inputs @ weights (anc_cli.brain.nflop.NFlop.advance), the same bits."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_nflop", "The n-flop's Euler substeps in C (same bits).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__nflop(void)
{
    return PyModule_Create(&module);
}
