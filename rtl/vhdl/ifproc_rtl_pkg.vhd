-- ifproc_rtl_pkg: the widths the VHDL reference RTL derives from the exported configuration
-- package, as ../ifproc_rtl_pkg.sv does for the SystemVerilog one (docs/fixed-point.md section 9
-- gives the bounds; each width keeps one bit of margin over them).
--
-- ifproc_math_pkg holds the two functions the widths need: a package's constants can call only
-- functions whose bodies are elaborated before it, so they live in a package of their own.
library ieee;
use ieee.std_logic_1164.all;
use ieee.numeric_std.all;

package ifproc_math_pkg is
  function max2(a, b : integer) return integer;
  -- ceil(log2(n)), 0 for n <= 1 (SystemVerilog's $clog2)
  function clog2(n : natural) return natural;
  -- the low 64 bits of a product, as a 64-bit SystemVerilog multiply keeps them
  function mul64(a, b : signed(63 downto 0)) return signed;
  -- a * b exactly (a'length + b'length bits), from integer products of b's chunks where a is
  -- narrow enough: numeric_std's "*" is a loop over bits that a simulator runs some 30 times
  -- slower, and the FIR and the complex multiply are the RTL's inner loop
  function mul(a, b : signed) return signed;
end package ifproc_math_pkg;

package body ifproc_math_pkg is
  function max2(a, b : integer) return integer is
  begin
    if a > b then
      return a;
    end if;
    return b;
  end function;

  function clog2(n : natural) return natural is
    variable bits : natural := 0;
    variable reach : natural := 1;
  begin
    while reach < n loop
      bits := bits + 1;
      reach := reach * 2;
    end loop;
    return bits;
  end function;

  function mul64(a, b : signed(63 downto 0)) return signed is
    variable p : signed(127 downto 0);
  begin
    p := a * b;
    return p(63 downto 0);
  end function;
  function mul(a, b : signed) return signed is
    constant LA : natural := a'length;
    constant LB : natural := b'length;
    constant K : integer := 30 - LA;  -- chunk bits: |a| * 2**K <= 2**29
    constant N_LO : integer := (LB - 1) / max2(K, 1);  -- unsigned K-bit chunks below the top one
    constant TOP : integer := LB - N_LO * K;  -- bits of the signed top chunk, 1 .. K
    variable bn : signed(LB - 1 downto 0);
    variable p : signed(LA + LB - 1 downto 0);
    variable ai : integer;
  begin
    if K < 1 then
      return a * b;
    end if;
    bn := b;
    ai := to_integer(a);
    p := shift_left(resize(to_signed(ai * to_integer(bn(LB - 1 downto N_LO * K)), LA + TOP), LA + LB), N_LO * K);
    for c in 0 to N_LO - 1 loop
      p := p + shift_left(resize(to_signed(ai * to_integer(unsigned(bn(c * K + K - 1 downto c * K))), LA + K + 1),
                                 LA + LB), c * K);
    end loop;
    return p;
  end function;
end package body ifproc_math_pkg;

-- ifproc_inject_pkg: the injected bugs of the mutation catalogue (tests/rtl/mutants.py) that the
-- VHDL twin carries: bits of the INJECT mask that ifproc_top builds from its IFPROC_INJECT_<NAME>
-- generics (the kit's `--define` under GHDL) and hands down; 0, the default, is the reference RTL.
library ieee;
use ieee.std_logic_1164.all;

package ifproc_inject_pkg is
  constant INJ_OVF_CODES_DOCS : natural := 1;  -- overflow codes numbered SAT, SAT_SYM, SAT_ZERO, WRAP
  constant INJ_SAT_SYM_LOW : natural := 2;  -- SAT_SYM's low bound -2**(B-1), not -hi
  constant INJ_RND_CONV_TIES_ODD : natural := 4;  -- RND_CONV's ties to odd
  constant INJ_COEFF_SLOPE_LATE : natural := 8;  -- the slope starts one sample late
  constant INJ_POSITION_TIES_DOWN : natural := 16;  -- position ties rounded down
  function injected(mask, bug : natural) return boolean;
end package ifproc_inject_pkg;

package body ifproc_inject_pkg is
  function injected(mask, bug : natural) return boolean is
  begin
    return (mask / bug) mod 2 = 1;
  end function;
end package body ifproc_inject_pkg;

library ieee;
use ieee.std_logic_1164.all;
use ieee.numeric_std.all;
use work.ifproc_cfg_pkg.all;
use work.ifproc_math_pkg.all;

package ifproc_rtl_pkg is
  -- Sample indices n, m and n_eff: absolute, below 2**53; m is signed (P(n) < 0 early in a run).
  constant IDX_W : integer := 64;

  -- Input history per stream: the FIR window of output n reaches back at most
  -- 2**DELAY_INT_BITS + 10 input samples from the newest one, q(n) + 5.
  constant HIST_AW : integer := clog2(2 ** DELAY_INT_BITS + 11);
  constant HIST_DEPTH : integer := 2 ** HIST_AW;

  -- Resampler stepping state (section 4): phase in [0, n_phases), rem in [0, 2S), tacc and
  -- tau1_lo in [0, 2**rate_shift).  2S = R_DEN * 2**(frac_bits + 1) may pass 2**31: its width
  -- is clog2(R_DEN) + frac_bits + 1, and it is built as a vector.
  constant PH_W : integer := max2(clog2(FIR_N_PHASES), 1);
  constant REM_W : integer := clog2(R_DEN) + DELAY_FRAC_BITS + 1;
  constant RS_W : integer := max2(DELAY_RATE_SHIFT, 1);
  constant TWO_S : unsigned(REM_W downto 0) := shift_left(to_unsigned(R_DEN, REM_W + 1), DELAY_FRAC_BITS + 1);

  -- Full-precision values in front of each requantization point (sections 5-8).
  constant FIR_ACC_W : integer := ADC_BITS + FIR_TAP_BITS + 3;
  constant CT_W : integer := max2(clog2(COEFF_PERIOD), 1);  -- t = n mod COEFF_PERIOD
  constant COEFF_ACC_W : integer := max2(COEFF_REG_BITS + COEFF_SLOPE_SHIFT, COEFF_SLOPE_BITS + CT_W) + 2;
  constant PRODUCT_ACC_W : integer := FIR_BITS + COEFF_BITS + 1;
  constant BEAM_ACC_W : integer := PRODUCT_BITS + clog2(MAX_SUBSET + 1) + 1;

  -- Register-load bus: one word of the wider kind; path index.
  constant REG_W : integer := max2(DELAY_WORD_BITS, COEFF_WORD_BITS);
  constant PATH_AW : integer := max2(clog2(N_PATHS), 1);

  -- Saturation counters, per path and point (fir, coeff, product) and per beam.
  constant SAT_W : integer := 48;
end package ifproc_rtl_pkg;
