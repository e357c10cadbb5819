// rshr(x, s) of docs/fixed-point.md: x 2^-s rounded half away from zero for s > 0, the exact
// left shift x 2^-s for s <= 0. Combinational, one adder and one shifter:
//
//   s > 0:  y = (x + 2^(s-1) - [x < 0]) >>> s
//
// which equals the spec's two branches: for x >= 0 it is (x + 2^(s-1)) >> s; for x < 0,
// -((-x + 2^(s-1)) >> s) = ceil((x - 2^(s-1)) / 2^s) = floor((x + 2^(s-1) - 1) / 2^s).
// `half` and `negb` switch the two terms (both 1: rshr; both 0: floor(x / 2^s)), for the core's
// split of rshr(ad D, 17) (fx_core).
`default_nettype none

module fx_rshr #(
    parameter integer W  = 56,          // x and y width; |x| < 2^(W-1) and the left shifts fit
    parameter integer SW = 7,           // signed shift width
    parameter integer LEFT = 1          // 0: s is never negative (no left shifter is built)
) (
    input  wire signed [W-1:0]  x,
    input  wire signed [SW-1:0] s,
    input  wire                 half,   // add 2^(s-1)
    input  wire                 negb,   // subtract [x < 0]
    output wire signed [W-1:0]  y
);
    // shift amounts as unsigned magnitudes: a signed amount makes synthesis build a two-way shifter
    wire              right = !s[SW-1] && s != {SW{1'b0}};
    wire [SW-2:0]     n_r   = s[SW-2:0];
    wire [SW-2:0]     n_l   = -s[SW-2:0];
    wire [SW-2:0]     n_r1  = n_r - 1'b1;
    wire [W:0]        h     = (right & half) ? {{W{1'b0}}, 1'b1} << n_r1 : {(W+1){1'b0}};
    wire signed [W:0] sum   = {x[W-1], x} + $signed(h) - $signed({{W{1'b0}}, right & negb & x[W-1]});
    wire signed [W:0] shr;
    wire signed [W-1:0] shl;

    // logarithmic shifters, one 2:1 mux per bit and stage (yosys maps `>>>` by a variable amount
    // on the Spartan-3E into much larger mux trees)
    genvar k;
    generate
        for (k = 0; k <= SW - 2; k = k + 1) begin : stage
            wire signed [W:0]   r_in, r_out;
            wire signed [W-1:0] l_in, l_out;
            if (k == 0) begin : first
                assign r_in = sum;
                assign l_in = x;
            end else begin : next
                assign r_in = stage[k-1].r_out;
                assign l_in = stage[k-1].l_out;
            end
            assign r_out = n_r[k] ? r_in >>> (1 << k) : r_in;
            assign l_out = n_l[k] ? l_in <<< (1 << k) : l_in;
        end
    endgenerate
    assign shr = stage[SW-2].r_out;
    assign shl = stage[SW-2].l_out;

    assign y = right ? shr[W-1:0] : (LEFT != 0 ? shl : x);

    wire unused = &{1'b0, shr[W]};
endmodule

`default_nettype wire
