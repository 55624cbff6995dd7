/* The state of one native exploration (explore.c), shared with the module glue (module.c). */
#ifndef DCA_EXPLORER_H
#define DCA_EXPLORER_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "native.h"

/* The reactions of one stable state's events, kept between expand's two passes. */
typedef struct {
    IVec meta;     /* per event: 11 ints (see expand) */
    IVec labels;   /* their labels, triples */
    IVec records;  /* their preemption then concurrent-start triples */
    BVec configs;  /* the configurations they ended in, packed */
} Batch;

typedef struct {
    NLayout lay;
    Reactor r;
    Py_buffer views[N_TABLES];
    int n_views;
    PyObject *flags, *progress;
    size_t run_w, fed_w;
    Interner configs;       /* stable configurations, packed (native.h); id: stable index, value: state */
    IVec st_info;           /* per stable index: its info id (its state: the value beside it) */
    Interner runs;          /* running sets (bitsets over instances) */
    Interner feds;          /* fed ports (bitsets over port ids) */
    Interner chain_keys;    /* (root status, running set) of chain states; value: info id */
    IntMap flags_of;        /* fed * n_inst + instance → controller_flags */
    Interner stable_keys;   /* (root, fed, running set bits) of stable states; value: info id */
    IVec info_meta;         /* per info id: stable?, root, run, fed (-1: a chain state's) */
    IVec info_ev;           /* per info id: first event, count */
    IVec info_sets;         /* per info id: first enabled, count, first blocked, count */
    IVec info_next;         /* per info id of a chain state: a label code (kind * n_inst + instance, -1: none)
                             * and the info id of the chain state that label leads to from it */
    IVec events;            /* triples: instance, ok, info of the chain state after it (-1: not yet met) */
    IVec sets;              /* instances: the enabled and the blocked sets */
    int32_t *lab_id;        /* (kind, instance) → label id, -1 before its first use */
    IVec labs;              /* per label id: kind, instance */
    IVec state_info;        /* per state: info id */
    IVec src, dst, label, pos;
    BVec world;
    IVec preempt;           /* pairs: transition, 2 * node + winner */
    IVec concurrent;        /* triples: transition, instance, position */
    uint8_t *cur;           /* the configuration being expanded */
    uint8_t *walk;          /* a chain key: the root status (8 bytes), then the running set */
    uint8_t *bits;          /* scratch bitset */
    uint8_t *packed;        /* the first reaction's configuration, packed */
    uint8_t *skey;          /* a stable key: root and fed (int32 each), then the running set */
    Batch batch;
} Explorer;

/* -1 with MemoryError set. */
#define NOMEM() (PyErr_NoMemory(), -1)

/* Reads the layout tables and sets e up (e zeroed first); -1 with an exception set. */
int explorer_setup(Explorer *e, PyObject *tables, int n_ports);
/* Explores; *complete says whether no state limit stopped it. -1 with an exception set. */
int explorer_run(Explorer *e, Py_ssize_t max_states, int *complete);
/* Frees what e holds (whatever point setup or the run reached). */
void explorer_free(Explorer *e);
/* The bytes of the engine's own tables, and of the LTS arrays it returns. */
size_t explorer_table_bytes(const Explorer *e);
size_t explorer_output_bytes(const Explorer *e);
/* The states of the explored LTS (objects.c): objects is (StateInfo, the root statuses by
 * code, the instances' paths, the ports' names); a new tuple, or NULL with an exception. */
PyObject *explorer_states(const Explorer *e, PyObject *objects);

#endif
