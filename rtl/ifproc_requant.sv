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
  localparam logic signed [CW-1:0] LO = (OVF == O_SAT_SYM) ? -HI : -(ONE <<< (OUT_W - 1));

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
          Q_TRN: up = 1'b0;
          Q_TRN_ZERO: up = neg && r_nz;
          Q_RND: up = r_ge_h;
          Q_RND_ZERO: up = r_gt_h || (r_eq_h && neg);
          Q_RND_INF: up = r_gt_h || (r_eq_h && !neg);
          Q_RND_MIN_INF: up = r_gt_h;
          default: up = r_gt_h || (r_eq_h && q[0]);  // Q_RND_CONV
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
  assign sat = over || under;
  always @* begin
    if (!sat || OVF == O_WRAP) y = xc[OUT_W-1:0];  // WRAP keeps the low OUT_W bits
    else if (OVF == O_SAT_ZERO) y = '0;
    else y = over ? HI[OUT_W-1:0] : LO[OUT_W-1:0];  // SAT, SAT_SYM
  end
endmodule : ifproc_requant
