// Board top for the Spartan-3E Starter Kit (XC3S500E, 50 MHz): paper A's torque controller.
//
// Every 2 ms (strobe, 500 Hz): the LTC1407A-1 samples the Hall signal on VINA (channel 0, behind
// the LTC6912-1 preamp, programmed once after reset), the core (ctrl_unit) runs one control update
// on it, and the LTC2624's DAC A receives the current command; all three share SPI_SCK / SPI_MOSI,
// used by one of them at a time, and the board's other SPI devices are held deselected (UG230).
// The UART (RS232 DCE, 115200 8N1) speaks the bench protocol (docs/protocol.md): PARAM (chain 0)
// writes parameter words while disengaged, COMMIT validates the block as written (fx_regs `status`,
// validate_paper_a) and, if it is valid, re-initializes the core's state, else raises fault 4 (bad
// parameters); COMMAND 1/2 engage (only with a valid committed block and no fault) / disengage,
// 4 clears the fault, 5 sets the reference (Q5.12), 6 reports STATS, 7 streams TELEMETRY every
// arg-th tick; PING answers STATS (also sent once after reset); every PARAM / COMMIT / COMMAND
// gets an ACK with the protocol's status. SAMPLE (u32 tick, i32 hall_code, i32 t_ref) puts the
// board in the loop: the ADC-driven ticks stop, each SAMPLE runs one control step on the host's
// inputs and is answered by OUTPUT (lock-step hardware in the loop).
//
// The ADC's two's-complement code becomes the chain's unsigned code by adding 2^13 (offset binary,
// docs/fixed-point.md, adc_bits = 14). The Q3.14 command goes to DAC A as 2048 + i_cmd / 2^DAC_SHIFT,
// clipped to 0..4095 (chosen: +-8 A over the DAC span around mid-scale = 0 A); disengaged, the
// DAC holds the 0 A code. Not here (see docs/fpga.md): a staging copy of the parameter block.
`default_nettype none

module board_s3e #(
    parameter integer TICK_DIV     = 100000,   // 50 MHz / 500 Hz
    parameter integer TICK_W       = 17,
    parameter integer CLKS_PER_BIT = 434,      // 115200 baud
    parameter [3:0]   AMP_GAIN_A   = 4'd1,     // LTC6912-1 code 1: gain -1, VINA 0.4 .. 2.9 V
    parameter integer DAC_SHIFT    = 6
) (
    input  wire       CLK_50MHZ,
    input  wire       BTN_SOUTH,
    output wire       SPI_SCK,
    output wire       SPI_MOSI,
    input  wire       SPI_MISO,
    output wire       AMP_CS,
    output wire       AMP_SHDN,
    input  wire       AMP_DOUT,
    output wire       AD_CONV,
    output wire       DAC_CS,
    output wire       DAC_CLR,
    output wire       SPI_SS_B,
    output wire       SF_CE0,
    output wire       FPGA_INIT_B,
    input  wire       RS232_DCE_RXD,
    output wire       RS232_DCE_TXD,
    output wire [7:0] LED
);
    wire clk = CLK_50MHZ;
    // power-on reset: a shift register that configuration loads with ones (its INIT; the only
    // initialised flip-flops) holds rst for POR_CLKS clks after the clock starts, no button press
    // needed; BTN_SOUTH, synchronized, resets as well. Every other register gets its value from rst.
    localparam integer POR_CLKS = 16;
`ifdef MRACT_MUTANT_NO_POR
    reg  [1:0] rst_sync;                                 // mutant: the button is the only reset
    always @(posedge clk) rst_sync <= {rst_sync[0], BTN_SOUTH};
`else
    reg  [POR_CLKS-1:0] por = {POR_CLKS{1'b1}};
    reg  [1:0] rst_sync = 2'b11;
    always @(posedge clk) begin
        por      <= {por[POR_CLKS-2:0], 1'b0};
        rst_sync <= {rst_sync[0], BTN_SOUTH | por[POR_CLKS-1]};
    end
`endif
    wire rst = rst_sync[1];

    assign SPI_SS_B    = 1'b1;                 // serial flash deselected
    assign SF_CE0      = 1'b1;                 // StrataFlash deselected
    assign FPGA_INIT_B = 1'b1;                 // platform flash deselected

    // ---- sample strobe and the per-tick sequence: ADC -> core -> DAC (-> telemetry)
    wire tick;
    strobe #(.DIV(TICK_DIV), .W(TICK_W)) u_tick (.clk(clk), .rst(rst), .tick(tick));

    localparam [2:0] S_AMP = 3'd0, S_AMPW = 3'd1, S_IDLE = 3'd2, S_ADC = 3'd3, S_CORE = 3'd4, S_DAC = 3'd5;
    reg  [2:0]  seq_state;
    reg         amp_go, adc_go, core_go, dac_go;
    reg  [31:0] n_tick;
    reg         engaged;
    reg  [15:0] stream_every, stream_count;
    reg  signed [17:0] t_ref;
    reg  [11:0] dac_code;
    // SAMPLE (hardware in the loop): the host's inputs replace the ADC and the reference
    reg         hil, s_run, s_done;
    reg  [95:0] sbuf;                          // u32 tick, i32 hall_code, i32 t_ref
    wire        s_req;                         // a SAMPLE waits for its step

    wire amp_done, amp_busy, adc_done, adc_busy, dac_done, dac_busy, core_done, core_busy;
    wire amp_sck, amp_mosi, adc_sck, dac_sck, dac_mosi;
    wire signed [13:0] ch0, ch1;
    wire [15:0] hall = {2'b00, ch0 ^ 14'h2000};  // two's complement + 2^13 = offset binary
    wire signed [17:0] t_s, t_hat, i_cmd;
    wire signed [31:0] integ, d_state;
    wire [15:0] s_hall = sbuf[63] ? 16'd0 : (|sbuf[62:48] ? 16'hFFFF : sbuf[47:32]);  // clamp (bits <= 16)
    wire [15:0] core_hall = hil ? s_hall : hall;

    // the current command as a DAC code
    wire signed [17:0] i_scaled = i_cmd >>> DAC_SHIFT;
    wire signed [18:0] code_w   = 19'sd2048 + i_scaled;
    wire [11:0] code_clip = code_w < 0 ? 12'd0 : (code_w > 19'sd4095 ? 12'd4095 : code_w[11:0]);

    always @(posedge clk) begin
        amp_go <= 1'b0; adc_go <= 1'b0; core_go <= 1'b0; dac_go <= 1'b0; s_done <= 1'b0;
        if (rst) begin
            s_run     <= 1'b0;
            seq_state <= S_AMP;
            n_tick    <= 32'd0;
            dac_code  <= 12'd2048;
        end else begin
            case (seq_state)
                S_AMP:  begin amp_go <= 1'b1; seq_state <= S_AMPW; end
                S_AMPW: if (amp_done) seq_state <= S_IDLE;
                S_IDLE: if (s_req && !s_run && !s_done) begin  // a SAMPLE's step, once
                    s_run <= 1'b1; core_go <= 1'b1; seq_state <= S_CORE;
                end else if (tick && !hil) begin adc_go <= 1'b1; seq_state <= S_ADC; end
                S_ADC:  if (adc_done) begin core_go <= 1'b1; seq_state <= S_CORE; end
                S_CORE: if (core_done) begin
                    dac_code  <= engaged ? code_clip : 12'd2048;
                    dac_go    <= 1'b1;
                    seq_state <= S_DAC;
                end
                S_DAC:  if (dac_done) begin
                    n_tick <= n_tick + 1'b1; seq_state <= S_IDLE;
                    if (s_run) begin s_run <= 1'b0; s_done <= 1'b1; end
                end
                default: seq_state <= S_IDLE;
            endcase
        end
    end

    amp_ltc6912 u_amp (
        .clk(clk), .rst(rst), .start(amp_go), .gain_a(AMP_GAIN_A), .gain_b(4'd0), .busy(amp_busy),
        .done(amp_done), .spi_sck(amp_sck), .spi_mosi(amp_mosi), .amp_cs(AMP_CS), .amp_shdn(AMP_SHDN),
        .amp_dout(AMP_DOUT)
    );
    adc_ltc1407a u_adc (
        .clk(clk), .rst(rst), .start(adc_go), .busy(adc_busy), .done(adc_done), .ch0(ch0), .ch1(ch1),
        .ad_conv(AD_CONV), .spi_sck(adc_sck), .spi_miso(SPI_MISO)
    );
    dac_ltc2624 u_dac (
        .clk(clk), .rst(rst), .start(dac_go), .address(4'b0000), .code(dac_code), .busy(dac_busy),
        .done(dac_done), .spi_sck(dac_sck), .spi_mosi(dac_mosi), .dac_cs(DAC_CS), .dac_clr(DAC_CLR),
        .dac_out(SPI_MISO)
    );
    // one device drives the shared bus at a time (the sequence above); idle SCK and MOSI are low
    assign SPI_SCK  = amp_sck | adc_sck | dac_sck;
    assign SPI_MOSI = amp_busy ? amp_mosi : dac_mosi;

    // ---- the bench protocol: frames in, parameter writes and commands
    wire       rx_valid, rx_err, f_ok;
    wire [7:0] rx_byte, f_type, f_len, rd_data;
    wire [15:0] f_seq, last_seq;
    wire [31:0] n_ok, n_crc, n_trunc, n_mal, n_rep;
    reg  [5:0] rd_addr;

    uart_rx #(.CLKS_PER_BIT(CLKS_PER_BIT)) u_rx (
        .clk(clk), .rst(rst), .rxd(RS232_DCE_RXD), .data(rx_byte), .valid(rx_valid), .frame_err(rx_err)
    );
    proto_rx u_proto (
        .clk(clk), .rst(rst), .check_replay(1'b1), .rx_valid(rx_valid), .rx_data(rx_byte), .ok(f_ok),
        .f_type(f_type), .f_seq(f_seq), .f_len(f_len), .rd_addr(rd_addr), .rd_data(rd_data), .n_ok(n_ok),
        .n_crc(n_crc), .n_truncated(n_trunc), .n_malformed(n_mal), .n_replayed(n_rep), .last_seq(last_seq)
    );

    // payload reader: one byte per clk into `word` (little-endian), a step per field
    localparam [3:0] H_IDLE = 4'd0, H_HEAD = 4'd1, H_ITEM = 4'd2, H_CMD = 4'd3, H_WRITE = 4'd4, H_DO = 4'd5,
                     H_COMMIT = 4'd6, H_SAMPLE = 4'd7, H_SWAIT = 4'd8;
    reg  [3:0]  h_state;
    assign s_req = h_state == H_SWAIT;
    reg  [3:0]  j;                             // byte within the field being read
    reg  [3:0]  items, item;
    reg  [7:0]  ftype_l;
    reg  [47:0] word;                          // item: {value i32, index u16}; command: {arg, code, x}
    reg         we, core_init, committed;
    reg  [7:0]  fault;
    wire signed [7:0] param_status;
    wire        param_valid;
    reg  [5:0]  waddr;
    reg  [31:0] wdata;
    // the core neither runs an update nor fills its histories, and the sequencer starts none now
    // (COMMIT's init needs no such wait: the core defers an init to the end of its update)
    wire        core_idle = !core_busy && seq_state != S_CORE;

    // replies: ACK per PARAM / COMMIT / COMMAND (status: 0 ok, 1 chain, 2 index, 3 state,
    // 4 command, 16 + k validation error k), STATS for PING and COMMAND 6 and once after reset
    reg         ack_go, stats_go, out_go, chk, bad_idx;
    reg  [7:0]  ack_st;
    reg  [15:0] seq_l;

    always @(posedge clk) begin
        we <= 1'b0;
        core_init <= 1'b0;
        ack_go <= 1'b0;
        stats_go <= 1'b0;
        out_go <= 1'b0;
        if (rst) begin
            hil <= 1'b0; sbuf <= 96'd0;
            h_state <= H_IDLE; rd_addr <= 6'd0; j <= 4'd0; items <= 4'd0; item <= 4'd0; ftype_l <= 8'd0;
            word <= 48'd0; waddr <= 6'd0; wdata <= 32'd0; seq_l <= 16'd0; ack_st <= 8'd0; chk <= 1'b1;
            bad_idx <= 1'b0;
            engaged <= 1'b0; stream_every <= 16'd0; t_ref <= 18'sd0; committed <= 1'b0; fault <= 8'd0;
            stats_go <= 1'b1;                       // the boot announcement (sent once rst is low)
        end else begin
            case (h_state)
                H_IDLE: if (f_ok) begin
                    ftype_l <= f_type;
                    seq_l   <= f_seq;
                    rd_addr <= 6'd0; j <= 4'd0;
                    case (f_type)
                        8'h01: stats_go <= 1'b1;                            // PING
                        8'h02: h_state <= H_HEAD;   // PARAM: u8 chain, u8 n, n x (u16, i32)
                        8'h03: h_state <= H_COMMIT; // COMMIT: u8 chain
                        8'h04: h_state <= H_CMD;    // COMMAND: u8 code, i32 arg
                        8'h05: if (f_len == 8'd12) h_state <= H_SAMPLE;   // u32 tick, i32 hall_code, i32 t_ref
                               else begin ack_st <= 8'd2; ack_go <= 1'b1; end  // not paper-a's 2 inputs
                        default: ;
                    endcase
                end
                H_COMMIT: if (param_valid) begin           // the status of every word written
                    h_state <= H_IDLE;
                    ack_go  <= 1'b1;
                    if (rd_data != 8'd0) ack_st <= 8'd1;
                    else if (engaged) ack_st <= 8'd3;
                    else if (param_status == 8'sd0) begin
                        core_init <= 1'b1;
                        committed <= 1'b1;
                        if (fault == 8'd4) fault <= 8'd0;
                        ack_st <= 8'd0;
                    end else begin
                        committed <= 1'b0;
                        fault <= 8'd4;
                        ack_st <= 8'd16 - param_status;     // 16 + k for error -k
                    end
                end
                H_HEAD: begin                               // bytes 0 (chain), 1 (n)
                    if (j == 4'd0) begin
                        if (rd_data != 8'd0 || engaged) begin
                            ack_st <= rd_data != 8'd0 ? 8'd1 : 8'd3; ack_go <= 1'b1; h_state <= H_IDLE;
                        end
                        rd_addr <= 6'd1; j <= 4'd1;
                    end else if (f_len != {rd_data[6:0], 1'b0} + {rd_data[5:0], 2'b0} + 8'd2) begin
                        ack_st <= 8'd2; ack_go <= 1'b1; h_state <= H_IDLE;   // LEN != 2 + 6 n
                    end else begin
                        items <= rd_data[3:0]; item <= 4'd0; j <= 4'd0; rd_addr <= 6'd2; h_state <= H_ITEM;
                        chk <= 1'b1; bad_idx <= 1'b0;       // a pass checking every index first
                    end
                end
                H_ITEM: begin                               // 6 bytes per item
                    word <= {rd_data, word[47:8]};
                    rd_addr <= rd_addr + 1'b1;
                    if (j == 4'd5) begin
                        j <= 4'd0; h_state <= H_WRITE;
                    end else j <= j + 1'b1;
                end
                H_WRITE: if (chk || core_idle) begin   // a write waits for the core's update (or fill)
                    if (chk) begin
                        if (word[15:0] > 16'd37) bad_idx <= 1'b1;
                    end else begin
                        we <= 1'b1; waddr <= word[5:0]; wdata <= word[47:16];
                    end
                    item <= item + 1'b1;
                    if (item + 1'b1 != items) h_state <= H_ITEM;
                    else if (chk && !(bad_idx || word[15:0] > 16'd37)) begin
                        chk <= 1'b0; item <= 4'd0; rd_addr <= 6'd2; h_state <= H_ITEM;   // now write
                        committed <= 1'b0;                  // the block changes: COMMIT again
                    end else begin
                        ack_st <= chk ? 8'd2 : 8'd0; ack_go <= 1'b1; h_state <= H_IDLE;  // whole or nothing
                    end
                end
                H_SAMPLE: begin                             // 12 bytes into sbuf, then one step
                    sbuf <= {rd_data, sbuf[95:8]};
                    rd_addr <= rd_addr + 1'b1;
                    if (j == 4'd11) begin
                        j <= 4'd0; hil <= 1'b1; h_state <= H_SWAIT;
                    end else j <= j + 1'b1;
                end
                H_SWAIT: if (s_done) begin out_go <= 1'b1; h_state <= H_IDLE; end
                H_CMD: begin                                // 5 bytes: code, arg (i32 LE)
                    word <= {rd_data, word[47:8]};
                    rd_addr <= rd_addr + 1'b1;
                    if (j == 4'd4) begin
                        j <= 4'd0; h_state <= H_DO;
                    end else j <= j + 1'b1;
                end
                H_DO: begin                                 // word[47:8] = {arg, code}
                    ack_go <= word[15:8] != 8'd6;
                    ack_st <= 8'd0;
                    case (word[15:8])
                        8'd1: if (committed && fault == 8'd0) engaged <= 1'b1; else ack_st <= 8'd3;
                        8'd2: engaged <= 1'b0;
                        8'd4: fault <= 8'd0;
                        8'd5: t_ref <= sat18(word[47:16]);
                        8'd6: stats_go <= 1'b1;
                        8'd7: stream_every <= word[47] ? 16'd0 : (|word[47:32] ? 16'hFFFF : word[31:16]);
                        default: ack_st <= 8'd4;
                    endcase
                    h_state <= H_IDLE;
                end
                default: h_state <= H_IDLE;
            endcase
        end
    end

    function signed [17:0] sat18;
        input [31:0] v;
        begin
            if ($signed(v) > 32'sd131071)       sat18 = 18'sd131071;
            else if ($signed(v) < -32'sd131072) sat18 = -18'sd131072;
            else                                sat18 = v[17:0];
        end
    endfunction

    ctrl_unit #(.FIXED_FORMATS(1)) u_ctrl (
        .clk(clk), .rst(rst), .we(we), .addr(waddr), .wdata(wdata), .init(core_init), .start(core_go),
        .hall_code(core_hall), .t_ref(hil ? sat18(sbuf[95:64]) : t_ref), .t_s(t_s), .t_hat(t_hat),
        .i_cmd(i_cmd), .integ(integ), .d(d_state), .done(core_done),
        .busy(core_busy), .status(param_status), .status_valid(param_valid)
    );

    // ---- telemetry every stream_every-th tick
    reg  tel_go;
    wire tel_busy;
    always @(posedge clk) begin
        tel_go <= 1'b0;
        if (rst) stream_count <= 16'd0;
        else if (seq_state == S_DAC && dac_done && stream_every != 16'd0) begin
            if (stream_count + 1'b1 >= stream_every) begin
                stream_count <= 16'd0;
                tel_go <= !tel_busy;
            end else stream_count <= stream_count + 1'b1;
        end
    end
    wire [7:0] dev_state = fault != 8'd0 ? 8'd3 : {7'd0, engaged};
    reply_tx #(.CLKS_PER_BIT(CLKS_PER_BIT)) u_tel (
        .clk(clk), .rst(rst), .ack(ack_go), .ack_seq(seq_l), .ack_type(ftype_l), .ack_status(ack_st),
        .stats(stats_go && !rst),
        .stats_fields({dev_state, committed ? 8'd0 : 8'd255, last_seq, n_rep, n_mal, n_trunc, n_crc, n_ok}),
        .outp(out_go), .out_len(engaged ? 8'd34 : 8'd14),
        .out_fields({d_state, integ, {{14{i_cmd[17]}}, i_cmd}, {{14{t_hat[17]}}, t_hat}, {{14{t_s[17]}}, t_s},
                     32'd0, 16'd0, {4'd0, dac_code} - 16'd2048, fault, dev_state, sbuf[31:0]}),
        .send(tel_go), .tick(n_tick), .state(dev_state), .fault(fault),
        .duty0({4'd0, dac_code} - 16'd2048), .duty1(16'd0), .adc({48'd0, hall}),
        .out0({{14{t_hat[17]}}, t_hat}), .busy(tel_busy), .txd(RS232_DCE_TXD)
    );

    assign LED = {engaged, n_tick[8], rx_err, n_ok[2:0], |n_crc, |(n_mal | n_trunc | n_rep)};

    wire unused = &{1'b0, ch1, adc_busy, dac_busy, t_s, n_ok[31:3]};
endmodule

`default_nettype wire
