// fx_sat against docs/fixed-point.md's sat_OW: clamp to [-2^(OW-1), 2^(OW-1) - 1] (yosys sat -prove).
`default_nettype none

module chk_fx_sat #(
    parameter integer IW = 56,
    parameter integer OW = 18
) (
    input  wire signed [IW-1:0] x,
    output wire                 ok
);
    wire signed [OW-1:0] y;
    fx_sat #(.IW(IW), .OW(OW)) dut (.x(x), .y(y));
    wire signed [IW:0] hi = (1 <<< (OW - 1)) - 1;
    wire signed [IW:0] lo = -(1 <<< (OW - 1));
    wire signed [IW:0] xw = x;
    wire signed [IW:0] spec = xw > hi ? hi : (xw < lo ? lo : xw);
    assign ok = $signed(y) == spec;
endmodule

`default_nettype wire
