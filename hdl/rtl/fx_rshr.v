// rshr(x, s) of docs/fixed-point.md: x 2^-s rounded half away from zero for s > 0, the exact
// left shift x 2^-s for s <= 0. Combinational, one shifter and one incrementer:
//
//   s > 0:  t = floor(x / 2^(s-1)),  y = floor((t + c) / 2),  c = 1 - [x < 0] [x mod 2^(s-1) = 0]
//
// (t is 2x shifted right by s, so s = 0 needs no bypass: t = 2x, c = 0, y = x)
// which equals the spec's two branches, i.e. floor((x + 2^(s-1) - [x < 0]) / 2^s): for any real
// a, floor((floor(a) + 1) / 2) = floor((a + 1) / 2), and floor((x - 1) / 2^(s-1)) is t - 1
// exactly when the bits shifted out are all zero (the shifter collects them: `sticky`). So no
// variable rounding constant 2^(s-1) is ever built. `half` and `negb` switch the two terms
// (both 1: rshr; both 0: floor(x / 2^s); half = 1, negb = 0: floor((x + 2^(s-1)) / 2^s)), for
// the core's split of rshr(ad D, 17) (fx_core).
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
    wire [SW-2:0]     n_r   = s[SW-1] ? {(SW-1){1'b0}} : s[SW-2:0];
    wire [SW-2:0]     n_l   = s[SW-1] ? -s[SW-2:0] : {(SW-1){1'b0}};

    // logarithmic shifters, one 2:1 mux per bit and stage (yosys maps `>>>` by a variable amount
    // on the Spartan-3E into much larger mux trees); the right one ORs what it shifts out
    genvar k;
    generate
        for (k = 0; k <= SW - 2; k = k + 1) begin : stage
            wire signed [W:0]   r_in, r_out;
            wire signed [W-1:0] l_in, l_out;
            wire                st_in, st_out;
            if (k == 0) begin : first
                assign r_in  = {x, 1'b0};
                assign l_in  = x;
                assign st_in = 1'b0;
            end else begin : next
                assign r_in  = stage[k-1].r_out;
                assign l_in  = stage[k-1].l_out;
                assign st_in = stage[k-1].st_out;
            end
            if ((1 << k) <= W) begin : fits
                assign r_out  = n_r[k] ? r_in >>> (1 << k) : r_in;
                assign st_out = st_in | (n_r[k] & |r_in[(1 << k) - 1:0]);
            end else begin : beyond
                assign r_out  = n_r[k] ? {(W+1){r_in[W]}} : r_in;
                assign st_out = st_in | (n_r[k] & |r_in);
            end
            assign l_out = n_l[k] ? l_in <<< (1 << k) : l_in;
        end
    endgenerate
    wire signed [W:0]   t      = stage[SW-2].r_out;
    wire                sticky = stage[SW-2].st_out;
    wire                c      = right & half & !(negb & x[W-1] & !sticky);
    wire signed [W:0]   tc     = t + {{W{1'b0}}, c};
    wire signed [W-1:0] shl    = stage[SW-2].l_out;

    assign y = (LEFT == 0 || !s[SW-1]) ? tc[W:1] : shl;

    wire unused = &{1'b0, tc[0]};
endmodule

`default_nettype wire
