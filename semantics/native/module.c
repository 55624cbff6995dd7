/* The CPython module semantics._explore_native: explore() runs an exploration (explore.c)
 * and hands its arrays to Python without a copy, with the states already objects
 * (objects.c); instances() makes the preemption records, also too many for a Python loop
 * (semantics/explore_native.py). */
#include <string.h>

#include "explorer.h"

/* A read-only buffer that owns malloc'd memory: the engine's arrays go to Python without a
 * copy (an LTS of millions of transitions is tens of megabytes, and each fresh page costs a
 * fault), and are freed when the last view of them is released. */
typedef struct {
    PyObject_HEAD
    void *data;
    Py_ssize_t len;
    size_t cap; /* the bytes the block was grown to (mem_free) */
} Owned;

static int owned_getbuffer(PyObject *self, Py_buffer *view, int flags) {
    Owned *o = (Owned *)self;
    return PyBuffer_FillInfo(view, self, o->data, o->len, 1, flags);
}

static void owned_dealloc(PyObject *self) {
    mem_free(((Owned *)self)->data, ((Owned *)self)->cap);
    PyObject_Free(self);
}

static PyBufferProcs owned_as_buffer = {owned_getbuffer, NULL};

static PyTypeObject OwnedType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "semantics._explore_native.Owned",
    .tp_basicsize = sizeof(Owned),
    .tp_dealloc = owned_dealloc,
    .tp_as_buffer = &owned_as_buffer,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Bytes of the native explorer's output (the buffer protocol only).",
};

/* The n bytes at *data (a block grown to cap bytes) as an Owned buffer, which takes the
 * block over (*data becomes NULL). */
static PyObject *own(void **data, size_t n, size_t cap) {
    Owned *o = PyObject_New(Owned, &OwnedType);
    if (!o) return NULL;
    if (!*data) *data = malloc(cap = 1); /* an empty vector: a valid pointer all the same */
    if (!*data) {
        PyObject_Free(o);
        return PyErr_NoMemory();
    }
    o->data = *data;
    o->len = (Py_ssize_t)n;
    o->cap = cap;
    *data = NULL;
    return (PyObject *)o;
}

static PyObject *as_bytes(IVec *a) {
    PyObject *o = own((void **)&a->v, a->n * 4, a->cap * 4);
    if (o) a->n = a->cap = 0;
    return o;
}

static PyObject *world_bytes(BVec *a) {
    PyObject *o = own((void **)&a->v, a->n, a->cap);
    if (o) a->n = a->cap = 0;
    return o;
}

static PyObject *result_dict(Explorer *e, int complete, PyObject *states) {
    Py_ssize_t tables = (Py_ssize_t)explorer_table_bytes(e), output = (Py_ssize_t)explorer_output_bytes(e);
    return Py_BuildValue("{s:O,s:N,s:N,s:N,s:N,s:N,s:N,s:N,s:N,s:N,s:n,s:n,s:n}", "complete",
                         complete ? Py_True : Py_False, "states", states, "src", as_bytes(&e->src), "dst",
                         as_bytes(&e->dst), "label", as_bytes(&e->label), "pos", as_bytes(&e->pos), "world",
                         world_bytes(&e->world), "labels", as_bytes(&e->labs), "preempt", as_bytes(&e->preempt),
                         "concurrent", as_bytes(&e->concurrent), "stable", (Py_ssize_t)e->configs.n,
                         "table_bytes", tables, "output_bytes", output);
}

/* The result of an exploration: the dict semantics/explore_native.py reads. */
static PyObject *result(Explorer *e, int complete, PyObject *objects) {
    PyObject *states = explorer_states(e, objects);
    return states ? result_dict(e, complete, states) : NULL;
}

/* The exception that stopped an exploration (a callback's, or a signal handler's: Ctrl-C,
 * the memory limit) says how many states the engine held then, as its states_held. */
static void note_states_held(size_t states) {
    PyObject *type, *value, *tb;
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    if (value) {
        PyObject *n = PyLong_FromSize_t(states);
        if (!n || PyObject_SetAttrString(value, "states_held", n) < 0) PyErr_Clear();
        Py_XDECREF(n);
    }
    if (tb && value) PyException_SetTraceback(value, tb);
    PyErr_Restore(type, value, tb);
}

static PyObject *py_explore(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *tables, *flags, *progress, *objects;
    int n_ports;
    Py_ssize_t max_states;
    if (!PyArg_ParseTuple(args, "OiOnOO!:explore", &tables, &n_ports, &flags, &max_states, &progress, &PyTuple_Type,
                          &objects))
        return NULL;
    if (!PyCallable_Check(flags) || (progress != Py_None && !PyCallable_Check(progress))) {
        PyErr_SetString(PyExc_TypeError, "explore(): flags and progress must be callables (progress may be None)");
        return NULL;
    }
    Explorer e;
    memset(&e, 0, sizeof e);
    e.flags = flags;
    e.progress = progress;
    int complete = 0;
    PyObject *out = NULL;
    if (explorer_setup(&e, tables, n_ports) == 0 && explorer_run(&e, max_states, &complete) == 0) out = result(&e, complete, objects);
    if (!out) note_states_held(e.state_info.n);
    explorer_free(&e);
    return out;
}

/* instances(cls, name, templates, pairs): a tuple of cls instances, one per int32 pair
 * (value, template) of pairs, each made as a frozen dataclass's __init__ makes it when
 * templates hold its other fields: object.__new__(cls), then object.__setattr__ of name
 * (the value) and of each field of dict templates[template], in the dict's order (the
 * records of an LTS: one per stable state, too many to make through __init__). Set that
 * way, in the order __init__ sets them, the fields go into the instance's shared-key value
 * array (CPython 3.11+): no dict per record. The instances are left untracked by the cyclic
 * collector: a frozen record whose fields (an int and the templates' values) never refer
 * back to it is in no cycle, and walking them (1.1 million objects at tidy-up N = 10) was a
 * large part of every collection after an exploration. */
static PyObject *py_instances(PyObject *self, PyObject *args) {
    (void)self;
    PyTypeObject *cls;
    PyObject *name, *templates, *empty = NULL, *out = NULL;
    Py_buffer pairs;
    if (!PyArg_ParseTuple(args, "O!UO!y*:instances", &PyType_Type, &cls, &name, &PyList_Type, &templates, &pairs))
        return NULL;
    Py_ssize_t n = pairs.len / 8, m = PyList_GET_SIZE(templates);
    const int32_t *p = pairs.buf;
    empty = PyTuple_New(0);
    if (!empty) goto done;
    out = PyTuple_New(n);
    for (Py_ssize_t i = 0; out && i < n; i++) {
        PyObject *t = p[2 * i + 1] >= 0 && p[2 * i + 1] < m ? PyList_GET_ITEM(templates, p[2 * i + 1]) : NULL;
        if (!t || !PyDict_Check(t)) {
            PyErr_Format(PyExc_IndexError, "instances(): pair %zd names no template dict", i);
            Py_CLEAR(out);
            break;
        }
        PyObject *obj = PyBaseObject_Type.tp_new(cls, empty, NULL);
        PyObject *v = PyLong_FromLong(p[2 * i]);
        int bad = !obj || !v || PyObject_GenericSetAttr(obj, name, v) < 0;
        Py_XDECREF(v);
        PyObject *key, *value;
        for (Py_ssize_t pos = 0; !bad && PyDict_Next(t, &pos, &key, &value);)
            bad = PyObject_GenericSetAttr(obj, key, value) < 0;
        if (bad) {
            Py_XDECREF(obj);
            Py_CLEAR(out);
            break;
        }
        PyObject_GC_UnTrack(obj); /* no cycle passes through a record (see above) */
        PyTuple_SET_ITEM(out, i, obj);
    }
done:
    Py_XDECREF(empty);
    PyBuffer_Release(&pairs);
    return out;
}

static PyMethodDef methods[] = {
    {"explore", py_explore, METH_VARARGS,
     "explore(tables, n_ports, flags, max_states, progress, objects) -> dict: the LTS of a layout "
     "(see semantics/explore_native.py)."},
    {"instances", py_instances, METH_VARARGS,
     "instances(cls, name, templates, pairs) -> tuple: records made from (value, template) int32 pairs."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "semantics._explore_native",
    "The native flat explorer (semantics/native/); use it through semantics.explore_native.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__explore_native(void) {
    if (PyType_Ready(&OwnedType) < 0) return NULL;
    return PyModule_Create(&module);
}
