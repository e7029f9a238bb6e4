/* test_wav.c — WAV uploads for /process: a float and a 16-bit PCM WAV file
 * built byte by byte here (RIFF layout, independent of libsndfile), base64
 * encoded, decoded and read back: the samples, the scale and the sample
 * rate survive; bad base64 and a non-WAV body are refused. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/formats/wav.h"

static void put32(unsigned char *p, uint32_t v)
{
    p[0] = v & 255;
    p[1] = (v >> 8) & 255;
    p[2] = (v >> 16) & 255;
    p[3] = v >> 24;
}
static void put16(unsigned char *p, uint16_t v)
{
    p[0] = v & 255;
    p[1] = v >> 8;
}

/* A mono WAV: format 3 (IEEE float, 32 bit) or 1 (PCM, 16 bit). */
static size_t make_wav(unsigned char *b, int fmt, int rate, const double *x, int n)
{
    int bps = fmt == 3 ? 4 : 2;
    memcpy(b, "RIFF", 4);
    put32(b + 4, (uint32_t)(36 + n * bps));
    memcpy(b + 8, "WAVEfmt ", 8);
    put32(b + 16, 16);
    put16(b + 20, (uint16_t)fmt);
    put16(b + 22, 1);
    put32(b + 24, (uint32_t)rate);
    put32(b + 28, (uint32_t)(rate * bps));
    put16(b + 32, (uint16_t)bps);
    put16(b + 34, (uint16_t)(8 * bps));
    memcpy(b + 36, "data", 4);
    put32(b + 40, (uint32_t)(n * bps));
    for (int i = 0; i < n; i++) {
        if (fmt == 3) {
            float f = (float)x[i];
            uint32_t u;
            memcpy(&u, &f, 4);
            put32(b + 44 + 4 * i, u);
        } else {
            put16(b + 44 + 2 * i, (uint16_t)(int16_t)lrint(x[i] * 32768)); /* libsndfile reads PCM as v / 32768 */
        }
    }
    return (size_t)(44 + n * bps);
}

static char *b64(const unsigned char *in, size_t n)
{
    static const char t[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    char *o = malloc(4 * (n / 3 + 2) + 1);
    size_t k = 0;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)in[i] << 16 | (i + 1 < n ? (uint32_t)in[i + 1] << 8 : 0) | (i + 2 < n ? in[i + 2] : 0);
        o[k++] = t[v >> 18];
        o[k++] = t[(v >> 12) & 63];
        o[k++] = i + 1 < n ? t[(v >> 6) & 63] : '=';
        o[k++] = i + 2 < n ? t[v & 63] : '=';
    }
    o[k] = 0;
    return o;
}

static void roundtrip(int fmt, double tol)
{
    enum { N = 480 };
    double x[N];
    for (int i = 0; i < N; i++)
        x[i] = 0.6 * sin(2 * M_PI * 50.0 * i / 4800.0) + 0.2 * cos(2 * M_PI * 730.0 * i / 4800.0);
    unsigned char wav[44 + 4 * N];
    size_t len = make_wav(wav, fmt, 4800, x, N);
    char *text = b64(wav, len);
    unsigned char back[sizeof wav];
    long nb = fmt_base64_decode(text, strlen(text), back, sizeof back);
    assert_int_equal(nb, (long)len);
    assert_memory_equal(back, wav, len);
    double *y = NULL, fs = 0;
    long n = 0;
    int ch = 0;
    char err[256];
    assert_int_equal(fmt_wav_read(back, (size_t)nb, 0, 2.385, &y, &n, &fs, &ch, err, sizeof err), 0);
    assert_int_equal(n, N);
    assert_int_equal(ch, 1);
    assert_float_equal(fs, 4800, 0);
    for (int i = 0; i < N; i++) assert_float_equal(y[i], 2.385 * x[i], tol);
    free(y);
    free(text);
}

static void test_float_wav(void **state)
{
    (void)state;
    roundtrip(3, 1e-6);
}

static void test_pcm16_wav(void **state)
{
    (void)state;
    roundtrip(1, 0.5 * 2.385 / 32768.0 + 1e-12); /* half a step of the 16-bit code */
}

static void test_refusals(void **state)
{
    (void)state;
    unsigned char out[64];
    assert_int_equal(fmt_base64_decode("not*base64", 10, out, sizeof out), -1);
    const char junk[] = "this is not a sound file at all, just text padding it out";
    double *y = NULL, fs;
    long n;
    int ch;
    char err[256];
    assert_int_equal(fmt_wav_read((const unsigned char *)junk, sizeof junk, 0, 1, &y, &n, &fs, &ch, err, sizeof err),
                     -1);
    assert_non_null(strstr(err, "sound file"));
}

/* RFC 4648 section 10's test vectors, padded and (as wav.h allows) unpadded. */
static void test_base64_vectors(void **state)
{
    (void)state;
    static const char *const enc[] = {"", "Zg==", "Zm8=", "Zm9v", "Zm9vYg==", "Zm9vYmE=", "Zm9vYmFy"};
    static const char *const unpadded[] = {"", "Zg", "Zm8", "Zm9v", "Zm9vYg", "Zm9vYmE", "Zm9vYmFy"};
    static const char *const dec[] = {"", "f", "fo", "foo", "foob", "fooba", "foobar"};
    unsigned char out[16];
    for (int i = 0; i < 7; i++) {
        long n = fmt_base64_decode(enc[i], strlen(enc[i]), out, sizeof out);
        assert_int_equal(n, (long)strlen(dec[i]));
        assert_memory_equal(out, dec[i], (size_t)n);
        n = fmt_base64_decode(unpadded[i], strlen(unpadded[i]), out, sizeof out);
        assert_int_equal(n, (long)strlen(dec[i]));
        assert_memory_equal(out, dec[i], (size_t)n);
    }
    /* MIME line breaks and spaces are ignored */
    assert_int_equal(fmt_base64_decode("Zm9v\r\nYmFy\n", 11, out, sizeof out), 6);
    assert_memory_equal(out, "foobar", 6);
}

/* Issue 19: mixed alphabets and = anywhere were accepted. */
static void test_base64_strict(void **state)
{
    (void)state;
    unsigned char out[16];
    char err[160];
    static const struct {
        const char *text, *why;
    } bad[] = {
        {"Zm9v-mFy", "URL-safe"},         /* the URL-safe alphabet (was taken for +) */
        {"Zm9v_mFy", "URL-safe"},         /* likewise for / */
        {"Zm=9vYmFy", "follows padding"}, /* = inside the text */
        {"=Zm9v", "follows padding"},
        {"Zg==Zg==", "follows padding"}, /* two padded groups concatenated */
        {"Zg=", "padding"},              /* padding that does not complete the group */
        {"Zg===", "padding"},
        {"Zm9vY", "lone character"}, /* 5 characters: one too many */
        {"Zh==", "bits set"},        /* not the canonical encoding of "f" */
        {"Zm9=", "bits set"},
        {"Zm9v*", "alphabet"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = 0;
        long n = fmt_base64_decode_msg(bad[i].text, strlen(bad[i].text), out, sizeof out, err, sizeof err);
        if (n != -1 || !strstr(err, bad[i].why))
            fail_msg("\"%s\": %ld, \"%s\" (expected -1 and \"%s\")", bad[i].text, n, err, bad[i].why);
    }
    /* too small an output buffer is an error, never a cut */
    assert_int_equal(fmt_base64_decode("Zm9vYmFy", 8, out, 3), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_float_wav),      cmocka_unit_test(test_pcm16_wav),     cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_base64_vectors), cmocka_unit_test(test_base64_strict),
    };
    return cmocka_run_group_tests_name("api_wav", tests, NULL, NULL);
}
