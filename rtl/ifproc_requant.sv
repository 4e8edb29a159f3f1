// ifproc_requant: one requantization (docs/fixed-point.md section 1), combinational.
//
// The exact value v (IN_W bits, two's complement, F_in fractional bits) becomes a code of the
// signed format s<OUT_W>.<F_out>, SHIFT = F_in - F_out: first quantization (QUANT, an
// ifproc_cfg_pkg Q_* code), then overflow (OVF, an O_* code).  sat flags the saturation event
// (the quantized value was outside the range, whatever the overflow mode).  Every point of the
// datapath has a signed output format (configuration validation), so only signed is built.
module ifproc_requant import ifproc_cfg_pkg::*; #(
  parameter int IN_W = 32,
  parameter int SHIFT = 0,
  parameter int OUT_W = 16,
  parameter int QUANT = 6,
  parameter int OVF = 0
) (
  input  logic signed [IN_W-1:0]  v,
  output logic signed [OUT_W-1:0] y,
  output logic                    sat
);
  // v sign-extended so that it has at least SHIFT + 1 bits: q = v >> SHIFT and r = the SHIFT
  // bits dropped exist even when SHIFT >= IN_W.
  localparam int VW = (SHIFT > 0 && SHIFT + 1 > IN_W) ? SHIFT + 1 : IN_W;
  // The quantized value: q (VW - SHIFT bits) plus the rounding bit, or v scaled up exactly.
  localparam int XW = (SHIFT > 0) ? VW - SHIFT + 1 : IN_W - SHIFT;
  // Compare width: both x and the output range fit with a sign bit to spare.
  localparam int CW = (XW > OUT_W ? XW : OUT_W) + 1;
  localparam logic signed [CW-1:0] ONE = 1;
  localparam logic signed [CW-1:0] HI = (ONE <<< (OUT_W - 1)) - ONE;
  localparam logic signed [CW-1:0] MIN = -(ONE <<< (OUT_W - 1));
`ifdef IFPROC_INJECT_OVF_CODES_DOCS
  // mutant: the overflow modes numbered SAT, SAT_SYM, SAT_ZERO, WRAP (codes 1 and 2 swapped)
  localparam int OVF_M = (OVF == O_SAT_ZERO) ? O_SAT_SYM : (OVF == O_SAT_SYM) ? O_SAT_ZERO : OVF;
`else
  localparam int OVF_M = OVF;
`endif
`ifdef IFPROC_INJECT_SAT_SYM_LOW
  localparam logic signed [CW-1:0] LO = MIN;  // mutant: SAT_SYM's low bound -2**(B-1), not -hi
`else
  localparam logic signed [CW-1:0] LO = (OVF_M == O_SAT_SYM) ? -HI : MIN;
`endif

  logic signed [VW-1:0] ve;
  logic signed [XW-1:0] x;
  assign ve = v;

  generate
    if (SHIFT > 0) begin : g_drop
      logic signed [XW-2:0] q;  // v >> SHIFT has VW - SHIFT significant bits
      logic [SHIFT-1:0] r, r_below_half;
      logic neg, r_nz, r_ge_h, r_eq_h, r_gt_h, up;
      assign q = (XW - 1)'(ve >>> SHIFT);
      assign r = ve[SHIFT-1:0];
      assign r_below_half = r << 1;  // r without its top bit (the weight of h = 2**(SHIFT-1))
      assign neg = ve[VW-1];
      assign r_nz = r != 0;
      assign r_ge_h = r[SHIFT-1];
      assign r_eq_h = r[SHIFT-1] && r_below_half == 0;
      assign r_gt_h = r[SHIFT-1] && r_below_half != 0;
      always @* begin
        case (QUANT)
`ifdef IFPROC_INJECT_TRN_ROUNDS
          Q_TRN: up = r_ge_h;  // mutant: TRN rounds
`else
          Q_TRN: up = 1'b0;
`endif
`ifdef IFPROC_INJECT_TRN_ZERO_FLOORS
          Q_TRN_ZERO: up = 1'b0;  // mutant: TRN_ZERO floors negative values
`else
          Q_TRN_ZERO: up = neg && r_nz;
`endif
`ifdef IFPROC_INJECT_RND_TIES_DOWN
          Q_RND: up = r_gt_h;  // mutant: RND's ties go down
`else
          Q_RND: up = r_ge_h;
`endif
`ifdef IFPROC_INJECT_RND_ZERO_TIES_SIGN
          Q_RND_ZERO: up = r_gt_h || (r_eq_h && !neg);  // mutant: ties away from zero
`else
          Q_RND_ZERO: up = r_gt_h || (r_eq_h && neg);
`endif
`ifdef IFPROC_INJECT_RND_INF_TIES_SIGN
          Q_RND_INF: up = r_gt_h || (r_eq_h && neg);  // mutant: ties toward zero
`else
          Q_RND_INF: up = r_gt_h || (r_eq_h && !neg);
`endif
`ifdef IFPROC_INJECT_RND_MIN_INF_TIES_UP
          Q_RND_MIN_INF: up = r_ge_h;  // mutant: ties up
`else
          Q_RND_MIN_INF: up = r_gt_h;
`endif
`ifdef IFPROC_INJECT_RND_CONV_TIES_ODD
          default: up = r_gt_h || (r_eq_h && !q[0]);  // mutant: ties to odd
`else
          default: up = r_gt_h || (r_eq_h && q[0]);  // Q_RND_CONV
`endif
        endcase
      end
      assign x = XW'(q) + XW'(up);
    end else begin : g_exact
      assign x = XW'(ve) <<< (-SHIFT);
    end
  endgenerate

  logic signed [CW-1:0] xc;
  logic over, under;
  assign xc = CW'(x);
  assign over = xc > HI;
  assign under = xc < LO;
  logic out;
  assign out = over || under;
`ifdef IFPROC_INJECT_WRAP_UNCOUNTED
  assign sat = out && OVF_M != O_WRAP;  // mutant: WRAP's events not counted
`elsif IFPROC_INJECT_SAT_SYM_MIN_UNCOUNTED
  assign sat = out && !(OVF_M == O_SAT_SYM && xc == MIN);  // mutant: the most negative code clamped, not counted
`else
  assign sat = out;
`endif
  always @* begin
`ifdef IFPROC_INJECT_WRAP_SATURATES
    if (!out) y = xc[OUT_W-1:0];  // mutant: WRAP clamps as SAT does
`else
    if (!out || OVF_M == O_WRAP) y = xc[OUT_W-1:0];  // WRAP keeps the low OUT_W bits
`endif
`ifndef IFPROC_INJECT_SAT_ZERO_CLAMPS  // the mutant clamps SAT_ZERO's values as SAT does
    else if (OVF_M == O_SAT_ZERO) y = '0;
`endif
    else y = over ? HI[OUT_W-1:0] : LO[OUT_W-1:0];  // SAT, SAT_SYM
  end
endmodule : ifproc_requant
