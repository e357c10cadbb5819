// Bench-protocol frame receiver (docs/protocol.md), the same state machine as the Python `Decoder`
// and the C receiver: 0x7E delimits, 0x7D escapes (next byte XOR 0x20), body = LEN TYPE SEQ
// PAYLOAD CRC. Each closed frame is checked in the protocol's order and counted once: truncated
// (< 6 bytes or < LEN + 6), malformed (LEN > 64, longer than LEN + 6, over 70 bytes, 0x7D before
// 0x7E, unknown type or a payload length the type does not allow), crc (CRC-16/CCITT-FALSE over
// LEN..PAYLOAD), replayed (SEQ not newer than the last accepted: (SEQ - last) mod 2^16 in
// 1..32767; PING is exempt). `ok` pulses for an accepted frame; its payload is then readable at
// rd_addr until the next byte arrives.
`default_nettype none

module proto_rx (
    input  wire        clk,
    input  wire        rst,
    input  wire        check_replay,
    input  wire        rx_valid,
    input  wire [7:0]  rx_data,
    output reg         ok,
    output reg  [7:0]  f_type,
    output reg  [15:0] f_seq,
    output reg  [7:0]  f_len,
    input  wire [5:0]  rd_addr,
    output wire [7:0]  rd_data,
    output reg  [31:0] n_ok,
    output reg  [31:0] n_crc,
    output reg  [31:0] n_truncated,
    output reg  [31:0] n_malformed,
    output reg  [31:0] n_replayed,
    output reg  [15:0] last_seq
);
    localparam [7:0] FLAG = 8'h7E, ESC = 8'h7D;

    reg  [7:0]  payload [0:63];
    reg  [6:0]  n;                        // body bytes so far
    reg         esc, drop;
    reg  [7:0]  len, typ;
    reg  [15:0] seq;
    reg  [15:0] c0, c1, c2;               // CRC after all bytes, all but the last, all but the last two
    reg  [7:0]  b1, b2;                   // the last and the one before
    wire [15:0] c0_next;
    reg  [7:0]  byte_in;
    reg         push;

    crc16 u_crc (.crc(c0), .data(byte_in), .next(c0_next));
    assign rd_data = payload[rd_addr];

    // lengths 2 + 6 j (PARAM) as a mask by length, built at elaboration: no divider in the logic
    function [63:0] mask_6j2;
        input integer first;              // the shortest length
        integer i;
        begin
            mask_6j2 = 64'd0;
            for (i = first; i <= 62; i = i + 6) mask_6j2[i] = 1'b1;
        end
    endfunction
    localparam [63:0] PARAM_LENS = mask_6j2(8);
    function allowed;                     // payload length n allowed for type t (protocol.md's table)
        input [7:0] t;
        input [7:0] l;
        begin
            case (t)
                8'h01:   allowed = l == 8'd0;
                8'h02:   allowed = l[7:6] == 2'd0 && PARAM_LENS[l[5:0]];          // 8, 14, .., 62
                8'h03:   allowed = l == 8'd1;
                8'h04:   allowed = l == 8'd5;
                8'h05:   allowed = l >= 8'd8 && l <= 8'd52 && l[1:0] == 2'd0;
                8'h81:   allowed = l == 8'd4;
                8'h82:   allowed = l >= 8'd14 && l <= 8'd62 && l[1:0] == 2'd2;      // 14 + 4 j
                8'h83:   allowed = l == 8'd22;
                8'h84:   allowed = l == 8'd24;
                default: allowed = 1'b0;
            endcase
        end
    endfunction

    wire [15:0] dseq   = seq - last_seq;
    wire        newer  = dseq != 16'd0 && !dseq[15];
    wire [7:0]  n8     = {1'b0, n};
    wire [8:0]  need   = {1'b0, len} + 9'd6;
    wire [5:0]  widx   = n8[5:0] - 6'd4;        // payload index of body byte n (mod 64)

    always @* begin
        push    = 1'b0;
        byte_in = rx_data;
        if (rx_valid && rx_data != FLAG && !drop) begin
            if (esc) begin
                push = 1'b1;
                byte_in = rx_data ^ 8'h20;
            end else if (rx_data != ESC) begin
                push = 1'b1;
            end
        end
    end

    always @(posedge clk) begin
        ok <= 1'b0;
        if (rst) begin
            n <= 7'd0; esc <= 1'b0; drop <= 1'b0;
            c0 <= 16'hFFFF; c1 <= 16'hFFFF; c2 <= 16'hFFFF;
            n_ok <= 32'd0; n_crc <= 32'd0; n_truncated <= 32'd0; n_malformed <= 32'd0; n_replayed <= 32'd0;
            last_seq <= 16'd0;
            f_type <= 8'd0; f_seq <= 16'd0; f_len <= 8'd0;
            len <= 8'd0; typ <= 8'd0; seq <= 16'd0; b1 <= 8'd0; b2 <= 8'd0;
        end else if (rx_valid) begin
            if (rx_data == FLAG) begin
                if (esc && !drop) begin
                    n_malformed <= n_malformed + 1'b1;
                end else if (n != 7'd0 && !drop) begin
                    if (n < 7'd6)                          n_truncated <= n_truncated + 1'b1;
                    else if (len > 8'd64)                  n_malformed <= n_malformed + 1'b1;
                    else if ({2'b0, n} < need)             n_truncated <= n_truncated + 1'b1;
                    else if ({2'b0, n} > need)             n_malformed <= n_malformed + 1'b1;
                    else if (c2 != {b1, b2})               n_crc <= n_crc + 1'b1;
                    else if (!allowed(typ, len))           n_malformed <= n_malformed + 1'b1;
                    else if (check_replay && typ != 8'h01 && !newer) n_replayed <= n_replayed + 1'b1;
                    else begin
                        n_ok <= n_ok + 1'b1;
                        if (check_replay && typ != 8'h01) last_seq <= seq;
                        ok <= 1'b1; f_type <= typ; f_seq <= seq; f_len <= len;
                    end
                end
                n <= 7'd0; esc <= 1'b0; drop <= 1'b0;
                c0 <= 16'hFFFF; c1 <= 16'hFFFF; c2 <= 16'hFFFF;
            end else if (!drop) begin
                if (esc) esc <= 1'b0;
                else if (rx_data == ESC) esc <= 1'b1;
                if (push) begin
                    if (n >= 7'd70) begin                   // longer than any body: drop to the next flag
                        n_malformed <= n_malformed + 1'b1;
                        drop <= 1'b1;
                        n <= 7'd0;
                    end else begin
                        case (n)
                            7'd0: len <= byte_in;
                            7'd1: typ <= byte_in;
                            7'd2: seq[7:0] <= byte_in;
                            7'd3: seq[15:8] <= byte_in;
                            default: if (n8 - 8'd4 < 8'd64) payload[widx] <= byte_in;
                        endcase
                        n <= n + 1'b1;
                        b2 <= b1; b1 <= byte_in;
                        c2 <= c1; c1 <= c0; c0 <= c0_next;
                    end
                end
            end
        end
    end
`ifdef FORMAL
    // the receiver returns to idle (no body bytes, no escape pending, not dropping) with the next
    // FLAG byte, from ANY state: checked by yosys-smtbmc with every register free at the start
    // (no reset), i.e. one byte bounds the return from any state, reachable or not
    reg f_flag = 1'b0;
    always @(posedge clk) f_flag <= !rst && rx_valid && rx_data == FLAG;
    always @* if (f_flag) assert(n == 7'd0 && !esc && !drop);
`endif
endmodule

`default_nettype wire
