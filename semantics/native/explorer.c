/* The native explorer's setup, its sizes and its teardown (the Explorer of explorer.h); the
 * exploration itself is explore.c. */
#include <string.h>

#include "explorer.h"

static size_t ivec_bytes(const IVec *a) { return a->cap * sizeof(int32_t); }

static size_t interner_bytes(const Interner *t) {
    return t->data.cap + t->nslot * sizeof(Slot);
}

/* The engine's own tables (what it holds besides the LTS it returns). */
size_t explorer_table_bytes(const Explorer *e) {
    return interner_bytes(&e->configs) + ivec_bytes(&e->st_info) +
           interner_bytes(&e->runs) + interner_bytes(&e->feds) + interner_bytes(&e->chain_keys) +
           interner_bytes(&e->stable_keys) +
           ivec_bytes(&e->info_meta) + ivec_bytes(&e->info_ev) + ivec_bytes(&e->info_sets) + ivec_bytes(&e->info_next) +
           ivec_bytes(&e->events) + ivec_bytes(&e->sets) + e->flags_of.nslot * sizeof(IntSlot);
}

/* The LTS it returns, as arrays. */
size_t explorer_output_bytes(const Explorer *e) {
    return ivec_bytes(&e->state_info) + ivec_bytes(&e->src) + ivec_bytes(&e->dst) + ivec_bytes(&e->label) +
           ivec_bytes(&e->pos) + e->world.cap + ivec_bytes(&e->preempt) + ivec_bytes(&e->concurrent);
}

void explorer_free(Explorer *e) {
    for (int i = 0; i < e->n_views; i++) PyBuffer_Release(&e->views[i]);
    reactor_free(&e->r);
    interner_free(&e->configs);
    interner_free(&e->runs);
    interner_free(&e->feds);
    interner_free(&e->stable_keys);
    interner_free(&e->chain_keys);
    intmap_free(&e->flags_of);
    IVec *vecs[] = {&e->st_info, &e->info_meta, &e->info_ev, &e->info_sets, &e->info_next, &e->events, &e->sets,
                    &e->labs, &e->state_info, &e->src, &e->dst, &e->label, &e->pos, &e->preempt,
                    &e->concurrent};
    for (size_t i = 0; i < sizeof vecs / sizeof vecs[0]; i++) ivec_free(vecs[i]);
    bvec_free(&e->world);
    ivec_free(&e->batch.labels);
    ivec_free(&e->batch.records);
    ivec_free(&e->batch.meta);
    bvec_free(&e->batch.configs);
    PyMem_Free(e->lab_id);
    PyMem_Free(e->cur);
    PyMem_Free(e->bits);
    PyMem_Free(e->walk);
    PyMem_Free(e->skey);
    PyMem_Free(e->packed);
}

int explorer_setup(Explorer *e, PyObject *tables, int n_ports) {
    if (nlayout_load(&e->lay, tables, n_ports, e->views, &e->n_views) < 0) return -1;
    const NLayout *L = &e->lay;
    e->run_w = ((size_t)L->n_inst + 63) / 64 * 8;
    e->fed_w = ((size_t)L->n_ports + 64) / 64 * 8; /* at least one word: no ports, one empty set */
    e->lab_id = PyMem_Malloc((size_t)N_LABEL_KINDS * (size_t)L->n_inst * sizeof(int32_t));
    e->cur = PyMem_Malloc(PADDED_SIZE(L->size)); /* unpack_config writes whole words */
    e->bits = PyMem_Malloc(e->run_w > e->fed_w ? e->run_w : e->fed_w);
    e->walk = PyMem_Calloc(8 + e->run_w, 1);
    e->skey = PyMem_Calloc(8 + e->run_w, 1);
    e->packed = PyMem_Calloc(PACKED_WIDTH(L->size), 1);
    if (!e->lab_id || !e->cur || !e->bits || !e->walk || !e->skey || !e->packed || reactor_init(&e->r, L) < 0 ||
        interner_init(&e->configs, PACKED_WIDTH(L->size)) < 0 || interner_init(&e->runs, e->run_w) < 0 ||
        interner_init(&e->feds, e->fed_w) < 0 || interner_init(&e->chain_keys, 8 + e->run_w) < 0 ||
        interner_init(&e->stable_keys, 8 + e->run_w) < 0 || intmap_init(&e->flags_of) < 0)
        return NOMEM();
    memset(e->lab_id, 0xff, (size_t)N_LABEL_KINDS * (size_t)L->n_inst * sizeof(int32_t));
    return 0;
}

