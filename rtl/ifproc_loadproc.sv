// ifproc_loadproc: turns a delay load into the resampler's stepping state (docs/fixed-point.md
// section 4), with one shared sequential divider: what the incremental form does "once per delay
// load", done when the load arrives, long before its n_eff.
//
// For a load (n_eff, tau0, tau1) it computes, at output n = n_eff (tau = tau0):
//   q, r   = divmod(n_eff * R_NUM, R_DEN)
//   e      = r * 2**frac_bits - R_DEN * tau0,   num = 2 * e * n_phases + S
//   u, rem = divmod(num, 2S);  m = q + floor(u / n_phases), phase = u mod n_phases
// and, for c in {0, 1}, D_c = 2 * n_phases * (R_NUM * 2**frac_bits - R_DEN * (tau1_hi + c)) split
// into (dm_c * n_phases + dph_c) * 2S + drem_c.  A division by 2S = R_DEN * 2**(frac_bits + 1) is
// an arithmetic shift and a division by R_DEN (floor(floor(x / a) / b) = floor(x / (a * b))).
// With `init` it also gives q(n0), r(n0) and t(n0) = n0 mod COEFF_PERIOD for the reset at n0,
// whose delay registers are zero.  For the resampler tap it also hands over tau0 (the delay
// register at n_eff) and tau1's whole part tau1 >> rate_shift (the step of tau besides the carry
// of tacc), each as 32 bits.  7 divisions (8 with init), each one cycle per significant bit.
module ifproc_loadproc import ifproc_cfg_pkg::*, ifproc_rtl_pkg::*; (
  input  logic                     clk,
  input  logic                     rst,
  input  logic                     start,
  input  logic                     init,
  input  logic [IDX_W-1:0]         n_eff,
  input  logic [TAU0_BITS-1:0]     tau0,
  input  logic signed [TAU1_BITS-1:0] tau1,
  output logic                     done,
  output logic signed [IDX_W-1:0]  m,
  output logic [PH_W-1:0]          phase,
  output logic [REM_W-1:0]         rem,
  output logic [RS_W-1:0]          tau1_lo,
  output logic signed [31:0]       tau_0,
  output logic signed [31:0]       tau1_whole,
  output logic signed [IDX_W-1:0]  dm0, dm1,
  output logic [PH_W-1:0]          dph0, dph1,
  output logic [REM_W-1:0]         drem0, drem1,
  output logic [IDX_W-1:0]         q0,
  output logic [IDX_W-1:0]         r0,
  output logic [CT_W-1:0]          t0
);
  localparam int DW = 32;
  localparam logic signed [63:0] RNUM = 64'(R_NUM);
  localparam logic signed [63:0] RDEN = 64'(R_DEN);
  localparam logic signed [63:0] NPH = 64'(FIR_N_PHASES);
  localparam logic signed [63:0] S = RDEN <<< DELAY_FRAC_BITS;
  localparam logic signed [63:0] LOW_MASK = (64'sd1 <<< (DELAY_FRAC_BITS + 1)) - 64'sd1;
  localparam logic [63:0] RS_MASK = (64'd1 << DELAY_RATE_SHIFT) - 64'd1;

  typedef enum logic [3:0] {IDLE, S_Q, S_U, S_W, S_D0, S_DM0, S_D1, S_DM1, S_T, S_DONE} state_t;
  state_t st;
  logic issued, is_init;
  logic signed [63:0] n_reg, tau0_reg, tau1_reg, q, r, u, qd;

  logic div_start, div_done;
  logic signed [63:0] div_a, div_q;
  logic [DW-1:0] div_d, div_r;
  ifproc_floordiv #(.W(64), .DW(DW)) u_div (
    .clk(clk), .rst(rst), .start(div_start), .dividend(div_a), .divisor(div_d),
    .done(div_done), .quotient(div_q), .remainder(div_r)
  );

  // The rate as the stepping state uses it (the mutants get its alignment or its sign wrong).
  logic signed [63:0] tau1_eff;
`ifdef IFPROC_INJECT_RATE_SHIFT_OFF_BY_ONE
  assign tau1_eff = 64'(tau1) <<< 1;  // mutant: tau1 aligned with rate_shift - 1
`elsif IFPROC_INJECT_RATE_SIGN_LOST
  assign tau1_eff = tau1[TAU1_BITS-1] ? -64'(tau1) : 64'(tau1);  // mutant: |tau1|
`else
  assign tau1_eff = 64'(tau1);
`endif

  // The values the states divide (combinational from the registers of the states before).
  logic signed [63:0] e, num, tau1_hi, d_c;
  logic signed [63:0] div_r64;
  assign e = (r <<< DELAY_FRAC_BITS) - RDEN * tau0_reg;
`ifdef IFPROC_INJECT_POSITION_TIES_DOWN
  assign num = ((e * NPH) <<< 1) + S - 64'sd1;  // mutant: position ties rounded down
`else
  assign num = ((e * NPH) <<< 1) + S;
`endif
  assign tau1_hi = tau1_reg >>> DELAY_RATE_SHIFT;
  assign d_c = (((RNUM <<< DELAY_FRAC_BITS) - RDEN * (tau1_hi + ((st == S_D1) ? 64'sd1 : 64'sd0))) * NPH) <<< 1;
  assign div_r64 = {{(64 - DW){1'b0}}, div_r};

  always @* begin
    div_a = '0;
    div_d = DW'(R_DEN);
    case (st)
      S_Q: div_a = n_reg * RNUM;
      S_U: div_a = num >>> (DELAY_FRAC_BITS + 1);
      S_W: begin div_a = u; div_d = DW'(FIR_N_PHASES); end
      S_D0, S_D1: div_a = d_c >>> (DELAY_FRAC_BITS + 1);
      S_DM0, S_DM1: begin div_a = qd; div_d = DW'(FIR_N_PHASES); end
      S_T: begin div_a = n_reg; div_d = DW'(COEFF_PERIOD); end
      default: ;
    endcase
  end
  assign div_start = (st != IDLE && st != S_DONE) && !issued;

  always @(posedge clk) begin
    done <= 1'b0;
    if (rst) begin
      st <= IDLE;
      issued <= 1'b0;
    end else if (st == IDLE) begin
      if (start) begin
        n_reg <= n_eff;
        tau0_reg <= {{(64 - TAU0_BITS){1'b0}}, tau0};
        tau1_reg <= tau1_eff;
        is_init <= init;
        tau1_lo <= RS_W'(tau1_eff & RS_MASK);
        st <= S_Q;
      end
    end else if (st == S_DONE) begin
      done <= 1'b1;
      st <= IDLE;
    end else if (!issued) begin
      issued <= 1'b1;
    end else if (div_done) begin
      issued <= 1'b0;
      case (st)
        S_Q: begin
          q <= div_q;
          r <= div_r64;
          st <= S_U;
        end
        S_U: begin
          u <= div_q;
          rem <= REM_W'((div_r64 <<< (DELAY_FRAC_BITS + 1)) + (num & LOW_MASK));
          st <= S_W;
        end
        S_W: begin
          m <= q + div_q;
          phase <= PH_W'(div_r);
          st <= S_D0;
        end
        S_D0, S_D1: begin
          qd <= div_q;
          if (st == S_D0) drem0 <= REM_W'((div_r64 <<< (DELAY_FRAC_BITS + 1)) + (d_c & LOW_MASK));
          else drem1 <= REM_W'((div_r64 <<< (DELAY_FRAC_BITS + 1)) + (d_c & LOW_MASK));
          st <= (st == S_D0) ? S_DM0 : S_DM1;
        end
        S_DM0: begin
          dm0 <= div_q;
          dph0 <= PH_W'(div_r);
          st <= S_D1;
        end
        S_DM1: begin
          dm1 <= div_q;
          dph1 <= PH_W'(div_r);
          st <= is_init ? S_T : S_DONE;
        end
        S_T: begin
          t0 <= CT_W'(div_r);
          st <= S_DONE;
        end
        default: st <= IDLE;
      endcase
    end
  end
  assign tau_0 = tau0_reg[31:0];
  assign tau1_whole = tau1_hi[31:0];
  assign q0 = q;
  assign r0 = r;
endmodule : ifproc_loadproc
