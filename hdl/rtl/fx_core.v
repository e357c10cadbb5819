// Paper A's torque controller core, docs/fixed-point.md section 2, on ONE shared datapath:
// a microprogram of operations drives a single 18 x 18 multiplier, one rounding shifter
// (fx_rshr), one adder and one saturation unit (fx_sat); each operation runs in phases of one clk
// with a register after each (FETCH, MUL, SHIFT, EXEC, WRITE; see `ph`), so that every path is
// single-cycle at the board's 50 MHz:
//
//   p = A B                        A: coefficient (parameter RAM), u, or 1
//   X = p | acc                    R = rshr(X, s_op)  (or floor, or without the borrow)
//   Y = ADD + R | ADD - R | ADD + ~R   ADD: 0, coefficient, acc, a PID state
//   result = sat_op(Y)  -> acc, a signal slot, a PID state, an output
//
// The rounding's last increment is folded into the adder: ADD + R = floor((2 ADD + t + c) / 2)
// with fx_rshr's t and c, ADD - R = floor((2 ADD + 1 + ~t + ~c) / 2), ADD + ~R (only at
// s = 0, c = 0) = floor((2 ADD + ~t) / 2).
//
// Program (n_b = arx_nb, n_a = arx_na):
//   U      u   = min(|rshr(x u_gain, u_shift)|, 65536)   (rshr is odd: = rshr(|x| u_gain, .))
//   LDH    h   = c4
//   H3..H0 h   = sat18(c_j + rshr(h u, 16 + f_{j+1} - f_j))
//   TS     T_s = sat18(rshr(h, f0 - 12)), or sat18(-sat18(.)) for an odd polynomial at x < 0;
//              pushed into the input history
//   B x n_b, A x n_a   acc = sum b_j u_h[nk + j] - sum a_j y_h[j]   (exact)
//   ARXO   T^  = sat18(rshr(acc, arx_f)); pushed into the output history if na > 0;
//              dy = sat18(T^ - y_prev) beside it, e = sat18(T_ref - T^) beside DLO
//   DLO, DHI, DR   rshr(ad D, 17) from L = ad D_lo and Z = ad D_hi + floor(L / 2^16)
//                  (D = D_hi 2^16 + D_lo, so ad D = Z 2^16 + L mod 2^16): it is
//                  floor((Z + 1 - [Z < 0] [L mod 2^16 = 0]) / 2), the bits of L below 2^16 only
//                  matter through the borrow of a negative tie (tested on every vector)
//   DKD    D   = sat32(acc - rshr(kd dy, kd_f - 16))
//   II, IS I'  = sat32(I + sat32(rshr(ki e, ki_f - 16)))   (the inner sat32 only where it can act)
//   PP, UD u   = I' + rshr(kp e, kp_f - 16) + D
//   C1, C2 above = u > i_max 2^14, below = u < i_min 2^14
//   ICMD   i_cmd = rshr(clamped u, 14)
//   CL1, CL2, CL3   I = clamp(above ? (e < 0 ? I' : I) : below ? (e > 0 ? I' : I) : I', lo, hi)
//
// P enters u without its sat40 (spec step 15): u only feeds the clamp, and whenever sat40 would
// act |u| > 2^38 exceeds both limits on the same side either way, so every output is the same.
// Latency: 67 + 3 (nb + na) clks from the edge that samples `start` to the one that raises
// `done` (79 for dasa-hall's na = nb = 2, 91 at na = nb = 4: 1.82 us at 50 MHz): the sum of the
// operations' phases (5 for U, H3..H0, TS, DKD; 4 for DLO, II, PP; 3 for the ARX products, DHI
// and ARXO; 2 for DR, IS, ICMD and CL3; 1 for LDH, UD and the other limit compares).
//
// Control: each operation's control word sits in a block ROM (`ucode`) read at the next
// operation's address, so the datapath's selects and load enables come straight from the ROM's
// output register; only the loops (IDLE, FILL, B, A) decide their successor in logic.
//
// Storage: the coefficients (u_gain, poly_c, arx_a, arx_b, y_init, u_init, kp, ki, kd, ad, i_min,
// i_max), written by their PARAM index through we/addr/wdata, sit in a block RAM read one clk
// ahead of their operation; the histories in a 16 x 18 single-port distributed RAM (rings: a push
// moves a pointer), h in the input ring's spare slot (the one T_s is pushed into); I, I' and D in
// registers. `init` clears the PID states and fills the histories with u_init / y_init (FILL,
// 12 clks, `busy` meanwhile; a `start` with init or during the fill samples its inputs then and
// runs at the fill's end).
//
// FIXED = 1: the fraction counts are constants (the ports are ignored), every shift amount is a
// constant of its operation, all of them >= 0 (no left shifter), and the datapath narrows to
// W = 38 bits (the ARX sum: 8 products < 2^34 each), the shifter to 36 (`ovf` below). Where every
// amount is a or BIG + a (0 <= a <= 7, as on dasa-hall: BIG = 10), the shifter has four stages.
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
    input  wire [15:0]        code_top,   // the ADC's largest code 2^adc_bits - 1 (fx_regs)
    input  wire [15:0]        code0,
    input  wire [5:0]         u_shift,
    input  wire               poly_odd,
    input  wire [24:0]        poly_f,
    input  wire [2:0]         arx_na,
    input  wire [2:0]         arx_nb,
    input  wire [1:0]         arx_nk,
    input  wire [4:0]         arx_f,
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
    localparam integer W = FIXED != 0 ? 38 : 56;
    // the shifter's width: on the fixed build every value it shifts fits 36 bits (products and u
    // < 2^35) but the ARX sum at ARXO, which past 36 bits only means that T^ saturates (`ovf`)
    localparam integer WS = FIXED != 0 ? 36 : W;

    // ---- shift amounts, by id (the ROM holds the id; FIXED: also the stages of its constant)
    localparam [3:0] S0 = 4'd0, SU = 4'd1, SH3 = 4'd2, SH2 = 4'd3, SH1 = 4'd4, SH0 = 4'd5, STS = 4'd6,
                     SAF = 4'd7, S16 = 4'd8, S1 = 4'd9, SKD = 4'd10, SKI = 4'd11, SKP = 4'd12, S14 = 4'd13;
    function signed [6:0] amount;
        input [3:0] id;
        input [5:0] us;
        input [24:0] pf;
        input [4:0] af, kpf, kif, kdf;
        case (id)
            SU:      amount = $signed({1'b0, us});
            SH3:     amount = 7'sd16 + $signed({2'b0, pf[24:20]}) - $signed({2'b0, pf[19:15]});
            SH2:     amount = 7'sd16 + $signed({2'b0, pf[19:15]}) - $signed({2'b0, pf[14:10]});
            SH1:     amount = 7'sd16 + $signed({2'b0, pf[14:10]}) - $signed({2'b0, pf[9:5]});
            SH0:     amount = 7'sd16 + $signed({2'b0, pf[9:5]}) - $signed({2'b0, pf[4:0]});
            STS:     amount = $signed({2'b0, pf[4:0]}) - 7'sd12;
            SAF:     amount = $signed({2'b0, af});
            S16:     amount = 7'sd16;
            S1:      amount = 7'sd1;
            SKD:     amount = $signed({2'b0, kdf}) - 7'sd16;
            SKI:     amount = $signed({2'b0, kif}) - 7'sd16;
            SKP:     amount = $signed({2'b0, kpf}) - 7'sd16;
            S14:     amount = 7'sd14;
            default: amount = 7'sd0;
        endcase
    endfunction
    function signed [6:0] fixed_amount;
        input [3:0] id;
        fixed_amount = amount(id, U_SHIFT, POLY_F, ARX_F, KP_F, KI_F, KD_F);
    endfunction
    // the fixed formats must give right shifts only (the conversion's formats on dasa-hall do)
    function left_needed;
        input integer n;                  // ids 0 .. n-1
        integer i;
        begin
            left_needed = 1'b0;
            for (i = 0; i < n; i = i + 1) if (fixed_amount(i[3:0]) < 7'sd0) left_needed = 1'b1;
        end
    endfunction
    // the BIG stage (8 .. 31) of a four-stage shifter that makes every fixed amount, 0 if none does
    function [6:0] big_stage;
        input integer n;                  // ids 0 .. n-1
        integer v, i;
        reg signed [6:0] a;
        reg ok;
        begin
            big_stage = 7'd0;
            for (v = 31; v >= 8; v = v - 1) begin
                ok = 1'b1;
                for (i = 0; i < n; i = i + 1) begin
                    a = fixed_amount(i[3:0]);
                    if (a > 7'sd7 && (a < $signed(v[6:0]) || a > $signed(v[6:0]) + 7'sd7)) ok = 1'b0;
                end
                if (ok) big_stage = v[6:0];
            end
        end
    endfunction
    localparam [6:0] BIG = FIXED != 0 ? big_stage(14) : 7'd0;
    // sat32(rshr(ki e, s)) can act only for s < 3 (|ki e| < 2^34 - 2^17)
    localparam       SAT_II = FIXED == 0 || fixed_amount(SKI) < 7'sd3;
    function [3:0] stages;                // fixed amount of id as {BIG, 4, 2, 1} enables
        input [3:0] id;
        reg [6:0] a;
        reg [2:0] b;
        begin
            a = fixed_amount(id);
            b = a[2:0] - BIG[2:0];        // a - BIG, which is 0 .. 7
            stages = $signed(a) > 7'sd7 ? {1'b1, b} : a[3:0];
        end
    endfunction
    generate
        if (FIXED != 0 && left_needed(14)) begin : bad_formats
            fixed_formats_need_left_shifts_build_with_FIXED_0 u_stop ();
        end
    endgenerate

    // ---- the program
    localparam [4:0] IDLE = 5'd0, FILL = 5'd1, U = 5'd2, LDH = 5'd3, H3 = 5'd4, H2 = 5'd5, H1 = 5'd6,
                     H0 = 5'd7, TS = 5'd8, OB = 5'd9, OA = 5'd10, ARXO = 5'd11, DLO = 5'd12, DHI = 5'd13,
                     DR = 5'd14, DKD = 5'd15, II = 5'd16, IS = 5'd17, PP = 5'd18, UD = 5'd19, C1 = 5'd20,
                     C2 = 5'd21, ICMD = 5'd22, CL1 = 5'd23, CL2 = 5'd24, CL3 = 5'd25;
    // control word fields
    localparam [2:0] BR_IDLE = 3'd0, BR_NEXT = 3'd1, BR_FILL = 3'd2, BR_B = 3'd3, BR_A = 3'd4;
    localparam [1:0] MA_CQ = 2'd0, MA_U = 2'd1, MA_ONE = 2'd2;
    localparam [2:0] MB_S = 3'd0, MB_X = 3'd1, MB_DLO = 3'd2, MB_DHI = 3'd3, MB_DY = 3'd4, MB_E = 3'd5,
                     MB_LIM = 3'd6;
    localparam [1:0] AD_0 = 2'd0, AD_CQ = 2'd1, AD_ACC = 2'd2, AD_P = 2'd3;
    localparam [1:0] SB_NO = 2'd0, SB_YES = 2'd1, SB_XNEG = 2'd2, SB_ODD = 2'd3;
    // the signal RAM's slot: h (the input ring's spare slot pu - 1, where T_s goes), u_h[nk + k],
    // y_h[k], the output ring's next slot, a FILL slot
    localparam [2:0] SL_H = 3'd0, SL_U = 3'd1, SL_Y = 3'd2, SL_YW = 3'd3, SL_FILL = 3'd4;
    localparam [1:0] PR_I = 2'd0, PR_D = 2'd1, PR_TK = 2'd2, PR_IN = 2'd3;     // PID state read
    // the word holds the B operand and the addend as one-hot selects (an AND-OR per bit)
    localparam integer CW = 72;
    localparam integer F_NX = 0, F_BR = 5, F_CN = 8, F_MA = 14, F_MBH = 16, F_XACC = 23, F_XICM = 24,
                       F_SHID = 25, F_STG = 29, F_HALF = 33, F_DR = 34, F_ADH = 35, F_ATK = 40,
                       F_ADDK = 41, F_ADDC = 42, F_SUB = 43, F_CIN0 = 45, F_ROFF = 46, F_SWE = 47,
                       F_SL = 48, F_CAB = 52, F_LU = 53, F_LACC = 54, F_LACCS = 55,
                       F_LIN = 56, F_LTS = 57, F_LARX = 58, F_LD = 59, F_LAB = 60, F_LBL = 61,
                       F_LICM = 62, F_LEND = 63, F_LDLO = 64, F_LE = 65,
                       F_PM = 66, F_PS = 67, F_PW = 68;

    function [CW-1:0] ucode;              // the control word of operation `op`
        input [4:0] op;
        reg [4:0] nx;
        reg [2:0] br, mb;
        reg [5:0] cn;
        reg [1:0] ma, add, sub, pra;
        reg [2:0] sl;
        reg [6:0] mbh;
        reg [4:0] adh;
        reg       atk;
        reg [3:0] shid;
        reg xacc, xicm, half, dr, addk, addc, cin0, roff, swe, cab;
        reg lu, lacc, laccs, lin, lts, larx, ld, lab, lbl, licm, lend, ldlo, le, pm, ps, pw;
        begin
            nx = op + 5'd1; br = BR_NEXT; cn = 6'd0; ma = MA_CQ; mb = MB_S; xacc = 1'b0; xicm = 1'b0;
            shid = S0; half = 1'b1; dr = 1'b0; add = AD_0; addk = 1'b0; addc = 1'b0; sub = SB_NO;
            cin0 = 1'b0; roff = 1'b0; swe = 1'b0; sl = SL_H; pra = PR_I; cab = 1'b0;
            lu = 1'b0; lacc = 1'b0; laccs = 1'b0; lin = 1'b0; lts = 1'b0; larx = 1'b0; ld = 1'b0;
            lab = 1'b0; lbl = 1'b0; licm = 1'b0; lend = 1'b0; ldlo = 1'b0; le = 1'b0;
            case (op)
                IDLE: begin br = BR_IDLE; cn = 6'd2; end                          // next: U (u_gain)
                FILL: begin br = BR_FILL; add = AD_CQ; roff = 1'b1; swe = 1'b1; sl = SL_FILL; end
                U:    begin cn = 6'd9; mb = MB_X; shid = SU; sub = SB_XNEG; lu = 1'b1; end
                LDH:  begin cn = 6'd8; add = AD_CQ; roff = 1'b1; swe = 1'b1; end
                H3:   begin cn = 6'd7; ma = MA_U; shid = SH3; add = AD_CQ; swe = 1'b1; end
                H2:   begin cn = 6'd6; ma = MA_U; shid = SH2; add = AD_CQ; swe = 1'b1; end
                H1:   begin cn = 6'd5; ma = MA_U; shid = SH1; add = AD_CQ; swe = 1'b1; end
                H0:   begin ma = MA_U; shid = SH0; add = AD_CQ; swe = 1'b1; end
                TS:   begin cn = 6'd22; ma = MA_ONE; shid = STS; sub = SB_ODD; swe = 1'b1;
                            lts = 1'b1; end
                OB:   begin br = BR_B; sl = SL_U; add = AD_ACC; addk = 1'b1; lacc = 1'b1; end
                OA:   begin br = BR_A; sl = SL_Y; add = AD_ACC; sub = SB_YES; lacc = 1'b1; end
                ARXO: begin cn = 6'd35; xacc = 1'b1; shid = SAF; swe = 1'b1; sl = SL_YW; larx = 1'b1; end
                DLO:  begin cn = 6'd35; mb = MB_DLO; pra = PR_D; shid = S16; half = 1'b0; lacc = 1'b1;
                            ldlo = 1'b1; end
                DHI:  begin mb = MB_DHI; pra = PR_D; add = AD_ACC; lacc = 1'b1; le = 1'b1; end
                DR:   begin cn = 6'd33; xacc = 1'b1; shid = S1; dr = 1'b1; lacc = 1'b1; end
                DKD:  begin cn = 6'd31; mb = MB_DY; shid = SKD; add = AD_ACC; sub = SB_YES; ld = 1'b1; end
                II:   begin mb = MB_E; shid = SKI; lacc = 1'b1; laccs = SAT_II; end
                IS:   begin cn = 6'd29; xacc = 1'b1; add = AD_P; lin = 1'b1; end
                PP:   begin mb = MB_E; shid = SKP; add = AD_P; pra = PR_IN; lacc = 1'b1; end
                UD:   begin cn = 6'd37; xacc = 1'b1; add = AD_P; pra = PR_D; lacc = 1'b1; end
                C1:   begin cn = 6'd36; mb = MB_LIM; add = AD_ACC; sub = SB_YES; cin0 = 1'b1; lab = 1'b1; end
                C2:   begin cab = 1'b1; mb = MB_LIM; add = AD_ACC; sub = SB_YES; lbl = 1'b1; end
                ICMD: begin cn = 6'd37; mb = MB_LIM; xicm = 1'b1; shid = S14; licm = 1'b1; end
                CL1:  begin cn = 6'd36; mb = MB_LIM; add = AD_P; pra = PR_TK; sub = SB_YES; cin0 = 1'b1;
                            lab = 1'b1; end
                CL2:  begin cab = 1'b1; mb = MB_LIM; add = AD_P; pra = PR_TK; sub = SB_YES; lbl = 1'b1; end
                CL3:  begin nx = IDLE; cn = 6'd2; mb = MB_LIM; add = AD_P; addc = 1'b1; pra = PR_TK;
                            lend = 1'b1; end
                default: begin nx = IDLE; br = BR_IDLE; end
            endcase
            mbh = 7'd1 << mb;
            // its phases: FETCH and MUL where it multiplies (not on acc, not the limit's constant
            // product, not a bare coefficient), SHIFT where its amount is not 0, EXEC always
            pm = !(xacc || roff || mb == MB_LIM || br == BR_IDLE);
            ps = shid != S0;
            // WRITE: the saturations (18, 32 bits, u's clamp) on the registered sum
            pw = (swe && !roff) || lin || ld || lend || lu || (lacc && laccs);
            adh = {add == AD_P && pra == PR_D, add == AD_P && pra == PR_IN, add == AD_P && pra == PR_I,
                   add == AD_ACC, add == AD_CQ};
            atk = add == AD_P && pra == PR_TK;
            ucode = {3'd0, pw, ps, pm, le, ldlo, lend, licm, lbl, lab, ld, larx, lts, lin, laccs, lacc, lu, cab, 1'b0, sl,
                     swe, roff, cin0, sub, addc, addk, atk, adh, dr, half, FIXED != 0 ? stages(shid) : 4'd0,
                     shid, xicm, xacc, mbh, ma, cn, br, nx};
        end
    endfunction

    function [32*CW-1:0] microprogram;    // every control word, evaluated at elaboration
        input integer n;                  // operations 0 .. n-1
        integer i;
        begin
            microprogram = {(32*CW){1'b0}};
            for (i = 0; i < n; i = i + 1) microprogram[i*CW +: CW] = ucode(i[4:0]);
        end
    endfunction
    localparam [32*CW-1:0] PROGRAM = microprogram(32);
    (* rom_style = "block" *) reg [CW-1:0] rom [0:31];
    integer ri;
    initial for (ri = 0; ri < 32; ri = ri + 1) rom[ri] = PROGRAM[ri*CW +: CW];

    reg  [CW-1:0] ctl;                    // the control word of the operation in progress
    wire [2:0]  br   = ctl[F_BR +: 3];
    localparam integer F_LIM = F_MBH + 6;                 // mbh[MB_LIM]
    wire [CW-1:0] ctl_x = ctl;
    wire [1:0]  sel_ma = ctl[F_MA +: 2], sel_sub = ctl_x[F_SUB +: 2];
    wire [6:0]  mbh  = ctl[F_MBH +: 7];
    wire [4:0]  adh  = ctl_x[F_ADH +: 5];
    wire [2:0]  sl   = ctl[F_SL +: 3];
    wire [3:0]  shid = ctl[F_SHID +: 4];

    reg  [1:0] k;                         // B / A term index
    reg  [3:0] fc;                        // FILL slot
    reg        above, below;              // flags of the last two compares
    reg        tk;                        // I' is taken (conditional integration)
    reg        pend;                      // a start with init or during FILL, run after it
    reg        ipend;                     // an init during an update, run at its end
    // init acts only outside an update: one that comes during an update waits for its `done`
    // (the update finishes on the old state, then FILL), so no update is ever cut short
    wire       in_upd = br != BR_IDLE && br != BR_FILL;
`ifdef MRACT_MUTANT_INIT_ABORTS
    wire       ini = init;                // mutant: init cuts an update short (its done is lost)
`else
    wire       ini = (init || ipend) && !in_upd;
`endif
    // the phases of an operation, one clk each, with a register after each: FETCH (the operands
    // into ma_q / mb_q) and MUL (the product into p_q) where it multiplies, SHIFT (the rounding
    // shifter's t and c into t_q / c_q) where its amount is not 0, EXEC (the add: the sum into
    // y_q, the result into its register) always, WRITE (sat18 of y_q into the signal RAM, T_s,
    // T^) where it writes an 18-bit signal; IDLE, FILL, LDH, IS, UD and the limit compares are EXEC
    // only. `ex`: the last phase, which loads the results and moves the program on.
    localparam [2:0] PH_F = 3'd0, PH_M = 3'd1, PH_S = 3'd2, PH_E = 3'd3, PH_W = 3'd4;
    function [95:0] first_phases;         // the first phase of each operation, 3 bits per op
        input integer n;
        integer i;
        reg [CW-1:0] w;
        begin
            first_phases = 96'd0;
            for (i = 0; i < n; i = i + 1) begin
                w = ucode(i[4:0]);
                first_phases[3*i +: 3] = w[F_PM] ? PH_F : (w[F_PS] ? PH_S : PH_E);
            end
        end
    endfunction
    localparam [95:0] FIRST_PH = first_phases(32);
    reg  [2:0] ph;
    wire       ex  = ctl[F_PW] ? ph == PH_W : ph == PH_E;
    wire       adv = ex || rst || ini;
    always @(posedge clk) begin
        if (adv)                           ph <= FIRST_PH[3*pc_n +: 3];
        else if (ph == PH_M && !ctl[F_PS]) ph <= PH_E;
        else                               ph <= ph + 3'd1;
    end

    wire [1:0] nb1 = arx_nb[1:0] - 2'd1;  // nb - 1 (nb 1..4)
    wire [1:0] na1 = arx_na[1:0] - 2'd1;
    reg  [4:0] pc_n;
    reg  [1:0] k_n;
    always @* begin
        pc_n = ctl[F_NX +: 5];
        k_n  = 2'd0;
        case (br)
            BR_IDLE: if (start | pend) pc_n = U; else pc_n = IDLE;
            BR_FILL: if (fc == 4'd11) pc_n = IDLE; else pc_n = FILL;
            BR_B:    if (k != nb1) begin pc_n = OB; k_n = k + 2'd1; end
                     else if (arx_na == 3'd0) pc_n = ARXO;
                     else pc_n = OA;
            BR_A:    if (k != na1) begin pc_n = OA; k_n = k + 2'd1; end
                     else pc_n = ARXO;
            default: ;
        endcase
        if (ini) pc_n = FILL;
        if (rst) pc_n = IDLE;
    end
    always @(posedge clk) if (adv) ctl <= rom[pc_n];

    // ---- coefficient RAM (block RAM), read one clk ahead: cq is the word of the next operation
    reg  [17:0] cmem [0:63];
    reg  [17:0] cq;
    reg  [5:0]  caddr;
    wire [3:0]  fc_n = ini ? 4'd0 : fc + 4'd1;
    always @* begin
        caddr = ctl[F_CN +: 6];
        if (ini || br == BR_FILL) caddr = fc_n[3] ? 6'd27 : 6'd28;     // y_init, u_init
        else if (br == BR_B)       caddr = k != nb1 ? 6'd22 + {4'd0, k_n} : 6'd18;   // b_k+1, a_0
        else if (br == BR_A)       caddr = 6'd18 + {4'd0, k_n};
        else if (ctl[F_CAB])       caddr = {5'b10010, above};           // the bound of ICMD / CL3
    end
    always @(posedge clk) begin
        if (we) cmem[addr] <= wdata[17:0];
        if (adv) cq <= cmem[caddr];
    end

    // ---- signals: input history ring (slots 0-7), output history ring (8-11), one address for
    // reads and writes (no operation writes one slot and reads another: a single-port RAM)
    reg  signed [17:0] smem [0:15];
    reg  [2:0]  pu;                       // slot of u_h[0]
    reg  [1:0]  py;                       // y_h[0] is slot 8 + py
    wire [2:0]  ku   = {1'b0, arx_nk} + {1'b0, k};
    reg  [3:0]  s_a;
    always @* begin
        case (sl)
            SL_U:    s_a = {1'b0, pu + ku};
            SL_Y:    s_a = {2'b10, py + k};
            SL_YW:   s_a = {2'b10, py - 2'd1};
            SL_FILL: s_a = fc;
            default: s_a = {1'b0, pu - 3'd1};
        endcase
    end
    wire signed [17:0] s_rd = smem[s_a];

    // ---- PID states: I (the `integ` output), I', D (the `d` output); init clears them
    reg  signed [31:0] integ_n;           // I'

    // ---- registers of the update
    reg  [16:0]        u;
    reg  signed [17:0] xs18;              // x = code - code0, |x| < 2^16
    reg                xneg, started, lo_nz;
    reg  signed [17:0] r, e, dy, t_prev;
    reg  signed [W-1:0] acc;

    // step 1-2 at start: clamp the code to 0 .. 2^adc_bits - 1, x = code - code0; the reference to s18
    wire        over = |hall_code[30:16] | |(hall_code[15:0] & ~code_top);
    wire [15:0] code = hall_code[31] ? 16'd0 : (over ? code_top : hall_code[15:0]);
    wire signed [17:0] x = $signed({2'b0, code}) - $signed({2'b0, code0});
    wire signed [17:0] r_sat;
    fx_sat #(.IW(32), .OW(18)) u_sat_ref (.x(t_ref), .y(r_sat));

    // ---- the datapath
    reg  signed [17:0] ma, mb, ma_q, mb_q;
    reg  signed [35:0] p_q;
    always @* begin
        case (sel_ma)
            MA_U:    ma = $signed({1'b0, u});
            MA_ONE:  ma = 18'sd1;
            default: ma = $signed(cq);
        endcase
        mb = ({18{mbh[MB_S]}} & s_rd) | ({18{mbh[MB_X]}} & xs18) | ({18{mbh[MB_DLO]}} & {2'b0, d[15:0]})
             | ({18{mbh[MB_DHI]}} & {{2{d[31]}}, d[31:16]}) | ({18{mbh[MB_DY]}} & dy) | ({18{mbh[MB_E]}} & e)
             | {3'd0, mbh[MB_LIM], 14'd0};               // i_lim 2^14
    end
`ifdef FORMAL_WIDTHS
    // the widths check abstracts the multiplier (the solver would otherwise bit-blast it in
    // every clk): any product with |p| <= |A| 2^17, which every real one meets (|B| <= 2^17);
    // exact for the limits' constant B = 2^14
    (* anyseq *) wire signed [35:0] f_prod;
    wire        [17:0] f_ma = ma_q[17] ? -ma_q : ma_q;
    wire        [35:0] f_pm = f_prod[35] ? -f_prod : f_prod;
    wire        [17:0] f_maq = f_ma;
    wire        [35:0] f_qm = p_q[35] ? -p_q : p_q;
    always @* assume(f_pm <= {f_ma, 17'd0} && !(f_prod[35] && f_prod[34:0] == 35'd0));
    wire signed [35:0]  prod   = mbh[MB_LIM] ? {{4{ma_q[17]}}, ma_q, 14'd0} : f_prod;
`else
    wire signed [35:0]  prod   = ma_q * mb_q;
`endif
    // FETCH -> MUL -> SHIFT / EXEC: the operands and the product in registers (the sources of ma /
    // mb hold still through an operation, so they load every clk; the product in MUL)
    always @(posedge clk) begin
        ma_q <= ma;
        mb_q <= mb;
        if (ph == PH_M) p_q <= prod;
    end
    // the limit's product i_lim 2^14 needs no multiplier
    wire signed [35:0]  p_op   = ctl_x[F_LIM] ? {{4{cq[17]}}, cq, 14'd0} : p_q;
    wire signed [WS-1:0] prod_s = {{(WS-35){p_op[35]}}, p_op[34:0]};
    wire                clamped = above | below;
    wire                xacc = ctl[F_XACC] || (ctl[F_XICM] && !clamped);
    wire signed [WS-1:0] xs = xacc ? acc[WS-1:0] : prod_s;
    wire                xs_sign = xacc ? acc[W-1] : p_op[35];
    wire [W-WS:0]       acc_top = acc[W-1:WS-1];
    wire                ovf = xacc && !(&acc_top || !(|acc_top));

    // the shift amount of the operation (FIXED: its stages come from the ROM)
    wire signed [6:0] sh = FIXED != 0 ? fixed_amount(shid)
                                      : amount(shid, u_shift, poly_f, arx_f, kp_f, ki_f, kd_f);
    wire signed [WS:0] t;
    wire              c;
    wire signed [WS-1:0] y_rshr;           // the rounded shift alone (its increment is folded below)
    wire              negb = !(ctl[F_DR] && lo_nz);
    fx_rshr #(.W(WS), .SW(7), .LEFT(FIXED == 0 ? 1 : 0), .BIG({25'd0, BIG})) u_rshr (
        .x(xs), .s(sh), .stg(ctl[F_STG +: 4]), .half(ctl[F_HALF]), .negb(negb), .y(y_rshr), .t(t), .c(c));

    // SHIFT -> EXEC: t and c in registers; an operation without SHIFT (amount 0) has t = 2 x, c = 0
    reg  signed [WS:0] t_q;
    reg                c_q, sign_q;
    always @(posedge clk) begin
        t_q    <= t;
        c_q    <= c;
        sign_q <= xs_sign;
    end
    // (the source by the operation alone: acc for IS / UD, the limit's product, else p_q)
    wire signed [WS-1:0] xs_e = ctl_x[F_XACC] ? acc[WS-1:0] : prod_s;
    wire signed [WS:0] t_e = ctl_x[F_PS] ? t_q : {xs_e, 1'b0};
    wire               c_e = ctl_x[F_PS] && c_q;

    // Y = ADD +- R, on 2 ADD + t + c (see the header)
    wire        xneg_sub = sel_sub == SB_XNEG ? xneg : (sel_sub == SB_ODD ? poly_odd & xneg : 1'b1);
    wire        sub   = sel_sub != SB_NO && xneg_sub;
    wire        r_on  = !ctl_x[F_ROFF] && !(ctl_x[F_ADDC] && !clamped);
    wire        negc  = sub && !ctl_x[F_CIN0];  // ADD - R (else ADD + ~R)
    // the addend: coefficient, acc (not for the first B term), or a PID state (I or I' by tk at
    // CL1-CL3; none at CL3 when the command was clamped)
    wire        p_on  = !(ctl_x[F_ADDC] && clamped);
    wire        a_acc = adh[1] && !(ctl_x[F_ADDK] && k == 2'd0);
    wire        a_i   = p_on && (adh[2] || (ctl_x[F_ATK] && !tk));
    wire        a_in  = p_on && (adh[3] || (ctl_x[F_ATK] && tk));
    wire        a_d   = p_on && adh[4];
    wire signed [W-1:0] add = ({W{adh[0]}} & {{(W-18){cq[17]}}, cq}) | ({W{a_acc}} & acc)
                            | ({W{a_i}} & {{(W-32){integ[31]}}, integ}) | ({W{a_in}} & {{(W-32){integ_n[31]}}, integ_n})
                            | ({W{a_d}} & {{(W-32){d[31]}}, d});
    wire              sign_e = ctl_x[F_PS] ? sign_q : (ctl_x[F_XACC] ? acc[W-1] : p_op[35]);
    wire signed [W:0] t_w  = {{(W-WS+1){sign_e}}, t_e[WS-1:0]};
    wire signed [W:0] t_op = r_on ? (sub ? ~t_w : t_w) : {(W+1){1'b0}};
    wire              cy   = r_on && (sub ? negc && !c_e : c_e);
    wire signed [W:0] y2   = {add, negc && r_on} + t_op + {{W{1'b0}}, cy};
    wire signed [W-1:0] y  = y2[W:1];

    // saturations: s18 (h, T^), s18 symmetric for the negated T_s, s32 (PID states)
    wire signed [17:0] y18;
    wire signed [31:0] y32;
    // (ovf flips a bit below the sign: the saturation then acts, by the sign, which is the sum's)
    // EXEC -> WRITE: the sum in y_q (with ovf), saturated to 18 bits in WRITE
    reg  signed [W-1:0] y_q;
    reg                 ovf_q;
    always @(posedge clk) begin
        y_q   <= y;
        ovf_q <= ovf;
    end
    wire signed [W-1:0] y_s = {y_q[W-1], y_q[W-2] ^ ovf_q, y_q[W-3:0]};
    fx_sat #(.IW(W), .OW(18)) u_sat18 (.x(y_s), .y(y18));
    fx_sat #(.IW(W), .OW(32)) u_sat32 (.x(y_q), .y(y32));
    // sat18(-sat18(R)) for an odd polynomial at x < 0: the datapath forms sat18(-R), which only
    // differs at R >= 2^17, after a left shift (FIXED has none, and there |R| <= 2^17 - 1 then)
    wire signed [17:0] ts_v = (FIXED == 0 && sub && y18 == -18'sd131072) ? -18'sd131071 : y18;
    wire        u_big = |y_q[W-1:17] | (y_q[16] & |y_q[15:0]);  // y > 65536 (y >= 0 here)

    // the PID's measurement difference dy = sat18(T^ - y_prev) beside DLO (ARXO left T^ in t_hat,
    // y_prev in t_prev), then its error e = sat18(T_ref - T^) beside DHI: one subtractor, on
    // registers only
    wire signed [17:0] dif_a = ctl[F_LDLO] ? t_hat : r;
    wire signed [17:0] dif_b = ctl[F_LDLO] ? t_prev : t_hat;
    wire signed [17:0] dif;
    fx_sat #(.IW(19), .OW(18)) u_sat_dif (.x({dif_a[17], dif_a} - {dif_b[17], dif_b}), .y(dif));
    wire        take = above ? e[17] : (below ? (!e[17] && e != 18'sd0) : 1'b1);

    // the signal RAM's write
    wire        s_we = ctl[F_SWE] && ex && (sl != SL_YW || arx_na != 3'd0);
    always @(posedge clk) begin
        if (s_we) smem[s_a] <= ctl[F_ROFF] ? cq : (ctl[F_LTS] ? ts_v : y18);   // FILL, LDH: a word
    end

    assign busy = br != BR_IDLE;

    // the inputs, as `start` samples them (also one that waits for init's FILL)
    always @(posedge clk) begin
        if (start && (ini || br == BR_IDLE || br == BR_FILL)) begin
            xs18 <= x;
            xneg <= x[17];                 // x < 0
            r    <= r_sat;
        end
    end

    // u = min(., 65536): the low bits' clear is their flip-flops' synchronous reset
    wire        u_ld = ctl[F_LU] && ex && !(rst || ini);
    always @(posedge clk) begin
        if (u_ld) u[16] <= u_big | y_q[16];
        if (u_ld && u_big) u[15:0] <= 16'd0;
        else if (u_ld)     u[15:0] <= y_q[15:0];
    end

    always @(posedge clk) begin
        if (adv) begin
            k  <= k_n;
            fc <= fc_n;
        end
        done <= 1'b0;
        ipend <= !rst && (ipend || init) && in_upd;
        if (rst || ini) begin
            pu      <= 3'd0;
            py      <= 2'd0;
            started <= 1'b0;
            integ   <= 32'sd0;
            integ_n <= 32'sd0;
            d       <= 32'sd0;
            pend    <= !rst && (start || pend);   // a pended start survives another init
            if (rst) begin
                t_s   <= 18'sd0;
                t_hat <= 18'sd0;
                i_cmd <= 18'sd0;
            end
        end else begin
            if (br == BR_FILL) pend <= pend | start;
            else if (br == BR_IDLE) pend <= 1'b0;
            if (ex) begin
                if (ctl[F_LACC])  acc <= (SAT_II && ctl[F_LACCS]) ? {{(W-32){y32[31]}}, y32} : y;   // (y32: WRITE)
                if (ctl[F_LDLO]) begin
                    lo_nz <= |p_q[15:0];
                    dy    <= dif;
                end
                if (ctl[F_LE])    e <= dif;
                if (ctl[F_LIN])   integ_n <= y32;
                if (ctl[F_LTS]) begin
                    t_s <= ts_v;
                    pu  <= pu - 3'd1;
                end
                if (ctl[F_LARX]) begin
                    t_hat   <= y18;
                    t_prev  <= started ? t_hat : y18;     // dy = 0 in the first update after init
                    started <= 1'b1;
                    if (arx_na != 3'd0) py <= py - 2'd1;
                end
                if (ctl[F_LD])    d <= y32;
                if (ctl[F_LAB])   above <= !y[W-1];
                if (ctl[F_LBL])   below <= y[W-1];
                if (ctl[F_LICM]) begin i_cmd <= y[17:0]; tk <= take; end
                if (ctl[F_LEND]) begin integ <= y32; done <= 1'b1; end
            end
        end
    end

`ifdef FORMAL
    // ---- properties, proved by bounded model checking (yosys-smtbmc; src/mract/fpga/formal.py)
    reg f_init = 1'b1;                    // the first clk: reset
    always @(posedge clk) f_init <= 1'b0;
    always @* if (f_init) assume(rst);
    always @* begin                       // a block the checks accept (fx_check, validate_paper_a)
        assume(arx_nb >= 3'd1 && arx_nb <= 3'd4 && arx_na <= 3'd4 && arx_nk <= 2'd2);
    end
    reg [2:0] f_na, f_nb;                 // the orders do not change under the core
    reg [1:0] f_nk;
    always @(posedge clk) begin f_na <= arx_na; f_nb <= arx_nb; f_nk <= arx_nk; end
    always @* if (!f_init) assume(arx_na == f_na && arx_nb == f_nb && arx_nk == f_nk);
    reg  [4:0] f_pc;                      // the operation whose control word ctl holds
    always @(posedge clk) if (adv) f_pc <= pc_n;
    // ph is one of the operation's phases (IDLE and FILL: EXEC)
    wire f_phase_ok = ph == PH_E || (ph == PH_W ? ctl[F_PW] : (ph == PH_S ? ctl[F_PS] : (ph <= PH_M && ctl[F_PM])));
`ifdef FORMAL_WIDTHS
    // widths: no value goes past its declared width. In every clk that loads a result, the adder's
    // W + 1 bits hold the exact sum (no wrap), u <= 65536 fits its 17 bits, i_cmd takes y whole
    // (it fits s18). Environment: the coefficients are words fx_check accepts (|c| <= 2^17 - 1;
    // the current limits, words 36 and 37, any s18).
    wire signed [W+3:0] f_sum = $signed({{3{add[W-1]}}, add, negc && r_on}) + $signed({{3{t_op[W]}}, t_op})
                              + $signed({{(W+3){1'b0}}, cy});
    reg  [5:0] f_ca;
    reg        f_uld;
    always @(posedge clk) begin if (adv) f_ca <= caddr; f_uld <= u_ld; end
    always @* if (!f_init && f_ca != 6'd36 && f_ca != 6'd37) assume(cq != 18'h20000);
    wire f_ld = ctl[F_LACC] | ctl[F_LIN] | ctl[F_LD] | ctl[F_LU] | ctl[F_LARX] | ctl[F_LTS] | ctl[F_LICM]
              | ctl[F_LEND] | ctl[F_SWE] | ctl[F_LAB] | ctl[F_LBL];
    // k-induction (yosys-smtbmc -i) needs what the program keeps in acc before each operation
    // that reads it, as invariants: the ARX sum of j terms (|b u|, |a y| <= M = (2^17 - 1) 2^17),
    // then the D, I' and u partial sums; and that ctl is the ROM word of the operation f_pc
    localparam [W-1:0] F_M = 38'd17179738112;                          // (2^17 - 1) 2^17
    wire [W-1:0] f_acc = acc[W-1] ? -acc : acc;
    wire [W-1:0] f_j = {{(W-3){1'b0}}, f_pc == OA ? arx_nb + {1'b0, k} : {1'b0, k}};
    reg  [W-1:0] f_bound;
    always @* begin
        f_bound = {W{1'b1}};             // acc not read next: no bound
        case (f_pc)
            OB, OA:         if (f_j != 0) f_bound = f_j * F_M;        // (OB's first term: acc unread)
            ARXO:           f_bound = ({{(W-3){1'b0}}, arx_na} + {{(W-3){1'b0}}, arx_nb}) * F_M;
            DHI:            f_bound = 38'd1 << 18;
            DR:             f_bound = (38'd1 << 34) + (38'd1 << 18);
            DKD:            f_bound = 38'd1 << 34;
            IS, UD:         f_bound = 38'd1 << 35;
            C1, C2, ICMD:   f_bound = 38'd1 << 36;
            default: ;
        endcase
    end
    always @* if (!f_init && !rst) begin
        assert(f_pc <= CL3 && ctl == rom[f_pc]);
        if (f_pc == OB) assert({1'b0, k} < arx_nb); else if (f_pc == OA) assert({1'b0, k} < arx_na);
        if (f_bound[W-1] == 1'b0) assert(f_acc <= f_bound && acc != {1'b1, {(W-1){1'b0}}});
        if (f_ld && ph == PH_E) assert(f_sum == $signed({{3{y2[W]}}, y2}));
        if (f_uld) assert(u <= 17'd65536);      // as loaded by U
        if (ctl[F_LICM] && ph == PH_E) assert(y[W-1:17] == {(W-17){y[17]}});
        // the pipeline registers: the operands as fetched, the product within its bound, t and c
        // as shifted
        assert(f_phase_ok);
        if (ctl[F_PM] && ph != PH_F) assert(ma_q == ma && mb_q == mb);
        if (ctl[F_PM] && ph >= PH_S)
            assert(f_qm <= {f_maq, 17'd0} && !(p_q[35] && p_q[34:0] == 35'd0));
        if (ctl[F_PS] && ph >= PH_E) assert(t_q == t && c_q == c && sign_q == xs_sign);
        // cq holds through an operation: only the limit compares hold a limit word (36, 37)
        if (f_pc != IDLE && f_pc < C1) assert(f_ca != 6'd36 && f_ca != 6'd37);
    end
`endif
`ifdef FORMAL_DONE
    // start -> done within the bound: a start, at any clk, is followed by a done (its own, or that
    // of the update it came during) within a fill, one clk and the longest update: 13 + 91 clks
    // (67 + 3 (na + nb) at na = nb = 4).
    // FORMAL_INIT: the same with an init (at most one) while it waits, 13 clks more: init never
    // loses a done. Proved for every reachable state by k-induction (yosys-smtbmc -i) on a ranking
    // function: f_left, the clks the current control state needs to raise done, plus the clks
    // already waited, never exceeds the bound; the other asserts are the invariants it needs.
    function [3:0] f_nph;                 // clks of operation op: its phases
        input [4:0] op;
        reg [CW-1:0] w;
        begin
            w = ucode(op);
            f_nph = 4'd1 + (w[F_PM] ? 4'd2 : 4'd0) + (w[F_PS] ? 4'd1 : 4'd0) + (w[F_PW] ? 4'd1 : 4'd0);
        end
    endfunction
    function [32*8-1:0] f_tails;          // clks from op to CL3, the ARX loop's OB / OA left out
        input integer n;
        integer i, j;
        reg [7:0] sum;
        begin
            f_tails = {(32*8){1'b0}};
            for (i = 0; i < n; i = i + 1) begin
                sum = 8'd0;
                for (j = i; j <= CL3; j = j + 1) if (j != OB && j != OA) sum = sum + {4'd0, f_nph(j[4:0])};
                f_tails[8*i +: 8] = sum;
            end
        end
    endfunction
    localparam [32*8-1:0] F_TAIL = f_tails(32);
    localparam [7:0] F_NOB = {4'd0, f_nph(OB)}, F_NOA = {4'd0, f_nph(OA)};
    localparam integer F_B2 = 13 + F_TAIL[8*U +: 8] + 4 * (F_NOB + F_NOA);
    reg        f_wait;
    reg  [7:0] f_cnt;
    reg        f_inits;
    always @(posedge clk) begin
        if (rst) begin f_wait <= 1'b0; f_cnt <= 8'd0; f_inits <= 1'b0; end
        else if (start && (done || !f_wait)) begin f_wait <= 1'b1; f_cnt <= 8'd0; f_inits <= init; end
        else if (done) begin f_wait <= 1'b0; f_inits <= 1'b0; end
        else if (f_wait) begin f_cnt <= f_cnt + 8'd1; f_inits <= f_inits | init; end
    end
    wire [7:0] f_a = {5'd0, arx_na}, f_b = {5'd0, arx_nb}, f_k = {6'd0, k};
    wire [7:0] f_lat = F_TAIL[8*U +: 8] + F_NOB * f_b + F_NOA * f_a;   // the update's clks
    wire [7:0] f_next = F_TAIL[{f_pc + 5'd1, 3'd0} +: 8];             // after this operation
    reg  [7:0] f_rem;                     // clks left in the current operation
    reg  [7:0] f_left;
    always @* begin
        // the operation's phases from ph on
        f_rem = {7'd0, ctl[F_PM] && ph <= PH_F} + {7'd0, ctl[F_PM] && ph <= PH_M} + {7'd0, ctl[F_PS] && ph <= PH_S}
              + {7'd0, ph <= PH_E} + {7'd0, ctl[F_PW]};
        if (done)                   f_left = 8'd0;
        else if (f_pc == FILL)      f_left = 8'd11 - {4'd0, fc} + 8'd2 + f_lat;
        else if (f_pc == IDLE)      f_left = 8'd1 + f_lat;
        else if (f_pc == OB)        f_left = f_rem + F_NOB * (f_b - f_k - 8'd1) + F_NOA * f_a + F_TAIL[8*ARXO +: 8];
        else if (f_pc == OA)        f_left = f_rem + F_NOA * (f_a - f_k - 8'd1) + F_TAIL[8*ARXO +: 8];
        else if (f_pc <= TS)        f_left = f_rem + f_next + F_NOB * f_b + F_NOA * f_a;
        else                        f_left = f_rem + f_next;
    end
`ifdef FORMAL_INIT
    always @* if (f_wait && f_inits) assume(!init);
`else
    always @* if (f_wait || start) assume(!init);
    always @* if (!f_init && !rst) assert(!f_inits);
`endif
    always @* if (!f_init && !rst) begin
        assert(f_pc <= CL3 && ctl == rom[f_pc]);
        if (f_pc == FILL) assert(fc <= 4'd11);
        assert(f_phase_ok);
        if (f_pc == OB) assert(f_k < f_b);
        else if (f_pc == OA) assert(f_k < f_a);
        else if (f_pc != IDLE) assert(k == 2'd0);   // (a reset in a loop leaves k for one clk)
        if (done) assert(f_pc == IDLE);
        if (f_wait && !done && (f_pc == IDLE || f_pc == FILL)) assert(pend);
        if (f_wait) assert(f_cnt + f_left <= F_B2 + (f_inits ? 8'd13 : 8'd0));
    end
`endif
`endif

    wire unused = &{1'b0, arx_nb[2], wdata[31:18], poly_f, u_shift, arx_f, kp_f, ki_f, kd_f, ctl[CW-1:F_PW+1], y_rshr, y2[0], t_e[WS]};
endmodule

`default_nettype wire
