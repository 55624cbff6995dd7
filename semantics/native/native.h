/* The native flat explorer: shared declarations (see docs/explorer.md).
 *
 * reactor.c is a transliteration of semantics/rules.py (the reaction of §4.2) onto a byte
 * status vector; intern.c holds the growable vectors and the hash tables; explore.c is the
 * breadth-first exploration of semantics/explore.py and the CPython module
 * semantics._explore_native. Every code here mirrors a Python constant: node statuses and
 * kinds are those of semantics/terms.py, label kinds are numbered as _LABEL_KINDS in
 * semantics/explore_native.py.
 */
#ifndef DCA_NATIVE_H
#define DCA_NATIVE_H

#include <setjmp.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* Node statuses (semantics.terms). */
enum { ST_IDLE = 0, ST_RUNNING = 1, ST_OK = 2, ST_FAILED = 3 };
/* Node kinds (semantics.terms.K_*). */
enum { K_CTRL = 0, K_GROUP = 1, K_PAR = 2, K_SEQ = 3, K_DIS = 4, K_COND = 5, K_REC = 6 };
/* Label kinds (semantics.explore_native._LABEL_KINDS). */
enum { L_START = 0, L_STOP = 1, L_DONE = 2, L_FAIL = 3, N_LABEL_KINDS = 4 };
/* The winner of a `#` (semantics.lts.Side, in semantics.explore_native._SIDES order). */
enum { W_LEFT = 0, W_RIGHT = 1 };

/* A growable vector of int32. */
typedef struct {
    int32_t *v;
    size_t n, cap;
} IVec;

/* A growable byte vector. */
typedef struct {
    uint8_t *v;
    size_t n, cap;
} BVec;

/* Blocks of memory: malloc for small ones, huge-page mappings for large ones (intern.c);
 * mem_free needs the size the block was grown to. */
void *mem_grow(void *p, size_t old_bytes, size_t new_bytes);
void *mem_zalloc(size_t bytes);
void mem_free(void *p, size_t bytes);

/* Room for extra more items: 0 on success, -1 when memory runs out (the vector is
 * unchanged then). The check is inline (it runs several times per transition); growing is
 * not. */
int ivec_grow(IVec *a, size_t extra);
int bvec_grow(BVec *a, size_t extra);
static inline int ivec_reserve(IVec *a, size_t extra) { return a->n + extra <= a->cap ? 0 : ivec_grow(a, extra); }
static inline int bvec_reserve(BVec *a, size_t extra) { return a->n + extra <= a->cap ? 0 : bvec_grow(a, extra); }
void ivec_free(IVec *a);
void bvec_free(BVec *a);

/* Appends without a check: the caller reserved room. */
#define IVEC_PUT(a, x) ((a)->v[(a)->n++] = (int32_t)(x))

uint64_t hash_bytes(const uint8_t *p, size_t n);

/* Packed configurations: a status (0..3) in 2 bits, 8 nodes in each 16-bit word, little
 * endian; PACKED_WIDTH bytes for size nodes (zero bits past the last node, so equal
 * configurations are equal bytes). A stable configuration is interned packed: a quarter of
 * the bytes to hash, compare and keep. */
#define PACKED_WIDTH(size) ((((size_t)(size) + 7) / 8) * 2)
/* The bytes of an unpacked configuration buffer: size rounded up to 8, so that packing
 * reads and unpacking writes whole words; the bytes past size are zero. */
#define PADDED_SIZE(size) ((((size_t)(size) + 7) / 8) * 8)
/* s: PADDED_SIZE(size) bytes, zero past size (the reactor's status vector is). */
void pack_config(uint8_t *out, const uint8_t *s, size_t size);
/* s: PADDED_SIZE(size) bytes; those past size become zero. */
void unpack_config(uint8_t *s, const uint8_t *packed, size_t size);
/* The status of node n in a packed configuration. */
static inline int packed_status(const uint8_t *packed, int32_t n) { return packed[n >> 2] >> (2 * (n & 3)) & 3; }

/* Fixed-width byte strings interned to dense ids 0, 1, 2, … in order of first sight. A slot
 * holds the hash with the id, so that a probe reads the stored string only when the hashes
 * agree (one cache miss per lookup, not three). */
typedef struct {
    uint32_t hash, id1; /* id1: entry id + 1, 0 empty */
} Slot;

typedef struct {
    size_t width;    /* of a key */
    size_t stride;   /* of an entry: the key, then an int32 value beside it (same cache line) */
    BVec data;       /* entry i is data.v[i*stride .. (i+1)*stride) */
    size_t n;
    Slot *slot;      /* open addressing */
    size_t nslot;    /* a power of two */
} Interner;

int interner_init(Interner *t, size_t width);
void interner_free(Interner *t);
/* The hash interner_intern uses: compute it early to interner_prefetch the slot. */
static inline uint32_t interner_hash(const Interner *t, const uint8_t *key) {
    return (uint32_t)hash_bytes(key, t->width);
}
static inline void interner_prefetch(const Interner *t, uint32_t h) {
    __builtin_prefetch(&t->slot[h & (t->nslot - 1)]);
}
/* The id of key (width bytes, hash h); *is_new says whether it was added. -1: out of memory. */
int64_t interner_intern_h(Interner *t, const uint8_t *key, uint32_t h, int *is_new);
static inline int64_t interner_intern(Interner *t, const uint8_t *key, int *is_new) {
    return interner_intern_h(t, key, interner_hash(t, key), is_new);
}
static inline const uint8_t *interner_at(const Interner *t, size_t id) { return t->data.v + id * t->stride; }
/* The value kept beside entry id (0 until set). */
static inline int32_t interner_value(const Interner *t, size_t id) {
    int32_t v;
    memcpy(&v, t->data.v + id * t->stride + t->width, sizeof v);
    return v;
}
static inline void interner_set_value(Interner *t, size_t id, int32_t v) {
    memcpy(t->data.v + id * t->stride + t->width, &v, sizeof v);
}

/* An int64 → int32 map (keys ≥ 0), open addressing; key and value share a slot (one cache
 * line per probe). */
typedef struct {
    int64_t key; /* -1: empty */
    int32_t val;
} IntSlot;

typedef struct {
    IntSlot *slot;
    size_t n, nslot;
} IntMap;

int intmap_init(IntMap *m);
void intmap_free(IntMap *m);
/* The value of key, or -1. */
int32_t intmap_get(const IntMap *m, int64_t key);
/* 0, or -1 when memory runs out. */
int intmap_put(IntMap *m, int64_t key, int32_t val);

/* The static tables of a semantics.terms.Layout, as flat int32 arrays (borrowed). */
typedef struct {
    int32_t size, n_inst, n_ports, n_feeds;
    const int32_t *kind, *left, *right, *end, *up, *owner, *inst, *pos; /* per node; pos -1: none */
    const int32_t *is_group, *term_root, *region_end;                   /* per instance */
    const int32_t *il_off, *il;  /* leaves of instance i: il[il_off[i] .. il_off[i+1]) */
    const int32_t *fa_off, *fa;  /* activator leaves of feed f */
    const int32_t *fs_off, *fs;  /* source leaves of feed f */
    const int32_t *fport;        /* the port id feed f feeds */
} NLayout;

/* The working copy of one reaction (semantics.rules.Reactor). */
typedef struct {
    const NLayout *lay;
    uint8_t *s, *d;     /* statuses, dirty bits */
    IVec labels;        /* triples: label kind, instance, position (-1: none) */
    IVec preempt;       /* triples: label count, node, winner */
    IVec concurrent;    /* triples: label count, instance, position */
    BVec snaps;         /* divergence check: per restart of a `:;`, s then d */
    IVec snap_meta;     /* pairs per snapshot: node, label count; */
    IVec snap_hash;     /* and a hash to compare quickly */
    int cycle_start;    /* set when a reaction diverges */
    jmp_buf escape;     /* longjmp target: RX_DIVERGED or RX_NOMEM */
} Reactor;

enum { RX_STABLE = 0, RX_DIVERGED = 1, RX_NOMEM = 2 };

int reactor_init(Reactor *r, const NLayout *lay);
void reactor_free(Reactor *r);
/* The first reaction from the idle root (Reactor.initial); r->s is the result. */
int reactor_initial(Reactor *r);
/* Controller inst does done (ok) or fail in config, then the reaction (Reactor.event). */
int reactor_event(Reactor *r, const uint8_t *config, int32_t inst, int ok);

#ifdef Py_PYTHON_H
/* The layout tables semantics/explore_native.py hands over, in this order. */
enum { N_TABLES = 18 };
/* Reads the tuple of N_TABLES int32 buffers into L (views keeps them; *n_views of them
 * are held, to release even on failure), checking that every index the reactor follows
 * is in range. -1 with a Python exception set when they are not a layout. */
int nlayout_load(NLayout *L, PyObject *tables, int n_ports, Py_buffer *views, int *n_views);
#endif

#endif
