/* anc_cli.sim.sensors.readings_of in C doubles: the same operations in the same order as its
 * numpy path, so the same bits. For segment i at (px, py, angle) and its sensor k at
 * ``across`` (one number) and ``along[k]`` in the segment's frame:
 *     cx = cos * across + px,            cy = sin * across + py
 *     x = (-sin) * along[k] + cx,        y = cos * along[k] + cy
 *     d = hypot(x - bx, y - by),  r = 1 - (d - radius) / range,  clipped to [0, 1]
 * with the C library's sin, cos and hypot (the ones math.sin, math.cos and numpy's hypot
 * call; a NaN stays NaN through the clip, as numpy's maximum and minimum keep it). Built with
 * -ffp-contract=off: no fused multiply-add. tests/test_sensors.py checks == against numpy.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include "../_doubles.h"
#include <math.h>

/* readings_into(poses, offsets, bx, by, radius, range, out): poses (n, 3), offsets (m, 2)
 * (sensor k at across = offsets[k][0], the same for all, and along = offsets[k][1]), out
 * (n * m,), sensor k of segment i at out[m * i + k]. */
static PyObject *readings_into(PyObject *self, PyObject *args)
{
    PyObject *poses_in, *offsets_in, *out_in;
    double bx, by, radius, range;
    if (!PyArg_ParseTuple(args, "OOddddO", &poses_in, &offsets_in, &bx, &by, &radius, &range,
                          &out_in))
        return NULL;
    Py_buffer poses, offsets, out;
    if (doubles(poses_in, &poses, 2, 0, "poses") < 0)
        return NULL;
    if (doubles(offsets_in, &offsets, 2, 0, "offsets") < 0) {
        PyBuffer_Release(&poses);
        return NULL;
    }
    if (doubles(out_in, &out, 1, 1, "out") < 0) {
        PyBuffer_Release(&poses);
        PyBuffer_Release(&offsets);
        return NULL;
    }
    Py_ssize_t n = poses.shape[0], m = offsets.shape[0];
    if (poses.shape[1] != 3 || offsets.shape[1] != 2 || m < 1 || out.shape[0] != n * m) {
        PyErr_SetString(PyExc_ValueError,
                        "readings_into: poses (n, 3), offsets (m, 2) and out (n * m,)");
    } else {
        const double *pose = poses.buf, *offset = offsets.buf, across = offset[0];
        double *reading = out.buf;
        for (Py_ssize_t i = 0; i < n; i++, pose += 3) {
            const double s = sin(pose[2]), c = cos(pose[2]), minus_s = -s;
            const double cx = c * across + pose[0], cy = s * across + pose[1];
            for (Py_ssize_t k = 0; k < m; k++) {
                const double along = offset[2 * k + 1];
                const double x = minus_s * along + cx, y = c * along + cy;
                double r = hypot(x - bx, y - by);
                r = r - radius;
                r = r / range;
                r = 1.0 - r;
                r = r < 0.0 ? 0.0 : r;
                *reading++ = r > 1.0 ? 1.0 : r;
            }
        }
    }
    PyBuffer_Release(&poses);
    PyBuffer_Release(&offsets);
    PyBuffer_Release(&out);
    if (PyErr_Occurred())
        return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"readings_into", readings_into, METH_VARARGS,
     "readings_into(poses, offsets, bx, by, radius, range, out): the touch readings "
     "(anc_cli.sim.sensors.readings_of, the same bits)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_sensors", "The touch sensors' readings in C (same bits).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__sensors(void)
{
    return PyModule_Create(&module);
}
