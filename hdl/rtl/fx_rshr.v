// rshr(x, s) of docs/fixed-point.md: x 2^-s rounded half away from zero for s > 0, the exact
// left shift x 2^-s for s <= 0. Combinational, one shifter:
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
//
// t and c are outputs too: a user that adds the result to something folds the final increment
// into its own adder (fx_core: a + y = floor((2a + t + c) / 2)); y is then left unused.
//
// BIG = 0: a logarithmic shifter by s (stages 1, 2, 4, ..., plus a left one when LEFT). BIG > 0:
// four right stages of 1, 2, 4 and BIG clks enabled by `stg` (s is ignored): enough for a core
// whose every shift amount is a constant of the form a or BIG + a, 0 <= a <= 7 (fx_core FIXED).
`default_nettype none

module fx_rshr #(
    parameter integer W  = 56,          // x and y width; |x| < 2^(W-1) and the left shifts fit
    parameter integer SW = 7,           // signed shift width
    parameter integer LEFT = 1,         // 0: s is never negative (no left shifter is built)
    parameter integer BIG = 0           // > 0: the four-stage shifter driven by stg
) (
    input  wire signed [W-1:0]  x,
    input  wire signed [SW-1:0] s,
    input  wire [3:0]           stg,    // BIG > 0: shift by stg[0] + 2 stg[1] + 4 stg[2] + BIG stg[3]
    input  wire                 half,   // add 2^(s-1)
    input  wire                 negb,   // subtract [x < 0]
    output wire signed [W-1:0]  y,
    output wire signed [W:0]    t,
    output wire                 c
);
    localparam integer NS = BIG > 0 ? 4 : SW - 1;
    function integer amount;            // shift of stage k
        input integer k;
        amount = (BIG > 0 && k == 3) ? BIG : (1 << k);
    endfunction

    // shift amounts as unsigned magnitudes: a signed amount makes synthesis build a two-way shifter
    wire              right = BIG > 0 ? |stg : !s[SW-1] && s != {SW{1'b0}};
    wire [NS-1:0]     n_r;
    wire [SW-2:0]     n_l   = (BIG > 0 || !s[SW-1]) ? {(SW-1){1'b0}} : -s[SW-2:0];
    generate
        if (BIG > 0) begin : fixed_stages
            assign n_r = stg;
        end else begin : log_stages
            assign n_r = s[SW-1] ? {NS{1'b0}} : s[SW-2:0];
        end
    endgenerate

    // one 2:1 mux per bit and stage (yosys maps `>>>` by a variable amount on the Spartan-3E into
    // much larger mux trees); the right shifter ORs what it shifts out
    genvar k;
    generate
        for (k = 0; k < NS; k = k + 1) begin : stage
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
            if (amount(k) <= W) begin : fits
                assign r_out  = n_r[k] ? r_in >>> amount(k) : r_in;
                assign st_out = st_in | (n_r[k] & |r_in[amount(k) - 1:0]);
            end else begin : beyond
                assign r_out  = n_r[k] ? {(W+1){r_in[W]}} : r_in;
                assign st_out = st_in | (n_r[k] & |r_in);
            end
            if (BIG > 0 || (1 << k) >= W) begin : no_left
                assign l_out = l_in;
            end else begin : left
                assign l_out = n_l[k] ? l_in <<< (1 << k) : l_in;
            end
        end
    endgenerate
    wire signed [W:0]   tr     = stage[NS-1].r_out;
    wire                sticky = stage[NS-1].st_out;
    wire                is_l   = LEFT != 0 && BIG == 0 && s[SW-1];
    wire signed [W-1:0] shl    = stage[NS-1].l_out;

    assign c = right & half & !(negb & x[W-1] & !sticky);
    assign t = is_l ? {shl, 1'b0} : tr;
    wire signed [W:0]   tc     = t + {{W{1'b0}}, c};
    assign y = tc[W:1];

    wire unused = &{1'b0, tc[0], n_l};
endmodule

`default_nettype wire
