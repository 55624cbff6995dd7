/* The reaction of §4.2, transliterated from semantics/rules.py function by function.
 *
 * Each function below names the Reactor method it mirrors; the order of every read, write,
 * emitted label and record is that method's, so that the explorer built on it gives the
 * LTS of semantics.explore_ref object for object (tests/semantics/test_explore_native.py).
 * Divergence (a `:;` whose restarts repeat a configuration) and running out of memory leave
 * the reaction by longjmp to the entry point; nothing is allocated on the way that the
 * jump would leak (all buffers belong to the Reactor).
 */
#include <stdlib.h>
#include <string.h>

#include "native.h"

#define LAY (r->lay)

static void need(Reactor *r, IVec *a, size_t extra) {
    if (ivec_reserve(a, extra) < 0) longjmp(r->escape, RX_NOMEM);
}

static int react_rule(Reactor *r, int32_t n);

/* Reactor.react: a node that ended, or runs and is clean, keeps its status (checked here,
 * inline in each operator: most children a reaction meets are clean); else its rule. */
static inline int react(Reactor *r, int32_t n) {
    int st = r->s[n];
    if (st >= ST_OK) return st;
    if (st == ST_RUNNING && !r->d[n]) return ST_RUNNING;
    return react_rule(r, n);
}

/* Reactor._live */
static inline int live(const Reactor *r, int32_t n) { return r->s[n] == ST_RUNNING; }

/* Reactor._running */
static int running(const Reactor *r, int32_t x) {
    for (int32_t k = LAY->il_off[x]; k < LAY->il_off[x + 1]; k++)
        if (live(r, LAY->il[k])) return 1;
    return 0;
}

/* Reactor._mark: n and its ancestors dirty, across group boundaries to the root. */
static void mark(Reactor *r, int32_t n) {
    while (n >= 0 && !r->d[n]) {
        r->d[n] = 1;
        int32_t p = LAY->up[n];
        if (p < 0) {
            int32_t g = LAY->owner[n];
            if (g >= 0)
                for (int32_t k = LAY->il_off[g]; k < LAY->il_off[g + 1]; k++)
                    if (live(r, LAY->il[k])) mark(r, LAY->il[k]);
            return;
        }
        n = p;
    }
}

/* Reactor._end: n ends with status; its subtree is reset. */
static int end_node(Reactor *r, int32_t n, int status) {
    r->s[n] = (uint8_t)status;
    int32_t e = LAY->end[n];
    if (e > n + 1) memset(r->s + n + 1, 0, (size_t)(e - n - 1));
    return status;
}

/* Reactor._end_instance */
static void end_instance(Reactor *r, int32_t x, int status, int32_t current) {
    if (LAY->is_group[x]) {
        int32_t t = LAY->term_root[x];
        if (t >= 0) memset(r->s + t, 0, (size_t)(LAY->region_end[x] - t));
    }
    for (int32_t k = LAY->il_off[x]; k < LAY->il_off[x + 1]; k++) {
        int32_t m = LAY->il[k];
        if (live(r, m)) {
            r->s[m] = (uint8_t)status;
            if (m != current) {
                r->d[m] = 0;
                mark(r, m);
            }
        }
    }
}

/* Reactor._emit */
static void emit(Reactor *r, int kind, int32_t n) {
    need(r, &r->labels, 3);
    IVEC_PUT(&r->labels, kind);
    IVEC_PUT(&r->labels, LAY->inst[n]);
    IVEC_PUT(&r->labels, LAY->pos[n]);
}

static void concurrent(Reactor *r, int32_t x, int32_t n) {
    need(r, &r->concurrent, 3);
    IVEC_PUT(&r->concurrent, r->labels.n / 3);
    IVEC_PUT(&r->concurrent, x);
    IVEC_PUT(&r->concurrent, LAY->pos[n]);
}

static void preemption(Reactor *r, int32_t n, int winner) {
    need(r, &r->preempt, 3);
    IVEC_PUT(&r->preempt, r->labels.n / 3);
    IVEC_PUT(&r->preempt, n);
    IVEC_PUT(&r->preempt, winner);
}

/* Reactor.react_controller */
static int react_controller(Reactor *r, int32_t n) {
    if (r->s[n] == ST_IDLE) {
        int32_t x = LAY->inst[n];
        if (running(r, x)) concurrent(r, x, n);
        emit(r, L_START, n);
        r->s[n] = ST_RUNNING;
    }
    return r->s[n];
}

/* Reactor.react_group */
static int react_group(Reactor *r, int32_t n) {
    int32_t g = LAY->inst[n];
    if (r->s[n] == ST_IDLE) {
        if (running(r, g)) concurrent(r, g, n);
        emit(r, L_START, n);
        r->s[n] = ST_RUNNING;
    }
    int32_t t = LAY->term_root[g];
    int ts = t < 0 ? ST_OK : react(r, t);
    if (ts >= ST_OK) {
        emit(r, ts == ST_OK ? L_DONE : L_FAIL, n);
        end_instance(r, g, ts, n);
        r->s[n] = (uint8_t)ts;
    }
    return r->s[n];
}

static int still_running(Reactor *r, int32_t n) {
    r->s[n] = ST_RUNNING;
    return ST_RUNNING;
}

/* Reactor.react_par */
static int react_par(Reactor *r, int32_t n) {
    int a = react(r, LAY->left[n]);
    int b = react(r, LAY->right[n]);
    if (a >= ST_OK && b >= ST_OK) return end_node(r, n, a == ST_OK && b == ST_OK ? ST_OK : ST_FAILED);
    return still_running(r, n);
}

/* Reactor.react_seq */
static int react_seq(Reactor *r, int32_t n) {
    if (react(r, LAY->left[n]) == ST_RUNNING) return still_running(r, n);
    int b = react(r, LAY->right[n]);
    if (b >= ST_OK) return end_node(r, n, b);
    return still_running(r, n);
}

/* Reactor.react_cond */
static int react_cond(Reactor *r, int32_t n) {
    int a = react(r, LAY->left[n]);
    if (a == ST_RUNNING) return still_running(r, n);
    if (a == ST_FAILED) return end_node(r, n, ST_FAILED);
    int b = react(r, LAY->right[n]);
    if (b >= ST_OK) return end_node(r, n, b);
    return still_running(r, n);
}

static void abort_subtree(Reactor *r, int32_t n);

/* Reactor.react_dis */
static int react_dis(Reactor *r, int32_t n) {
    int a = react(r, LAY->left[n]);
    if (a >= ST_OK) {
        abort_subtree(r, LAY->right[n]);
        preemption(r, n, W_LEFT);
        return end_node(r, n, a);
    }
    int b = react(r, LAY->right[n]);
    if (b >= ST_OK) {
        abort_subtree(r, LAY->left[n]);
        preemption(r, n, W_RIGHT);
        return end_node(r, n, b);
    }
    return still_running(r, n);
}

/* The divergence check of Reactor.react_rec: the key (n, s, d) seen before in this
 * reaction raises Divergence with the label count recorded then; else it is recorded. */
static void restart_seen(Reactor *r, int32_t n) {
    size_t size = (size_t)LAY->size;
    uint64_t h = hash_bytes(r->s, size) * 31u + hash_bytes(r->d, size) + (uint64_t)n;
    int32_t h32 = (int32_t)(h ^ (h >> 32));
    size_t count = r->snap_meta.n / 2;
    for (size_t i = 0; i < count; i++) {
        if (r->snap_hash.v[i] != h32 || r->snap_meta.v[2 * i] != n) continue;
        const uint8_t *snap = r->snaps.v + i * 2 * size;
        if (memcmp(snap, r->s, size) == 0 && memcmp(snap + size, r->d, size) == 0) {
            r->cycle_start = r->snap_meta.v[2 * i + 1];
            longjmp(r->escape, RX_DIVERGED);
        }
    }
    need(r, &r->snap_meta, 2);
    need(r, &r->snap_hash, 1);
    if (bvec_reserve(&r->snaps, 2 * size) < 0) longjmp(r->escape, RX_NOMEM);
    memcpy(r->snaps.v + r->snaps.n, r->s, size);
    memcpy(r->snaps.v + r->snaps.n + size, r->d, size);
    r->snaps.n += 2 * size;
    IVEC_PUT(&r->snap_meta, n);
    IVEC_PUT(&r->snap_meta, r->labels.n / 3);
    IVEC_PUT(&r->snap_hash, h32);
}

/* Reactor.react_rec: P :; Q read as P : (Q ; (P :; Q)). */
static int react_rec(Reactor *r, int32_t n) {
    for (;;) {
        int a = react(r, LAY->left[n]);
        if (a == ST_RUNNING) return still_running(r, n);
        if (a == ST_FAILED) return end_node(r, n, ST_FAILED);
        if (react(r, LAY->right[n]) == ST_RUNNING) return still_running(r, n);
        end_node(r, n, ST_RUNNING); /* Q ended: a fresh copy of P :; Q */
        restart_seen(r, n);
    }
}

/* Reactor.abort: stop(x) for every running instance below n, post-order, left to right. */
static void abort_subtree(Reactor *r, int32_t n) {
    if (!live(r, n)) return;
    switch (LAY->kind[n]) {
    case K_CTRL:
        emit(r, L_STOP, n);
        end_instance(r, LAY->inst[n], ST_FAILED, n);
        r->s[n] = ST_FAILED;
        return;
    case K_GROUP: {
        int32_t g = LAY->inst[n];
        int32_t t = LAY->term_root[g];
        if (t >= 0) abort_subtree(r, t);
        if (live(r, n)) { /* a concurrent use may have stopped it meanwhile */
            emit(r, L_STOP, n);
            end_instance(r, g, ST_FAILED, n);
            r->s[n] = ST_FAILED;
        }
        return;
    }
    default: /* an operator (explore.c checks that every kind is one of the seven) */
        abort_subtree(r, LAY->left[n]);
        abort_subtree(r, LAY->right[n]);
        return;
    }
}

/* The rest of Reactor.react (a node idle, or running and dirty), with the exhaustive
 * dispatch of Reactor._rule. */
static int react_rule(Reactor *r, int32_t n) {
    r->d[n] = 0;
    switch (LAY->kind[n]) {
    case K_CTRL: return react_controller(r, n);
    case K_GROUP: return react_group(r, n);
    case K_PAR: return react_par(r, n);
    case K_SEQ: return react_seq(r, n);
    case K_DIS: return react_dis(r, n);
    case K_COND: return react_cond(r, n);
    case K_REC: return react_rec(r, n);
    default: abort(); /* unreachable: explore.c rejects a layout with another kind */
    }
}

/* Reactor._settle */
static void settle(Reactor *r) {
    while (r->d[0]) {
        if (r->s[0] >= ST_OK) {
            r->d[0] = 0;
            break;
        }
        react(r, 0);
    }
}

/* Reactor._begin */
static void begin(Reactor *r, const uint8_t *config) {
    size_t size = (size_t)LAY->size;
    if (config) memcpy(r->s, config, size);
    else memset(r->s, 0, size);
    memset(r->d, 0, size);
    r->labels.n = r->preempt.n = r->concurrent.n = 0;
    r->snaps.n = r->snap_meta.n = r->snap_hash.n = 0;
}

int reactor_initial(Reactor *r) {
    begin(r, NULL);
    /* setjmp only as a whole controlling expression (C11 7.13.1.1). */
    switch (setjmp(r->escape)) {
    case 0: break;
    case RX_DIVERGED: return RX_DIVERGED;
    default: return RX_NOMEM;
    }
    mark(r, 0);
    settle(r);
    return RX_STABLE;
}

int reactor_event(Reactor *r, const uint8_t *config, int32_t inst, int ok) {
    begin(r, config);
    /* setjmp only as a whole controlling expression (C11 7.13.1.1). */
    switch (setjmp(r->escape)) {
    case 0: break;
    case RX_DIVERGED: return RX_DIVERGED;
    default: return RX_NOMEM;
    }
    end_instance(r, inst, ok ? ST_OK : ST_FAILED, -1);
    settle(r);
    return RX_STABLE;
}

int reactor_init(Reactor *r, const NLayout *lay) {
    memset(r, 0, sizeof *r);
    r->lay = lay;
    r->s = calloc(PADDED_SIZE(lay->size), 1); /* padded with zeros for pack_config */
    r->d = calloc((size_t)lay->size, 1);
    return r->s && r->d ? 0 : -1;
}

void reactor_free(Reactor *r) {
    free(r->s);
    free(r->d);
    ivec_free(&r->labels);
    ivec_free(&r->preempt);
    ivec_free(&r->concurrent);
    bvec_free(&r->snaps);
    ivec_free(&r->snap_meta);
    ivec_free(&r->snap_hash);
}
