/* plugins.c — loading effect plug-ins (engine/effect_plugin.h) with dlopen,
 * checking them whole before anything joins the registry, and the hooks'
 * trampolines that name the plug-in in an error.
 *
 * Why trampolines: the engine calls effects_hooks of effects.h; a plug-in's
 * descriptor is the versioned frame_effect, copied here (zero-extended to
 * this host's size) so the two can evolve separately. The add_loads and
 * alloc hooks go through one fixed function per registry slot, which clears
 * err, turns a positive return into ENGINE_EINVAL, prefixes the message with
 * the effect and the file, and keeps it for api_plugins_hook_error (the
 * identification swarm scores a failed evaluation as infinitely bad and would
 * otherwise lose the message). Cost: one extra indirect call per hook call.
 * The stage hooks of ABI 2 (blade, circulation, wake, core, source) have
 * trampolines of their own; an ABI 1 plug-in's descriptor (smaller size) is
 * zero-extended, so it has none of them and no inputs. */
#include "api/plugins.h"

#include <dirent.h>
#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/effect_plugin.h"
#include "engine/effects.h"
#include "engine/engine.h"

/* ---- SHA-256 (FIPS 180-4), for the origin a model records ---- */

typedef struct {
    uint32_t h[8];
    uint64_t len;
    unsigned char buf[64];
    size_t nbuf;
} sha256_ctx;

static const uint32_t K256[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

#define ROR(x, n) (((x) >> (n)) | ((x) << (32 - (n))))

static void sha256_block(sha256_ctx *c, const unsigned char *p)
{
    uint32_t w[64], a[8];
    for (int i = 0; i < 16; i++)
        w[i] = (uint32_t)p[4 * i] << 24 | (uint32_t)p[4 * i + 1] << 16 | (uint32_t)p[4 * i + 2] << 8 | p[4 * i + 3];
    for (int i = 16; i < 64; i++) {
        uint32_t s0 = ROR(w[i - 15], 7) ^ ROR(w[i - 15], 18) ^ (w[i - 15] >> 3);
        uint32_t s1 = ROR(w[i - 2], 17) ^ ROR(w[i - 2], 19) ^ (w[i - 2] >> 10);
        w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    memcpy(a, c->h, sizeof a);
    for (int i = 0; i < 64; i++) {
        uint32_t t1 =
            a[7] + (ROR(a[4], 6) ^ ROR(a[4], 11) ^ ROR(a[4], 25)) + ((a[4] & a[5]) ^ (~a[4] & a[6])) + K256[i] + w[i];
        uint32_t t2 = (ROR(a[0], 2) ^ ROR(a[0], 13) ^ ROR(a[0], 22)) + ((a[0] & a[1]) ^ (a[0] & a[2]) ^ (a[1] & a[2]));
        memmove(a + 1, a, 7 * sizeof a[0]);
        a[4] += t1;
        a[0] = t1 + t2;
    }
    for (int i = 0; i < 8; i++) c->h[i] += a[i];
}

static void sha256_init(sha256_ctx *c)
{
    static const uint32_t h0[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                   0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
    memcpy(c->h, h0, sizeof h0);
    c->len = 0;
    c->nbuf = 0;
}

static void sha256_update(sha256_ctx *c, const unsigned char *p, size_t n)
{
    c->len += n;
    while (n > 0) {
        size_t k = 64 - c->nbuf < n ? 64 - c->nbuf : n;
        memcpy(c->buf + c->nbuf, p, k);
        c->nbuf += k;
        p += k;
        n -= k;
        if (c->nbuf == 64) {
            sha256_block(c, c->buf);
            c->nbuf = 0;
        }
    }
}

static void sha256_final(sha256_ctx *c, char hex[65])
{
    uint64_t bits = c->len * 8;
    unsigned char pad = 0x80, z = 0, l[8];
    sha256_update(c, &pad, 1);
    while (c->nbuf != 56) sha256_update(c, &z, 1);
    for (int i = 0; i < 8; i++) l[i] = (unsigned char)(bits >> (56 - 8 * i));
    sha256_update(c, l, 8);
    for (int i = 0; i < 8; i++) snprintf(hex + 8 * i, 9, "%08x", c->h[i]);
}

int api_sha256_file(const char *path, char hex[65])
{
    FILE *f = fopen(path, "rb");
    if (!f) return -1;
    sha256_ctx c;
    sha256_init(&c);
    unsigned char b[8192];
    size_t k;
    while ((k = fread(b, 1, sizeof b, f)) > 0) sha256_update(&c, b, k);
    int bad = ferror(f);
    fclose(f);
    if (bad) return -1;
    sha256_final(&c, hex);
    return 0;
}

/* ---- the plug-in effects ---- */

typedef struct {
    frame_effect fx;     /* the plug-in's descriptor, zero-extended */
    effects_effect desc; /* what joins the registry */
    effects_hooks hooks; /* trampolines */
    char file[128];      /* base name of the .so */
    char sha256[65];
    int index; /* registry index once registered */
} slot;

static slot slots[EFFECTS_MAX_REGISTERED];
static int nslots; /* written by the loader before any request thread exists */

static _Thread_local char hook_msg[1024];
static _Thread_local int hook_failed;

static int hook_fail(const slot *s, const char *hook, int rc, char *err, size_t n)
{
    char why[384];
    snprintf(why, sizeof why, "%s", err && n && err[0] ? err : "(the hook gave no message)");
    int status = rc < 0 ? rc : ENGINE_EINVAL;
    /* an allocation failure's message keeps its "out of memory" start (engine.h) */
    if (status == ENGINE_ENOMEM)
        snprintf(hook_msg, sizeof hook_msg, "%s (effect %s, plug-in %s, %s hook)", why, s->fx.name, s->file, hook);
    else
        snprintf(hook_msg, sizeof hook_msg, "effect %s (plug-in %s) %s hook: %s", s->fx.name, s->file, hook, why);
    if (err && n) snprintf(err, n, "%s", hook_msg);
    hook_failed = 1;
    return status;
}

static int t_alloc(int k, void **state, int b, int ns, const double *r, const double *c, int na, int wr, char *err,
                   size_t n)
{
    const slot *s = &slots[k];
    if (err && n) err[0] = 0;
    int rc = s->fx.alloc(state, b, ns, r, c, na, wr, err, n);
    return rc ? hook_fail(s, "alloc", rc, err, n) : 0;
}

static int t_loads(int k, void *state, const effects_context *c, effects_loads *l, char *err, size_t n)
{
    const slot *s = &slots[k];
    if (err && n) err[0] = 0;
    int rc = s->fx.add_loads(state, c, l, err, n);
    return rc ? hook_fail(s, "add_loads", rc, err, n) : 0;
}

/* The stage hooks (ABI 2): one trampoline body per stage. */
#define STAGE_T(kind, T)                                                                         \
    static int t_##kind(int k, void *state, const effects_context *c, T *a, char *err, size_t n) \
    {                                                                                            \
        const slot *s = &slots[k];                                                               \
        if (err && n) err[0] = 0;                                                                \
        int rc = s->fx.kind(state, c, a, err, n);                                                \
        return rc ? hook_fail(s, #kind, rc, err, n) : 0;                                         \
    }
STAGE_T(blade, effects_blade)
STAGE_T(circulation, effects_circulation)
STAGE_T(wake, effects_wake)
STAGE_T(core, effects_core)
STAGE_T(source, effects_source)
#undef STAGE_T

#define STAGE_K(kind, T, k)                                                             \
    static int kind##_##k(void *s, const effects_context *c, T *a, char *err, size_t n) \
    {                                                                                   \
        return t_##kind(k, s, c, a, err, n);                                            \
    }
#define TRAMP(k)                                                                                               \
    STAGE_K(blade, effects_blade, k)                                                                           \
    STAGE_K(circulation, effects_circulation, k)                                                               \
    STAGE_K(wake, effects_wake, k)                                                                             \
    STAGE_K(core, effects_core, k)                                                                             \
    STAGE_K(source, effects_source, k)                                                                         \
    static int alloc_##k(void **s, int b, int ns, const double *r, const double *c, int na, int wr, char *err, \
                         size_t n)                                                                             \
    {                                                                                                          \
        return t_alloc(k, s, b, ns, r, c, na, wr, err, n);                                                     \
    }                                                                                                          \
    static int loads_##k(void *s, const effects_context *c, effects_loads *l, char *err, size_t n)             \
    {                                                                                                          \
        return t_loads(k, s, c, l, err, n);                                                                    \
    }
TRAMP(0)
TRAMP(1)
TRAMP(2)
TRAMP(3)
TRAMP(4)
TRAMP(5)
TRAMP(6)
TRAMP(7)
#undef TRAMP
#undef STAGE_K
_Static_assert(EFFECTS_MAX_REGISTERED == 8, "one trampoline set per registry slot");

static const struct {
    int (*alloc)(void **, int, int, const double *, const double *, int, int, char *, size_t);
    int (*add_loads)(void *, const effects_context *, effects_loads *, char *, size_t);
    int (*blade)(void *, const effects_context *, effects_blade *, char *, size_t);
    int (*circulation)(void *, const effects_context *, effects_circulation *, char *, size_t);
    int (*wake)(void *, const effects_context *, effects_wake *, char *, size_t);
    int (*core)(void *, const effects_context *, effects_core *, char *, size_t);
    int (*source)(void *, const effects_context *, effects_source *, char *, size_t);
} tramps[EFFECTS_MAX_REGISTERED] = {
#define TR(k)                                                                            \
    {                                                                                    \
        alloc_##k, loads_##k, blade_##k, circulation_##k, wake_##k, core_##k, source_##k \
    }
    TR(0), TR(1), TR(2), TR(3), TR(4),
    TR(5), TR(6), TR(7)
#undef TR
};

int api_plugins_hook_error(char *err, size_t n)
{
    if (!hook_failed) return 0;
    if (err && n) snprintf(err, n, "%s", hook_msg);
    hook_failed = 0;
    return 1;
}

int api_plugins_count(void) { return nslots; }

static const slot *slot_of(int effect)
{
    for (int k = 0; k < nslots; k++)
        if (slots[k].index == effect) return &slots[k];
    return NULL;
}

/* "built-in", "plug-in x.so" or "registered by the program" for messages. */
static void owner_text(int effect, char *out, size_t n)
{
    const slot *s = slot_of(effect);
    if (effect < 0)
        snprintf(out, n, "a core parameter");
    else if (s)
        snprintf(out, n, "effect %s of plug-in %s", s->fx.name, s->file);
    else if (effect < EFFECTS_NBUILTIN)
        snprintf(out, n, "the built-in effect %s", effects_get(effect)->name);
    else
        snprintf(out, n, "effect %s registered by the program", effects_get(effect)->name);
}

/* ---- one plug-in's registration ---- */

typedef struct {
    const char *file;
    int first, count; /* slots[first .. first + count) queued, not yet registered */
    int bad;
    char *err;
    size_t n;
} pending;

static int refuse(pending *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int refuse(pending *p, const char *fmt, ...)
{
    if (p->bad) return -1; /* the first reason is the one reported */
    int k = snprintf(p->err, p->n, "%s: ", p->file);
    va_list ap;
    va_start(ap, fmt);
    if (k >= 0 && (size_t)k < p->n) vsnprintf(p->err + k, p->n - (size_t)k, fmt, ap);
    va_end(ap);
    p->bad = 1;
    return -1;
}

static int name_ok(const char *s)
{
    if (!s || !s[0] || strlen(s) > 63) return 0;
    for (; *s; s++)
        if (!((*s >= 'a' && *s <= 'z') || (*s >= '0' && *s <= '9') || *s == '_')) return 0;
    return 1;
}

/* The queued effect named name, or NULL. */
static const slot *queued(const pending *p, const char *name, int upto)
{
    for (int k = p->first; k < upto; k++)
        if (strcmp(slots[k].fx.name, name) == 0) return &slots[k];
    return NULL;
}

static int check_params(pending *p, const frame_effect *fx, int upto)
{
    size_t nl = strlen(fx->name);
    int total = effects_param_count();
    for (int k = p->first; k < upto; k++) total += slots[k].fx.nparams;
    if (fx->nparams < 0 || (fx->nparams > 0 && !fx->params))
        return refuse(p, "effect %s: nparams %d without a parameter table", fx->name, fx->nparams);
    if (total + fx->nparams > EFFECTS_MAX_PARAMS)
        return refuse(p, "effect %s: the parameter vector would exceed %d parameters", fx->name, EFFECTS_MAX_PARAMS);
    for (int j = 0; j < fx->nparams; j++) {
        const effects_param *q = &fx->params[j];
        if (!q->name || strncmp(q->name, fx->name, nl) != 0 || q->name[nl] != '.' || !name_ok(q->name + nl + 1))
            return refuse(p, "effect %s: parameter %d is named \"%s\"; it must be \"%s.<name>\" ([a-z0-9_])", fx->name,
                          j, q->name ? q->name : "(null)", fx->name);
        if (!q->unit || !q->description)
            return refuse(p, "effect %s: parameter %s needs a unit (\"\" if none) and a description", fx->name,
                          q->name);
        if (!(isfinite(q->lo) && isfinite(q->hi) && q->lo <= q->def && q->def <= q->hi && q->lo < q->hi))
            return refuse(p, "effect %s: parameter %s needs finite bounds lo < hi with lo <= default <= hi", fx->name,
                          q->name);
        int other = effects_param_index(q->name);
        if (other >= 0) {
            char who[160];
            owner_text(effects_param_owner(other), who, sizeof who);
            return refuse(p, "parameter %s of effect %s collides with parameter %s of %s", q->name, fx->name, q->name,
                          who);
        }
        for (int k = p->first; k < upto; k++)
            for (int i = 0; i < slots[k].fx.nparams; i++)
                if (strcmp(slots[k].fx.params[i].name, q->name) == 0)
                    return refuse(p,
                                  "parameter %s of effect %s collides with parameter %s of effect %s of the same "
                                  "plug-in",
                                  q->name, fx->name, q->name, slots[k].fx.name);
        for (int i = 0; i < j; i++)
            if (strcmp(fx->params[i].name, q->name) == 0)
                return refuse(p, "effect %s lists parameter %s twice", fx->name, q->name);
    }
    return 0;
}

/* The effect's known inputs (ABI 2): named "<effect>.<input>", bounds around
 * the default, no collision, within EFFECTS_MAX_INPUTS. */
static int check_inputs(pending *p, const frame_effect *fx, int upto)
{
    size_t nl = strlen(fx->name);
    int total = effects_input_count();
    for (int k = p->first; k < upto; k++) total += slots[k].fx.ninputs;
    if (fx->ninputs < 0 || (fx->ninputs > 0 && !fx->inputs))
        return refuse(p, "effect %s: ninputs %d without an input table", fx->name, fx->ninputs);
    if (total + fx->ninputs > EFFECTS_MAX_INPUTS)
        return refuse(p, "effect %s: the input vector would exceed %d inputs", fx->name, EFFECTS_MAX_INPUTS);
    for (int j = 0; j < fx->ninputs; j++) {
        const effects_input *q = &fx->inputs[j];
        if (!q->name || strncmp(q->name, fx->name, nl) != 0 || q->name[nl] != '.' || !name_ok(q->name + nl + 1))
            return refuse(p, "effect %s: input %d is named \"%s\"; it must be \"%s.<name>\" ([a-z0-9_])", fx->name, j,
                          q->name ? q->name : "(null)", fx->name);
        if (!q->unit || !q->description)
            return refuse(p, "effect %s: input %s needs a unit (\"\" if none) and a description", fx->name, q->name);
        if (!(isfinite(q->lo) && isfinite(q->hi) && q->lo <= q->def && q->def <= q->hi && q->lo < q->hi))
            return refuse(p, "effect %s: input %s needs finite bounds lo < hi with lo <= default <= hi", fx->name,
                          q->name);
        if (effects_input_index(q->name) >= 0 || effects_param_index(q->name) >= 0)
            return refuse(p, "input %s of effect %s collides with an existing parameter or input", q->name, fx->name);
        for (int i = 0; i < j; i++)
            if (strcmp(fx->inputs[i].name, q->name) == 0)
                return refuse(p, "effect %s lists input %s twice", fx->name, q->name);
    }
    return 0;
}

static int host_register(const frame_effect_host *host, const frame_effect *e)
{
    pending *p = host->opaque;
    if (!e) return refuse(p, "register_effect(NULL)");
    if (e->abi < FRAME_EFFECT_ABI_MIN || e->abi > FRAME_EFFECT_ABI)
        return refuse(p,
                      "built against effect plug-in ABI %u, this frame speaks ABI %d (and loads ABI %d to %d): "
                      "rebuild it against this frame's engine/effect_plugin.h (make effect SRC=..., or pkg-config "
                      "frame-effect)",
                      e->abi, FRAME_EFFECT_ABI, FRAME_EFFECT_ABI_MIN, FRAME_EFFECT_ABI);
    /* what each ABI's frame_effect holds at least: ABI 1 up to add_loads, ABI 2 up to ninputs */
    size_t need = e->abi == 1 ? offsetof(frame_effect, add_loads) + sizeof e->add_loads
                              : offsetof(frame_effect, ninputs) + sizeof e->ninputs;
    if (e->size < need)
        return refuse(p, "its frame_effect is %zu bytes, ABI %u needs at least %zu: built against a broken header",
                      e->size, e->abi, need);
    int k = p->first + p->count;
    if (effects_count() + p->count >= EFFECTS_NBUILTIN + EFFECTS_MAX_REGISTERED || k >= EFFECTS_MAX_REGISTERED)
        return refuse(p, "the registry is full (at most %d registered effects)", EFFECTS_MAX_REGISTERED);
    slot *s = &slots[k];
    memset(s, 0, sizeof *s);
    memcpy(&s->fx, e, e->size < sizeof s->fx ? e->size : sizeof s->fx); /* a newer plug-in: the fields we know */
    s->fx.size = sizeof s->fx;
    const frame_effect *fx = &s->fx;
    if (!name_ok(fx->name))
        return refuse(p, "effect name \"%s\" must be 1-63 characters of [a-z0-9_]", fx->name ? fx->name : "(null)");
    if (!fx->version || !fx->version[0] || !fx->description || !fx->signature || !fx->components)
        return refuse(p, "effect %s needs a version, a description, a signature and components", fx->name);
    int other = effects_find(fx->name);
    if (other >= 0) {
        char who[160];
        owner_text(other, who, sizeof who);
        return refuse(p, "effect %s collides with %s", fx->name, who);
    }
    if (queued(p, fx->name, k)) return refuse(p, "registers effect %s twice", fx->name);
    if (fx->requires && effects_find(fx->requires) < 0 && !queued(p, fx->requires, k))
        return refuse(p, "effect %s requires effect %s, which is not registered", fx->name, fx->requires);
    if (check_params(p, fx, k)) return -1;
    if (check_inputs(p, fx, k)) return -1;
    snprintf(s->file, sizeof s->file, "%s", p->file);
    p->count++;
    return 0;
}

/* Registers the queued effects of p (all checked). */
static int commit(pending *p)
{
    for (int k = p->first; k < p->first + p->count; k++) {
        slot *s = &slots[k];
        const frame_effect *fx = &s->fx;
        s->hooks = (effects_hooks){fx->alloc ? tramps[k].alloc : NULL,
                                   fx->free,
                                   fx->add_loads ? tramps[k].add_loads : NULL,
                                   fx->blade ? tramps[k].blade : NULL,
                                   fx->circulation ? tramps[k].circulation : NULL,
                                   fx->wake ? tramps[k].wake : NULL,
                                   fx->core ? tramps[k].core : NULL,
                                   fx->source ? tramps[k].source : NULL};
        int has = fx->alloc || fx->free || fx->add_loads || fx->blade || fx->circulation || fx->wake || fx->core ||
                  fx->source;
        s->desc = (effects_effect){fx->name,
                                   fx->description,
                                   fx->signature,
                                   fx->components,
                                   fx->default_on,
                                   fx->requires ? effects_find(fx->requires) : -1,
                                   fx->params,
                                   fx->nparams,
                                   has ? &s->hooks : NULL,
                                   fx->ninputs > 0 ? fx->inputs : NULL,
                                   fx->ninputs};
        int rc = effects_register(&s->desc);
        if (rc < 0)
            return refuse(p, "effects_register(%s) refused it (%s)", fx->name,
                          rc == ENGINE_ESTATE   ? "an engine workspace exists: plug-ins load at start-up only"
                          : rc == ENGINE_ELIMIT ? "the registry is full"
                                                : "an invalid descriptor");
        s->index = rc;
        nslots = k + 1;
    }
    return 0;
}

static int load_one(const char *dir, const char *name, char *err, size_t n)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    pending p = {name, nslots, 0, 0, err, n};
    char hex[65];
    if (api_sha256_file(path, hex)) return refuse(&p, "cannot read %s: %s", path, strerror(errno));
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) return refuse(&p, "dlopen failed: %s", dlerror());
    frame_effect_entry entry;
    void *sym = dlsym(h, FRAME_EFFECT_ENTRY);
    memcpy(&entry, &sym, sizeof entry); /* ISO C has no object-to-function pointer conversion */
    if (!sym) {
        dlclose(h);
        return refuse(&p, "no %s entry point: not a FRAME effect plug-in (engine/effect_plugin.h)", FRAME_EFFECT_ENTRY);
    }
    frame_effect_host host = {FRAME_EFFECT_ABI, sizeof host, name, host_register, &p};
    int rc = entry(&host);
    if (!p.bad && rc != 0) refuse(&p, "%s returned %d", FRAME_EFFECT_ENTRY, rc);
    if (!p.bad && p.count == 0) refuse(&p, "registers no effect");
    if (!p.bad) commit(&p);
    if (p.bad) {
        if (nslots == p.first) dlclose(h); /* nothing of it is in the registry */
        return -1;
    }
    for (int k = p.first; k < nslots; k++) memcpy(slots[k].sha256, hex, sizeof hex);
    return 0; /* the handle stays open for the life of the process */
}

static int by_name(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

int api_plugins_load(const char *dir, char *err, size_t n)
{
    if (!dir || !dir[0]) return 0;
    DIR *d = opendir(dir);
    if (!d) {
        snprintf(err, n, "effects folder %s: %s", dir, strerror(errno));
        return -1;
    }
    char **names = NULL;
    size_t cnt = 0, cap = 0;
    int rc = 0;
    for (struct dirent *de; (de = readdir(d));) {
        size_t l = strlen(de->d_name);
        if (l < 4 || strcmp(de->d_name + l - 3, ".so") != 0 || de->d_name[0] == '.') continue;
        if (cnt == cap) {
            char **nn = realloc(names, sizeof *names * (cap = cap ? 2 * cap : 16));
            if (!nn) {
                rc = -1;
                break;
            }
            names = nn;
        }
        if (!(names[cnt] = strdup(de->d_name))) {
            rc = -1;
            break;
        }
        cnt++;
    }
    closedir(d);
    if (rc) snprintf(err, n, "out of memory listing %s", dir);
    if (names) qsort(names, cnt, sizeof *names, by_name);
    for (size_t i = 0; i < cnt && !rc; i++) rc = load_one(dir, names[i], err, n);
    for (size_t i = 0; i < cnt; i++) free(names[i]);
    free(names);
    return rc;
}

/* ---- origins, models ---- */

static json_t *origin(const slot *s)
{
    return json_pack("{s:s,s:s,s:s}", "file", s->file, "version", s->fx.version, "sha256", s->sha256);
}

json_t *api_plugin_origin_json(int effect)
{
    const slot *s = slot_of(effect);
    return s ? origin(s) : NULL;
}

json_t *api_plugins_used_json(const unsigned char *effects)
{
    json_t *a = NULL;
    for (int k = 0; k < nslots; k++) {
        if (!effects[slots[k].index]) continue;
        if (!a && !(a = json_array())) return NULL;
        json_t *o = origin(&slots[k]);
        if (o) json_object_set_new(o, "effect", json_string(slots[k].fx.name));
        json_array_append_new(a, o);
    }
    return a;
}

int api_model_effects_parse_v(const json_t *effects, const json_t *report, long long model_id, unsigned char *out,
                              api_invalid *e)
{
    if (!effects) return 0;
    if (!json_is_object(effects))
        return api_invalid_set(e, API_P_INTERNAL, "model.effects", "model %lld: its effects are not an object",
                               model_id);
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)effects, key, v)
    {
        char f[160];
        api_path(f, sizeof f, "model.effects.%s", key);
        if (!json_is_boolean(v)) return api_invalid_set(e, API_P_INTERNAL, f, "%s must be true or false", f);
        int k = effects_find(key);
        if (k >= 0) {
            out[k] = json_is_true(v);
            continue;
        }
        if (!json_is_true(v)) continue; /* an effect the model had off: nothing of it is needed */
        const json_t *rec = NULL, *r;
        size_t i;
        json_array_foreach(json_object_get(report, "plugins"), i, r)
        {
            const char *name = json_string_value(json_object_get(r, "effect"));
            if (name && strcmp(name, key) == 0) rec = r;
        }
        if (rec)
            return api_invalid_set(
                e, API_P_CONFLICT, f,
                "model %lld was identified with effect %s of plug-in %s (version %s, sha256 %s), which this server "
                "has not loaded: start it with --effects-dir (FRAME_EFFECTS_DIR) naming a folder that holds it",
                model_id, key, json_string_value(json_object_get(rec, "file")),
                json_string_value(json_object_get(rec, "version")), json_string_value(json_object_get(rec, "sha256")));
        return api_invalid_set(e, API_P_CONFLICT, f,
                               "model %lld was identified with effect %s, which this server does not have (a plug-in "
                               "not loaded? see GET /effects)",
                               model_id, key);
    }
    return 0;
}

int api_model_effects_parse(const json_t *effects, const json_t *report, long long model_id, unsigned char *out,
                            api_response *res)
{
    api_invalid e;
    return api_model_effects_parse_v(effects, report, model_id, out, &e) ? api_invalid_problem(res, &e) : 0;
}

void api_model_params_prune(json_t *params)
{
    if (!json_is_object(params)) return;
    const char *key;
    json_t *v, *tmp;
    json_object_foreach_safe(params, tmp, key, v)
    {
        (void)v;
        const char *dot = strchr(key, '.');
        char eff[128];
        if (effects_param_index(key) >= 0 || !dot || (size_t)(dot - key) >= sizeof eff) continue;
        memcpy(eff, key, (size_t)(dot - key));
        eff[dot - key] = 0;
        if (effects_find(eff) < 0) json_object_del(params, key);
    }
}
