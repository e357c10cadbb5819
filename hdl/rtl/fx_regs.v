// Paper A's parameter block: the fields that steer the core (not the coefficients, which the
// core keeps in its block RAM from the same writes) as registers, written one i32 word at a time by its index in
// mract_fx_paper_a_params (docs/fixed-point.md, the bench protocol's PARAM indices): 0 adc_bits,
// 1 code0, 2 u_gain, 3 u_shift, 4 poly_odd, 5-9 poly_c[0..4], 10-14 poly_f[0..4], 15 arx_na,
// 16 arx_nb, 17 arx_nk, 18-21 arx_a[0..3], 22-25 arx_b[0..3], 26 arx_f, 27 y_init, 28 u_init,
// 29 kp, 30 kp_f, 31 ki, 32 ki_f, 33 kd, 34 kd_f, 35 ad, 36 i_min, 37 i_max. Each register keeps
// the low bits its field needs; adc_bits becomes the ADC's code mask `code_top`. Each write is
// range-checked on its full 32-bit value (fx_check) and `status` is validate_paper_a's code for the block as written (0, or the first bad field's
// negative code, in the same order; docs/fixed-point.md), valid with `status_valid` (a scanner
// walks the per-field flags, 39 clks after the last write): COMMIT uses it. After reset every
// field counts as out of range (E_RANGE) until it is written.
//
// FIXED_FORMATS = 1 fixes the fraction counts (u_shift, poly_f, arx_f, kp_f, ki_f, kd_f) at
// synthesis time, as docs/fixed-point.md allows an FPGA build to: every rounding shift of the core
// becomes a constant and synthesis reduces the shifters to wiring. Writes to those indices are
// then checked against the built counts (E_FORMAT otherwise) and not stored; the defaults are
// the formats the conversion gives on the identified dasa-hall bench (docs/fixed-point.md).
`default_nettype none

module fx_regs #(
    parameter integer CHECK = 1,          // 0 drops the write-time range checks (timing proxy only)
    parameter integer FIXED_FORMATS = 0,
    parameter [5:0]   U_SHIFT = 6'd11,
    parameter [24:0]  POLY_F  = {5'd12, 5'd11, 5'd11, 5'd13, 5'd13},   // f4 .. f0
    parameter [4:0]   ARX_F   = 5'd17,
    parameter [4:0]   KP_F    = 5'd18,
    parameter [4:0]   KI_F    = 5'd20,
    parameter [4:0]   KD_F    = 5'd30
) (
    input  wire        clk,
    input  wire        rst,
    input  wire        we,
    input  wire [5:0]  addr,
    input  wire [31:0] wdata,
    output reg  [15:0] code_top,          // the ADC's largest code 2^adc_bits - 1
    output reg  [15:0] code0,
    output wire [5:0]  u_shift,
    output reg         poly_odd,
    output wire [24:0] poly_f,
    output reg  [2:0]  arx_na,
    output reg  [2:0]  arx_nb,
    output reg  [1:0]  arx_nk,
    output wire [4:0]  arx_f,
    output wire [4:0]  kp_f,
    output wire [4:0]  ki_f,
    output wire [4:0]  kd_f,
    output reg  [17:0] i_min,
    output reg  [17:0] i_max,
    output reg  signed [7:0] status,
    output reg         status_valid
);
    reg [4:0]  f [0:4];

    reg [5:0]  r_u_shift;
    reg [4:0]  r_arx_f, r_kp_f, r_ki_f, r_kd_f;
    wire       fixed = FIXED_FORMATS != 0;

    assign poly_f  = fixed ? POLY_F : {f[4], f[3], f[2], f[1], f[0]};
    assign u_shift = fixed ? U_SHIFT : r_u_shift;
    assign arx_f   = fixed ? ARX_F : r_arx_f;
    assign kp_f    = fixed ? KP_F : r_kp_f;
    assign ki_f    = fixed ? KI_F : r_ki_f;
    assign kd_f    = fixed ? KD_F : r_kd_f;

    // the write-time range check, and one flag per field
    localparam [1:0] OK = 2'd0, RANGE = 2'd1, FORMAT = 2'd2;
    localparam signed [7:0] E_RANGE = -8'sd2, E_ORDER = -8'sd3, E_LIMITS = -8'sd4, E_FORMAT = -8'sd5;
    wire [1:0] chk;
    generate
        if (CHECK != 0) begin : checked
            fx_check #(.FIXED_FORMATS(FIXED_FORMATS), .U_SHIFT(U_SHIFT), .POLY_F(POLY_F), .ARX_F(ARX_F),
                       .KP_F(KP_F), .KI_F(KI_F), .KD_F(KD_F)) u_check (.addr(addr), .wdata(wdata), .bad(chk));
        end else begin : unchecked
            assign chk = OK;
        end
    endgenerate

    // The flags live in a 64 x 2 distributed RAM at the field's place in validate_paper_a's
    // order (pos: c_j and f_j interleaved; a_j and b_j are interleaved there too, but all of
    // them are range errors, so their order does not change the code), and a scanner walks them
    // in that order: `status` is the code of the first bad field, or E_LIMITS, or 0, and
    // `status_valid` rises when a whole walk (39 clks) has passed since the last write. After
    // reset a first walk of 64 clks marks every field E_RANGE (not written yet); writes wait
    // for status_valid.
    function [5:0] pos;
        input [5:0] k;
        if (k >= 6'd5 && k <= 6'd9)        pos = {k[4:0], 1'b0} - 6'd5;     // c_j -> 5 + 2j
        else if (k >= 6'd10 && k <= 6'd14) pos = {k[4:0], 1'b0} - 6'd14;    // f_j -> 6 + 2j
        else                               pos = k;
    endfunction

    // pos as a table by address (one 64-entry column per bit: logic of the address alone)
    function [63:0] pos_col;
        input [2:0] b;
        integer k;
        reg [5:0] pk;
        begin
            pos_col = 64'd0;
            for (k = 0; k < 64; k = k + 1) begin
                pk = pos(k[5:0]);
                pos_col[k] = pk[b];
            end
        end
    endfunction
    localparam [63:0] POS0 = pos_col(3'd0), POS1 = pos_col(3'd1), POS2 = pos_col(3'd2), POS3 = pos_col(3'd3),
                      POS4 = pos_col(3'd4), POS5 = pos_col(3'd5);
    wire [5:0] pos_a = {POS5[addr], POS4[addr], POS3[addr], POS2[addr], POS1[addr], POS0[addr]};
    reg  [1:0] flags [0:63];
    reg  [5:0] q;                         // the scanner's place
    reg        sweep, found;
    reg  signed [7:0] code;
    wire       w_flag = we && addr < 6'd38;
    wire [5:0] f_addr = w_flag ? pos_a : q;
    wire [1:0] f_rd   = flags[f_addr];
    always @(posedge clk) begin
        if (w_flag || sweep) flags[f_addr] <= w_flag ? chk : RANGE;
    end

    function signed [7:0] code_of;
        input [1:0] fl;
        code_of = fl == RANGE ? E_RANGE : (fl == FORMAT ? E_FORMAT : E_ORDER);
    endfunction
    // code_top = 2^adc_bits - 1, shifted in one bit per clk after adc_bits is written (16 clks at
    // most, so before any walk publishes; all ones for adc_bits >= 16); code0 must fit it
    reg  [4:0]  ones;                     // ones still to shift in
    always @(posedge clk) begin
        if (rst || (we && addr == 6'd0)) code_top <= 16'd0;
        else if (ones != 5'd0)           code_top <= {code_top[14:0], 1'b1};
        if (rst)                         ones <= 5'd0;
        else if (we && addr == 6'd0)     ones <= wdata[4:0];
        else if (ones != 5'd0)           ones <= ones - 5'd1;
    end
    wire        code0_bad = |(code0 & ~code_top);
    reg         found0;                   // the first bad field is adc_bits, before code0

    // i_min >= i_max as the sign of one subtraction (yosys maps the signed compare much larger)
    wire [18:0] lim_d = {i_min[17], i_min} - {i_max[17], i_max};
    always @(posedge clk) begin
        if (rst) begin
            q            <= 6'd0;
            sweep        <= 1'b1;
            found        <= 1'b0;
            found0       <= 1'b0;
            status_valid <= 1'b0;
            status       <= E_RANGE;
        end else if (sweep) begin
            q <= q + 6'd1;
            if (q == 6'd63) sweep <= 1'b0;
        end else if (w_flag) begin
            q            <= 6'd0;
            found        <= 1'b0;
            status_valid <= 1'b0;
        end else if (q != 6'd38) begin
            q <= q + 6'd1;
            if (!found && f_rd != OK) begin
                found  <= 1'b1;
                found0 <= q == 6'd0;
                code   <= code_of(f_rd);
            end
        end else begin                    // the walk is complete: publish and walk again
            status       <= (found && found0) ? code : code0_bad ? E_RANGE : found ? code
                            : (!lim_d[18] ? E_LIMITS : 8'sd0);
            status_valid <= 1'b1;
            q            <= 6'd0;
            found        <= 1'b0;
        end
    end

    always @(posedge clk) begin
        if (we) begin
            case (addr)
                6'd1:  code0    <= wdata[15:0];
                6'd3:  r_u_shift <= wdata[5:0];
                6'd4:  poly_odd <= wdata[0];
                6'd10: f[0]     <= wdata[4:0];
                6'd11: f[1]     <= wdata[4:0];
                6'd12: f[2]     <= wdata[4:0];
                6'd13: f[3]     <= wdata[4:0];
                6'd14: f[4]     <= wdata[4:0];
                6'd15: arx_na   <= wdata[2:0];
                6'd16: arx_nb   <= wdata[2:0];
                6'd17: arx_nk   <= wdata[1:0];
                6'd26: r_arx_f  <= wdata[4:0];
                6'd30: r_kp_f   <= wdata[4:0];
                6'd32: r_ki_f   <= wdata[4:0];
                6'd34: r_kd_f   <= wdata[4:0];
                6'd36: i_min    <= wdata[17:0];
                6'd37: i_max    <= wdata[17:0];
                default: ;
            endcase
        end
    end

    wire unused = &{1'b0, wdata[31:18], lim_d[17:0]};
endmodule

`default_nettype wire
