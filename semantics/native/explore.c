/* The breadth-first exploration of semantics/explore.py in C (module.c makes it the module
 * semantics._explore_native; the Python side is semantics/explore_native.py).
 *
 * explorer_run explores the LTS of one layout exactly as semantics.explore.explore does: the same state numbering (state 0 the idle
 * root, chain states in chain order, a stable state numbered when first met), the same
 * transitions in the same order, the same records, the same state limit, into integer
 * arrays; the wrapper makes the Python objects.
 *
 * Per state it returns an *info id*: states with equal annotations share one. A chain
 * state's annotation is (root status, running set); a stable state's is (root status,
 * running set, fed inputs) with the enabled and blocked controllers and the controller
 * events these imply. Which events a running controller has is asked of the Python callback
 * flags(instance, fed-set id, fed ports) — semantics.enabled.controller_events, the one
 * statement of the rule — once per (instance, fed set); stable_info composes the answers
 * in the order of semantics.enabled.stable_events. Running sets are tracked along each
 * chain from its labels (start adds, every other label removes), as both Python explorers
 * do.
 */
#include <string.h>

#include "explorer.h"

/* ------------------------------------------------------------------ interning */

/* The id of label (kind, x), numbered in order of first use (TransitionTable.of's order). */
static inline int32_t label_id(Explorer *e, int kind, int32_t x) {
    int32_t *slot = &e->lab_id[(size_t)kind * (size_t)e->lay.n_inst + (size_t)x];
    if (*slot < 0) {
        if (ivec_reserve(&e->labs, 2) < 0) return NOMEM();
        *slot = (int32_t)(e->labs.n / 2);
        IVEC_PUT(&e->labs, kind);
        IVEC_PUT(&e->labs, x);
    }
    return *slot;
}

/* A new annotation: stable or not, root status, running set, fed set (-1 for a chain
 * state); its events and its enabled and blocked sets start empty. */
static int32_t new_info(Explorer *e, int stable, int root, int32_t run, int32_t fed) {
    if (ivec_reserve(&e->info_meta, 4) < 0 || ivec_reserve(&e->info_ev, 2) < 0 || ivec_reserve(&e->info_sets, 4) < 0 ||
        ivec_reserve(&e->info_next, 2) < 0)
        return NOMEM();
    int32_t id = (int32_t)(e->info_meta.n / 4);
    IVEC_PUT(&e->info_meta, stable);
    IVEC_PUT(&e->info_meta, root);
    IVEC_PUT(&e->info_meta, run);
    IVEC_PUT(&e->info_meta, fed);
    IVEC_PUT(&e->info_ev, e->events.n / 3);
    IVEC_PUT(&e->info_ev, 0);
    for (int i = 0; i < 4; i++) IVEC_PUT(&e->info_sets, 0);
    IVEC_PUT(&e->info_next, -1);
    IVEC_PUT(&e->info_next, -1);
    return id;
}

/* The id of running set bits. */
static int32_t run_id(Explorer *e, const uint8_t *bits) {
    int is_new;
    int64_t id = interner_intern(&e->runs, bits, &is_new);
    return id < 0 || id > INT32_MAX ? NOMEM() : (int32_t)id;
}

/* The info id of the chain state e->walk (root status, running set). */
static int32_t chain_info(Explorer *e) {
    int is_new;
    int64_t k = interner_intern(&e->chain_keys, e->walk, &is_new);
    if (k < 0) return NOMEM();
    if (!is_new) return interner_value(&e->chain_keys, (size_t)k);
    int32_t run = run_id(e, e->walk + 8);
    if (run < 0) return -1;
    int32_t info = new_info(e, 0, e->walk[0], run, -1);
    if (info < 0) return -1;
    interner_set_value(&e->chain_keys, (size_t)k, info);
    return info;
}

/* The members of a bitset as a tuple of ints. */
static PyObject *members(const uint8_t *bits, size_t width) {
    PyObject *out = PyList_New(0);
    if (!out) return NULL;
    for (size_t i = 0; i < 8 * width; i++)
        if (bits[i >> 3] >> (i & 7) & 1) {
            PyObject *n = PyLong_FromSize_t(i);
            if (!n || PyList_Append(out, n) < 0) {
                Py_XDECREF(n);
                Py_DECREF(out);
                return NULL;
            }
            Py_DECREF(n);
        }
    PyObject *t = PyList_AsTuple(out);
    Py_DECREF(out);
    return t;
}

enum { F_DONE = 1, F_FAIL = 2, F_BLOCKED = 4 };

/* semantics.enabled.controller_events(x, fed) as F_* bits: the Python callback, once per
 * (instance, fed set). */
static int controller_flags(Explorer *e, int32_t x, int32_t fed) {
    int64_t key = (int64_t)fed * e->lay.n_inst + x;
    int32_t v = intmap_get(&e->flags_of, key);
    if (v >= 0) return v;
    PyObject *fm = members(interner_at(&e->feds, (size_t)fed), e->fed_w);
    PyObject *res = fm ? PyObject_CallFunction(e->flags, "iiO", (int)x, (int)fed, fm) : NULL;
    Py_XDECREF(fm);
    if (!res) return -1;
    int done, fail, blocked;
    int ok = PyArg_ParseTuple(res, "ppp", &done, &fail, &blocked);
    Py_DECREF(res);
    if (!ok) {
        PyErr_SetString(PyExc_TypeError, "flags() must return (done, fail, blocked), as controller_events does");
        return -1;
    }
    v = (done ? F_DONE : 0) | (fail ? F_FAIL : 0) | (blocked ? F_BLOCKED : 0);
    return intmap_put(&e->flags_of, key, v) < 0 ? NOMEM() : v;
}

/* The info id of a stable state (root, running set bits, fed), new on first sight (the
 * running set is interned then: keyed by its bits, a stable state met again costs one
 * lookup, not two):
 * semantics.enabled.stable_events over the running instances in pre-order (their index
 * order), each decided by controller_flags — a running controller that may do done is
 * enabled and has the event done, one that may end but lacks an input is blocked, and one
 * that may fail has the event fail; the events only while the root runs (annotate). */
static int32_t stable_info(Explorer *e, int root, const uint8_t *bits, int32_t fed) {
    int32_t head[2] = {root, fed};
    memcpy(e->skey, head, sizeof head);
    memcpy(e->skey + sizeof head, bits, e->run_w);
    int is_new;
    int64_t k = interner_intern(&e->stable_keys, e->skey, &is_new);
    if (k < 0) return NOMEM();
    if (!is_new) return interner_value(&e->stable_keys, (size_t)k);
    int32_t run = run_id(e, bits);
    if (run < 0) return -1;
    int32_t info = new_info(e, 1, root, run, fed);
    if (info < 0) return info;
    interner_set_value(&e->stable_keys, (size_t)k, info);
    size_t en0 = e->sets.n;
    IVec blocked = {0};
    int failed = 0;
    for (int32_t x = 0; x < e->lay.n_inst && !failed; x++) {
        if (!(interner_at(&e->runs, (size_t)run)[x >> 3] >> (x & 7) & 1)) continue;
        int f = controller_flags(e, x, fed);
        if (f < 0) {
            failed = 1;
            break;
        }
        if (ivec_reserve(&e->events, 6) < 0 || ivec_reserve(&e->sets, 1) < 0 || ivec_reserve(&blocked, 1) < 0) {
            failed = NOMEM();
            break;
        }
        if (f & F_DONE) {
            IVEC_PUT(&e->sets, x);
            if (root == ST_RUNNING) IVEC_PUT(&e->events, x), IVEC_PUT(&e->events, 1), IVEC_PUT(&e->events, -1);
        } else if (f & F_BLOCKED) {
            IVEC_PUT(&blocked, x);
        }
        if ((f & F_FAIL) && root == ST_RUNNING) IVEC_PUT(&e->events, x), IVEC_PUT(&e->events, 0), IVEC_PUT(&e->events, -1);
    }
    size_t en_n = e->sets.n - en0, bl_n = blocked.n;
    if (!failed && ivec_reserve(&e->sets, bl_n) < 0) failed = NOMEM();
    if (!failed && blocked.n) {
        memcpy(e->sets.v + e->sets.n, blocked.v, blocked.n * sizeof(int32_t));
        e->sets.n += blocked.n;
    }
    ivec_free(&blocked);
    if (failed) return -1;
    int32_t *ev = e->info_ev.v + 2 * info;
    ev[1] = (int32_t)(e->events.n / 3) - ev[0];
    int32_t *st = e->info_sets.v + 4 * info;
    st[0] = (int32_t)en0, st[1] = (int32_t)en_n, st[2] = (int32_t)(en0 + en_n), st[3] = (int32_t)bl_n;
    return info;
}

static int any_running(const uint8_t *packed, const int32_t *leaves, int32_t from, int32_t to) {
    for (int32_t k = from; k < to; k++)
        if (packed_status(packed, leaves[k]) == ST_RUNNING) return 1;
    return 0;
}

/* Layout.fed: the ports some live connection feeds in (packed) config s, interned. */
static int32_t fed_of(Explorer *e, const uint8_t *s) {
    const NLayout *L = &e->lay;
    memset(e->bits, 0, e->fed_w);
    for (int32_t f = 0; f < L->n_feeds; f++) {
        int32_t p = L->fport[f];
        if (e->bits[p >> 3] >> (p & 7) & 1) continue;
        if (any_running(s, L->fa, L->fa_off[f], L->fa_off[f + 1]) &&
            any_running(s, L->fs, L->fs_off[f], L->fs_off[f + 1]))
            e->bits[p >> 3] |= (uint8_t)(1u << (p & 7));
    }
    int is_new;
    int64_t id = interner_intern(&e->feds, e->bits, &is_new);
    return id < 0 || id > INT32_MAX ? NOMEM() : (int32_t)id;
}

/* The state of stable configuration s (packed), new (numbered next) on first sight; bits is
 * the running set the chain leading here tracked, hash the configuration's interner_hash. */
static int32_t stable(Explorer *e, const uint8_t *s, uint32_t hash, const uint8_t *bits) {
    int is_new;
    int64_t id = interner_intern_h(&e->configs, s, hash, &is_new);
    if (id < 0 || id > INT32_MAX) return NOMEM();
    if (!is_new) return interner_value(&e->configs, (size_t)id);
    int32_t sid = (int32_t)e->state_info.n;
    int32_t fed = fed_of(e, s);
    if (fed < 0) return -1;
    int32_t info = stable_info(e, packed_status(s, 0), bits, fed);
    if (info < 0) return -1;
    if (ivec_reserve(&e->st_info, 1) < 0 || ivec_reserve(&e->state_info, 1) < 0)
        return NOMEM();
    interner_set_value(&e->configs, (size_t)id, sid);
    IVEC_PUT(&e->st_info, info);
    IVEC_PUT(&e->state_info, info);
    return sid;
}

/* ------------------------------------------------------------------ chains */

/* One reaction as add_chain reads it: its labels, records and result (the reactor's own
 * buffers for the first reaction; copies in the batch of expand for the others). */
typedef struct {
    const int32_t *labels, *preempt, *concurrent; /* triples */
    size_t n_labels, n_preempt, n_concurrent;     /* in triples */
    const uint8_t *s;                             /* the configuration it ended in */
    int rx;
    int32_t cycle_start;
    uint32_t hc; /* interner_hash of s */
} Reaction;

/* Step j of a chain into the chain key e->walk (the root status, then the running set):
 * the controller event on x when j < offset, else label j - offset of labels. A start
 * adds its instance to the running set and every other label removes it; a label of the
 * root instance (0) sets the root status (Builder.chain_states). */
static inline void walk_step(Explorer *e, size_t j, int offset, int32_t x, const int32_t *labels) {
    uint8_t *bits = e->walk + 8;
    int32_t y = x;
    int add = 0;
    if ((int)j >= offset) {
        const int32_t *lab = labels + 3 * (j - (size_t)offset);
        y = lab[1];
        add = lab[0] == L_START;
        if (y == 0) e->walk[0] = (uint8_t)(add ? ST_RUNNING : lab[0] == L_DONE ? ST_OK : ST_FAILED);
    }
    if (add) bits[y >> 3] |= (uint8_t)(1u << (y & 7));
    else bits[y >> 3] &= (uint8_t)~(1u << (y & 7));
}

/* Appends the chain from state src: the controller event number ev of e->events — (x, ok)
 * at position evpos — first when ev ≥ 0 (Builder.expand), else only the first reaction
 * (Builder.chain); then the labels of reaction rv. root and run: the root status and
 * running set in src. The preemption and concurrent-start records come first, with the
 * index of the chain's first transition, as Builder.records adds them. */
static int add_chain(Explorer *e, int32_t src, int32_t ev, int32_t x, int ok, int32_t evpos, const Reaction *rv,
                     int root, int32_t run) {
    int has_event = ev >= 0;
    const int32_t *labels = rv->labels;
    size_t n_labels = rv->n_labels;
    int32_t chain_start = (int32_t)e->src.n;
    int offset = has_event ? 1 : 0;
    if (ivec_reserve(&e->preempt, 2 * rv->n_preempt) < 0 || ivec_reserve(&e->concurrent, 3 * rv->n_concurrent) < 0)
        return NOMEM();
    for (size_t i = 0; i < rv->n_preempt; i++) {
        IVEC_PUT(&e->preempt, chain_start);
        IVEC_PUT(&e->preempt, 2 * rv->preempt[3 * i + 1] + rv->preempt[3 * i + 2]);
    }
    for (size_t i = 0; i < rv->n_concurrent; i++) {
        IVEC_PUT(&e->concurrent, chain_start + offset + rv->concurrent[3 * i]);
        IVEC_PUT(&e->concurrent, rv->concurrent[3 * i + 1]);
        IVEC_PUT(&e->concurrent, rv->concurrent[3 * i + 2]);
    }
    size_t steps = n_labels + (size_t)offset;
    if (ivec_reserve(&e->state_info, steps) < 0) return NOMEM();
    int32_t base = (int32_t)e->state_info.n;
    /* The chain's states (Builder.chain_states): a state after each step but the last
     * (that one reaches dst). A chain state's annotation follows from the state's before it
     * and the step, so it is looked up (chain_info: a hash of the key, two cache misses on
     * a large LTS) only where that pair is new: the annotation after the event is kept
     * beside the event (it depends only on the stable state's annotation), the one after a
     * label beside the annotation before it, with the label (one successor per annotation:
     * the abort of a `#` stops the running instances in post-order, so the same running set
     * nearly always loses the same instance next). */
    uint8_t *bits = e->walk + 8;
    e->walk[0] = (uint8_t)root;
    memcpy(bits, interner_at(&e->runs, (size_t)run), e->run_w);
    int32_t prev = has_event ? -1 : e->state_info.v[src]; /* a chain state's annotation, or -1 */
    for (size_t j = 0; j < steps; j++) {
        walk_step(e, j, offset, x, labels);
        if (j + 1 < steps) {
            int32_t info = -1, code = -1;
            if (prev < 0) {
                info = e->events.v[3 * ev + 2];
            } else {
                const int32_t *lab = labels + 3 * (j - (size_t)offset);
                code = lab[0] * e->lay.n_inst + lab[1];
                if (e->info_next.v[2 * prev] == code) info = e->info_next.v[2 * prev + 1];
            }
            if (info < 0) {
                info = chain_info(e);
                if (info < 0) return -1;
                if (prev < 0) e->events.v[3 * ev + 2] = info;
                else e->info_next.v[2 * prev] = code, e->info_next.v[2 * prev + 1] = info;
            }
            IVEC_PUT(&e->state_info, info);
            prev = info;
        }
    }
    int32_t dst;
    if (rv->rx == RX_DIVERGED) {
        int32_t back = rv->cycle_start + offset - 1;
        dst = back >= 0 ? base + back : src;
    } else {
        dst = stable(e, rv->s, rv->hc, bits);
        if (dst < 0) return -1;
    }
    if (ivec_reserve(&e->src, steps) < 0 || ivec_reserve(&e->dst, steps) < 0 || ivec_reserve(&e->label, steps) < 0 ||
        ivec_reserve(&e->pos, steps) < 0 || bvec_reserve(&e->world, steps) < 0)
        return NOMEM();
    for (size_t j = 0; j < steps; j++) {
        int32_t lab, pos;
        if ((int)j < offset) {
            lab = label_id(e, ok ? L_DONE : L_FAIL, x);
            pos = evpos;
        } else {
            const int32_t *l = labels + 3 * (j - (size_t)offset);
            lab = label_id(e, l[0], l[1]);
            pos = l[2];
        }
        if (lab < 0) return -1;
        IVEC_PUT(&e->src, j == 0 ? src : base + (int32_t)j - 1);
        IVEC_PUT(&e->dst, j + 1 == steps ? dst : base + (int32_t)j);
        IVEC_PUT(&e->label, lab);
        IVEC_PUT(&e->pos, pos);
        e->world.v[e->world.n++] = (uint8_t)((int)j < offset);
    }
    return 0;
}

/* The reaction in the reactor r, ended with rx; its configuration packed into packed. */
static Reaction reaction_of(const Explorer *e, const Reactor *r, int rx, uint8_t *packed) {
    Reaction rv = {r->labels.v,    r->preempt.v,      r->concurrent.v, r->labels.n / 3, r->preempt.n / 3,
                   r->concurrent.n / 3, packed, rx,               r->cycle_start,  0};
    if (rx != RX_DIVERGED) {
        pack_config(packed, r->s, (size_t)e->lay.size);
        rv.hc = interner_hash(&e->configs, packed);
    }
    return rv;
}

/* semantics.enabled.event_pos: the position of the first running leaf of x (-1: none). */
static int32_t event_pos(const NLayout *L, const uint8_t *s, int32_t x) {
    for (int32_t k = L->il_off[x]; k < L->il_off[x + 1]; k++)
        if (s[L->il[k]] == ST_RUNNING) return L->pos[L->il[k]];
    return -1;
}

/* Starts loading what the lookup of key (hash h) in t reads: its slot and, when the slot
 * holds an entry of that hash, the entry (the lookup is then one cache hit, not two misses). */
static void prefetch_lookup(const Interner *t, uint32_t h) {
    Slot sl = t->slot[h & (t->nslot - 1)];
    if (sl.id1 && sl.hash == h) __builtin_prefetch(interner_at(t, sl.id1 - 1));
}

/* Builder.expand: the chain of every event of stable state idx.
 *
 * In two passes, for the memory's sake: first every event's reaction (kept in the batch),
 * with the table slots its chain will look up prefetched; then the chains. On a large LTS
 * those lookups miss the cache, and this way the misses of one state's events overlap
 * instead of following one another. The chains are added in the same order either way. */
static int expand(Explorer *e, size_t idx) {
    const NLayout *L = &e->lay;
    size_t size = (size_t)L->size;
    size_t pw = e->configs.width;
    unpack_config(e->cur, interner_at(&e->configs, idx), size);
    int32_t sid = interner_value(&e->configs, idx), info = e->st_info.v[idx];
    int32_t run = e->info_meta.v[4 * info + 2];
    int32_t first = e->info_ev.v[2 * info], count = e->info_ev.v[2 * info + 1];
    Batch *b = &e->batch;
    b->labels.n = b->records.n = b->configs.n = b->meta.n = 0;
    for (int32_t i = 0; i < count; i++) {
        int32_t x = e->events.v[3 * (first + i)];
        int ok = e->events.v[3 * (first + i) + 1];
        int32_t evpos = event_pos(L, e->cur, x);
        const Reactor *r = &e->r;
        int rx = reactor_event(&e->r, e->cur, x, ok);
        if (rx == RX_NOMEM) return NOMEM();
        if (bvec_reserve(&b->configs, pw) < 0) return NOMEM();
        Reaction rv = reaction_of(e, r, rx, b->configs.v + b->configs.n);
        b->configs.n += pw;
        if (rx != RX_DIVERGED) interner_prefetch(&e->configs, rv.hc);
        /* meta per event: x, ok, evpos, rx, cycle_start, hc, and where its parts start */
        if (ivec_reserve(&b->meta, 11) < 0 || ivec_reserve(&b->labels, r->labels.n) < 0 ||
            ivec_reserve(&b->records, r->preempt.n + r->concurrent.n) < 0)
            return NOMEM();
        int32_t m[11] = {x, ok, evpos, rx, rv.cycle_start, (int32_t)rv.hc, (int32_t)b->labels.n,
                         (int32_t)r->labels.n, (int32_t)b->records.n, (int32_t)r->preempt.n, (int32_t)r->concurrent.n};
        memcpy(b->meta.v + b->meta.n, m, sizeof m);
        b->meta.n += 11;
        /* (a reactor vector never grown is NULL, and memcpy from NULL is undefined even for 0 bytes) */
        if (r->labels.n) memcpy(b->labels.v + b->labels.n, r->labels.v, r->labels.n * sizeof(int32_t));
        b->labels.n += r->labels.n;
        if (r->preempt.n) memcpy(b->records.v + b->records.n, r->preempt.v, r->preempt.n * sizeof(int32_t));
        if (r->concurrent.n)
            memcpy(b->records.v + b->records.n + r->preempt.n, r->concurrent.v, r->concurrent.n * sizeof(int32_t));
        b->records.n += r->preempt.n + r->concurrent.n;
    }
    for (int32_t i = 0; i < count; i++) { /* the slots are in by now: start loading the entries */
        const int32_t *m = b->meta.v + 11 * i;
        if (m[3] != RX_DIVERGED) prefetch_lookup(&e->configs, (uint32_t)m[5]);
    }
    for (int32_t i = 0; i < count; i++) {
        const int32_t *m = b->meta.v + 11 * i;
        const int32_t *rec = b->records.v + m[8];
        Reaction rv = {b->labels.v + m[6], rec, rec + m[9], (size_t)m[7] / 3, (size_t)m[9] / 3, (size_t)m[10] / 3,
                       b->configs.v + (size_t)i * pw, m[3], m[4], (uint32_t)m[5]};
        if (add_chain(e, sid, first + i, m[0], m[1], m[2], &rv, ST_RUNNING, run) < 0) return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ run (setup and free: explorer.c) */

int explorer_run(Explorer *e, Py_ssize_t max_states, int *complete) {
    /* State 0: the idle root, nothing running (the empty set is running set 0). */
    memset(e->walk, 0, 8 + e->run_w);
    if (run_id(e, e->walk + 8) != 0) return -1;
    int32_t info0 = chain_info(e);
    if (info0 < 0 || ivec_reserve(&e->state_info, 1) < 0) return info0 < 0 ? -1 : NOMEM();
    IVEC_PUT(&e->state_info, info0);
    int rx = reactor_initial(&e->r);
    if (rx == RX_NOMEM) return NOMEM();
    Reaction rv = reaction_of(e, &e->r, rx, e->packed);
    if (add_chain(e, 0, -1, -1, 0, -1, &rv, ST_IDLE, 0) < 0) return -1;
    /* Stable states are expanded in the order they were numbered: that is the queue of
     * semantics.explore (it holds the stable states whose root runs, in that order). */
    size_t head = 0, popped = 0;
    *complete = 1;
    for (;;) {
        while (head < e->configs.n && packed_status(interner_at(&e->configs, head), 0) != ST_RUNNING) head++;
        if (head == e->configs.n) break;
        if ((Py_ssize_t)e->state_info.n >= max_states) {
            *complete = 0;
            break;
        }
        if (expand(e, head++) < 0) return -1;
        popped++;
        if (popped % 16 == 0) {
            /* Let other threads in (dcaverify.limits' memory guard watches from one), then
             * run the Python handlers of signals that came meanwhile (Ctrl-C, the guard's). */
            Py_BEGIN_ALLOW_THREADS
            Py_END_ALLOW_THREADS
            if (PyErr_CheckSignals() < 0) return -1;
        }
        if (popped % 512 == 0 && e->progress != Py_None) {
            PyObject *res = PyObject_CallFunction(e->progress, "n", (Py_ssize_t)e->state_info.n);
            if (!res) return -1;
            Py_DECREF(res);
        }
    }
    return 0;
}
