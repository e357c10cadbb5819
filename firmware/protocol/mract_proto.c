/* Bench protocol frames (docs/protocol.md). Mirrors src/mract/device/frames.py. */
#include "mract_proto.h"

uint16_t mp_crc16(const uint8_t *data, size_t n, uint16_t crc)
{
    for (size_t i = 0; i < n; i++) {
        crc ^= (uint16_t)(data[i] << 8);
        for (int b = 0; b < 8; b++)
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

int mp_payload_ok(uint8_t type, uint8_t len)
{
    switch (type) {
    case MP_PING: return len == 0;
    case MP_PARAM: return len >= 8 && (len - 2) % 6 == 0 && (len - 2) / 6 <= 10;
    case MP_COMMIT: return len == 1;
    case MP_COMMAND: return len == 5;
    case MP_SAMPLE: return len >= 8 && len % 4 == 0 && (len - 4) / 4 <= 12;
    case MP_ACK: return len == 4;
    case MP_OUTPUT: return len >= 14 && (len - 14) % 4 == 0 && (len - 14) / 4 <= 12;
    case MP_TELEMETRY: return len == 22;
    case MP_STATS: return len == 24;
    case MP_ACTUATORS: return len == 20;
    default: return 0;
    }
}

int mp_seq_newer(uint16_t seq, uint16_t last)
{
    uint16_t d = (uint16_t)(seq - last);
    return d >= 1u && d <= 0x7FFFu;
}

static size_t put_escaped(uint8_t *dst, size_t at, size_t cap, uint8_t b)
{
    if (b == MP_FLAG || b == MP_ESC) {
        if (at + 2 > cap) return 0;
        dst[at] = MP_ESC;
        dst[at + 1] = (uint8_t)(b ^ MP_ESC_XOR);
        return at + 2;
    }
    if (at + 1 > cap) return 0;
    dst[at] = b;
    return at + 1;
}

size_t mp_encode(uint8_t *dst, size_t cap, uint8_t type, uint16_t seq, const uint8_t *payload, uint8_t len)
{
    uint8_t head[4] = {len, type, (uint8_t)seq, (uint8_t)(seq >> 8)};
    if (len > MP_MAX_PAYLOAD || !mp_payload_ok(type, len) || cap < 2) return 0;
    uint16_t crc = mp_crc16(head, 4, 0xFFFFu);
    crc = mp_crc16(payload, len, crc);
    size_t at = 0;
    dst[at++] = MP_FLAG;
    for (size_t i = 0; i < 4 && at; i++) at = put_escaped(dst, at, cap, head[i]);
    for (size_t i = 0; i < len && at; i++) at = put_escaped(dst, at, cap, payload[i]);
    if (at) at = put_escaped(dst, at, cap, (uint8_t)crc);
    if (at) at = put_escaped(dst, at, cap, (uint8_t)(crc >> 8));
    if (!at || at + 1 > cap) return 0;
    dst[at++] = MP_FLAG;
    return at;
}

void mp_rx_init(mp_rx_t *rx, int check_replay)
{
    *rx = (mp_rx_t){0};
    rx->check_replay = (uint8_t)(check_replay != 0);
}

uint32_t mp_rx_rejected(const mp_rx_t *rx)
{
    return rx->cnt.crc + rx->cnt.truncated + rx->cnt.malformed + rx->cnt.replayed;
}

/* A complete body between two delimiters: the checks of protocol.md's rejection table, in order. */
static int close_frame(mp_rx_t *rx, mp_frame_t *out)
{
    const uint8_t *b = rx->buf;
    unsigned n = rx->n;
    if (n < 6u) return rx->cnt.truncated++, 0;
    unsigned len = b[0];
    if (len > MP_MAX_PAYLOAD) return rx->cnt.malformed++, 0;
    if (n < len + 6u) return rx->cnt.truncated++, 0;
    if (n > len + 6u) return rx->cnt.malformed++, 0;
    if (mp_crc16(b, n - 2u, 0xFFFFu) != mp_get_u16(b + n - 2u)) return rx->cnt.crc++, 0;
    if (!mp_payload_ok(b[1], (uint8_t)len)) return rx->cnt.malformed++, 0;
    uint16_t seq = mp_get_u16(b + 2);
    if (rx->check_replay && b[1] != MP_PING) {
        if (!mp_seq_newer(seq, rx->last_seq)) return rx->cnt.replayed++, 0;
        rx->last_seq = seq;
    }
    out->type = b[1];
    out->len = (uint8_t)len;
    out->seq = seq;
    for (unsigned i = 0; i < len; i++) out->payload[i] = b[4 + i];
    rx->cnt.ok++;
    return 1;
}

static void push(mp_rx_t *rx, uint8_t b)
{
    if (rx->n >= MP_MAX_BODY) {
        rx->cnt.malformed++;
        rx->drop = 1;
        rx->n = 0;
    } else {
        rx->buf[rx->n++] = b;
    }
}

int mp_rx_byte(mp_rx_t *rx, uint8_t byte, mp_frame_t *out)
{
    int got = 0;
    if (byte == MP_FLAG) {
        if (rx->esc && !rx->drop)
            rx->cnt.malformed++;
        else if (rx->n && !rx->drop)
            got = close_frame(rx, out);
        rx->n = 0;
        rx->esc = rx->drop = 0;
    } else if (rx->drop) {
        /* discard until the next delimiter */
    } else if (rx->esc) {
        rx->esc = 0;
        push(rx, (uint8_t)(byte ^ MP_ESC_XOR));
    } else if (byte == MP_ESC) {
        rx->esc = 1;
    } else {
        push(rx, byte);
    }
    return got;
}
