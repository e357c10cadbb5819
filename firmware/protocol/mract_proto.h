/* The bench protocol of docs/protocol.md: frame encoder and streaming receiver.
 *
 * No heap, no floats; one receiver instance per direction. Shared by the host tests, the libFuzzer
 * harness and both firmware targets, and held equal to src/mract/device/frames.py by
 * vectors/frames/frames.txt. */
#ifndef MRACT_PROTO_H
#define MRACT_PROTO_H

#include <stddef.h>
#include <stdint.h>

#define MP_FLAG 0x7Eu
#define MP_ESC 0x7Du
#define MP_ESC_XOR 0x20u
#define MP_MAX_PAYLOAD 64u
#define MP_MAX_BODY (MP_MAX_PAYLOAD + 6u)
/* worst case on the wire: every body byte escaped, plus two delimiters */
#define MP_MAX_WIRE (2u * MP_MAX_BODY + 2u)

enum mp_type {
    MP_PING = 0x01, MP_PARAM = 0x02, MP_COMMIT = 0x03, MP_COMMAND = 0x04, MP_SAMPLE = 0x05,
    MP_ACK = 0x81, MP_OUTPUT = 0x82, MP_TELEMETRY = 0x83, MP_STATS = 0x84,
    MP_ACTUATORS = 0x85 /* u32 tick, i32 motor set-point (Q15.16 rad/s), i32 i0, i1 applied (Q3.14 A), u8 over, 3 pad */
};

enum mp_command {
    MP_CMD_ENGAGE = 1, MP_CMD_DISENGAGE, MP_CMD_DEMAG, MP_CMD_CLEAR_FAULT, MP_CMD_SET_REF, MP_CMD_STATS,
    MP_CMD_STREAM, MP_CMD_HALT, MP_CMD_SET_AUX,
    MP_CMD_TEST_CRASH /* test builds only (APP_TEST_COMMANDS, the QEMU image): a HardFault */
};

enum mp_status {
    MP_ST_OK = 0, MP_ST_CHAIN = 1, MP_ST_INDEX = 2, MP_ST_STATE = 3, MP_ST_COMMAND = 4, MP_ST_PARAM_BASE = 16
};

typedef struct {
    uint8_t type;
    uint8_t len;
    uint16_t seq;
    uint8_t payload[MP_MAX_PAYLOAD];
} mp_frame_t;

typedef struct {
    uint32_t ok, crc, truncated, malformed, replayed;
} mp_counters_t;

typedef struct {
    uint8_t buf[MP_MAX_BODY];
    uint8_t n;
    uint8_t esc;          /* the previous byte was MP_ESC */
    uint8_t drop;         /* discarding until the next delimiter */
    uint8_t check_replay; /* reject frames whose SEQ is not newer (PING exempt) */
    uint16_t last_seq;
    mp_counters_t cnt;
} mp_rx_t;

uint16_t mp_crc16(const uint8_t *data, size_t n, uint16_t crc);
/* 1 if a payload of len bytes is allowed for type (protocol.md's message table) */
int mp_payload_ok(uint8_t type, uint8_t len);
int mp_seq_newer(uint16_t seq, uint16_t last);

/* Writes one frame (delimiters included) to dst; returns its length, or 0 if it does not fit in
 * cap or the payload length is not allowed for the type. */
size_t mp_encode(uint8_t *dst, size_t cap, uint8_t type, uint16_t seq, const uint8_t *payload, uint8_t len);

void mp_rx_init(mp_rx_t *rx, int check_replay);
/* Feeds one received byte; returns 1 when it completed an accepted frame (copied to *out). */
int mp_rx_byte(mp_rx_t *rx, uint8_t byte, mp_frame_t *out);
uint32_t mp_rx_rejected(const mp_rx_t *rx);

/* little-endian field access */
static inline uint16_t mp_get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline uint32_t mp_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static inline int32_t mp_get_i32(const uint8_t *p) { return (int32_t)mp_get_u32(p); }
static inline void mp_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static inline void mp_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

#endif
