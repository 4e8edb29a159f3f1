// ifproc_axil_top: the reference RTL with a register map on an AXI4-Lite slave in place of the
// register-load stream (docs/rtl.md, "The register map"): the host writes each load's fields into
// its path's shadow registers, then the path's COMMIT register, which sends them to the datapath
// as one load; it takes effect at the output sample its N_EFF registers name.  Every other port is
// ifproc_top's.
//
// Register map (32-bit registers, byte addresses; writes of whole registers, byte strobes ignored):
//   0x000 ID      RO  REGMAP_ID          0x004 STATUS  RO  bit 0 a commit waits for the datapath,
//   0x008 N_PATHS RO                                       bit 1 err_late_load, bit 2 ready
//   path p at PATH_BASE + p * PATH_STRIDE (0x100 + p * 0x40):
//   +0x00 DELAY_NEFF_LO  +0x04 DELAY_NEFF_HI  +0x08 TAU0  +0x0C TAU1        (RW shadow registers)
//   +0x10 COEFF_NEFF_LO  +0x14 COEFF_NEFF_HI  +0x18 A0  +0x1C A1  +0x20 B0  +0x24 B1
//   +0x30 COMMIT_DELAY   +0x34 COMMIT_COEFF   (WO: any value sends the shadow as a load)
// A commit's write response comes when the datapath has taken the load (ifproc_top's s_reg
// handshake), so a host that waits for it keeps the kit's rule (a load before the input beat
// that completes its n_eff).  Fields narrower than 32 bits take the low bits (signed ones are
// two's complement: the upper bits are ignored); an address outside the map answers SLVERR.
module ifproc_axil_top import ifproc_cfg_pkg::*, ifproc_rtl_pkg::*; #(
  parameter int AXIL_AW = 16
) (
  input  logic                                clk,
  input  logic                                rst,
  input  logic [IDX_W-1:0]                    start_sample,
  output logic                                ready,
  input  logic                                s_adc_tvalid,
  output logic                                s_adc_tready,
  input  logic [N_STREAMS*2*ADC_BITS-1:0]     s_adc_tdata,
  // AXI4-Lite slave
  input  logic [AXIL_AW-1:0]                  s_axil_awaddr,
  /* verilator lint_off UNUSEDSIGNAL */  // protection and strobes: whole registers, any access
  input  logic [2:0]                          s_axil_awprot,
  input  logic                                s_axil_awvalid,
  output logic                                s_axil_awready,
  input  logic [31:0]                         s_axil_wdata,
  input  logic [3:0]                          s_axil_wstrb,
  input  logic                                s_axil_wvalid,
  output logic                                s_axil_wready,
  output logic [1:0]                          s_axil_bresp,
  output logic                                s_axil_bvalid,
  input  logic                                s_axil_bready,
  input  logic [AXIL_AW-1:0]                  s_axil_araddr,
  input  logic [2:0]                          s_axil_arprot,
  /* verilator lint_on UNUSEDSIGNAL */
  input  logic                                s_axil_arvalid,
  output logic                                s_axil_arready,
  output logic [31:0]                         s_axil_rdata,
  output logic [1:0]                          s_axil_rresp,
  output logic                                s_axil_rvalid,
  input  logic                                s_axil_rready,
  output logic                                m_out_tvalid,
  output logic [IDX_W-1:0]                    m_out_n,
  output logic [N_BEAMS*2*BEAM_BITS-1:0]      m_beam_tdata,
  output logic [N_PATHS*2*FIR_BITS-1:0]       m_fir_tdata,
  output logic [N_PATHS*2*COEFF_BITS-1:0]     m_coeff_tdata,
  output logic [N_PATHS*2*PRODUCT_BITS-1:0]   m_product_tdata,
  output logic [N_PATHS*64-1:0]               m_resampler_tdata,
  output logic [N_PATHS*SAT_W-1:0]            sat_fir,
  output logic [N_PATHS*SAT_W-1:0]            sat_coeff,
  output logic [N_PATHS*SAT_W-1:0]            sat_product,
  output logic [N_BEAMS*SAT_W-1:0]            sat_beam,
  output logic                                err_late_load
);
  localparam logic [31:0] REGMAP_ID = 32'h1f0c_0001;  // the map's identity and version 1
  localparam int PATH_BASE = 'h100;
  localparam int PATH_STRIDE = 'h40;
  localparam int R_ID = 'h0, R_STATUS = 'h4, R_N_PATHS = 'h8;
  localparam int F_DNEFF_LO = 0, F_DNEFF_HI = 1, F_TAU0 = 2, F_TAU1 = 3, F_CNEFF_LO = 4, F_CNEFF_HI = 5;
  localparam int F_A0 = 6, F_A1 = 7, F_B0 = 8, F_B1 = 9, F_COMMIT_DELAY = 12, F_COMMIT_COEFF = 13;
  localparam int N_FIELDS = 10;  // the shadow registers of a path (fields 0 .. 9)
  initial begin
    if (PATH_BASE + N_PATHS * PATH_STRIDE > (1 << AXIL_AW)) $fatal(1, "AXIL_AW too narrow for N_PATHS");
  end

  // shadow registers, sh[p][f]
  logic [31:0] sh [0:N_PATHS-1][0:N_FIELDS-1];

  // an address: in the map's fixed part, or path p's field f
  function automatic logic in_paths(input logic [AXIL_AW-1:0] a);
    return a >= AXIL_AW'(PATH_BASE) && a < AXIL_AW'(PATH_BASE + N_PATHS * PATH_STRIDE);
  endfunction
  function automatic int path_of(input logic [AXIL_AW-1:0] a);
    return (int'(a) - PATH_BASE) / PATH_STRIDE;
  endfunction
  /* verilator lint_off UNUSEDSIGNAL */  // the field is the address's bits 5:2
  function automatic int field_of(input logic [AXIL_AW-1:0] a);
    return int'(a[5:2]);
  endfunction
  /* verilator lint_on UNUSEDSIGNAL */

  // -- the load on its way to the datapath ------------------------------------------------------
  logic commit_valid, commit_kind, s_reg_tready;
  logic [PATH_AW-1:0] commit_path;
  logic [REG_W-1:0] commit_word;

  // -- writes: AW and W together, one at a time ----------------------------------------------------
  logic wr;
  logic [1:0] bresp;
  assign wr = s_axil_awvalid && s_axil_wvalid && !s_axil_bvalid && !commit_valid;
  assign s_axil_awready = wr;
  assign s_axil_wready = wr;
  assign s_axil_bresp = bresp;

  always @(posedge clk) begin
    if (rst) begin
      s_axil_bvalid <= 1'b0;
      commit_valid <= 1'b0;
    end else begin
      if (s_axil_bvalid && s_axil_bready) s_axil_bvalid <= 1'b0;
      if (commit_valid && s_reg_tready) begin  // taken: now the host may go on
        commit_valid <= 1'b0;
        s_axil_bvalid <= 1'b1;
      end
      if (wr) begin
        bresp <= 2'b00;
        if (!in_paths(s_axil_awaddr) || field_of(s_axil_awaddr) >= F_COMMIT_COEFF + 1
            || (field_of(s_axil_awaddr) >= N_FIELDS && field_of(s_axil_awaddr) < F_COMMIT_DELAY)) begin
          bresp <= 2'b10;  // SLVERR: read-only or unmapped
          s_axil_bvalid <= 1'b1;
        end else if (field_of(s_axil_awaddr) < N_FIELDS) begin
          sh[path_of(s_axil_awaddr)][field_of(s_axil_awaddr)] <= s_axil_wdata;
          s_axil_bvalid <= 1'b1;
        end else begin  // a commit: the path's shadow as one load word in the exported layout
          commit_valid <= 1'b1;
          commit_path <= PATH_AW'(path_of(s_axil_awaddr));
          commit_kind <= field_of(s_axil_awaddr) == F_COMMIT_COEFF;
          commit_word <= '0;
          if (field_of(s_axil_awaddr) == F_COMMIT_COEFF) begin
            commit_word[COEFF_N_EFF_LSB +: NEFF_BITS] <= {sh[path_of(s_axil_awaddr)][F_CNEFF_HI], sh[path_of(s_axil_awaddr)][F_CNEFF_LO]};
            commit_word[COEFF_A0_LSB +: COEFF_REG_BITS] <= sh[path_of(s_axil_awaddr)][F_A0][COEFF_REG_BITS-1:0];
            commit_word[COEFF_A1_LSB +: COEFF_SLOPE_BITS] <= sh[path_of(s_axil_awaddr)][F_A1][COEFF_SLOPE_BITS-1:0];
            commit_word[COEFF_B0_LSB +: COEFF_REG_BITS] <= sh[path_of(s_axil_awaddr)][F_B0][COEFF_REG_BITS-1:0];
            commit_word[COEFF_B1_LSB +: COEFF_SLOPE_BITS] <= sh[path_of(s_axil_awaddr)][F_B1][COEFF_SLOPE_BITS-1:0];
          end else begin
            commit_word[DELAY_N_EFF_LSB +: NEFF_BITS] <= {sh[path_of(s_axil_awaddr)][F_DNEFF_HI], sh[path_of(s_axil_awaddr)][F_DNEFF_LO]};
            commit_word[DELAY_TAU0_LSB +: TAU0_BITS] <= sh[path_of(s_axil_awaddr)][F_TAU0][TAU0_BITS-1:0];
            commit_word[DELAY_TAU1_LSB +: TAU1_BITS] <= sh[path_of(s_axil_awaddr)][F_TAU1][TAU1_BITS-1:0];
          end
        end
      end
    end
  end

  // -- reads ----------------------------------------------------------------------------------------
  assign s_axil_arready = !s_axil_rvalid;
  always @(posedge clk) begin
    if (rst) begin
      s_axil_rvalid <= 1'b0;
    end else if (s_axil_rvalid) begin
      if (s_axil_rready) s_axil_rvalid <= 1'b0;
    end else if (s_axil_arvalid) begin
      s_axil_rvalid <= 1'b1;
      s_axil_rresp <= 2'b00;
      s_axil_rdata <= '0;
      if (s_axil_araddr == AXIL_AW'(R_ID)) s_axil_rdata <= REGMAP_ID;
      else if (s_axil_araddr == AXIL_AW'(R_STATUS)) s_axil_rdata <= {29'd0, ready, err_late_load, commit_valid};
      else if (s_axil_araddr == AXIL_AW'(R_N_PATHS)) s_axil_rdata <= 32'(N_PATHS);
      else if (in_paths(s_axil_araddr) && field_of(s_axil_araddr) < N_FIELDS)
        s_axil_rdata <= sh[path_of(s_axil_araddr)][field_of(s_axil_araddr)];
      else s_axil_rresp <= 2'b10;
    end
  end

  ifproc_top u_top (
    .clk(clk), .rst(rst), .start_sample(start_sample), .ready(ready),
    .s_adc_tvalid(s_adc_tvalid), .s_adc_tready(s_adc_tready), .s_adc_tdata(s_adc_tdata),
    .s_reg_tvalid(commit_valid), .s_reg_tready(s_reg_tready), .s_reg_kind(commit_kind),
    .s_reg_path(commit_path), .s_reg_tdata(commit_word),
    .m_out_tvalid(m_out_tvalid), .m_out_n(m_out_n), .m_beam_tdata(m_beam_tdata), .m_fir_tdata(m_fir_tdata),
    .m_coeff_tdata(m_coeff_tdata), .m_product_tdata(m_product_tdata),
    .m_resampler_tdata(m_resampler_tdata),
    .sat_fir(sat_fir), .sat_coeff(sat_coeff), .sat_product(sat_product), .sat_beam(sat_beam),
    .err_late_load(err_late_load)
  );
endmodule : ifproc_axil_top
