/* The layout tables handed over from Python (semantics/explore_native.py), checked. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

#include "native.h"

/* ------------------------------------------------------------------ input */

static int table(Py_buffer *views, int *n_views, PyObject *obj, const int32_t **out, Py_ssize_t *len, const char *name) {
    Py_buffer *v = &views[*n_views];
    if (PyObject_GetBuffer(obj, v, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
    (*n_views)++;
    if (v->itemsize != 4 || v->ndim != 1 || !v->format || (strcmp(v->format, "i") && strcmp(v->format, "=i"))) {
        PyErr_Format(PyExc_TypeError, "layout table %s must be an array('i')", name);
        return -1;
    }
    *out = v->buf;
    *len = v->len / 4;
    return 0;
}

static int in_range(const int32_t *a, Py_ssize_t n, int32_t lo, int32_t hi, const char *name) {
    for (Py_ssize_t i = 0; i < n; i++)
        if (a[i] < lo || a[i] >= hi) {
            PyErr_Format(PyExc_ValueError, "layout table %s: entry %zd is %d, outside [%d, %d)", name, i,
                         (int)a[i], (int)lo, (int)hi);
            return -1;
        }
    return 0;
}

static int offsets_ok(const int32_t *off, Py_ssize_t n, Py_ssize_t total, const char *name) {
    if (off[0] != 0 || off[n] != total) goto bad;
    for (Py_ssize_t i = 0; i < n; i++)
        if (off[i] > off[i + 1]) goto bad;
    return 0;
bad:
    PyErr_Format(PyExc_ValueError, "layout table %s: not the offsets of %zd rows", name, n);
    return -1;
}

/* Reads and checks the tables (every index the reactor follows is in range). */
int nlayout_load(NLayout *L, PyObject *tables, int n_ports, Py_buffer *views, int *n_views) {
    static const char *names[N_TABLES] = {"kind",   "left",  "right",  "end", "up",  "owner",
                                          "inst",   "pos",   "is_group", "term_root", "region_end",
                                          "il_off", "il",    "fa_off", "fa",  "fs_off", "fs", "fport"};
    const int32_t *t[N_TABLES];
    Py_ssize_t n[N_TABLES];
    if (!PyTuple_Check(tables) || PyTuple_GET_SIZE(tables) != N_TABLES) {
        PyErr_Format(PyExc_TypeError, "explore() takes a tuple of %d layout tables", N_TABLES);
        return -1;
    }
    for (int i = 0; i < N_TABLES; i++)
        if (table(views, n_views, PyTuple_GET_ITEM(tables, i), &t[i], &n[i], names[i]) < 0) return -1;
    Py_ssize_t size = n[0], n_inst = n[8], n_feeds = n[17];
    if (size < 1 || size > INT32_MAX / 4 || n_inst < 1 || n_inst >= (1 << 24) || n_ports < 0) {
        PyErr_SetString(PyExc_ValueError, "layout too large or empty for the native explorer");
        return -1;
    }
    for (int i = 1; i < 8; i++)
        if (n[i] != size) goto shape;
    if (n[9] != n_inst || n[10] != n_inst || n[11] != n_inst + 1 || n[13] != n_feeds + 1 || n[15] != n_feeds + 1)
        goto shape;
    if (in_range(t[0], size, K_CTRL, K_REC + 1, "kind") || in_range(t[1], size, -1, (int32_t)size, "left") ||
        in_range(t[2], size, -1, (int32_t)size, "right") || in_range(t[3], size, 1, (int32_t)size + 1, "end") ||
        in_range(t[4], size, -1, (int32_t)size, "up") || in_range(t[5], size, -1, (int32_t)n_inst, "owner") ||
        in_range(t[6], size, -1, (int32_t)n_inst, "inst") || in_range(t[8], n_inst, 0, 2, "is_group") ||
        in_range(t[9], n_inst, -1, (int32_t)size, "term_root") ||
        in_range(t[10], n_inst, -1, (int32_t)size + 1, "region_end") ||
        offsets_ok(t[11], n_inst, n[12], "il_off") || in_range(t[12], n[12], 0, (int32_t)size, "il") ||
        offsets_ok(t[13], n_feeds, n[14], "fa_off") || in_range(t[14], n[14], 0, (int32_t)size, "fa") ||
        offsets_ok(t[15], n_feeds, n[16], "fs_off") || in_range(t[16], n[16], 0, (int32_t)size, "fs") ||
        in_range(t[17], n_feeds, 0, n_ports, "fport"))
        return -1;
    for (Py_ssize_t m = 0; m < size; m++) {
        int k = t[0][m];
        int leaf = k == K_CTRL || k == K_GROUP;
        if (leaf ? t[6][m] < 0 : (t[1][m] < 0 || t[2][m] < 0)) {
            PyErr_Format(PyExc_ValueError, "layout node %zd: a %s without its %s", m, leaf ? "leaf" : "operator",
                         leaf ? "instance" : "operands");
            return -1;
        }
    }
    for (Py_ssize_t x = 0; x < n_inst; x++)
        if (t[9][x] >= 0 && t[10][x] < t[9][x]) {
            PyErr_Format(PyExc_ValueError, "layout instance %zd: its region ends before it begins", x);
            return -1;
        }
    L->size = (int32_t)size;
    L->n_inst = (int32_t)n_inst;
    L->n_ports = n_ports;
    L->n_feeds = (int32_t)n_feeds;
    L->kind = t[0], L->left = t[1], L->right = t[2], L->end = t[3], L->up = t[4], L->owner = t[5];
    L->inst = t[6], L->pos = t[7], L->is_group = t[8], L->term_root = t[9], L->region_end = t[10];
    L->il_off = t[11], L->il = t[12], L->fa_off = t[13], L->fa = t[14], L->fs_off = t[15], L->fs = t[16];
    L->fport = t[17];
    return 0;
shape:
    PyErr_SetString(PyExc_ValueError, "layout tables of inconsistent lengths");
    return -1;
}

