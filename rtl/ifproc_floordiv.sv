// ifproc_floordiv: sequential floor division of a signed W-bit dividend by a positive divisor.
//
// quotient = floor(dividend / divisor), remainder = dividend - quotient * divisor in
// [0, divisor): the `floor` and `mod` of docs/fixed-point.md.  One quotient bit per cycle
// (restoring division of the magnitude, its leading zeros skipped): `done` pulses as many cycles
// after `start` as the magnitude has significant bits (at least one), and the results hold until
// the next start.  A negative dividend x is divided as ~x = -x - 1 >= 0, which gives
// the floor without overflow: x = ~q * d + (d - 1 - r) when ~x = q * d + r.
module ifproc_floordiv #(
  parameter int W = 64,
  parameter int DW = 32
) (
  input  logic                clk,
  input  logic                rst,
  input  logic                start,
  input  logic signed [W-1:0] dividend,
  input  logic [DW-1:0]       divisor,
  output logic                done,
  output logic signed [W-1:0] quotient,
  output logic [DW-1:0]       remainder
);
  logic [W-1:0] a, qu;
  logic [DW-1:0] d, r;
  logic neg, running;
  localparam int CW = $clog2(W + 1);
  logic [CW-1:0] left;
  logic [DW:0] shifted;
  logic [W-1:0] mag;
  logic [CW-1:0] sig;  // significant bits of mag

  assign mag = dividend[W-1] ? ~dividend : dividend;
  always @* begin
    sig = 1;
    for (int i = 1; i < W; i++) if (mag[i]) sig = CW'(i + 1);
  end
  assign shifted = {r, a[W-1]};
  assign quotient = neg ? ~qu : qu;
  assign remainder = neg ? d - 1'b1 - r : r;

  always @(posedge clk) begin
    done <= 1'b0;
    if (rst) begin
      running <= 1'b0;
    end else if (start) begin
      neg <= dividend[W-1];
      a <= mag << (CW'(W) - sig);
      d <= divisor;
      r <= '0;
      qu <= '0;
      left <= sig;
      running <= 1'b1;
    end else if (running) begin
      if (shifted >= {1'b0, d}) begin
        r <= DW'(shifted - {1'b0, d});
        qu <= {qu[W-2:0], 1'b1};
      end else begin
        r <= shifted[DW-1:0];
        qu <= {qu[W-2:0], 1'b0};
      end
      a <= a << 1;
      left <= left - 1'b1;
      if (left == 1) begin
        running <= 1'b0;
        done <= 1'b1;
      end
    end
  end
endmodule : ifproc_floordiv
