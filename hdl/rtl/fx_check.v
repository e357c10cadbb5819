// Range check of one i32 word of paper A's parameter block as it is written (combinational):
// the per-field rules of validate_paper_a (docs/fixed-point.md) that need the full 32-bit value.
// bad = 0 ok, 1 E_RANGE, 2 E_FORMAT, 3 an ARX order outside its range (E_ORDER at commit).
// code0 is checked against 0..65535 here and against 2^adc_bits - 1 at commit (fx_regs).
// FIXED_FORMATS = 1 (the board build): a fraction count is a format error unless it is the
// built one (fx_core's FIXED formats), which is in range.
`default_nettype none

module fx_check #(
    parameter integer FIXED_FORMATS = 0,
    // the built fraction counts with FIXED_FORMATS = 1 (fx_regs passes its own)
    parameter [5:0]   U_SHIFT = 6'd0,
    parameter [24:0]  POLY_F  = 25'd0,
    parameter [4:0]   ARX_F   = 5'd0, KP_F = 5'd0, KI_F = 5'd0, KD_F = 5'd0
) (
    input  wire [5:0]  addr,
    input  wire [31:0] wdata,
    output reg  [1:0]  bad
);
    localparam [1:0] OK = 2'd0, RANGE = 2'd1, FORMAT = 2'd2, ORDER = 2'd3;

    // the value's class, shared by every field: the ranges are 18-bit words or small counts
    wire       z17 = ~|wdata[31:17];              // 0 <= v < 2^17
    wire       o17 = &wdata[31:17];               // -2^17 <= v < 0
    wire       s18 = z17 | o17;                   // -131072 .. 131071
    wire       sym = z17 | (o17 & |wdata[16:0]);  // -131071 .. 131071
    wire       u16 = z17 & ~wdata[16];            // 0 .. 65535
    wire       z6  = z17 & ~|wdata[16:6];         // 0 .. 63
    wire [5:0] lo  = wdata[5:0];

    function [1:0] range_code;                         // z6 and lo_min <= lo <= lo_max, else `code`
        input       z;
        input [5:0] v, lo_min, lo_max;
        input [1:0] code;
        range_code = (z && v >= lo_min && v <= lo_max) ? OK : code;
    endfunction
    function [1:0] count_code;                           // a fraction count: 0 .. max, or the built one
        input       z;
        input [5:0] v, max, built;
        count_code = FIXED_FORMATS != 0 ? range_code(z, v, built, built, FORMAT) : range_code(z, v, 6'd0, max, FORMAT);
    endfunction

    always @* begin
        case (addr)
            6'd0:                          bad = range_code(z6, lo, 6'd1, 6'd16, RANGE);           // adc_bits
            6'd1:                          bad = u16 ? OK : RANGE;                              // code0
            6'd2, 6'd29, 6'd31, 6'd33, 6'd35: bad = z17 ? OK : RANGE;        // u_gain, kp, ki, kd, ad
            6'd3:                          bad = count_code(z6, lo, 6'd40, U_SHIFT);                 // u_shift
            6'd4:                          bad = range_code(z6, lo, 6'd0, 6'd1, RANGE);            // poly_odd
            6'd5, 6'd6, 6'd7, 6'd8, 6'd9,
            6'd18, 6'd19, 6'd20, 6'd21,
            6'd22, 6'd23, 6'd24, 6'd25:    bad = sym ? OK : RANGE;                   // poly_c, arx_a, arx_b
            6'd10:                         bad = count_code(z6, lo, 6'd30, {1'b0, POLY_F[4:0]});     // poly_f
            6'd11:                         bad = count_code(z6, lo, 6'd30, {1'b0, POLY_F[9:5]});
            6'd12:                         bad = count_code(z6, lo, 6'd30, {1'b0, POLY_F[14:10]});
            6'd13:                         bad = count_code(z6, lo, 6'd30, {1'b0, POLY_F[19:15]});
            6'd14:                         bad = count_code(z6, lo, 6'd30, {1'b0, POLY_F[24:20]});
            6'd15:                         bad = range_code(z6, lo, 6'd0, 6'd4, ORDER);            // arx_na
            6'd16:                         bad = range_code(z6, lo, 6'd1, 6'd4, ORDER);            // arx_nb
            6'd17:                         bad = range_code(z6, lo, 6'd0, 6'd2, ORDER);            // arx_nk
            6'd26:                         bad = count_code(z6, lo, 6'd24, {1'b0, ARX_F});           // arx_f
            6'd27, 6'd28, 6'd36, 6'd37:    bad = s18 ? OK : RANGE;           // y_init, u_init, i_min, i_max
            6'd30:                         bad = count_code(z6, lo, 6'd30, {1'b0, KP_F});            // kp_f
            6'd32:                         bad = count_code(z6, lo, 6'd30, {1'b0, KI_F});            // ki_f
            6'd34:                         bad = count_code(z6, lo, 6'd30, {1'b0, KD_F});            // kd_f
            default:                       bad = OK;
        endcase
    end
endmodule

`default_nettype wire
