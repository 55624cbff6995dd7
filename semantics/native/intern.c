/* Growable vectors and the two hash tables of the native explorer (see native.h). */
#define _GNU_SOURCE /* mremap */
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "native.h"

/* Large blocks (the LTS arrays, the set of configurations: tens of megabytes) are mapped
 * with transparent huge pages where the kernel offers them (madvise mode): a fresh 4 KiB
 * page costs a fault of several microseconds in a virtual machine, and these arrays are
 * written once, front to back. Smaller blocks come from malloc. */
enum { BIG = 4 << 20, HUGE = 2 << 20 };

static size_t map_len(size_t bytes) { return (bytes + HUGE - 1) & ~(size_t)(HUGE - 1); }

static void *map_new(size_t bytes) {
    void *q = mmap(NULL, map_len(bytes), PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (q == MAP_FAILED) return NULL;
#ifdef MADV_HUGEPAGE
    madvise(q, map_len(bytes), MADV_HUGEPAGE);
#endif
    return q;
}

void *mem_grow(void *p, size_t old_bytes, size_t new_bytes) {
    if (new_bytes < BIG) return realloc(p, new_bytes);
    if (old_bytes < BIG) {
        void *q = map_new(new_bytes);
        if (!q) return NULL;
        if (p) memcpy(q, p, old_bytes);
        free(p);
        return q;
    }
    void *q = mremap(p, map_len(old_bytes), map_len(new_bytes), MREMAP_MAYMOVE);
    if (q == MAP_FAILED) return NULL;
#ifdef MADV_HUGEPAGE
    madvise(q, map_len(new_bytes), MADV_HUGEPAGE);
#endif
    return q;
}

void *mem_zalloc(size_t bytes) { return bytes < BIG ? calloc(bytes, 1) : map_new(bytes); }

void mem_free(void *p, size_t bytes) {
    if (!p) return;
    if (bytes < BIG) free(p);
    else munmap(p, map_len(bytes));
}

static int grow(void **v, size_t *cap, size_t need, size_t elem) {
    if (need <= *cap) return 0;
    size_t c = *cap ? *cap : 64;
    while (c < need) c *= 2;
    void *p = mem_grow(*v, *cap * elem, c * elem);
    if (!p) return -1;
    *v = p;
    *cap = c;
    return 0;
}

int ivec_grow(IVec *a, size_t extra) { return grow((void **)&a->v, &a->cap, a->n + extra, sizeof(int32_t)); }
int bvec_grow(BVec *a, size_t extra) { return grow((void **)&a->v, &a->cap, a->n + extra, 1); }

void ivec_free(IVec *a) {
    mem_free(a->v, a->cap * sizeof(int32_t));
    a->v = NULL;
    a->n = a->cap = 0;
}

void bvec_free(BVec *a) {
    mem_free(a->v, a->cap);
    a->v = NULL;
    a->n = a->cap = 0;
}

/* The 128-bit product of a and b, folded to 64 bits (wyhash's "mum"). */
static inline uint64_t mum(uint64_t a, uint64_t b) {
    __uint128_t r = (__uint128_t)a * b;
    return (uint64_t)r ^ (uint64_t)(r >> 64);
}

/* A wyhash-style hash: one 64×64→128-bit multiply per 16 bytes, every bit of the result
 * mixed (the tables index by the low bits). Configurations and chain keys are short byte
 * strings hashed millions of times, so the dependency chain per byte is what counts: this
 * is half the multiplies of a word-at-a-time hash. */
uint64_t hash_bytes(const uint8_t *p, size_t n) {
    const uint64_t k0 = 0xa0761d6478bd642full, k1 = 0xe7037ed1a0b428dbull, k2 = 0x8ebc6af09c88c6e3ull;
    uint64_t h = 0x9E3779B97F4A7C15ull ^ (uint64_t)n;
    size_t i = 0;
    for (; i + 16 <= n; i += 16) {
        uint64_t a, b;
        memcpy(&a, p + i, 8);
        memcpy(&b, p + i + 8, 8);
        h = mum(a ^ k0, b ^ h);
    }
    uint64_t t[2] = {0, 0};
    memcpy(t, p + i, n - i);
    h = mum(t[0] ^ k0, t[1] ^ h);
    return mum(h ^ k1, (uint64_t)n ^ k2);
}

/* 8 statuses (a byte each, 0..3) in x to 16 bits, by shifts within the word. */
static inline uint64_t pack8(uint64_t x) {
    x &= 0x0303030303030303ull;
    x = (x | x >> 6) & 0x000F000F000F000Full;
    x = (x | x >> 12) & 0x000000FF000000FFull;
    return (x | x >> 24) & 0xFFFFull;
}

static inline uint64_t unpack8(uint64_t x) {
    x = (x | x << 24) & 0x000000FF000000FFull;
    x = (x | x << 12) & 0x000F000F000F000Full;
    return (x | x << 6) & 0x0303030303030303ull;
}

void pack_config(uint8_t *out, const uint8_t *s, size_t size) {
    for (size_t i = 0; i < size; i += 8) {
        uint64_t x;
        memcpy(&x, s + i, 8);
        uint16_t w = (uint16_t)pack8(x);
        memcpy(out + i / 4, &w, 2);
    }
}

void unpack_config(uint8_t *s, const uint8_t *packed, size_t size) {
    for (size_t i = 0; i < size; i += 8) {
        uint16_t w;
        memcpy(&w, packed + i / 4, 2);
        uint64_t x = unpack8(w);
        memcpy(s + i, &x, 8);
    }
}

/* ------------------------------------------------------------------ Interner */

int interner_init(Interner *t, size_t width) {
    memset(t, 0, sizeof *t);
    t->width = width;
    t->stride = width + sizeof(int32_t);
    t->nslot = 1024;
    t->slot = mem_zalloc(t->nslot * sizeof(Slot));
    return t->slot ? 0 : -1;
}

void interner_free(Interner *t) {
    bvec_free(&t->data);
    mem_free(t->slot, t->nslot * sizeof(Slot));
    t->slot = NULL;
}

static int interner_rehash(Interner *t) {
    size_t nslot = t->nslot * 2;
    Slot *slot = mem_zalloc(nslot * sizeof(Slot));
    if (!slot) return -1;
    for (size_t k = 0; k < t->nslot; k++) {
        if (!t->slot[k].id1) continue;
        size_t i = t->slot[k].hash & (nslot - 1);
        while (slot[i].id1) i = (i + 1) & (nslot - 1);
        slot[i] = t->slot[k];
    }
    mem_free(t->slot, t->nslot * sizeof(Slot));
    t->slot = slot;
    t->nslot = nslot;
    return 0;
}

/* Whether a and b agree on n bytes (short keys: no call into the C library). */
static inline int same_bytes(const uint8_t *a, const uint8_t *b, size_t n) {
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        uint64_t x, y;
        memcpy(&x, a + i, 8);
        memcpy(&y, b + i, 8);
        if (x != y) return 0;
    }
    for (; i < n; i++)
        if (a[i] != b[i]) return 0;
    return 1;
}

int64_t interner_intern_h(Interner *t, const uint8_t *key, uint32_t h, int *is_new) {
    size_t mask = t->nslot - 1;
    size_t i = h & mask;
    for (;;) {
        Slot e = t->slot[i];
        if (!e.id1) break;
        if (e.hash == h && same_bytes(interner_at(t, e.id1 - 1), key, t->width)) {
            *is_new = 0;
            return (int64_t)(e.id1 - 1);
        }
        i = (i + 1) & mask;
    }
    if (t->n >= UINT32_MAX - 1) return -1;
    if (bvec_reserve(&t->data, t->stride) < 0) return -1;
    size_t id = t->n++;
    memcpy(t->data.v + t->data.n, key, t->width);
    memset(t->data.v + t->data.n + t->width, 0, t->stride - t->width);
    t->data.n += t->stride;
    t->slot[i].hash = h;
    t->slot[i].id1 = (uint32_t)(id + 1);
    *is_new = 1;
    /* Load ≤ 3/4: a slot is 8 bytes, so a probe sequence mostly stays in one cache line. */
    if (4 * t->n > 3 * t->nslot && interner_rehash(t) < 0) return -1;
    return (int64_t)id;
}

/* ------------------------------------------------------------------ IntMap */

static size_t mix64(int64_t k) {
    uint64_t x = (uint64_t)k;
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdull;
    x ^= x >> 33;
    return (size_t)x;
}

static IntSlot *intmap_slots(size_t nslot) {
    IntSlot *slot = malloc(nslot * sizeof(IntSlot));
    if (slot)
        for (size_t i = 0; i < nslot; i++) slot[i].key = -1;
    return slot;
}

int intmap_init(IntMap *m) {
    m->n = 0;
    m->nslot = 256;
    m->slot = intmap_slots(m->nslot);
    return m->slot ? 0 : -1;
}

void intmap_free(IntMap *m) {
    free(m->slot);
    m->slot = NULL;
}

int32_t intmap_get(const IntMap *m, int64_t key) {
    size_t mask = m->nslot - 1;
    for (size_t i = mix64(key) & mask;; i = (i + 1) & mask) {
        if (m->slot[i].key == key) return m->slot[i].val;
        if (m->slot[i].key < 0) return -1;
    }
}

/* The slot of key, or the empty slot where it goes. */
static IntSlot *intmap_find(IntSlot *slot, size_t nslot, int64_t key) {
    size_t mask = nslot - 1;
    size_t i = mix64(key) & mask;
    while (slot[i].key >= 0 && slot[i].key != key) i = (i + 1) & mask;
    return &slot[i];
}

int intmap_put(IntMap *m, int64_t key, int32_t val) {
    if (2 * (m->n + 1) > m->nslot) { /* load ≤ 1/2 */
        size_t nslot = m->nslot * 2;
        IntSlot *slot = intmap_slots(nslot);
        if (!slot) return -1;
        for (size_t i = 0; i < m->nslot; i++)
            if (m->slot[i].key >= 0) *intmap_find(slot, nslot, m->slot[i].key) = m->slot[i];
        free(m->slot);
        m->slot = slot;
        m->nslot = nslot;
    }
    IntSlot *e = intmap_find(m->slot, m->nslot, key);
    if (e->key < 0) m->n++;
    e->key = key;
    e->val = val;
    return 0;
}
