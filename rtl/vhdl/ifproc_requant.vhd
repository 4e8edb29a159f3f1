-- ifproc_requant: one requantization (docs/fixed-point.md section 1), combinational; the VHDL twin
-- of ../ifproc_requant.sv.
--
-- The exact value v (IN_W bits, two's complement, F_in fractional bits) becomes a code of the
-- signed format s<OUT_W>.<F_out>, SHIFT = F_in - F_out: first quantization (QUANT, an
-- ifproc_cfg_pkg Q_* code), then overflow (OVF, an O_* code).  sat flags the saturation event
-- (the quantized value was outside the range, whatever the overflow mode).
library ieee;
use ieee.std_logic_1164.all;
use ieee.numeric_std.all;
use work.ifproc_cfg_pkg.all;
use work.ifproc_math_pkg.all;
use work.ifproc_inject_pkg.all;

entity ifproc_requant is
  generic (
    IN_W  : integer := 32;
    SHIFT : integer := 0;
    OUT_W : integer := 16;
    QUANT : integer := 6;
    OVF   : integer := 0;
    INJECT : natural := 0  -- injected bugs (ifproc_inject_pkg), 0 in the reference RTL
  );
  port (
    v   : in  signed(IN_W - 1 downto 0);
    y   : out signed(OUT_W - 1 downto 0);
    sat : out std_logic
  );
end entity ifproc_requant;

architecture rtl of ifproc_requant is
  function pick(c : boolean; a, b : integer) return integer is
  begin
    if c then
      return a;
    end if;
    return b;
  end function;
  -- v sign-extended so that it has at least SHIFT + 1 bits: q = v >> SHIFT and r = the SHIFT
  -- bits dropped exist even when SHIFT >= IN_W.
  constant VW : integer := pick(SHIFT > 0 and SHIFT + 1 > IN_W, SHIFT + 1, IN_W);
  -- The quantized value: q (VW - SHIFT bits) plus the rounding bit, or v scaled up exactly.
  constant XW : integer := pick(SHIFT > 0, VW - SHIFT + 1, IN_W - SHIFT);
  -- Compare width: both x and the output range fit with a sign bit to spare.
  constant CW : integer := max2(XW, OUT_W) + 1;

  function hi_code return signed is  -- 2**(OUT_W-1) - 1
    variable h : signed(CW - 1 downto 0) := (others => '0');
  begin
    h(OUT_W - 2 downto 0) := (others => '1');
    return h;
  end function;
  constant HI : signed(CW - 1 downto 0) := hi_code;
  -- the overflow mode as built: the catalogue's OVF_CODES_DOCS swaps codes 1 and 2
  constant OVF_M : integer := pick(injected(INJECT, INJ_OVF_CODES_DOCS) and OVF = O_SAT_ZERO, O_SAT_SYM,
                                   pick(injected(INJECT, INJ_OVF_CODES_DOCS) and OVF = O_SAT_SYM, O_SAT_ZERO, OVF));
  function lo_code return signed is  -- -(2**(OUT_W-1)), or -HI for SAT_SYM
    variable l : signed(CW - 1 downto 0) := (others => '1');
  begin
    if OVF_M = O_SAT_SYM and not injected(INJECT, INJ_SAT_SYM_LOW) then
      return -HI;
    end if;
    l(OUT_W - 2 downto 0) := (others => '0');
    return l;
  end function;
  constant LO : signed(CW - 1 downto 0) := lo_code;

  signal x : signed(XW - 1 downto 0);
begin
  g_drop : if SHIFT > 0 generate
    process (v)
      variable ve : signed(VW - 1 downto 0);
      variable q : signed(XW - 2 downto 0);  -- v >> SHIFT has VW - SHIFT significant bits
      variable r, r_below_half : unsigned(SHIFT - 1 downto 0);
      variable neg, r_nz, r_ge_h, r_eq_h, r_gt_h, up : boolean;
    begin
      ve := resize(v, VW);
      q := ve(VW - 1 downto SHIFT);
      r := unsigned(ve(SHIFT - 1 downto 0));
      r_below_half := shift_left(r, 1);  -- r without its top bit (the weight of h = 2**(SHIFT-1))
      neg := ve(VW - 1) = '1';
      r_nz := r /= 0;
      r_ge_h := r(SHIFT - 1) = '1';
      r_eq_h := r_ge_h and r_below_half = 0;
      r_gt_h := r_ge_h and r_below_half /= 0;
      if QUANT = Q_TRN then
        up := false;
      elsif QUANT = Q_TRN_ZERO then
        up := neg and r_nz;
      elsif QUANT = Q_RND then
        up := r_ge_h;
      elsif QUANT = Q_RND_ZERO then
        up := r_gt_h or (r_eq_h and neg);
      elsif QUANT = Q_RND_INF then
        up := r_gt_h or (r_eq_h and not neg);
      elsif QUANT = Q_RND_MIN_INF then
        up := r_gt_h;
      else  -- Q_RND_CONV
        up := r_gt_h or (r_eq_h and (q(0) = '1') /= injected(INJECT, INJ_RND_CONV_TIES_ODD));
      end if;
      if up then
        x <= resize(q, XW) + 1;
      else
        x <= resize(q, XW);
      end if;
    end process;
  end generate;

  g_exact : if SHIFT <= 0 generate
    x <= shift_left(resize(v, XW), -SHIFT);
  end generate;

  process (x)
    variable xc : signed(CW - 1 downto 0);
    variable over, under : boolean;
  begin
    xc := resize(x, CW);
    over := xc > HI;
    under := xc < LO;
    if over or under then
      sat <= '1';
    else
      sat <= '0';
    end if;
    if not (over or under) or OVF_M = O_WRAP then
      y <= xc(OUT_W - 1 downto 0);  -- WRAP keeps the low OUT_W bits
    elsif OVF_M = O_SAT_ZERO then
      y <= (others => '0');
    elsif over then  -- SAT, SAT_SYM
      y <= HI(OUT_W - 1 downto 0);
    else
      y <= LO(OUT_W - 1 downto 0);
    end if;
  end process;
end architecture rtl;
