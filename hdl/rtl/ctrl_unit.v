// The controller as the board uses it and as synthesis measures it: paper A's parameter block in
// registers (fx_regs, written by index, range-checked as written: `status`) driving the
// fixed-point core (fx_core). The Hall code
// comes from the 14-bit ADC as a 16-bit unsigned code, the reference is s18 Q5.12.
// FIXED_FORMATS (fx_regs): the board build fixes the fraction counts at synthesis time.
`default_nettype none

module ctrl_unit #(
    parameter integer FIXED_FORMATS = 1,
    parameter integer CHECK = 1           // fx_regs' write-time range checks (0: timing proxy only)
) (
    input  wire               clk,
    input  wire               rst,
    input  wire               we,
    input  wire [5:0]         addr,
    input  wire [31:0]        wdata,
    input  wire               init,
    input  wire               start,
    input  wire [15:0]        hall_code,
    input  wire signed [17:0] t_ref,
    output wire signed [17:0] t_s,
    output wire signed [17:0] t_hat,
    output wire signed [17:0] i_cmd,
    output wire signed [31:0] integ,      // the PID states after the update (Q3.28)
    output wire signed [31:0] d,
    output wire               done,
    output wire               busy,
    output wire signed [7:0]  status,     // the written block's validation code (0 = valid)
    output wire               status_valid // status is that of every word written so far
);
    wire [4:0]  arx_f, kp_f, ki_f, kd_f;
    wire [15:0] code_top;
    wire [15:0] code0;
    wire [5:0]  u_shift;
    wire        poly_odd;
    wire [24:0] poly_f;
    wire [2:0]  arx_na, arx_nb;
    wire [1:0]  arx_nk;
    wire [17:0] i_min, i_max;

    fx_regs #(.CHECK(CHECK), .FIXED_FORMATS(FIXED_FORMATS)) u_regs (
        .clk(clk), .rst(rst), .we(we), .addr(addr), .wdata(wdata), .code_top(code_top), .code0(code0),
        .u_shift(u_shift), .poly_odd(poly_odd), .poly_f(poly_f), .arx_na(arx_na), .arx_nb(arx_nb),
        .arx_nk(arx_nk), .arx_f(arx_f), .kp_f(kp_f), .ki_f(ki_f),
        .kd_f(kd_f), .i_min(i_min), .i_max(i_max), .status(status),
        .status_valid(status_valid)
    );
    // the core takes the coefficient words from the same writes (its block RAM)
    fx_core #(.FIXED(FIXED_FORMATS)) u_core (
        .clk(clk), .rst(rst), .init(init), .start(start), .hall_code({16'd0, hall_code}),
        .t_ref({{14{t_ref[17]}}, t_ref}), .we(we), .addr(addr), .wdata(wdata), .code_top(code_top),
        .code0(code0), .u_shift(u_shift), .poly_odd(poly_odd), .poly_f(poly_f), .arx_na(arx_na),
        .arx_nb(arx_nb), .arx_nk(arx_nk), .arx_f(arx_f), .kp_f(kp_f),
        .ki_f(ki_f), .kd_f(kd_f), .t_s(t_s), .t_hat(t_hat), .i_cmd(i_cmd), .integ(integ), .d(d),
        .done(done), .busy(busy)
    );

    wire unused = &{1'b0, i_min, i_max};
endmodule

`default_nettype wire
