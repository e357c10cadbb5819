// Paper A's parameter block: the fields that steer the core (not the coefficients, which the
// core keeps in its block RAM from the same writes) as registers, written one i32 word at a time by its index in
// mract_fx_paper_a_params (docs/fixed-point.md, the bench protocol's PARAM indices): 0 adc_bits,
// 1 code0, 2 u_gain, 3 u_shift, 4 poly_odd, 5-9 poly_c[0..4], 10-14 poly_f[0..4], 15 arx_na,
// 16 arx_nb, 17 arx_nk, 18-21 arx_a[0..3], 22-25 arx_b[0..3], 26 arx_f, 27 y_init, 28 u_init,
// 29 kp, 30 kp_f, 31 ki, 32 ki_f, 33 kd, 34 kd_f, 35 ad, 36 i_min, 37 i_max. Each register keeps
// the low bits its field needs. Each write is range-checked on its full 32-bit value (fx_check) and
// `status` is validate_paper_a's code for the block as written (0, or the first bad field's
// negative code, in the same order; docs/fixed-point.md): COMMIT uses it. After reset every field
// counts as out of range (E_RANGE) until it is written.
//
// FIXED_FORMATS = 1 fixes the fraction counts (u_shift, poly_f, arx_f, kp_f, ki_f, kd_f) at
// synthesis time, as docs/fixed-point.md allows an FPGA build to: every rounding shift of the core
// becomes a constant and synthesis reduces the shifters to wiring. Writes to those indices are
// then ignored; the defaults are the formats the conversion gives on the identified dasa-hall
// bench (docs/fixed-point.md).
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
    output reg  [4:0]  adc_bits,
    output reg  [15:0] code0,
    output wire [5:0]  u_shift,
    output reg         poly_odd,
    output wire [24:0] poly_f,
    output reg  [2:0]  arx_na,
    output reg  [2:0]  arx_nb,
    output reg  [1:0]  arx_nk,
    output wire [4:0]  arx_f,
    output reg  [17:0] y_init,
    output reg  [17:0] u_init,
    output wire [4:0]  kp_f,
    output wire [4:0]  ki_f,
    output wire [4:0]  kd_f,
    output reg  [17:0] i_min,
    output reg  [17:0] i_max,
    output reg  signed [7:0] status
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
    reg  [1:0] bad [0:37];
    wire [1:0] chk;
    generate
        if (CHECK != 0) begin : checked
            fx_check u_check (.addr(addr), .wdata(wdata), .bad(chk));
        end else begin : unchecked
            assign chk = OK;
        end
    endgenerate
    // with fixed formats a fraction count other than the built one is a format error too
    reg        fmt_mismatch;
    always @* begin
        case (addr)
            6'd3:  fmt_mismatch = wdata != {26'd0, U_SHIFT};
            6'd10: fmt_mismatch = wdata != {27'd0, POLY_F[4:0]};
            6'd11: fmt_mismatch = wdata != {27'd0, POLY_F[9:5]};
            6'd12: fmt_mismatch = wdata != {27'd0, POLY_F[14:10]};
            6'd13: fmt_mismatch = wdata != {27'd0, POLY_F[19:15]};
            6'd14: fmt_mismatch = wdata != {27'd0, POLY_F[24:20]};
            6'd26: fmt_mismatch = wdata != {27'd0, ARX_F};
            6'd30: fmt_mismatch = wdata != {27'd0, KP_F};
            6'd32: fmt_mismatch = wdata != {27'd0, KI_F};
            6'd34: fmt_mismatch = wdata != {27'd0, KD_F};
            default: fmt_mismatch = 1'b0;
        endcase
    end
    wire [1:0] flag = (chk == OK && fixed && fmt_mismatch) ? FORMAT : chk;
    integer m;
    always @(posedge clk) begin
        if (rst) begin
            for (m = 0; m < 38; m = m + 1) bad[m] <= RANGE;
        end else if (we && addr < 6'd38) begin
            bad[addr] <= flag;
        end
    end

    function signed [7:0] code_of;
        input [1:0] fl;
        code_of = fl == RANGE ? E_RANGE : (fl == FORMAT ? E_FORMAT : E_ORDER);
    endfunction
    wire [16:0] top_code = ({12'd0, 5'd1} << adc_bits) - 1'b1;    // 2^adc_bits - 1 (adc_bits <= 16 once valid)

    always @* begin
        if (bad[0] != OK) status = code_of(bad[0]);
        else if (bad[1] != OK || {1'b0, code0} > top_code) status = E_RANGE;             // code0
        else if (bad[2] != OK) status = code_of(bad[2]);
        else if (bad[3] != OK) status = code_of(bad[3]);
        else if (bad[4] != OK) status = code_of(bad[4]);
        else if (bad[5] != OK) status = code_of(bad[5]);
        else if (bad[10] != OK) status = code_of(bad[10]);
        else if (bad[6] != OK) status = code_of(bad[6]);
        else if (bad[11] != OK) status = code_of(bad[11]);
        else if (bad[7] != OK) status = code_of(bad[7]);
        else if (bad[12] != OK) status = code_of(bad[12]);
        else if (bad[8] != OK) status = code_of(bad[8]);
        else if (bad[13] != OK) status = code_of(bad[13]);
        else if (bad[9] != OK) status = code_of(bad[9]);
        else if (bad[14] != OK) status = code_of(bad[14]);
        else if (bad[15] != OK || bad[16] != OK || bad[17] != OK) status = E_ORDER;   // arx orders
        else if (bad[18] != OK) status = code_of(bad[18]);
        else if (bad[22] != OK) status = code_of(bad[22]);
        else if (bad[19] != OK) status = code_of(bad[19]);
        else if (bad[23] != OK) status = code_of(bad[23]);
        else if (bad[20] != OK) status = code_of(bad[20]);
        else if (bad[24] != OK) status = code_of(bad[24]);
        else if (bad[21] != OK) status = code_of(bad[21]);
        else if (bad[25] != OK) status = code_of(bad[25]);
        else if (bad[26] != OK) status = code_of(bad[26]);
        else if (bad[27] != OK) status = code_of(bad[27]);
        else if (bad[28] != OK) status = code_of(bad[28]);
        else if (bad[29] != OK) status = code_of(bad[29]);
        else if (bad[30] != OK) status = code_of(bad[30]);
        else if (bad[31] != OK) status = code_of(bad[31]);
        else if (bad[32] != OK) status = code_of(bad[32]);
        else if (bad[33] != OK) status = code_of(bad[33]);
        else if (bad[34] != OK) status = code_of(bad[34]);
        else if (bad[35] != OK) status = code_of(bad[35]);
        else if (bad[36] != OK || bad[37] != OK) status = E_RANGE;            // i_limits
        else if ($signed(i_min) >= $signed(i_max)) status = E_LIMITS;
        else status = 8'sd0;
    end

    always @(posedge clk) begin
        if (we) begin
            case (addr)
                6'd0:  adc_bits <= wdata[4:0];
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
                6'd27: y_init   <= wdata[17:0];
                6'd28: u_init   <= wdata[17:0];
                6'd30: r_kp_f   <= wdata[4:0];
                6'd32: r_ki_f   <= wdata[4:0];
                6'd34: r_kd_f   <= wdata[4:0];
                6'd36: i_min    <= wdata[17:0];
                6'd37: i_max    <= wdata[17:0];
                default: ;
            endcase
        end
    end

    wire unused = &{1'b0, wdata[31:18]};
endmodule

`default_nettype wire
