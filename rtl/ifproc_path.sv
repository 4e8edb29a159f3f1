// ifproc_path: one signal path (antenna, pol, tuning, beam): its delay and coefficient registers,
// the resampler position, the FIR, the coefficient and the complex multiply
// (docs/fixed-point.md sections 3-7).
//
// Every register kind has an active load and one pending slot.  The pending load becomes active
// at the output sample n_next = its n_eff (the mux `use_*`), so the bits do not depend on when
// it arrived.  When `fire` is high, output n_next enters the pipeline:
//   fire edge:  position (m, phase) and coefficient accumulators of n_next latched; state stepped
//   window:     the top reads x[m - 3 .. m + 4] at `win_m` into `window` (a registered read)
//   stage 1:    FIR sums over the window
//   stage 2:    FIR and coefficient requantized (fir_*, coeff_* and their saturation flags), and
//               the resampler tap of the same n (res_u, res_tau) alongside
//   stage 3:    complex product requantized (prod_*, its flags)
// A stage's registers load only when it holds a sample; the top, which has the same valid
// chain, counts the flags of valid samples only.
module ifproc_path import ifproc_cfg_pkg::*, ifproc_rtl_pkg::*; (
  input  logic                       clk,
  input  logic                       rst,
  input  logic                       fire,
  input  logic [IDX_W-1:0]           n_next,
  input  logic [CT_W-1:0]            t_next,
  input  logic [IDX_W-1:0]           q_next,  // q(n_next), for the resampler tap's u
  // the reset state (all paths at once) and the processed loads (this path's write strobes)
  input  logic                       init_load,
  input  logic                       wr_delay,
  input  logic                       wr_coeff,
  input  logic [IDX_W-1:0]           ld_n_eff,
  input  logic signed [IDX_W-1:0]    ld_m,
  input  logic [PH_W-1:0]            ld_phase,
  input  logic [REM_W-1:0]           ld_rem,
  input  logic [RS_W-1:0]            ld_tau1_lo,
  input  logic signed [31:0]         ld_tau0, ld_tau1_hi,  // tau at n_eff; tau1 >> rate_shift
  input  logic signed [IDX_W-1:0]    ld_dm0, ld_dm1,
  input  logic [PH_W-1:0]            ld_dph0, ld_dph1,
  input  logic [REM_W-1:0]           ld_drem0, ld_drem1,
  input  logic signed [COEFF_REG_BITS-1:0]   ld_a0, ld_b0,
  input  logic signed [COEFF_SLOPE_BITS-1:0] ld_a1, ld_b1,
  output logic                       delay_slot_busy,
  output logic                       coeff_slot_busy,
  output logic                       late,
  // the FIR window, registered by the top a cycle after `win_m`: x[win_m - 3 + k] at
  // window[k * 2 * ADC_BITS +: 2 * ADC_BITS] = {I, Q}
  output logic signed [IDX_W-1:0]    win_m,
  input  logic [8*2*ADC_BITS-1:0]    window,
  output logic signed [FIR_BITS-1:0]     fir_i, fir_q,
  output logic signed [COEFF_BITS-1:0]   coeff_a, coeff_b,
  output logic [1:0]                     fir_sat, coeff_sat,
  // the resampler tap (docs/mcap.md): u = (m - q(n)) * n_phases + phase and tau(n), with fir_*
  output logic signed [31:0]             res_u, res_tau,
  output logic signed [PRODUCT_BITS-1:0] prod_i, prod_q,
  output logic [1:0]                     prod_sat
);
  localparam logic [REM_W:0] TWO_S_W = (REM_W + 1)'(TWO_S);
  localparam logic [PH_W:0] NPH_W = (PH_W + 1)'(FIR_N_PHASES);
  localparam logic [RS_W:0] ONE_RS = (RS_W + 1)'(64'd1 << DELAY_RATE_SHIFT);
  // tacc where a delay segment starts: 0 (tau = tau0 + floor(tau1 * (n - n_eff) / 2**rate_shift))
`ifdef IFPROC_INJECT_DELAY_ROUNDED
  localparam logic [RS_W-1:0] TACC0 = RS_W'(ONE_RS >> 1);  // mutant: the delay rounded, not floored
`else
  localparam logic [RS_W-1:0] TACC0 = '0;
`endif

  // -- delay registers and position: active state for n_next, pending slot ---------------------
  logic signed [IDX_W-1:0] cur_m, pd_m, pd_dm0, pd_dm1, cur_dm0, cur_dm1;
  logic [PH_W-1:0] cur_ph, pd_ph, cur_dph0, cur_dph1, pd_dph0, pd_dph1;
  logic [REM_W-1:0] cur_rem, pd_rem, cur_drem0, cur_drem1, pd_drem0, pd_drem1;
  logic [RS_W-1:0] cur_tacc, cur_t1lo, pd_t1lo;
  logic [IDX_W-1:0] pd_n;
  logic pd_valid, use_pd;
  // the delay register tau(n) of the tap: tau0 at a segment start, then + tau1_hi + the carry
  logic signed [31:0] cur_tau, pd_tau, cur_t1hi, pd_t1hi, e_tau, e_t1hi;

  assign use_pd = pd_valid && pd_n == n_next;
  // the load in force at n_next: a segment start has tacc = 0 (tau1 * (n - n_eff) = 0)
  logic signed [IDX_W-1:0] e_m, e_dm0, e_dm1;
  logic [PH_W-1:0] e_ph, e_dph0, e_dph1;
  logic [REM_W-1:0] e_rem, e_drem0, e_drem1;
  logic [RS_W-1:0] e_tacc, e_t1lo;
  assign e_m = use_pd ? pd_m : cur_m;
  assign e_ph = use_pd ? pd_ph : cur_ph;
  assign e_rem = use_pd ? pd_rem : cur_rem;
`ifdef IFPROC_INJECT_DELAY_TACC_CARRIED
  assign e_tacc = cur_tacc;  // mutant: the accumulator's low part carried across delay loads
`else
  assign e_tacc = use_pd ? TACC0 : cur_tacc;
`endif
  assign e_t1lo = use_pd ? pd_t1lo : cur_t1lo;
  assign e_tau = use_pd ? pd_tau : cur_tau;
  assign e_t1hi = use_pd ? pd_t1hi : cur_t1hi;
  assign e_dm0 = use_pd ? pd_dm0 : cur_dm0;
  assign e_dm1 = use_pd ? pd_dm1 : cur_dm1;
  assign e_dph0 = use_pd ? pd_dph0 : cur_dph0;
  assign e_dph1 = use_pd ? pd_dph1 : cur_dph1;
  assign e_drem0 = use_pd ? pd_drem0 : cur_drem0;
  assign e_drem1 = use_pd ? pd_drem1 : cur_drem1;

  // The step from n to n + 1 (section 4, incremental form): adds and compares only.
  logic [RS_W:0] tsum;
  logic carry;
  logic [REM_W:0] rsum;
  logic [PH_W:0] psum;
  logic signed [IDX_W-1:0] nx_m;
  logic [PH_W-1:0] nx_ph;
  logic [REM_W-1:0] nx_rem;
  logic [RS_W-1:0] nx_tacc;
  logic signed [31:0] nx_tau, e_u;
  always @* begin
    tsum = {1'b0, e_tacc} + {1'b0, e_t1lo};
    carry = tsum >= ONE_RS;
    nx_tacc = RS_W'(carry ? tsum - ONE_RS : tsum);
    rsum = {1'b0, e_rem} + {1'b0, carry ? e_drem1 : e_drem0};
    psum = {1'b0, e_ph} + {1'b0, carry ? e_dph1 : e_dph0};
    if (rsum >= TWO_S_W) begin
      rsum = rsum - TWO_S_W;
      psum = psum + 1'b1;
    end
    nx_rem = rsum[REM_W-1:0];
    nx_m = e_m + (carry ? e_dm1 : e_dm0);
    if (psum >= NPH_W) begin
      psum = psum - NPH_W;
      nx_m = nx_m + 1'b1;
    end
    nx_ph = psum[PH_W-1:0];
    nx_tau = e_tau + e_t1hi + 32'(carry);
  end
  assign e_u = 32'((e_m - $signed(q_next)) * $signed(IDX_W'(FIR_N_PHASES))) + 32'(e_ph);

  // -- coefficient registers: active for n_next, pending slot, accumulators ----------------------
  logic signed [COEFF_REG_BITS-1:0] ca0, cb0, pc_a0, pc_b0, e_a0, e_b0;
  logic signed [COEFF_SLOPE_BITS-1:0] ca1, cb1, pc_a1, pc_b1, e_a1, e_b1;
  logic signed [COEFF_ACC_W-1:0] acc_a, acc_b, e_acc_a, e_acc_b;
  logic [IDX_W-1:0] pc_n;
  logic pc_valid, use_pc;
  assign use_pc = pc_valid && pc_n == n_next;
  assign e_a0 = use_pc ? pc_a0 : ca0;
  assign e_a1 = use_pc ? pc_a1 : ca1;
  assign e_b0 = use_pc ? pc_b0 : cb0;
  assign e_b1 = use_pc ? pc_b1 : cb1;
  // A = a0 * 2**slope_shift at the start of an epoch (t = 0), then A += a1 (section 6)
`ifdef IFPROC_INJECT_EPOCH_NO_RESTART
  logic restart;
  assign restart = t_next == 0 && use_pc;  // mutant: an epoch without a load keeps accumulating
`else
  logic restart;
  assign restart = t_next == 0;
`endif
  assign e_acc_a = restart ? COEFF_ACC_W'(e_a0) <<< COEFF_SLOPE_SHIFT : acc_a;
  assign e_acc_b = restart ? COEFF_ACC_W'(e_b0) <<< COEFF_SLOPE_SHIFT : acc_b;
  // the slopes added after this sample
  logic signed [COEFF_SLOPE_BITS-1:0] step_a, step_b;
`ifdef IFPROC_INJECT_COEFF_SLOPE_LATE
  assign step_a = restart ? '0 : e_a1;  // mutant: the slope starts one sample late
  assign step_b = restart ? '0 : e_b1;
`elsif IFPROC_INJECT_COEFF_SLOPES_SWAPPED
  assign step_a = e_b1;  // mutant: a accumulates b1 and b a1
  assign step_b = e_a1;
`else
  assign step_a = e_a1;
  assign step_b = e_b1;
`endif

  assign delay_slot_busy = pd_valid;
  assign coeff_slot_busy = pc_valid;
  assign late = (pd_valid && pd_n < n_next) || (pc_valid && pc_n < n_next);

  // -- pipeline registers ------------------------------------------------------------------------
  logic s0_valid, w_valid, s1_valid, s2_valid;  // the stages' registers hold output n_next - k
  logic [PH_W-1:0] s0_ph, w_ph;
  logic signed [31:0] s0_u, s0_tau, w_u, w_tau, s1_u, s1_tau;
  logic signed [COEFF_ACC_W-1:0] s0_a, s0_b, w_a, w_b, s1_a, s1_b;
  logic signed [FIR_ACC_W-1:0] s1_i, s1_q;

  always @(posedge clk) begin
    if (rst) {s0_valid, w_valid, s1_valid, s2_valid} <= '0;
    else {s0_valid, w_valid, s1_valid, s2_valid} <= {fire, s0_valid, w_valid, s1_valid};
  end

  always @(posedge clk) begin
    if (rst) begin
      pd_valid <= 1'b0;
      pc_valid <= 1'b0;
    end else begin
      if (init_load) begin  // the reset state: zero registers, position of n0 from the processor
        cur_m <= ld_m;
        cur_ph <= ld_phase;
        cur_rem <= ld_rem;
        cur_tacc <= TACC0;
        cur_t1lo <= ld_tau1_lo;
        cur_tau <= ld_tau0;  // zero: the reset state's delay registers
        cur_t1hi <= ld_tau1_hi;
        cur_dm0 <= ld_dm0;
        cur_dm1 <= ld_dm1;
        cur_dph0 <= ld_dph0;
        cur_dph1 <= ld_dph1;
        cur_drem0 <= ld_drem0;
        cur_drem1 <= ld_drem1;
        {ca0, ca1, cb0, cb1} <= '0;
        acc_a <= '0;
        acc_b <= '0;
      end
      if (fire) begin
        win_m <= e_m;
        s0_ph <= e_ph;
        s0_u <= e_u;
        s0_tau <= e_tau;
        s0_a <= e_acc_a;
        s0_b <= e_acc_b;
        cur_m <= nx_m;
        cur_ph <= nx_ph;
        cur_rem <= nx_rem;
        cur_tacc <= nx_tacc;
        cur_t1lo <= e_t1lo;
        cur_tau <= nx_tau;
        cur_t1hi <= e_t1hi;
        cur_dm0 <= e_dm0;
        cur_dm1 <= e_dm1;
        cur_dph0 <= e_dph0;
        cur_dph1 <= e_dph1;
        cur_drem0 <= e_drem0;
        cur_drem1 <= e_drem1;
        {ca0, ca1, cb0, cb1} <= {e_a0, e_a1, e_b0, e_b1};
        acc_a <= e_acc_a + COEFF_ACC_W'(step_a);
        acc_b <= e_acc_b + COEFF_ACC_W'(step_b);
        if (use_pd) pd_valid <= 1'b0;
        if (use_pc) pc_valid <= 1'b0;
      end
      // a processed load fills the free slot (never in the cycle that frees it: see ifproc_top)
      if (wr_delay) begin
        pd_valid <= 1'b1;
        pd_n <= ld_n_eff;
        pd_m <= ld_m;
        pd_ph <= ld_phase;
        pd_rem <= ld_rem;
        pd_t1lo <= ld_tau1_lo;
        pd_tau <= ld_tau0;
        pd_t1hi <= ld_tau1_hi;
        pd_dm0 <= ld_dm0;
        pd_dm1 <= ld_dm1;
        pd_dph0 <= ld_dph0;
        pd_dph1 <= ld_dph1;
        pd_drem0 <= ld_drem0;
        pd_drem1 <= ld_drem1;
      end
      if (wr_coeff) begin
        pc_valid <= 1'b1;
        pc_n <= ld_n_eff;
        {pc_a0, pc_a1, pc_b0, pc_b1} <= {ld_a0, ld_a1, ld_b0, ld_b1};
      end
    end
  end

  // -- stage 1: FIR sums (section 5) -------------------------------------------------------------
  // The tap table as a ROM, entry phase * 8 + k (a variable slice of the package's packed table
  // would be as correct, and far slower to simulate).
  logic signed [FIR_TAP_BITS-1:0] taps [0:FIR_N_PHASES*8-1];
  genvar gt;
  generate
    for (gt = 0; gt < FIR_N_PHASES * 8; gt++) begin : g_rom
      assign taps[gt] = FIR_TABLE[gt * FIR_TAP_BITS +: FIR_TAP_BITS];
    end
  endgenerate
  logic signed [FIR_ACC_W-1:0] sum_i, sum_q;
  // the table row and the tap of window sample k; the I and Q lanes of a window word
`ifdef IFPROC_INJECT_PHASE_MIRRORED
  wire [PH_W-1:0] row = PH_W'(FIR_N_PHASES - 1) - w_ph;  // mutant: row n_phases - 1 - phase
`else
  wire [PH_W-1:0] row = w_ph;
`endif
`ifdef IFPROC_INJECT_TAPS_REVERSED
  function automatic int tap_of(input int k); return 7 - k; endfunction  // mutant: taps reversed
`else
  function automatic int tap_of(input int k); return k; endfunction
`endif
`ifdef IFPROC_INJECT_ADC_IQ_SWAPPED
  localparam int LANE_I = 0, LANE_Q = ADC_BITS;  // mutant: I and Q of the input swapped
`else
  localparam int LANE_I = ADC_BITS, LANE_Q = 0;
`endif
  always @* begin
    sum_i = '0;
    sum_q = '0;
    for (int k = 0; k < 8; k++) begin
      sum_i = sum_i + FIR_ACC_W'(taps[row * 8 + tap_of(k)]) * FIR_ACC_W'($signed(window[k * 2 * ADC_BITS + LANE_I +: ADC_BITS]));
      sum_q = sum_q + FIR_ACC_W'(taps[row * 8 + tap_of(k)]) * FIR_ACC_W'($signed(window[k * 2 * ADC_BITS + LANE_Q +: ADC_BITS]));
    end
  end
  always @(posedge clk) begin
    if (s0_valid) begin  // while the top reads the window
      w_ph <= s0_ph;
      w_u <= s0_u;
      w_tau <= s0_tau;
      w_a <= s0_a;
      w_b <= s0_b;
    end
    if (w_valid) begin
      s1_i <= sum_i;
      s1_q <= sum_q;
      s1_a <= w_a;
      s1_b <= w_b;
      s1_u <= w_u;
      s1_tau <= w_tau;
    end
  end

  // -- stage 2: FIR and coefficient requantization (sections 5, 6) --------------------------------
`ifdef IFPROC_INJECT_COEFF_RND
  // The injected bug docs/rtl.md describes: RND where the configuration says RND_CONV.
  localparam int COEFF_Q = (COEFF_QUANT == Q_RND_CONV) ? Q_RND : COEFF_QUANT;
`else
  localparam int COEFF_Q = COEFF_QUANT;
`endif
  logic signed [FIR_BITS-1:0] y_i, y_q;
  logic signed [COEFF_BITS-1:0] c_a, c_b;
  logic [1:0] y_sat, c_sat;
  ifproc_requant #(.IN_W(FIR_ACC_W), .SHIFT(FIR_FRAC_IN - FIR_FRAC), .OUT_W(FIR_BITS),
                   .QUANT(FIR_QUANT), .OVF(FIR_OVF)) u_fir_i (.v(s1_i), .y(y_i), .sat(y_sat[1]));
  ifproc_requant #(.IN_W(FIR_ACC_W), .SHIFT(FIR_FRAC_IN - FIR_FRAC), .OUT_W(FIR_BITS),
                   .QUANT(FIR_QUANT), .OVF(FIR_OVF)) u_fir_q (.v(s1_q), .y(y_q), .sat(y_sat[0]));
  ifproc_requant #(.IN_W(COEFF_ACC_W), .SHIFT(COEFF_FRAC_IN - COEFF_FRAC), .OUT_W(COEFF_BITS),
                   .QUANT(COEFF_Q), .OVF(COEFF_OVF)) u_coeff_a (.v(s1_a), .y(c_a), .sat(c_sat[1]));
  ifproc_requant #(.IN_W(COEFF_ACC_W), .SHIFT(COEFF_FRAC_IN - COEFF_FRAC), .OUT_W(COEFF_BITS),
                   .QUANT(COEFF_Q), .OVF(COEFF_OVF)) u_coeff_b (.v(s1_b), .y(c_b), .sat(c_sat[0]));
  always @(posedge clk) begin
    if (s1_valid) begin
      fir_i <= y_i;
      fir_q <= y_q;
      coeff_a <= c_a;
      coeff_b <= c_b;
      fir_sat <= y_sat;
      coeff_sat <= c_sat;
      res_u <= s1_u;
      res_tau <= s1_tau;
    end
  end

  // -- stage 3: complex multiply (section 7) -----------------------------------------------------
  logic signed [PRODUCT_ACC_W-1:0] p_re, p_im;
  logic signed [PRODUCT_BITS-1:0] pr, pi;
  logic [1:0] p_sat;
`ifdef IFPROC_INJECT_CMUL_CONJUGATE
  // mutant: y times the conjugate coefficient
  assign p_re = PRODUCT_ACC_W'(fir_i) * PRODUCT_ACC_W'(coeff_a) + PRODUCT_ACC_W'(fir_q) * PRODUCT_ACC_W'(coeff_b);
  assign p_im = PRODUCT_ACC_W'(fir_q) * PRODUCT_ACC_W'(coeff_a) - PRODUCT_ACC_W'(fir_i) * PRODUCT_ACC_W'(coeff_b);
`else
  assign p_re = PRODUCT_ACC_W'(fir_i) * PRODUCT_ACC_W'(coeff_a) - PRODUCT_ACC_W'(fir_q) * PRODUCT_ACC_W'(coeff_b);
  assign p_im = PRODUCT_ACC_W'(fir_i) * PRODUCT_ACC_W'(coeff_b) + PRODUCT_ACC_W'(fir_q) * PRODUCT_ACC_W'(coeff_a);
`endif
`ifdef IFPROC_INJECT_PRODUCT_WRAP
  localparam int PRODUCT_O = (PRODUCT_OVF == O_SAT) ? O_WRAP : PRODUCT_OVF;  // mutant: WRAP where SAT
`else
  localparam int PRODUCT_O = PRODUCT_OVF;
`endif
  ifproc_requant #(.IN_W(PRODUCT_ACC_W), .SHIFT(PRODUCT_FRAC_IN - PRODUCT_FRAC), .OUT_W(PRODUCT_BITS),
                   .QUANT(PRODUCT_QUANT), .OVF(PRODUCT_O)) u_prod_i (.v(p_re), .y(pr), .sat(p_sat[1]));
  ifproc_requant #(.IN_W(PRODUCT_ACC_W), .SHIFT(PRODUCT_FRAC_IN - PRODUCT_FRAC), .OUT_W(PRODUCT_BITS),
                   .QUANT(PRODUCT_QUANT), .OVF(PRODUCT_O)) u_prod_q (.v(p_im), .y(pi), .sat(p_sat[0]));
  always @(posedge clk) begin
    if (s2_valid) begin
`ifdef IFPROC_INJECT_CMUL_IQ_SWAPPED
      {prod_i, prod_q} <= {pi, pr};  // mutant: the product's I and Q swapped
      prod_sat <= {p_sat[0], p_sat[1]};
`else
      prod_i <= pr;
      prod_q <= pi;
      prod_sat <= p_sat;
`endif
    end
  end
endmodule : ifproc_path
