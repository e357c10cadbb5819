// Paper A's torque controller core, docs/fixed-point.md section 2, on ONE shared datapath:
// a microprogram of one operation per clk drives a single 18 x 18 multiplier, one rounding
// shifter (fx_rshr), one adder and one saturation unit (fx_sat):
//
//   p = A B                        A: coefficient (parameter RAM), u, or 1
//   X = p | acc                    R = rshr(X, s_op)  (or floor, or without the borrow)
//   Y = ADD + R | ADD - R | ADD + ~R   ADD: 0, coefficient, acc, a PID state
//   result = sat_op(Y)  -> acc, a signal slot, a PID state, an output
//
// Program (one clk each; n_b = arx_nb, n_a = arx_na):
//   U      u   = min(|rshr(x u_gain, u_shift)|, 65536)   (rshr is odd: = rshr(|x| u_gain, .))
//   LDH    h   = c4
//   H3..H0 h   = sat18(c_j + rshr(h u, 16 + f_{j+1} - f_j))
//   TS     T_s = sat18(rshr(h, f0 - 12)), or sat18(-sat18(.)) for an odd polynomial at x < 0;
//              pushed into the input history
//   B x n_b, A x n_a   acc = sum b_j u_h[nk + j] - sum a_j y_h[j]   (exact)
//   ARXO   T^  = sat18(rshr(acc, arx_f)); pushed into the output history if na > 0;
//              e = sat18(T_ref - T^), dy = sat18(T^ - y_prev) beside it
//   DLO, DHI, DR   rshr(ad D, 17) from L = ad D_lo and Z = ad D_hi + floor(L / 2^16)
//                  (D = D_hi 2^16 + D_lo, so ad D = Z 2^16 + L mod 2^16): it is
//                  floor((Z + 1 - [Z < 0] [L mod 2^16 = 0]) / 2), the bits of L below 2^16 only
//                  matter through the borrow of a negative tie (tested on every vector)
//   DKD    D   = sat32(acc - rshr(kd dy, kd_f - 16))
//   II, IS I'  = sat32(I + sat32(rshr(ki e, ki_f - 16)))
//   UD, PP u   = I' + D + rshr(kp e, kp_f - 16)
//   C1, C2 above = u > i_max 2^14, below = u < i_min 2^14
//   ICMD   i_cmd = rshr(clamped u, 14)
//   CL1, CL2, CL3   I = clamp(above ? (e < 0 ? I' : I) : below ? (e > 0 ? I' : I) : I', lo, hi)
//
// P enters u without its sat40 (spec step 15): u only feeds the clamp, and whenever sat40 would
// act |u| > 2^38 exceeds both limits on the same side either way, so every output is the same.
// Latency: 7 + nb + na + 15 clks from the edge that samples `start` to the one that raises
// `done` (26 for dasa-hall's na = nb = 2, 30 at na = nb = 4).
//
// Storage: the coefficients (u_gain, poly_c, arx_a, arx_b, kp, ki, kd, ad, i_min, i_max), written
// by their PARAM index through we/addr/wdata, sit in a block RAM read one clk ahead of their
// operation; the histories and h in a 16 x 18 distributed RAM (rings: a push moves a pointer),
// I, I' and D in registers. `init` clears the PID states and the history counters: history
// slots not yet written since init read as u_init / y_init.
//
// FIXED = 1: the fraction counts are constants (the ports are ignored), every shift amount is a
// constant of its operation, all of them >= 0 (no left shifter), and the datapath narrows to
// W = 40 bits: the widest value is then the ARX sum (8 products < 2^34 each).
`default_nettype none

module fx_core #(
    parameter integer FIXED = 0,
    parameter [5:0]   U_SHIFT = 6'd11,
    parameter [24:0]  POLY_F  = {5'd12, 5'd11, 5'd11, 5'd13, 5'd13},   // f4 .. f0
    parameter [4:0]   ARX_F   = 5'd17,
    parameter [4:0]   KP_F    = 5'd18,
    parameter [4:0]   KI_F    = 5'd20,
    parameter [4:0]   KD_F    = 5'd30
) (
    input  wire               clk,
    input  wire               rst,
    input  wire               init,
    input  wire               start,
    input  wire signed [31:0] hall_code,
    input  wire signed [31:0] t_ref,      // Q5.12, saturated to s18 here
    // coefficient words by PARAM index (docs/fixed-point.md field order)
    input  wire               we,
    input  wire [5:0]         addr,
    input  wire [31:0]        wdata,
    // the other fields of the block
    input  wire [4:0]         adc_bits,
    input  wire [15:0]        code0,
    input  wire [5:0]         u_shift,
    input  wire               poly_odd,
    input  wire [24:0]        poly_f,
    input  wire [2:0]         arx_na,
    input  wire [2:0]         arx_nb,
    input  wire [1:0]         arx_nk,
    input  wire [4:0]         arx_f,
    input  wire signed [17:0] y_init,
    input  wire signed [17:0] u_init,
    input  wire [4:0]         kp_f,
    input  wire [4:0]         ki_f,
    input  wire [4:0]         kd_f,
    // outputs of the update
    output reg  signed [17:0] t_s,
    output reg  signed [17:0] t_hat,
    output reg  signed [17:0] i_cmd,      // Q3.14
    output reg  signed [31:0] integ,
    output reg  signed [31:0] d,
    output reg                done,
    output wire               busy
);
    localparam integer W = FIXED != 0 ? 40 : 56;
    // the fixed formats must give right shifts only (the conversion's formats on dasa-hall do)
    localparam integer F0 = {27'd0, POLY_F[4:0]}, F1 = {27'd0, POLY_F[9:5]}, F2 = {27'd0, POLY_F[14:10]},
                       F3 = {27'd0, POLY_F[19:15]}, F4 = {27'd0, POLY_F[24:20]};
    localparam         LEFT_NEEDED = F0 < 12 || KP_F < 5'd16 || KI_F < 5'd16 || KD_F < 5'd16 || 16 + F1 < F0
                                     || 16 + F2 < F1 || 16 + F3 < F2 || 16 + F4 < F3;
    generate
        if (FIXED != 0 && LEFT_NEEDED) begin : bad_formats
            fixed_formats_need_left_shifts_build_with_FIXED_0 u_stop ();
        end
    endgenerate

    // ---- the program
    localparam [4:0] IDLE = 5'd0, U = 5'd1, LDH = 5'd2, H3 = 5'd3, H2 = 5'd4, H1 = 5'd5, H0 = 5'd6,
                     TS = 5'd7, OB = 5'd8, OA = 5'd9, ARXO = 5'd10, DLO = 5'd11, DHI = 5'd12, DR = 5'd13,
                     DKD = 5'd14, II = 5'd15, IS = 5'd16, UD = 5'd17, PP = 5'd18, C1 = 5'd19, C2 = 5'd20,
                     ICMD = 5'd21, CL1 = 5'd22, CL2 = 5'd23, CL3 = 5'd24;

    reg  [4:0] pc;
    reg  [1:0] k;                         // B / A term index
    reg        above, below;              // flags of the last two compares
    reg        tk;                        // I' is taken (conditional integration)

    wire [1:0] nb1 = arx_nb[1:0] - 2'd1;  // nb - 1 (nb 1..4)
    wire [1:0] na1 = arx_na[1:0] - 2'd1;
    reg  [4:0] pc_n;
    reg  [1:0] k_n;
    always @* begin
        pc_n = pc + 5'd1;
        k_n  = 2'd0;
        case (pc)
            IDLE: pc_n = start ? U : IDLE;
            OB:   if (k != nb1) begin pc_n = OB; k_n = k + 2'd1; end
                  else if (arx_na == 3'd0) pc_n = ARXO;
            OA:   if (k != na1) begin pc_n = OA; k_n = k + 2'd1; end
            CL3:  pc_n = IDLE;
            default: ;
        endcase
        if (rst || init) pc_n = IDLE;
    end

    // ---- coefficient RAM (block RAM), read one clk ahead: cq is the word of caddr(pc_n)
    reg  [17:0] cmem [0:63];
    reg  [17:0] cq;
    reg  [5:0]  caddr;
    always @* begin
        case (pc_n)
            U:               caddr = 6'd2;                      // u_gain
            LDH:             caddr = 6'd9;                      // c4
            H3:              caddr = 6'd8;
            H2:              caddr = 6'd7;
            H1:              caddr = 6'd6;
            H0:              caddr = 6'd5;                      // c0
            OB:              caddr = 6'd22 + {4'd0, k_n};       // b_k
            OA:              caddr = 6'd18 + {4'd0, k_n};       // a_k
            DLO, DHI:        caddr = 6'd35;                     // ad
            DKD:             caddr = 6'd33;                     // kd
            II:              caddr = 6'd31;                     // ki
            PP:              caddr = 6'd29;                     // kp
            C1, CL1:         caddr = 6'd37;                     // i_max
            ICMD, CL3:       caddr = above ? 6'd37 : 6'd36;     // the bound u / I is clamped to
            default:         caddr = 6'd36;                     // i_min (C2, CL2)
        endcase
    end
    always @(posedge clk) begin
        if (we) cmem[addr] <= wdata[17:0];
        cq <= cmem[caddr];
    end

    // ---- signals: input history ring (slots 0-7), output history ring (8-11), h (12)
    reg  signed [17:0] smem [0:15];
    reg  [2:0]  pu;                       // slot of u_h[0]
    reg  [1:0]  py;                       // y_h[0] is slot 8 + py
    reg  [2:0]  nu;                       // u_h[j] written since init for j < nu (<= 6)
    reg  [2:0]  ny;                       // y_h[j] for j < ny (<= 4)
    wire [2:0]  ku   = {1'b0, arx_nk} + {1'b0, k};
    wire [3:0]  s_ra = pc == OB ? {1'b0, pu + ku} : (pc == OA ? {2'b10, py + k} : 4'd12);
    wire signed [17:0] s_rd = smem[s_ra];
    wire        hist_fresh = pc == OB ? ku < nu : {1'b0, k} < ny;  // else still the init value
    reg         s_we;
    reg  [3:0]  s_wa;

    // ---- PID states: I (0, the `integ` output), I' (1), D (2, the `d` output); init clears them
    reg  signed [31:0] integ_n;           // I'
    reg  [1:0]  p_ra;
    wire signed [31:0] p_rd = p_ra == 2'd2 ? d : (p_ra == 2'd1 ? integ_n : integ);

    // ---- registers of the update
    reg  [16:0]        u;
    reg  signed [17:0] xs18;              // x = code - code0, |x| < 2^16
    reg                xneg, started, lo_nz;
    reg  signed [17:0] r, e, dy;
    reg  signed [W-1:0] acc;

    // step 1-2 at start: clamp the code, x = code - code0; the reference to s18
    wire signed [32:0] top  = (33'sd1 <<< adc_bits) - 33'sd1;
    wire signed [32:0] hc   = {hall_code[31], hall_code};
    wire signed [32:0] code = hc < 0 ? 33'sd0 : (hc > top ? top : hc);
    wire signed [32:0] x    = code - $signed({17'd0, code0});
    wire signed [17:0] r_sat;
    fx_sat #(.IW(32), .OW(18)) u_sat_ref (.x(t_ref), .y(r_sat));

    // ---- the datapath
    reg  signed [17:0] ma, mb;
    always @* begin
        case (pc)
            H3, H2, H1, H0: ma = $signed({1'b0, u});
            TS:             ma = 18'sd1;
            default:        ma = $signed(cq);
        endcase
        case (pc)
            U:              mb = xs18;
            LDH:            mb = 18'sd1;
            OB:             mb = hist_fresh ? s_rd : u_init;
            OA:             mb = hist_fresh ? s_rd : y_init;
            DLO:            mb = $signed({2'b0, p_rd[15:0]});
            DHI:            mb = {{2{p_rd[31]}}, p_rd[31:16]};
            DKD:            mb = dy;
            II, PP:         mb = e;
            C1, C2, ICMD, CL1, CL2, CL3: mb = 18'sd16384;      // i_lim 2^14
            default:        mb = s_rd;                         // h
        endcase
    end
    wire signed [35:0]  prod   = ma * mb;
    wire signed [W-1:0] prod_w = {{(W-36){prod[35]}}, prod};

    // the shift amount of each operation (constants when FIXED)
    wire [5:0]  us  = FIXED != 0 ? U_SHIFT : u_shift;
    wire [24:0] pf  = FIXED != 0 ? POLY_F : poly_f;
    wire [4:0]  af  = FIXED != 0 ? ARX_F : arx_f;
    wire [4:0]  kpf = FIXED != 0 ? KP_F : kp_f;
    wire [4:0]  kif = FIXED != 0 ? KI_F : ki_f;
    wire [4:0]  kdf = FIXED != 0 ? KD_F : kd_f;
    function signed [6:0] hs;             // 16 + f_{j+1} - f_j
        input [4:0] fj1, fj;
        hs = 7'sd16 + $signed({2'b0, fj1}) - $signed({2'b0, fj});
    endfunction
    reg  signed [6:0]  sh;
    reg  signed [W-1:0] xs;
    always @* begin
        xs = prod_w;
        sh = 7'sd0;
        case (pc)
            U:     sh = $signed({1'b0, us});
            H3:    sh = hs(pf[24:20], pf[19:15]);
            H2:    sh = hs(pf[19:15], pf[14:10]);
            H1:    sh = hs(pf[14:10], pf[9:5]);
            H0:    sh = hs(pf[9:5], pf[4:0]);
            TS:    sh = $signed({2'b0, pf[4:0]}) - 7'sd12;
            ARXO:  begin xs = acc; sh = $signed({2'b0, af}); end
            DLO:   sh = 7'sd16;
            DR:    begin xs = acc; sh = 7'sd1; end
            DKD:   sh = $signed({2'b0, kdf}) - 7'sd16;
            II:    sh = $signed({2'b0, kif}) - 7'sd16;
            PP:    sh = $signed({2'b0, kpf}) - 7'sd16;
            IS, UD: xs = acc;
            ICMD:  begin xs = (above | below) ? prod_w : acc; sh = 7'sd14; end
            default: ;
        endcase
    end
    wire signed [W-1:0] rs;
    wire                half = pc != DLO;               // DLO: floor(L / 2^16)
    wire                negb = pc != DR || !lo_nz;
    fx_rshr #(.W(W), .SW(7), .LEFT(FIXED == 0 ? 1 : 0)) u_rshr (.x(xs), .s(sh), .half(half), .negb(negb), .y(rs));

    // ADD +- R
    reg  signed [W-1:0] add;
    reg                 sub, cin, r_on;
    always @* begin
        add  = {W{1'b0}};
        sub  = 1'b0;
        cin  = 1'b0;
        r_on = 1'b1;
        case (pc)
            U:              begin sub = xneg; cin = xneg; end               // |R|
            H3, H2, H1, H0: add = {{(W-18){cq[17]}}, cq};
            TS:             begin sub = poly_odd & xneg; cin = poly_odd & xneg; end
            OB:             if (k != 2'd0) add = acc;
            OA:             begin add = acc; sub = 1'b1; cin = 1'b1; end
            DHI:            add = acc;
            DKD:            begin add = acc; sub = 1'b1; cin = 1'b1; end
            IS, UD:         add = {{(W-32){p_rd[31]}}, p_rd};
            PP:             add = acc;
            C1:             begin add = acc; sub = 1'b1; end                 // acc - p - 1 >= 0: acc > p
            C2:             begin add = acc; sub = 1'b1; cin = 1'b1; end     // acc - p < 0: acc < p
            CL1:            begin add = {{(W-32){p_rd[31]}}, p_rd}; sub = 1'b1; end
            CL2:            begin add = {{(W-32){p_rd[31]}}, p_rd}; sub = 1'b1; cin = 1'b1; end
            CL3:            begin if (!(above | below)) add = {{(W-32){p_rd[31]}}, p_rd}; r_on = above | below; end
            default: ;
        endcase
    end
    wire signed [W-1:0] r_op = r_on ? (sub ? ~rs : rs) : {W{1'b0}};
    wire signed [W-1:0] y    = add + r_op + {{(W-1){1'b0}}, cin};

    // saturations: s18 (h, T^), s18 symmetric for the negated T_s, s32 (PID states)
    wire signed [17:0] y18;
    wire signed [31:0] y32;
    fx_sat #(.IW(W), .OW(18)) u_sat18 (.x(y), .y(y18));
    fx_sat #(.IW(W), .OW(32)) u_sat32 (.x(y), .y(y32));
    wire signed [17:0] ts_v = (sub && y18 == -18'sd131072) ? -18'sd131071 : y18;
    wire        u_big = |y[W-1:17] | (y[16] & |y[15:0]);        // y > 65536 (y >= 0 here)

    // the PID error and measurement difference, beside ARXO (T^ = y18)
    wire signed [17:0] e_v, dy_v;
    fx_sat #(.IW(19), .OW(18)) u_sat_e (.x({r[17], r} - {y18[17], y18}), .y(e_v));
    fx_sat #(.IW(19), .OW(18)) u_sat_dy (.x({y18[17], y18} - {t_hat[17], t_hat}), .y(dy_v));
    wire        take = above ? e[17] : (below ? (!e[17] && e != 18'sd0) : 1'b1);

    // writes of the distributed RAMs
    always @* begin
        s_we = 1'b0;
        s_wa = 4'd12;
        p_ra = 2'd0;
        case (pc)
            LDH, H3, H2, H1, H0: s_we = 1'b1;
            TS:   begin s_we = 1'b1; s_wa = {1'b0, pu - 3'd1}; end
            ARXO: begin s_we = arx_na != 3'd0; s_wa = {2'b10, py - 2'd1}; end
            UD, DLO, DHI: p_ra = 2'd2;
            CL1, CL2, CL3: p_ra = {1'b0, tk};
            default: ;
        endcase
    end
    always @(posedge clk) begin
        if (s_we) smem[s_wa] <= pc == TS ? ts_v : y18;
    end

    assign busy = pc != IDLE;

    always @(posedge clk) begin
        pc   <= pc_n;
        k    <= k_n;
        done <= 1'b0;
        if (rst || init) begin
            pu      <= 3'd0;
            py      <= 2'd0;
            nu      <= 3'd0;
            ny      <= 3'd0;
            started <= 1'b0;
            integ   <= 32'sd0;
            integ_n <= 32'sd0;
            d       <= 32'sd0;
            if (rst) begin
                t_s   <= 18'sd0;
                t_hat <= 18'sd0;
                i_cmd <= 18'sd0;
            end
        end else begin
            case (pc)
                IDLE: if (start) begin
                    xs18 <= x[17:0];
                    xneg <= x < 0;
                    r    <= r_sat;
                end
                U:    u <= u_big ? 17'd65536 : y[16:0];
                DLO:  begin acc <= y; lo_nz <= |prod[15:0]; end
                OB, OA, DHI, DR, UD, PP: acc <= y;
                II: acc <= {{(W-32){y32[31]}}, y32};
                IS: begin acc <= {{(W-32){y32[31]}}, y32}; integ_n <= y32; end
                TS: begin
                    t_s <= ts_v;
                    pu  <= pu - 3'd1;
                    if (nu != 3'd6) nu <= nu + 3'd1;
                end
                ARXO: begin
                    t_hat   <= y18;
                    e       <= e_v;
                    dy      <= started ? dy_v : 18'sd0;
                    started <= 1'b1;
                    if (arx_na != 3'd0) begin
                        py <= py - 2'd1;
                        if (ny != 3'd4) ny <= ny + 3'd1;
                    end
                end
                DKD:  d <= y32;
                C1, CL1: above <= !y[W-1];
                C2, CL2: below <= y[W-1];
                ICMD: begin i_cmd <= y[17:0]; tk <= take; end
                CL3: begin
                    integ <= y32;
                    done  <= 1'b1;
                end
                default: ;
            endcase
        end
    end

    wire unused = &{1'b0, arx_nb[2], wdata[31:18], x[32:18], poly_f, u_shift, arx_f, kp_f, ki_f, kd_f};
endmodule

`default_nettype wire
