// Formal top for fx_core's properties (src/mract/fpga/formal.py): the core with every input
// free and no output, so that each check keeps only the logic its assertions depend on.
`default_nettype none

module fv_core #(
    parameter integer FIXED = 1
) (
    input wire               clk,
    input wire               rst,
    input wire               init,
    input wire               start,
    input wire signed [31:0] hall_code,
    input wire signed [31:0] t_ref,
    input wire               we,
    input wire [5:0]         addr,
    input wire [31:0]        wdata,
    input wire [15:0]        code_top,
    input wire [15:0]        code0,
    input wire [5:0]         u_shift,
    input wire               poly_odd,
    input wire [24:0]        poly_f,
    input wire [2:0]         arx_na,
    input wire [2:0]         arx_nb,
    input wire [1:0]         arx_nk,
    input wire [4:0]         arx_f,
    input wire [4:0]         kp_f,
    input wire [4:0]         ki_f,
    input wire [4:0]         kd_f
);
    /* verilator lint_off PINCONNECTEMPTY */
    fx_core #(.FIXED(FIXED)) u_core (
        .clk(clk), .rst(rst), .init(init), .start(start), .hall_code(hall_code), .t_ref(t_ref), .we(we),
        .addr(addr), .wdata(wdata), .code_top(code_top), .code0(code0), .u_shift(u_shift),
        .poly_odd(poly_odd), .poly_f(poly_f), .arx_na(arx_na), .arx_nb(arx_nb), .arx_nk(arx_nk),
        .arx_f(arx_f), .kp_f(kp_f), .ki_f(ki_f), .kd_f(kd_f), .t_s(), .t_hat(), .i_cmd(), .integ(), .d(),
        .done(), .busy()
    );
    /* verilator lint_on PINCONNECTEMPTY */
endmodule

`default_nettype wire
