// The device's frames of the bench protocol (docs/protocol.md) over the UART, one sender for all:
//   ACK       0x81, LEN 4:  u16 seq of the acknowledged frame, u8 its type, u8 status
//   STATS     0x84, LEN 24: u32 ok, crc, truncated, malformed, replayed, u16 last_accepted,
//                           u8 active chain (255: none), u8 state
//   TELEMETRY 0x83, LEN 22: u32 tick, u8 state, u8 fault, i16 duty0, i16 duty1, u16 adc[4], i32 out0
//   OUTPUT    0x82, LEN out_len (14 + 4 n, up to 34): the caller's payload
// little-endian. `ack`, `stats` and `outp` are requests that wait (one of each) while a frame is going
// out; `send` (telemetry) is taken only when nothing is going out or waiting (`busy` low).
// STATS carries the counters as they are when its frame starts. SEQ counts every frame sent
// (the first is 1).
`default_nettype none

module reply_tx #(
    parameter integer CLKS_PER_BIT = 434
) (
    input  wire         clk,
    input  wire         rst,
    // ACK request
    input  wire         ack,
    input  wire [15:0]  ack_seq,
    input  wire [7:0]   ack_type,
    input  wire [7:0]   ack_status,
    // STATS request and its fields (read when the frame starts)
    input  wire         stats,
    input  wire [191:0] stats_fields,   // byte 0 in the low bits
    // OUTPUT request (SAMPLE's answer), its payload latched with the request
    input  wire         outp,
    input  wire [271:0] out_fields,
    input  wire [7:0]   out_len,
    // TELEMETRY
    input  wire         send,
    input  wire [31:0]  tick,
    input  wire [7:0]   state,
    input  wire [7:0]   fault,
    input  wire [15:0]  duty0,
    input  wire [15:0]  duty1,
    input  wire [63:0]  adc,            // adc[k] = adc[16k +: 16]
    input  wire [31:0]  out0,
    output wire         busy,
    output wire         txd
);
    reg  [271:0] fields;                // the payload being sent, byte 0 in the low bits
    reg  [7:0]   len, ftype;
    reg  [15:0]  seq;
    reg          go;
    reg          ack_pend, stats_pend, out_pend;
    reg  [31:0]  ack_f;
    reg  [271:0] out_f;
    reg  [7:0]   out_l;
    wire [5:0]   pl_addr;
    wire [7:0]   pl_data = fields[8*pl_addr +: 8];
    wire         tx_start, tx_busy, done, busy_frame;
    wire [7:0]   tx_data;
    wire         idle = !busy_frame && !go;

    always @(posedge clk) begin
        go <= 1'b0;
        if (rst) begin
            seq        <= 16'd0;
            fields     <= 272'd0;
            out_pend   <= 1'b0;
            out_f      <= 272'd0;
            out_l      <= 8'd0;
            len        <= 8'd0;
            ftype      <= 8'd0;
            ack_pend   <= 1'b0;
            stats_pend <= 1'b0;
            ack_f      <= 32'd0;
        end else begin
            if (ack) begin
                ack_pend <= 1'b1;
                ack_f    <= {ack_status, ack_type, ack_seq};
            end
            if (stats) stats_pend <= 1'b1;
            if (outp) begin
                out_pend <= 1'b1;
                out_f    <= out_fields;
                out_l    <= out_len;
            end
            if (idle && ack_pend && !ack) begin
                fields <= {240'd0, ack_f}; len <= 8'd4; ftype <= 8'h81;
                ack_pend <= 1'b0; seq <= seq + 1'b1; go <= 1'b1;
            end else if (idle && out_pend && !ack_pend && !outp) begin
                fields <= out_f; len <= out_l; ftype <= 8'h82;
                out_pend <= 1'b0; seq <= seq + 1'b1; go <= 1'b1;
            end else if (idle && stats_pend && !ack_pend && !out_pend && !stats) begin
                fields <= {80'd0, stats_fields}; len <= 8'd24; ftype <= 8'h84;
                stats_pend <= 1'b0; seq <= seq + 1'b1; go <= 1'b1;
            end else if (idle && send && !ack_pend && !stats_pend && !out_pend && !ack && !stats && !outp) begin
                fields <= {96'd0, out0, adc, duty1, duty0, fault, state, tick}; len <= 8'd22; ftype <= 8'h83;
                seq <= seq + 1'b1; go <= 1'b1;
            end
        end
    end

    proto_tx u_frame (
        .clk(clk), .rst(rst), .start(go), .len(len), .ftype(ftype), .seq(seq), .pl_addr(pl_addr),
        .pl_data(pl_data), .busy(busy_frame), .done(done), .tx_start(tx_start), .tx_data(tx_data),
        .tx_busy(tx_busy)
    );
    assign busy = busy_frame | go | ack_pend | stats_pend | out_pend;

    uart_tx #(.CLKS_PER_BIT(CLKS_PER_BIT)) u_uart (
        .clk(clk), .rst(rst), .start(tx_start), .data(tx_data), .busy(tx_busy), .txd(txd)
    );

    wire unused = &{1'b0, done};
endmodule

`default_nettype wire
