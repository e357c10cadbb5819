// fx_rshr against docs/fixed-point.md's rshr (yosys sat -prove), on every operand and shift:
//   s > 0:  y = floor((x + half 2^(s-1) - [half negb x < 0]) / 2^s)
//           (half = negb = 1: the spec's round half away from zero; half = 0: floor;
//            half = 1, negb = 0: round without the borrow)
//   s <= 0: y = x 2^-s, where that fits W bits (the core's formats never shift further)
// BIG = 0: the logarithmic shifter by s in SMIN .. SMAX; BIG > 0: the four-stage shifter, s =
// stg[0] + 2 stg[1] + 4 stg[2] + BIG stg[3]. The folded form the core uses, floor((t + c) / 2),
// is y itself (checked too).
`default_nettype none

module chk_fx_rshr #(
    parameter integer W = 56,
    parameter integer SW = 7,
    parameter integer LEFT = 1,
    parameter integer BIG = 0,
    parameter integer SMIN = -16,
    parameter integer SMAX = 46
) (
    input  wire signed [W-1:0]  x,
    input  wire signed [SW-1:0] s_in,
    input  wire [3:0]           stg,
    input  wire                 half,
    input  wire                 negb,
    output wire                 ok
);
    wire signed [W-1:0] y;
    wire signed [W:0]   t;
    wire                c;
    fx_rshr #(.W(W), .SW(SW), .LEFT(LEFT), .BIG(BIG)) dut (
        .x(x), .s(s_in), .stg(stg), .half(half), .negb(negb), .y(y), .t(t), .c(c));
    wire signed [7:0] s = BIG > 0 ? $signed({4'd0, stg[0] + 2 * stg[1] + 4 * stg[2]}) + (stg[3] ? BIG : 0)
                                  : $signed(s_in);
    localparam integer XW = 2 * W + 64;
    wire signed [XW-1:0] xw = x;
    wire signed [XW-1:0] rnd = (s > 0 && half) ? ($signed({{(XW-1){1'b0}}, 1'b1}) <<< (s - 1)) : 0;
    wire signed [XW-1:0] brw = (s > 0 && half && negb && x < 0) ? 1 : 0;
    wire signed [XW-1:0] spec = s > 0 ? (xw + rnd - brw) >>> s : xw <<< (-s);
    wire signed [W:0]    tc = t + c;
    wire in_range = BIG > 0 || (s >= SMIN && s <= SMAX);
    wire fits = s > 0 || (spec >>> (W - 1)) == 0 || (spec >>> (W - 1)) == -1;   // the left shift fits
    wire valid = in_range && fits && (BIG > 0 || LEFT != 0 || s >= 0);
    assign ok = !valid || ($signed(y) == spec && $signed(tc >>> 1) == spec);
endmodule

`default_nettype wire
