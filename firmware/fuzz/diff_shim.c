/* The C receiver behind a flat interface for the differential fuzzer (tests/device/
 * test_frames_differential.py, through ctypes): feed one byte stream to a fresh receiver and report
 * what it accepted and counted, so that the host's Python decoder (mract.device.frames) can be held
 * against it on the same streams. Built as a shared library (cc -shared -fPIC with mract_proto.c). */
#include <stddef.h>
#include <stdint.h>

#include "mract_proto.h"

/* Accepted frames go to out as [type, seq lo, seq hi, len, payload...]; counts gets ok, crc,
 * truncated, malformed, replayed. Returns the bytes written to out, or -1 if out is too small. */
long mp_diff_feed(const uint8_t *data, size_t n, int check_replay, uint8_t *out, size_t cap, uint32_t counts[5])
{
    mp_rx_t rx;
    mp_frame_t f;
    size_t at = 0;
    mp_rx_init(&rx, check_replay);
    for (size_t i = 0; i < n; i++) {
        if (!mp_rx_byte(&rx, data[i], &f)) continue;
        if (at + 4u + f.len > cap) return -1;
        out[at++] = f.type;
        out[at++] = (uint8_t)f.seq;
        out[at++] = (uint8_t)(f.seq >> 8);
        out[at++] = f.len;
        for (unsigned k = 0; k < f.len; k++) out[at++] = f.payload[k];
    }
    counts[0] = rx.cnt.ok;
    counts[1] = rx.cnt.crc;
    counts[2] = rx.cnt.truncated;
    counts[3] = rx.cnt.malformed;
    counts[4] = rx.cnt.replayed;
    return (long)at;
}
