/* wav.c — see wav.h. */
#include "api/formats/wav.h"

#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int b64_value(int c)
{
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
}

static long b64_fail(char *err, size_t errn, const char *fmt, size_t at)
{
    if (err && errn) snprintf(err, errn, fmt, at);
    return -1;
}

long fmt_base64_decode_msg(const char *in, size_t len, unsigned char *out, size_t cap, char *err, size_t errn)
{
    unsigned acc = 0;
    int bits = 0;
    size_t n = 0, digits = 0, pad = 0, last = 0;
    for (size_t i = 0; i < len; i++) {
        int c = (unsigned char)in[i];
        if (c == ' ' || c == '\n' || c == '\r' || c == '\t') continue; /* line breaks of MIME-wrapped text */
        if (c == '=') {
            pad++;
            continue;
        }
        int v = b64_value(c);
        if (v < 0)
            return b64_fail(err, errn,
                            c == '-' || c == '_' ? "character %zu is of the URL-safe alphabet; use the standard one "
                                                   "(RFC 4648 section 4: + and /)"
                                                 : "character %zu is not in the base64 alphabet (RFC 4648 section 4)",
                            i);
        if (pad) return b64_fail(err, errn, "character %zu follows padding: = may only end the text", i);
        digits++;
        last = i;
        acc = (acc << 6) | (unsigned)v;
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            if (n >= cap) return b64_fail(err, errn, "the decoded data exceed %zu bytes", cap);
            out[n++] = (unsigned char)(acc >> bits);
            acc &= (1u << bits) - 1;
        }
    }
    size_t rem = digits % 4;
    if (rem == 1) return b64_fail(err, errn, "the text ends in a lone character (position %zu)", last);
    if (pad && (pad > 2 || (digits + pad) % 4))
        return b64_fail(err, errn, "%zu padding characters do not complete the last group of four", pad);
    if (acc) return b64_fail(err, errn, "the last character (position %zu) has bits set beyond the data", last);
    return (long)n;
}

long fmt_base64_decode(const char *in, size_t len, unsigned char *out, size_t cap)
{
    return fmt_base64_decode_msg(in, len, out, cap, NULL, 0);
}

typedef struct {
    const unsigned char *p;
    sf_count_t len, pos;
} membuf;

static sf_count_t vio_len(void *u) { return ((membuf *)u)->len; }
static sf_count_t vio_tell(void *u) { return ((membuf *)u)->pos; }

static sf_count_t vio_seek(sf_count_t off, int whence, void *u)
{
    membuf *m = u;
    sf_count_t to = whence == SEEK_SET ? off : whence == SEEK_CUR ? m->pos + off : m->len + off;
    if (to < 0 || to > m->len) return -1;
    return m->pos = to;
}

static sf_count_t vio_read(void *ptr, sf_count_t count, void *u)
{
    membuf *m = u;
    sf_count_t k = m->len - m->pos < count ? m->len - m->pos : count;
    memcpy(ptr, m->p + m->pos, (size_t)k);
    m->pos += k;
    return k;
}

static sf_count_t vio_write(const void *ptr, sf_count_t count, void *u)
{
    (void)ptr;
    (void)count;
    (void)u;
    return 0;
}

int fmt_wav_read(const unsigned char *bytes, size_t len, int channel, double scale, double **samples, long *n,
                 double *sample_rate_hz, int *channels, char *err, size_t errn)
{
    SF_VIRTUAL_IO vio = {vio_len, vio_seek, vio_read, vio_write, vio_tell};
    membuf m = {bytes, (sf_count_t)len, 0};
    SF_INFO info = {0};
    SNDFILE *f = sf_open_virtual(&vio, SFM_READ, &info, &m);
    if (!f) {
        snprintf(err, errn, "not a readable sound file: %s", sf_strerror(NULL));
        return -1;
    }
    *channels = info.channels;
    if (channel < 0 || channel >= info.channels || info.frames <= 0 || info.frames > 100000000) {
        if (channel < 0 || channel >= info.channels)
            snprintf(err, errn, "the file has %d channel(s)", info.channels);
        else
            snprintf(err, errn, "the file holds %lld frames", (long long)info.frames);
        sf_close(f);
        return -1;
    }
    double *all = malloc(sizeof(double) * (size_t)info.frames * (size_t)info.channels);
    double *one = malloc(sizeof(double) * (size_t)info.frames);
    sf_count_t got = all && one ? sf_readf_double(f, all, info.frames) : 0;
    sf_close(f);
    if (got <= 0) {
        free(all);
        free(one);
        snprintf(err, errn, "cannot read the samples");
        return -1;
    }
    for (sf_count_t i = 0; i < got; i++) one[i] = scale * all[i * info.channels + channel];
    free(all);
    *samples = one;
    *n = (long)got;
    *sample_rate_hz = info.samplerate;
    return 0;
}
