// ifproc_rtl_pkg: the widths the reference RTL derives from the exported configuration package.
//
// ifproc_cfg_pkg (written by `ifproc export --format testbench`) holds the configuration; this
// package turns it into register and intermediate widths (docs/fixed-point.md section 9 gives
// the bounds; each width below keeps one bit of margin over them).
package ifproc_rtl_pkg;
  import ifproc_cfg_pkg::*;

  function automatic int max2(input int a, input int b);
    return a > b ? a : b;
  endfunction

  // Sample indices n, m and n_eff: absolute, below 2**53; m is signed (P(n) < 0 early in a run).
  localparam int IDX_W = 64;

  // Input history per stream: the FIR window of output n reaches back at most
  // 2**DELAY_INT_BITS + 10 input samples from the newest one, q(n) + 5.
  localparam int HIST_AW = $clog2((1 << DELAY_INT_BITS) + 11);
  localparam int HIST_DEPTH = 1 << HIST_AW;

  // Resampler stepping state (section 4): phase in [0, n_phases), rem in [0, 2S), tacc and
  // tau1_lo in [0, 2**rate_shift).
  localparam longint TWO_S = longint'(R_DEN) << (DELAY_FRAC_BITS + 1);  // up to 2**34
  localparam int PH_W = max2($clog2(FIR_N_PHASES), 1);
  localparam int REM_W = $clog2(TWO_S);
  localparam int RS_W = max2(DELAY_RATE_SHIFT, 1);

  // Full-precision values in front of each requantization point (sections 5-8).
  localparam int FIR_ACC_W = ADC_BITS + FIR_TAP_BITS + 3;
  localparam int CT_W = max2($clog2(COEFF_PERIOD), 1);  // t = n mod COEFF_PERIOD
  localparam int COEFF_ACC_W = max2(COEFF_REG_BITS + COEFF_SLOPE_SHIFT, COEFF_SLOPE_BITS + CT_W) + 2;
  localparam int PRODUCT_ACC_W = FIR_BITS + COEFF_BITS + 1;
  localparam int BEAM_ACC_W = PRODUCT_BITS + $clog2(MAX_SUBSET + 1) + 1;

  // Register-load bus: one word of the wider kind; path index.
  localparam int REG_W = max2(DELAY_WORD_BITS, COEFF_WORD_BITS);
  localparam int PATH_AW = max2($clog2(N_PATHS), 1);

  // Saturation counters, per path and point (fir, coeff, product) and per beam.
  localparam int SAT_W = 48;
endpackage : ifproc_rtl_pkg
