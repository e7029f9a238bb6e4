/* wav.h — a microphone recording uploaded as a WAV file (base64 in the
 * JSON request), read with libsndfile from memory. Ownership: *samples is
 * malloc'd and owned by the caller. Prefix fmt_ as every codec. */
#ifndef FRAME_API_WAV_H
#define FRAME_API_WAV_H

#include <stddef.h>

/* Decodes base64 text strictly (RFC 4648 section 4): the standard alphabet
 * only (A-Z a-z 0-9 + /; the URL-safe - and _ are refused), = only at the
 * end, completing the last group of four (the padding may be left out:
 * an unpadded last group of 2 or 3 characters is taken), no lone last
 * character, no bits set beyond the data (the canonical encoding, section
 * 3.5). Spaces, tabs, CR and LF are ignored anywhere (MIME line breaks).
 * Returns the byte count, or -1 with the reason and the position in err. */
long fmt_base64_decode_msg(const char *in, size_t len, unsigned char *out, size_t cap, char *err, size_t errn);
/* The same without the message. */
long fmt_base64_decode(const char *in, size_t len, unsigned char *out, size_t cap);

/* Reads channel `channel` (0-based) of the WAV bytes as doubles (libsndfile's
 * normalisation: integer PCM to [-1, 1), float files as stored) times
 * scale. 0, or -1 with a message in err. */
int fmt_wav_read(const unsigned char *bytes, size_t len, int channel, double scale, double **samples, long *n,
                 double *sample_rate_hz, int *channels, char *err, size_t errn);

#endif
