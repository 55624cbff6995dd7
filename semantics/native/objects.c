/* The states of the LTS as Python objects: one semantics.lts.StateInfo per annotation id,
 * shared by every state that has it, and the tuple of states.
 *
 * A StateInfo is made as its dataclass __init__ makes it: object.__new__, then
 * object.__setattr__ of each field (a frozen dataclass's __init__ does exactly that); here
 * in C because an LTS has tens of thousands of annotations and a Python loop over them
 * cost more than the exploration. Running and fed sets are frozensets of the instances'
 * paths and the ports' names, one object per set id.
 *
 * None of these objects is in a cycle: a frozenset holds strings, a StateInfo a bool, a
 * RootStatus and frozensets, and nothing they hold refers back. They are untracked by the
 * cyclic collector (as module.c's records are): at tidy-up N = 10 they are 350,000 objects,
 * and the first collection after the exploration (the young generation: all of them) cost
 * 70 ms, 3-4 % of explore(), to find nothing. */
#include <string.h>

#include "explorer.h"

/* The fields of semantics.lts.StateInfo, in its order. */
static const char *const FIELDS[6] = {"stable", "root", "running", "enabled", "blocked", "fed"};

/* The frozenset of names[i] for the members i of bits (width bytes), or NULL. Filled by
 * PySet_Add while no other code has it (the C API allows that for a new frozenset): no
 * list in between. */
static PyObject *named_set(const uint8_t *bits, size_t width, PyObject *names, PyObject *empty) {
    Py_ssize_t n = PyTuple_GET_SIZE(names);
    PyObject *out = NULL;
    for (size_t i = 0; i < 8 * width && (Py_ssize_t)i < n; i++) {
        if (!(bits[i >> 3] >> (i & 7) & 1)) continue;
        if (!out && !(out = PyFrozenSet_New(NULL))) return NULL;
        if (PySet_Add(out, PyTuple_GET_ITEM(names, (Py_ssize_t)i)) < 0) {
            Py_DECREF(out);
            return NULL;
        }
    }
    if (!out) {
        Py_INCREF(empty);
        out = empty;
    } else {
        PyObject_GC_UnTrack(out); /* strings only: in no cycle (see above) */
    }
    return out;
}

/* The frozenset of names[ids[0 .. n)], or NULL (filled as named_set fills its sets). */
static PyObject *listed_set(const int32_t *ids, int32_t n, PyObject *names, PyObject *empty) {
    if (n == 0) {
        Py_INCREF(empty);
        return empty;
    }
    PyObject *out = PyFrozenSet_New(NULL);
    for (int32_t i = 0; out && i < n; i++)
        if (PySet_Add(out, PyTuple_GET_ITEM(names, ids[i])) < 0) Py_CLEAR(out);
    if (out) PyObject_GC_UnTrack(out); /* strings only: in no cycle (see above) */
    return out;
}

/* The set of id k of t (made once, kept in cache[k]); a borrowed reference, or NULL. */
static PyObject *cached_set(PyObject **cache, const Interner *t, int32_t k, PyObject *names, PyObject *empty) {
    if (!cache[k]) cache[k] = named_set(interner_at(t, (size_t)k), t->width, names, empty);
    return cache[k];
}

/* StateInfo(*values), as its __init__ would make it; a new reference, or NULL. */
static PyObject *state_info(PyTypeObject *cls, PyObject *const fields[6], PyObject *const values[6],
                            PyObject *no_args) {
    PyObject *obj = PyBaseObject_Type.tp_new(cls, no_args, NULL);
    for (int i = 0; obj && i < 6; i++)
        if (PyObject_GenericSetAttr(obj, fields[i], values[i]) < 0) Py_CLEAR(obj);
    if (obj) PyObject_GC_UnTrack(obj); /* its fields refer to nothing that refers back (see above) */
    return obj;
}

static void release(PyObject **objs, size_t n) {
    if (!objs) return;
    for (size_t i = 0; i < n; i++) Py_XDECREF(objs[i]);
    PyMem_Free(objs);
}

PyObject *explorer_states(const Explorer *e, PyObject *objects) {
    PyTypeObject *cls;
    PyObject *statuses, *names, *ports;
    if (!PyArg_ParseTuple(objects, "O!O!O!O!:objects", &PyType_Type, &cls, &PyTuple_Type, &statuses, &PyTuple_Type,
                          &names, &PyTuple_Type, &ports))
        return NULL;
    if (PyTuple_GET_SIZE(statuses) != 4 || PyTuple_GET_SIZE(names) != e->lay.n_inst ||
        PyTuple_GET_SIZE(ports) != e->lay.n_ports) {
        PyErr_SetString(PyExc_ValueError, "explore(): objects must be (StateInfo, 4 root statuses, the instances' "
                                          "paths, the ports' names) of this layout");
        return NULL;
    }
    size_t n_info = e->info_meta.n / 4;
    PyObject *fields[6] = {NULL}, *no_args = PyTuple_New(0), *empty = PyFrozenSet_New(NULL), *out = NULL;
    PyObject **runs = PyMem_Calloc(e->runs.n + 1, sizeof(PyObject *));
    PyObject **feds = PyMem_Calloc(e->feds.n + 1, sizeof(PyObject *));
    PyObject **infos = PyMem_Calloc(n_info + 1, sizeof(PyObject *));
    int ok = no_args && empty && runs && feds && infos;
    if (empty) PyObject_GC_UnTrack(empty);
    for (int i = 0; ok && i < 6; i++) ok = (fields[i] = PyUnicode_InternFromString(FIELDS[i])) != NULL;
    if (!ok && !PyErr_Occurred()) PyErr_NoMemory();
    for (size_t k = 0; ok && k < n_info; k++) {
        const int32_t *m = e->info_meta.v + 4 * k, *st = e->info_sets.v + 4 * k;
        PyObject *running = cached_set(runs, &e->runs, m[2], names, empty);
        PyObject *enabled = NULL, *blocked = NULL, *fed = empty;
        if (!running) break;
        if (m[0]) {
            fed = cached_set(feds, &e->feds, m[3], ports, empty);
            enabled = listed_set(e->sets.v + st[0], st[1], names, empty);
            blocked = listed_set(e->sets.v + st[2], st[3], names, empty);
        } else {
            Py_INCREF(empty), Py_INCREF(empty);
            enabled = blocked = empty;
        }
        if (fed && enabled && blocked) {
            PyObject *values[6] = {m[0] ? Py_True : Py_False, PyTuple_GET_ITEM(statuses, m[1]), running, enabled,
                                   blocked, fed};
            infos[k] = state_info(cls, fields, values, no_args);
        }
        Py_XDECREF(enabled);
        Py_XDECREF(blocked);
        ok = infos[k] != NULL;
    }
    if (ok) out = PyTuple_New((Py_ssize_t)e->state_info.n);
    for (size_t i = 0; out && i < e->state_info.n; i++) {
        PyObject *x = infos[e->state_info.v[i]];
        Py_INCREF(x);
        PyTuple_SET_ITEM(out, (Py_ssize_t)i, x);
    }
    /* No cycle passes through the tuple (its StateInfos never refer to it), and walking its
     * millions of items was most of the first collection after a large exploration. */
    if (out) PyObject_GC_UnTrack(out);
    for (int i = 0; i < 6; i++) Py_XDECREF(fields[i]);
    Py_XDECREF(no_args);
    Py_XDECREF(empty);
    release(runs, e->runs.n);
    release(feds, e->feds.n);
    release(infos, n_info);
    return out;
}
