// ifproc_top: the reference RTL of the ifproc datapath (docs/fixed-point.md), every width and mode
// from the exported package ifproc_cfg_pkg; docs/rtl.md documents the interface.
//
// One clock at the input rate.  The ADC stream takes one sample of every stream per beat
// (valid/ready); each accepted input sample m completes at most one output n (the one with
// q(n) + 5 = m, section 10), which leaves the pipeline six cycles later on the m_out_* ports with
// its index n: at the full input rate, 103 outputs per 155 inputs.  Register loads arrive on their
// own valid/ready port; a delay load is turned into stepping state by ifproc_loadproc (the ADC
// port is not ready meanwhile), then waits for its path's pending slot.
//
// Reset (rst high, synchronous) samples start_sample = n0; the reset state is computed after rst
// falls, and `ready` rises when it is (both ports accept from then on).
module ifproc_top import ifproc_cfg_pkg::*, ifproc_rtl_pkg::*; (
  input  logic                                clk,
  input  logic                                rst,
  input  logic [IDX_W-1:0]                    start_sample,
  output logic                                ready,
  // ADC input: stream s at [s * 2 * ADC_BITS +: 2 * ADC_BITS] = {I, Q}
  input  logic                                s_adc_tvalid,
  output logic                                s_adc_tready,
  input  logic [N_STREAMS*2*ADC_BITS-1:0]     s_adc_tdata,
  // register loads: kind 0 delay, 1 coefficient; data = the kind's word (docs/rtl.md)
  input  logic                                s_reg_tvalid,
  output logic                                s_reg_tready,
  input  logic                                s_reg_kind,
  input  logic [PATH_AW-1:0]                  s_reg_path,
  input  logic [REG_W-1:0]                    s_reg_tdata,
  // outputs of sample n, every beam and every path's taps, {I, Q} ({a, b}) per element
  output logic                                m_out_tvalid,
  output logic [IDX_W-1:0]                    m_out_n,
  output logic [N_BEAMS*2*BEAM_BITS-1:0]      m_beam_tdata,
  output logic [N_PATHS*2*FIR_BITS-1:0]       m_fir_tdata,
  output logic [N_PATHS*2*COEFF_BITS-1:0]     m_coeff_tdata,
  output logic [N_PATHS*2*PRODUCT_BITS-1:0]   m_product_tdata,
  // the resampler tap (docs/mcap.md), {u[31:0], tau[31:0]} per path: the position
  // u = (m - q(n)) * n_phases + phase and the delay register tau(n) of the FIR's sample n
  output logic [N_PATHS*64-1:0]               m_resampler_tdata,
  // saturation counters (section 8): events so far, each saturated component one event
  output logic [N_PATHS*SAT_W-1:0]            sat_fir,
  output logic [N_PATHS*SAT_W-1:0]            sat_coeff,
  output logic [N_PATHS*SAT_W-1:0]            sat_product,
  output logic [N_BEAMS*SAT_W-1:0]            sat_beam,
  // sticky: a register load was still pending after its n_eff had passed (the driver was late)
  output logic                                err_late_load
);
  localparam logic [IDX_W-1:0] R_INT = IDX_W'(R_NUM) / IDX_W'(R_DEN);  // q(n + 1) - q(n) is R_INT or R_INT + 1
  localparam logic [IDX_W-1:0] R_FRAC = IDX_W'(R_NUM) % IDX_W'(R_DEN);

  // -- reset, init and the register-load sequencer ------------------------------------------------
  typedef enum logic [2:0] {RESET, INIT, INIT_WAIT, IDLE, DELAY, SLOT} seq_t;
  seq_t seq;
  logic [IDX_W-1:0] n0;
  logic lp_start, lp_init, lp_done;
  logic [IDX_W-1:0] lp_n;
  logic [TAU0_BITS-1:0] lp_tau0;
  logic signed [TAU1_BITS-1:0] lp_tau1;
  logic signed [IDX_W-1:0] ld_m, ld_dm0, ld_dm1;
  logic [PH_W-1:0] ld_phase, ld_dph0, ld_dph1;
  logic [REM_W-1:0] ld_rem, ld_drem0, ld_drem1;
  logic [RS_W-1:0] ld_tau1_lo;
  logic signed [31:0] ld_tau0, ld_tau1_hi;
  logic [IDX_W-1:0] q_init, r_init;
  logic [CT_W-1:0] t_init;
  ifproc_loadproc u_lp (
    .clk(clk), .rst(rst), .start(lp_start), .init(lp_init), .n_eff(lp_n), .tau0(lp_tau0), .tau1(lp_tau1),
    .done(lp_done), .m(ld_m), .phase(ld_phase), .rem(ld_rem), .tau1_lo(ld_tau1_lo),
    .tau_0(ld_tau0), .tau1_whole(ld_tau1_hi),
    .dm0(ld_dm0), .dm1(ld_dm1), .dph0(ld_dph0), .dph1(ld_dph1), .drem0(ld_drem0), .drem1(ld_drem1),
    .q0(q_init), .r0(r_init), .t0(t_init)
  );

  logic ld_kind;
  logic [PATH_AW-1:0] ld_path;
  logic [IDX_W-1:0] ld_n_eff;
  logic signed [COEFF_REG_BITS-1:0] ld_a0, ld_b0;
  logic signed [COEFF_SLOPE_BITS-1:0] ld_a1, ld_b1;
  logic init_load;
  logic [N_PATHS-1:0] delay_busy, coeff_busy, late, wr_delay, wr_coeff;
  logic slot_busy;
  assign slot_busy = ld_kind ? coeff_busy[ld_path] : delay_busy[ld_path];

  assign lp_start = (seq == INIT) || (seq == IDLE && s_reg_tvalid && s_reg_tready && !s_reg_kind);
  assign lp_init = seq == INIT;
  assign lp_n = (seq == INIT) ? n0 : s_reg_tdata[DELAY_N_EFF_LSB +: NEFF_BITS];
  assign lp_tau0 = (seq == INIT) ? '0 : s_reg_tdata[DELAY_TAU0_LSB +: TAU0_BITS];
  assign lp_tau1 = (seq == INIT) ? '0 : s_reg_tdata[DELAY_TAU1_LSB +: TAU1_BITS];
  assign ready = seq == IDLE || seq == DELAY || seq == SLOT;
  assign s_reg_tready = seq == IDLE;
  // Not while a delay load is processed, nor in the cycle a load fills its slot: an output that
  // needs the load can then not fire before the slot holds it.  While the slot is still busy
  // (its load not yet active), inputs flow, so that the outputs that free it are produced.
  assign s_adc_tready = seq == IDLE || (seq == SLOT && slot_busy);
  assign init_load = seq == INIT_WAIT && lp_done;
  always @* begin
    wr_delay = '0;
    wr_coeff = '0;
`ifdef IFPROC_INJECT_LOAD_AT_RESET_DROPPED
    if (seq == SLOT && !slot_busy && ld_n_eff != n0) begin  // mutant: the reset state wins over a load at n0
`else
    if (seq == SLOT && !slot_busy) begin
`endif
      if (ld_kind) wr_coeff[ld_path] = 1'b1;
      else wr_delay[ld_path] = 1'b1;
    end
  end

  // -- sample counters: next input m_in, next output n_next, q(n_next), its remainder, t --------
  logic [IDX_W-1:0] m_in, m0, n_next, q_next, r_next;
  logic [CT_W-1:0] t_next;
  logic accept, fire;
  assign accept = s_adc_tvalid && s_adc_tready;
  assign fire = accept && m_in == q_next + 5;

  always @(posedge clk) begin
    if (rst) begin
      seq <= RESET;
      n0 <= start_sample;
      err_late_load <= 1'b0;
    end else begin
      err_late_load <= err_late_load || (|late);
      case (seq)
        RESET: seq <= INIT;
        INIT: seq <= INIT_WAIT;
        INIT_WAIT: if (lp_done) begin
          n_next <= n0;
          q_next <= q_init;
          r_next <= r_init;
`ifdef IFPROC_INJECT_PARTIAL_EPOCH_T0
          t_next <= '0;  // mutant: t(n0) = 0, the first epoch taken to start at the reset
`else
          t_next <= t_init;
`endif
          m_in <= q_init;  // m0 = q(n0): the first input sample supplied
          m0 <= q_init;
          seq <= IDLE;
        end
        IDLE: if (s_reg_tvalid) begin
          ld_kind <= s_reg_kind;
          ld_path <= s_reg_path;
          ld_n_eff <= s_reg_tdata[COEFF_N_EFF_LSB +: NEFF_BITS];
          ld_a0 <= s_reg_tdata[COEFF_A0_LSB +: COEFF_REG_BITS];
          ld_a1 <= s_reg_tdata[COEFF_A1_LSB +: COEFF_SLOPE_BITS];
          ld_b0 <= s_reg_tdata[COEFF_B0_LSB +: COEFF_REG_BITS];
          ld_b1 <= s_reg_tdata[COEFF_B1_LSB +: COEFF_SLOPE_BITS];
          if (!s_reg_kind) ld_n_eff <= s_reg_tdata[DELAY_N_EFF_LSB +: NEFF_BITS];
          seq <= s_reg_kind ? SLOT : DELAY;
        end
        DELAY: if (lp_done) seq <= SLOT;
        SLOT: if (!slot_busy) seq <= IDLE;
        default: seq <= RESET;
      endcase
      if (accept) m_in <= m_in + 1'b1;
      if (fire) begin
        n_next <= n_next + 1'b1;
        t_next <= (t_next == CT_W'(COEFF_PERIOD - 1)) ? '0 : t_next + 1'b1;
        if (r_next + R_FRAC >= IDX_W'(R_DEN)) begin
          r_next <= r_next + R_FRAC - IDX_W'(R_DEN);
          q_next <= q_next + R_INT + 1'b1;
        end else begin
          r_next <= r_next + R_FRAC;
          q_next <= q_next + R_INT;
        end
      end
    end
  end

  // -- valid and sample index along the pipeline: position, window, FIR sums, fir and coeff,
  // product, beam (the output)
  logic [5:0] v;
  logic [IDX_W-1:0] n_pipe [0:5];
  always @(posedge clk) begin
    if (rst) v <= '0;
    else v <= {v[4:0], fire};
    if (fire) n_pipe[0] <= n_next;
    for (int i = 1; i < 6; i++) if (v[i - 1]) n_pipe[i] <= n_pipe[i - 1];
  end

  // -- input history: HIST_DEPTH samples per stream, x[m] at address m mod HIST_DEPTH ------------
  logic [2*ADC_BITS-1:0] hist [0:N_STREAMS-1][0:HIST_DEPTH-1];
  genvar gs;
  generate
    for (gs = 0; gs < N_STREAMS; gs++) begin : g_hist
      always @(posedge clk) begin
        if (accept) hist[gs][m_in[HIST_AW-1:0]] <= s_adc_tdata[gs * 2 * ADC_BITS +: 2 * ADC_BITS];
      end
    end
  endgenerate

  // -- paths ----------------------------------------------------------------------------------------
  logic signed [FIR_BITS-1:0] fir_i [0:N_PATHS-1], fir_q [0:N_PATHS-1];
  logic signed [COEFF_BITS-1:0] coeff_a [0:N_PATHS-1], coeff_b [0:N_PATHS-1];
  logic signed [PRODUCT_BITS-1:0] prod_i [0:N_PATHS-1], prod_q [0:N_PATHS-1];
  logic [1:0] fir_sat [0:N_PATHS-1], coeff_sat [0:N_PATHS-1], prod_sat [0:N_PATHS-1];
  logic signed [31:0] res_u [0:N_PATHS-1], res_tau [0:N_PATHS-1];

  genvar gp, gk;
  generate
    for (gp = 0; gp < N_PATHS; gp++) begin : g_path
`ifdef IFPROC_INJECT_TUNING_SWAPPED
      // mutant: the path reads the other tuning's stream (of two)
      localparam int STREAM = PATH_STREAM[gp * PATH_STREAM_W +: PATH_STREAM_W] ^ (N_TUNINGS == 2 ? 1 : 0);
`else
      localparam int STREAM = PATH_STREAM[gp * PATH_STREAM_W +: PATH_STREAM_W];
`endif
      logic signed [IDX_W-1:0] win_m;
      logic [8*2*ADC_BITS-1:0] window;
      for (gk = 0; gk < 8; gk++) begin : g_tap
        logic signed [IDX_W-1:0] mk;
`ifdef IFPROC_INJECT_TAP_OFFSET_LATE
        assign mk = win_m - IDX_W'(FIR_TAP_OFFSET) + IDX_W'(gk) + 1'b1;  // mutant: window one sample late
`else
        assign mk = win_m - IDX_W'(FIR_TAP_OFFSET) + IDX_W'(gk);
`endif
        // a registered read, as of a block RAM; samples before the first one supplied are the
        // reset zeros (section 2)
        always @(posedge clk) begin
          if (v[0]) window[gk * 2 * ADC_BITS +: 2 * ADC_BITS] <=
            (mk < $signed(m0)) ? '0 : hist[STREAM][mk[HIST_AW-1:0]];
        end
      end
      ifproc_path u_path (
        .clk(clk), .rst(rst), .fire(fire), .n_next(n_next), .t_next(t_next), .q_next(q_next),
        .init_load(init_load), .wr_delay(wr_delay[gp]), .wr_coeff(wr_coeff[gp]),
        .ld_n_eff(ld_n_eff), .ld_m(ld_m), .ld_phase(ld_phase), .ld_rem(ld_rem),
        .ld_tau1_lo(ld_tau1_lo), .ld_tau0(ld_tau0), .ld_tau1_hi(ld_tau1_hi), .ld_dm0(ld_dm0), .ld_dm1(ld_dm1), .ld_dph0(ld_dph0), .ld_dph1(ld_dph1),
        .ld_drem0(ld_drem0), .ld_drem1(ld_drem1), .ld_a0(ld_a0), .ld_b0(ld_b0), .ld_a1(ld_a1), .ld_b1(ld_b1),
        .delay_slot_busy(delay_busy[gp]), .coeff_slot_busy(coeff_busy[gp]), .late(late[gp]),
        .win_m(win_m), .window(window),
        .fir_i(fir_i[gp]), .fir_q(fir_q[gp]), .coeff_a(coeff_a[gp]), .coeff_b(coeff_b[gp]),
        .fir_sat(fir_sat[gp]), .coeff_sat(coeff_sat[gp]),
        .res_u(res_u[gp]), .res_tau(res_tau[gp]),
        .prod_i(prod_i[gp]), .prod_q(prod_q[gp]), .prod_sat(prod_sat[gp])
      );
    end
  endgenerate

  // -- stage 4: beam sums (section 8) over each beam's paths [BEAM_FIRST_PATH[j], ...[j + 1]) ----
  logic signed [BEAM_BITS-1:0] z_i [0:N_BEAMS-1], z_q [0:N_BEAMS-1];
  logic [1:0] z_sat [0:N_BEAMS-1];
  genvar gb;
  generate
    for (gb = 0; gb < N_BEAMS; gb++) begin : g_beam
      localparam int FIRST = BEAM_FIRST_PATH[gb * BEAM_FIRST_PATH_W +: BEAM_FIRST_PATH_W];
`ifdef IFPROC_INJECT_BEAM_SUBSET_OVERRUN
      // mutant: the beam sums one path past its subset
      localparam int LAST = BEAM_FIRST_PATH[(gb + 1) * BEAM_FIRST_PATH_W +: BEAM_FIRST_PATH_W] + 1;
`else
      localparam int LAST = BEAM_FIRST_PATH[(gb + 1) * BEAM_FIRST_PATH_W +: BEAM_FIRST_PATH_W];
`endif
      logic signed [BEAM_ACC_W-1:0] sum_i, sum_q;
      logic signed [BEAM_BITS-1:0] bi, bq;
      logic [1:0] bsat;
      always @* begin
        sum_i = '0;
        sum_q = '0;
        for (int p = 0; p < N_PATHS; p++) begin
          if (p >= FIRST && p < LAST) begin
            sum_i = sum_i + BEAM_ACC_W'(prod_i[p]);
            sum_q = sum_q + BEAM_ACC_W'(prod_q[p]);
          end
        end
      end
      ifproc_requant #(.IN_W(BEAM_ACC_W), .SHIFT(BEAM_FRAC_IN - BEAM_FRAC), .OUT_W(BEAM_BITS),
                       .QUANT(BEAM_QUANT), .OVF(BEAM_OVF)) u_bi (.v(sum_i), .y(bi), .sat(bsat[1]));
      ifproc_requant #(.IN_W(BEAM_ACC_W), .SHIFT(BEAM_FRAC_IN - BEAM_FRAC), .OUT_W(BEAM_BITS),
                       .QUANT(BEAM_QUANT), .OVF(BEAM_OVF)) u_bq (.v(sum_q), .y(bq), .sat(bsat[0]));
      always @(posedge clk) begin
        if (v[4]) begin
          z_i[gb] <= bi;
          z_q[gb] <= bq;
          z_sat[gb] <= bsat;
        end
      end
      assign m_beam_tdata[gb * 2 * BEAM_BITS +: 2 * BEAM_BITS] = {z_i[gb], z_q[gb]};
    end
  endgenerate

  // -- outputs: taps delayed to line up with the beams; saturation counters --------------------
  logic signed [FIR_BITS-1:0] fir_i_d [0:1][0:N_PATHS-1], fir_q_d [0:1][0:N_PATHS-1];
  logic signed [COEFF_BITS-1:0] coeff_a_d [0:1][0:N_PATHS-1], coeff_b_d [0:1][0:N_PATHS-1];
  logic signed [PRODUCT_BITS-1:0] prod_i_d [0:N_PATHS-1], prod_q_d [0:N_PATHS-1];
  logic signed [31:0] res_u_d [0:1][0:N_PATHS-1], res_tau_d [0:1][0:N_PATHS-1];
  logic [SAT_W-1:0] cnt_fir [0:N_PATHS-1], cnt_coeff [0:N_PATHS-1], cnt_prod [0:N_PATHS-1];
  logic [SAT_W-1:0] cnt_beam [0:N_BEAMS-1];
  // v[3]: fir and coeff registers valid, v[4]: product, v[5]: beam
  always @(posedge clk) begin
    for (int p = 0; p < N_PATHS; p++) begin
      if (v[3]) begin
        fir_i_d[0][p] <= fir_i[p];
        fir_q_d[0][p] <= fir_q[p];
        coeff_a_d[0][p] <= coeff_a[p];
        coeff_b_d[0][p] <= coeff_b[p];
        res_u_d[0][p] <= res_u[p];
        res_tau_d[0][p] <= res_tau[p];
      end
      if (v[4]) begin
        fir_i_d[1][p] <= fir_i_d[0][p];
        fir_q_d[1][p] <= fir_q_d[0][p];
        coeff_a_d[1][p] <= coeff_a_d[0][p];
        coeff_b_d[1][p] <= coeff_b_d[0][p];
        res_u_d[1][p] <= res_u_d[0][p];
        res_tau_d[1][p] <= res_tau_d[0][p];
        prod_i_d[p] <= prod_i[p];
        prod_q_d[p] <= prod_q[p];
      end
    end
    if (rst) begin
      for (int p = 0; p < N_PATHS; p++) begin
        cnt_fir[p] <= '0;
        cnt_coeff[p] <= '0;
        cnt_prod[p] <= '0;
      end
      for (int j = 0; j < N_BEAMS; j++) cnt_beam[j] <= '0;
    end else begin
      for (int p = 0; p < N_PATHS; p++) begin
        if (v[3]) begin
`ifdef IFPROC_INJECT_SAT_COUNT_PER_SAMPLE
          cnt_fir[p] <= cnt_fir[p] + SAT_W'(|fir_sat[p]);  // mutant: one event per sample, not per component
`else
          cnt_fir[p] <= cnt_fir[p] + SAT_W'(fir_sat[p][1]) + SAT_W'(fir_sat[p][0]);
`endif
`ifndef IFPROC_INJECT_COEFF_SAT_UNCOUNTED  // the mutant never counts the coefficient's events
          cnt_coeff[p] <= cnt_coeff[p] + SAT_W'(coeff_sat[p][1]) + SAT_W'(coeff_sat[p][0]);
`endif
        end
        if (v[4]) cnt_prod[p] <= cnt_prod[p] + SAT_W'(prod_sat[p][1]) + SAT_W'(prod_sat[p][0]);
      end
      if (v[5]) for (int j = 0; j < N_BEAMS; j++) cnt_beam[j] <= cnt_beam[j] + SAT_W'(z_sat[j][1]) + SAT_W'(z_sat[j][0]);
    end
  end
  generate
    for (gp = 0; gp < N_PATHS; gp++) begin : g_out
      assign m_fir_tdata[gp * 2 * FIR_BITS +: 2 * FIR_BITS] = {fir_i_d[1][gp], fir_q_d[1][gp]};
      assign m_coeff_tdata[gp * 2 * COEFF_BITS +: 2 * COEFF_BITS] = {coeff_a_d[1][gp], coeff_b_d[1][gp]};
      assign m_product_tdata[gp * 2 * PRODUCT_BITS +: 2 * PRODUCT_BITS] = {prod_i_d[gp], prod_q_d[gp]};
      assign m_resampler_tdata[gp * 64 +: 64] = {res_u_d[1][gp], res_tau_d[1][gp]};
      assign sat_fir[gp * SAT_W +: SAT_W] = cnt_fir[gp];
      assign sat_coeff[gp * SAT_W +: SAT_W] = cnt_coeff[gp];
      assign sat_product[gp * SAT_W +: SAT_W] = cnt_prod[gp];
    end
    for (gb = 0; gb < N_BEAMS; gb++) begin : g_sat_beam
      assign sat_beam[gb * SAT_W +: SAT_W] = cnt_beam[gb];
    end
  endgenerate
  assign m_out_tvalid = v[5];
  assign m_out_n = n_pipe[5];
endmodule : ifproc_top
