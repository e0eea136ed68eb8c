/* A tick's chipmunk calls, each loop in one call from Python.
 *
 * steps: a control tick's physics steps (anc_cli.sim.world.World.step): for each of its
 * substeps, the wall's foot pushed and chipmunk stepped,
 *     v = cpBodyGetVelocity(foot)
 *     cpBodySetForce(foot, cpv(force - damping * (v.x - base_vx), 0))
 *     cpSpaceStep(space, dt)
 * the very chipmunk calls the Python loop makes through pymunk's cffi module, in the same
 * order, with the same doubles (built with -ffp-contract=off: no fused multiply-add), so the
 * same bits; only the Python around each call is gone (a tick is 12 steps: 24 calls).
 *
 * poses_into: the x, y and angle of chosen bodies (anc_cli.sim.bodies.PoseReader), by
 * cpBodyGetPosition and cpBodyGetAngle: the doubles chipmunk holds.
 *
 * This module links to no chipmunk of its own: pymunk's cffi module gives the functions'
 * addresses and the space's and bodies' (anc_cli.sim.bodies), and the objects that own them
 * outlive every call (the world holds them). tests/test_world.py checks the worlds it steps
 * and reads against the Python loop's, bit for bit.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

typedef struct {
    double x, y;
} Vect; /* chipmunk's cpVect (pymunk builds chipmunk with double cpFloat) */

typedef Vect (*GetVelocity)(void *body); /* and cpBodyGetPosition */
typedef double (*GetAngle)(void *body);
typedef void (*SetForce)(void *body, Vect force);
typedef void (*Step)(void *space, double dt);

/* steps(step, get_velocity, set_force, space, foot, count, dt, force, damping, base_vx):
 * the first five are addresses (ints); count substeps of dt seconds. */
static PyObject *steps(PyObject *self, PyObject *args)
{
    unsigned long long step_at, velocity_at, force_at, space_at, foot_at;
    Py_ssize_t count;
    double dt, force, damping, base_vx;
    if (!PyArg_ParseTuple(args, "KKKKKndddd", &step_at, &velocity_at, &force_at, &space_at,
                          &foot_at, &count, &dt, &force, &damping, &base_vx))
        return NULL;
    if (!step_at || !velocity_at || !force_at || !space_at || !foot_at || count < 0) {
        PyErr_SetString(PyExc_ValueError, "steps: null address or negative count");
        return NULL;
    }
    Step step = (Step)(uintptr_t)step_at;
    GetVelocity get_velocity = (GetVelocity)(uintptr_t)velocity_at;
    SetForce set_force = (SetForce)(uintptr_t)force_at;
    void *space = (void *)(uintptr_t)space_at, *foot = (void *)(uintptr_t)foot_at;
    for (Py_ssize_t i = 0; i < count; i++) {
        Vect velocity = get_velocity(foot);
        Vect push = {force - damping * (velocity.x - base_vx), 0.0};
        set_force(foot, push);
        step(space, dt);
    }
    Py_RETURN_NONE;
}

/* poses_into(get_position, get_angle, bodies, out): bodies a C-contiguous uint64 array of
 * cpBody addresses (n,), out a C-contiguous float64 array (n, 3): x, y, angle of each. */
static PyObject *poses_into(PyObject *self, PyObject *args)
{
    unsigned long long position_at, angle_at;
    PyObject *bodies_in, *out_in;
    if (!PyArg_ParseTuple(args, "KKOO", &position_at, &angle_at, &bodies_in, &out_in))
        return NULL;
    if (!position_at || !angle_at) {
        PyErr_SetString(PyExc_ValueError, "poses_into: null address");
        return NULL;
    }
    Py_buffer bodies, out;
    if (PyObject_GetBuffer(bodies_in, &bodies, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return NULL;
    if (PyObject_GetBuffer(out_in, &out, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE)
        < 0) {
        PyBuffer_Release(&bodies);
        return NULL;
    }
    if (bodies.ndim != 1 || bodies.itemsize != 8 || (strcmp(bodies.format, "Q") != 0 && strcmp(bodies.format, "L") != 0) ||
        out.ndim != 2 || out.itemsize != 8 || strcmp(out.format, "d") != 0 ||
        out.shape[0] != bodies.shape[0] || out.shape[1] != 3) {
        PyErr_SetString(PyExc_ValueError, "poses_into: bodies (n,) uint64, out (n, 3) float64");
    } else {
        GetVelocity get_position = (GetVelocity)(uintptr_t)position_at;
        GetAngle get_angle = (GetAngle)(uintptr_t)angle_at;
        const unsigned long long *body = bodies.buf;
        double *pose = out.buf;
        for (Py_ssize_t i = 0; i < bodies.shape[0]; i++, pose += 3) {
            void *handle = (void *)(uintptr_t)body[i];
            Vect position = get_position(handle);
            pose[0] = position.x;
            pose[1] = position.y;
            pose[2] = get_angle(handle);
        }
    }
    PyBuffer_Release(&bodies);
    PyBuffer_Release(&out);
    if (PyErr_Occurred())
        return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"steps", steps, METH_VARARGS,
     "steps(step, get_velocity, set_force, space, foot, count, dt, force, damping, base_vx): "
     "a control tick's physics steps, the foot pushed before each (World.step, the same "
     "bits)."},
    {"poses_into", poses_into, METH_VARARGS,
     "poses_into(get_position, get_angle, bodies, out): x, y and angle of each body "
     "(PoseReader.poses, the same doubles)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_physics", "A tick's chipmunk calls, each loop in one call.", -1,
    methods,
};

PyMODINIT_FUNC PyInit__physics(void)
{
    return PyModule_Create(&module);
}
