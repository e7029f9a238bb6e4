/* wav.h — a microphone recording uploaded as a WAV file (base64 in the
 * JSON request), read with libsndfile from memory. Ownership: *samples is
 * malloc'd and owned by the caller. Prefix fmt_ as every codec. */
#ifndef FRAME_API_WAV_H
#define FRAME_API_WAV_H

#include <stddef.h>

/* Decodes base64 text (RFC 4648, padding optional, whitespace ignored).
 * Returns the byte count, or -1 on a character outside the alphabet. */
long fmt_base64_decode(const char *in, size_t len, unsigned char *out, size_t cap);

/* Reads channel `channel` (0-based) of the WAV bytes as doubles (libsndfile's
 * normalisation: integer PCM to [-1, 1), float files as stored) times
 * scale. 0, or -1 with a message in err. */
int fmt_wav_read(const unsigned char *bytes, size_t len, int channel, double scale, double **samples, long *n,
                 double *sample_rate_hz, int *channels, char *err, size_t errn);

#endif
