-- ifproc_loadproc: turns a delay load into the resampler's stepping state (docs/fixed-point.md
-- section 4), with one shared sequential divider; the VHDL twin of ../ifproc_loadproc.sv, whose
-- header gives the arithmetic.  7 divisions (8 with init), each one cycle per significant bit.
library ieee;
use ieee.std_logic_1164.all;
use ieee.numeric_std.all;
use work.ifproc_cfg_pkg.all;
use work.ifproc_math_pkg.all;
use work.ifproc_rtl_pkg.all;
use work.ifproc_inject_pkg.all;

entity ifproc_loadproc is
  generic (
    INJECT : natural := 0  -- injected bugs (ifproc_inject_pkg), 0 in the reference RTL
  );
  port (
    clk     : in  std_logic;
    rst     : in  std_logic;
    start   : in  std_logic;
    init    : in  std_logic;
    n_eff   : in  unsigned(IDX_W - 1 downto 0);
    tau0    : in  unsigned(TAU0_BITS - 1 downto 0);
    tau1    : in  signed(TAU1_BITS - 1 downto 0);
    done    : out std_logic := '0';
    m       : out signed(IDX_W - 1 downto 0) := (others => '0');
    phase   : out unsigned(PH_W - 1 downto 0) := (others => '0');
    rem_o   : out unsigned(REM_W - 1 downto 0) := (others => '0');
    tau1_lo : out unsigned(RS_W - 1 downto 0) := (others => '0');
    -- for the resampler tap: tau0 (the delay register at n_eff) and tau1 >> rate_shift, 32 bits
    tau_0      : out signed(31 downto 0);
    tau1_whole : out signed(31 downto 0);
    dm0     : out signed(IDX_W - 1 downto 0) := (others => '0');
    dm1     : out signed(IDX_W - 1 downto 0) := (others => '0');
    dph0    : out unsigned(PH_W - 1 downto 0) := (others => '0');
    dph1    : out unsigned(PH_W - 1 downto 0) := (others => '0');
    drem0   : out unsigned(REM_W - 1 downto 0) := (others => '0');
    drem1   : out unsigned(REM_W - 1 downto 0) := (others => '0');
    q0      : out unsigned(IDX_W - 1 downto 0);
    r0      : out unsigned(IDX_W - 1 downto 0);
    t0      : out unsigned(CT_W - 1 downto 0) := (others => '0')
  );
end entity ifproc_loadproc;

architecture rtl of ifproc_loadproc is
  constant DW : integer := 32;
  constant RNUM : signed(63 downto 0) := to_signed(R_NUM, 64);
  constant RDEN : signed(63 downto 0) := to_signed(R_DEN, 64);
  constant NPH : signed(63 downto 0) := to_signed(FIR_N_PHASES, 64);
  function position_tie_offset return integer is
  begin
    if injected(INJECT, INJ_POSITION_TIES_DOWN) then
      return 1;
    end if;
    return 0;
  end function;
  constant TIE_OFFSET : integer := position_tie_offset;
  constant S : signed(63 downto 0) := shift_left(RDEN, DELAY_FRAC_BITS);
  constant LOW_MASK : signed(63 downto 0) := shift_left(to_signed(1, 64), DELAY_FRAC_BITS + 1) - 1;
  constant RS_MASK : signed(63 downto 0) := shift_left(to_signed(1, 64), DELAY_RATE_SHIFT) - 1;

  type state_t is (IDLE, S_Q, S_U, S_W, S_D0, S_DM0, S_D1, S_DM1, S_T, S_DONE);
  signal st : state_t := IDLE;
  signal issued, is_init : std_logic := '0';
  signal n_reg, tau0_reg, tau1_reg, q, r, u, qd : signed(63 downto 0) := (others => '0');

  signal div_start, div_done : std_logic;
  signal div_a, div_q : signed(63 downto 0);
  signal div_d, div_r : unsigned(DW - 1 downto 0);

  -- The values the states divide (combinational from the registers of the states before).
  signal e, num, tau1_hi, d_c, div_r64 : signed(63 downto 0);
begin
  u_div : entity work.ifproc_floordiv
    generic map (W => 64, DW => DW)
    port map (
      clk => clk, rst => rst, start => div_start, dividend => div_a, divisor => div_d,
      done => div_done, quotient => div_q, remainder => div_r
    );

  e <= shift_left(r, DELAY_FRAC_BITS) - mul64(RDEN, tau0_reg);
  num <= shift_left(mul64(e, NPH), 1) + S - TIE_OFFSET;  -- the catalogue's POSITION_TIES_DOWN: ties rounded down
  tau1_hi <= shift_right(tau1_reg, DELAY_RATE_SHIFT);
  d_c <= shift_left(mul64(shift_left(RNUM, DELAY_FRAC_BITS) - mul64(RDEN, tau1_hi + 1), NPH), 1) when st = S_D1
    else shift_left(mul64(shift_left(RNUM, DELAY_FRAC_BITS) - mul64(RDEN, tau1_hi), NPH), 1);
  div_r64 <= signed(resize(div_r, 64));

  process (all)
  begin
    div_a <= (others => '0');
    div_d <= to_unsigned(R_DEN, DW);
    case st is
      when S_Q => div_a <= mul64(n_reg, RNUM);
      when S_U => div_a <= shift_right(num, DELAY_FRAC_BITS + 1);
      when S_W => div_a <= u; div_d <= to_unsigned(FIR_N_PHASES, DW);
      when S_D0 | S_D1 => div_a <= shift_right(d_c, DELAY_FRAC_BITS + 1);
      when S_DM0 | S_DM1 => div_a <= qd; div_d <= to_unsigned(FIR_N_PHASES, DW);
      when S_T => div_a <= n_reg; div_d <= to_unsigned(COEFF_PERIOD, DW);
      when others => null;
    end case;
  end process;
  div_start <= '1' when st /= IDLE and st /= S_DONE and issued = '0' else '0';

  process (clk)
    variable low : signed(63 downto 0);
  begin
    if rising_edge(clk) then
      done <= '0';
      if rst = '1' then
        st <= IDLE;
        issued <= '0';
      elsif st = IDLE then
        if start = '1' then
          n_reg <= signed(n_eff);
          tau0_reg <= signed(resize(tau0, 64));
          tau1_reg <= resize(tau1, 64);
          is_init <= init;
          tau1_lo <= resize(unsigned(resize(tau1, 64) and RS_MASK), RS_W);
          st <= S_Q;
        end if;
      elsif st = S_DONE then
        done <= '1';
        st <= IDLE;
      elsif issued = '0' then
        issued <= '1';
      elsif div_done = '1' then
        issued <= '0';
        case st is
          when S_Q =>
            q <= div_q;
            r <= div_r64;
            st <= S_U;
          when S_U =>
            u <= div_q;
            low := shift_left(div_r64, DELAY_FRAC_BITS + 1) + (num and LOW_MASK);
            rem_o <= unsigned(low(REM_W - 1 downto 0));
            st <= S_W;
          when S_W =>
            m <= q + div_q;
            phase <= resize(div_r, PH_W);
            st <= S_D0;
          when S_D0 | S_D1 =>
            qd <= div_q;
            low := shift_left(div_r64, DELAY_FRAC_BITS + 1) + (d_c and LOW_MASK);
            if st = S_D0 then
              drem0 <= unsigned(low(REM_W - 1 downto 0));
              st <= S_DM0;
            else
              drem1 <= unsigned(low(REM_W - 1 downto 0));
              st <= S_DM1;
            end if;
          when S_DM0 =>
            dm0 <= div_q;
            dph0 <= resize(div_r, PH_W);
            st <= S_D1;
          when S_DM1 =>
            dm1 <= div_q;
            dph1 <= resize(div_r, PH_W);
            if is_init = '1' then
              st <= S_T;
            else
              st <= S_DONE;
            end if;
          when S_T =>
            t0 <= resize(div_r, CT_W);
            st <= S_DONE;
          when others =>
            st <= IDLE;
        end case;
      end if;
    end if;
  end process;
  tau_0 <= tau0_reg(31 downto 0);
  tau1_whole <= tau1_hi(31 downto 0);
  q0 <= unsigned(q);
  r0 <= unsigned(r);
end architecture rtl;
