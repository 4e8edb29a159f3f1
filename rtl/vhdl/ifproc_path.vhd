-- ifproc_path: one signal path (antenna, pol, tuning, beam): its delay and coefficient registers,
-- the resampler position, the FIR, the coefficient and the complex multiply (docs/fixed-point.md
-- sections 3-7); the VHDL twin of ../ifproc_path.sv, whose header describes the pipeline:
--   fire edge:  position (m, phase) and coefficient accumulators of n_next latched; state stepped
--   window:     the top reads x[m - 3 .. m + 4] at `win_m` into `window` (a registered read)
--   stage 1:    FIR sums over the window
--   stage 2:    FIR and coefficient requantized (fir_*, coeff_* and their saturation flags), and
--               the resampler tap of the same n (res_u, res_tau) alongside
--   stage 3:    complex product requantized (prod_*, its flags)
-- The generic COEFF_Q is the coefficient point's quantization, the package's by default:
-- ifproc_top sets it for the injected bug of docs/rtl.md; INJECT carries the other injected bugs
-- (ifproc_inject_pkg) to the requantizations and the slope.
library ieee;
use ieee.std_logic_1164.all;
use ieee.numeric_std.all;
use work.ifproc_cfg_pkg.all;
use work.ifproc_math_pkg.all;
use work.ifproc_rtl_pkg.all;
use work.ifproc_inject_pkg.all;

entity ifproc_path is
  generic (
    COEFF_Q : integer := COEFF_QUANT;  -- the coefficient's quantization (an injected bug changes it)
    INJECT  : natural := 0  -- injected bugs (ifproc_inject_pkg), 0 in the reference RTL
  );
  port (
    clk             : in  std_logic;
    rst             : in  std_logic;
    fire            : in  std_logic;
    n_next          : in  unsigned(IDX_W - 1 downto 0);
    t_next          : in  unsigned(CT_W - 1 downto 0);
    q_next          : in  unsigned(IDX_W - 1 downto 0);  -- q(n_next), for the resampler tap's u
    -- the reset state (all paths at once) and the processed loads (this path's write strobes)
    init_load       : in  std_logic;
    wr_delay        : in  std_logic;
    wr_coeff        : in  std_logic;
    ld_n_eff        : in  unsigned(IDX_W - 1 downto 0);
    ld_m            : in  signed(IDX_W - 1 downto 0);
    ld_phase        : in  unsigned(PH_W - 1 downto 0);
    ld_rem          : in  unsigned(REM_W - 1 downto 0);
    ld_tau1_lo      : in  unsigned(RS_W - 1 downto 0);
    ld_tau0, ld_tau1_hi : in signed(31 downto 0);  -- tau at n_eff; tau1 >> rate_shift
    ld_dm0, ld_dm1  : in  signed(IDX_W - 1 downto 0);
    ld_dph0, ld_dph1 : in unsigned(PH_W - 1 downto 0);
    ld_drem0, ld_drem1 : in unsigned(REM_W - 1 downto 0);
    ld_a0, ld_b0    : in  signed(COEFF_REG_BITS - 1 downto 0);
    ld_a1, ld_b1    : in  signed(COEFF_SLOPE_BITS - 1 downto 0);
    delay_slot_busy : out std_logic;
    coeff_slot_busy : out std_logic;
    late            : out std_logic;
    -- the FIR window, registered by the top a cycle after `win_m`: x[win_m - 3 + k] at
    -- window(k * 2 * ADC_BITS + 2 * ADC_BITS - 1 downto k * 2 * ADC_BITS) = {I, Q}
    win_m           : out signed(IDX_W - 1 downto 0) := (others => '0');
    window          : in  std_logic_vector(8 * 2 * ADC_BITS - 1 downto 0);
    fir_i, fir_q    : out signed(FIR_BITS - 1 downto 0) := (others => '0');
    coeff_a, coeff_b : out signed(COEFF_BITS - 1 downto 0) := (others => '0');
    fir_sat, coeff_sat : out std_logic_vector(1 downto 0) := "00";
    -- the resampler tap (docs/mcap.md): u = (m - q(n)) * n_phases + phase and tau(n), with fir_*
    res_u, res_tau  : out signed(31 downto 0) := (others => '0');
    prod_i, prod_q  : out signed(PRODUCT_BITS - 1 downto 0) := (others => '0');
    prod_sat        : out std_logic_vector(1 downto 0) := "00"
  );
end entity ifproc_path;

architecture rtl of ifproc_path is
  constant TWO_S_W : unsigned(REM_W downto 0) := TWO_S;
  constant NPH_W : unsigned(PH_W downto 0) := to_unsigned(FIR_N_PHASES, PH_W + 1);
  constant ONE_RS : unsigned(RS_W downto 0) := shift_left(to_unsigned(1, RS_W + 1), DELAY_RATE_SHIFT);

  subtype idx_t is signed(IDX_W - 1 downto 0);
  subtype ph_t is unsigned(PH_W - 1 downto 0);
  subtype rem_t is unsigned(REM_W - 1 downto 0);
  subtype rs_t is unsigned(RS_W - 1 downto 0);
  subtype c0_t is signed(COEFF_REG_BITS - 1 downto 0);
  subtype c1_t is signed(COEFF_SLOPE_BITS - 1 downto 0);
  subtype acc_t is signed(COEFF_ACC_W - 1 downto 0);
  subtype fir_acc_t is signed(FIR_ACC_W - 1 downto 0);

  -- -- delay registers and position: active state for n_next, pending slot -------------------
  signal cur_m, pd_m, pd_dm0, pd_dm1, cur_dm0, cur_dm1 : idx_t := (others => '0');
  signal cur_ph, pd_ph, cur_dph0, cur_dph1, pd_dph0, pd_dph1 : ph_t := (others => '0');
  signal cur_rem, pd_rem, cur_drem0, cur_drem1, pd_drem0, pd_drem1 : rem_t := (others => '0');
  signal cur_tacc, cur_t1lo, pd_t1lo : rs_t := (others => '0');
  signal pd_n : unsigned(IDX_W - 1 downto 0) := (others => '0');
  signal pd_valid : std_logic := '0';
  signal use_pd : boolean;
  -- the delay register tau(n) of the tap: tau0 at a segment start, then + tau1_hi + the carry
  subtype tau_t is signed(31 downto 0);
  signal cur_tau, pd_tau, cur_t1hi, pd_t1hi : tau_t := (others => '0');
  signal e_tau, e_t1hi, nx_tau, e_u : tau_t;

  -- the load in force at n_next: a segment start has tacc = 0 (tau1 * (n - n_eff) = 0)
  signal e_m, e_dm0, e_dm1 : idx_t;
  signal e_ph, e_dph0, e_dph1 : ph_t;
  signal e_rem, e_drem0, e_drem1 : rem_t;
  signal e_tacc, e_t1lo : rs_t;

  -- the step from n to n + 1
  signal nx_m : idx_t;
  signal nx_ph : ph_t;
  signal nx_rem : rem_t;
  signal nx_tacc : rs_t;

  -- -- coefficient registers: active for n_next, pending slot, accumulators --------------------
  signal ca0, cb0, pc_a0, pc_b0, e_a0, e_b0 : c0_t := (others => '0');
  signal ca1, cb1, pc_a1, pc_b1, e_a1, e_b1, step_a, step_b : c1_t := (others => '0');
  signal acc_a, acc_b, e_acc_a, e_acc_b : acc_t := (others => '0');
  signal pc_n : unsigned(IDX_W - 1 downto 0) := (others => '0');
  signal pc_valid : std_logic := '0';
  signal use_pc : boolean;

  -- -- pipeline registers ------------------------------------------------------------------------
  signal s0_valid, w_valid, s1_valid, s2_valid : std_logic := '0';  -- registers hold output n_next - k
  signal s0_ph, w_ph : ph_t := (others => '0');
  signal s0_u, s0_tau, w_u, w_tau, s1_u, s1_tau : tau_t := (others => '0');
  signal s0_a, s0_b, w_a, w_b, s1_a, s1_b : acc_t := (others => '0');
  signal s1_i, s1_q, sum_i, sum_q : fir_acc_t := (others => '0');

  -- the tap table as a ROM, entry phase * 8 + k
  type taps_t is array (0 to FIR_N_PHASES * 8 - 1) of signed(FIR_TAP_BITS - 1 downto 0);
  function tap_rom return taps_t is
    variable t : taps_t;
  begin
    for i in t'range loop
      t(i) := to_signed(FIR_TABLE(i), FIR_TAP_BITS);
    end loop;
    return t;
  end function;
  constant TAPS : taps_t := tap_rom;

  signal y_i, y_q : signed(FIR_BITS - 1 downto 0);
  signal c_a, c_b : signed(COEFF_BITS - 1 downto 0);
  signal y_sat, c_sat, p_sat : std_logic_vector(1 downto 0);
  signal p_re, p_im : signed(PRODUCT_ACC_W - 1 downto 0);
  signal pr, pi : signed(PRODUCT_BITS - 1 downto 0);
  signal fir_i_r, fir_q_r : signed(FIR_BITS - 1 downto 0) := (others => '0');
  signal coeff_a_r, coeff_b_r : signed(COEFF_BITS - 1 downto 0) := (others => '0');
begin
  use_pd <= pd_valid = '1' and pd_n = n_next;
  e_m <= pd_m when use_pd else cur_m;
  e_ph <= pd_ph when use_pd else cur_ph;
  e_rem <= pd_rem when use_pd else cur_rem;
  e_tacc <= (others => '0') when use_pd else cur_tacc;
  e_t1lo <= pd_t1lo when use_pd else cur_t1lo;
  e_tau <= pd_tau when use_pd else cur_tau;
  e_t1hi <= pd_t1hi when use_pd else cur_t1hi;
  e_dm0 <= pd_dm0 when use_pd else cur_dm0;
  e_dm1 <= pd_dm1 when use_pd else cur_dm1;
  e_dph0 <= pd_dph0 when use_pd else cur_dph0;
  e_dph1 <= pd_dph1 when use_pd else cur_dph1;
  e_drem0 <= pd_drem0 when use_pd else cur_drem0;
  e_drem1 <= pd_drem1 when use_pd else cur_drem1;

  -- The step from n to n + 1 (section 4, incremental form): adds and compares only.
  process (all)
    variable tsum : unsigned(RS_W downto 0);
    variable carry : boolean;
    variable rsum : unsigned(REM_W downto 0);
    variable psum : unsigned(PH_W downto 0);
    variable m : idx_t;
  begin
    tsum := ('0' & e_tacc) + ('0' & e_t1lo);
    carry := tsum >= ONE_RS;
    if carry then
      nx_tau <= e_tau + e_t1hi + 1;
      nx_tacc <= resize(tsum - ONE_RS, RS_W);
      rsum := ('0' & e_rem) + ('0' & e_drem1);
      psum := ('0' & e_ph) + ('0' & e_dph1);
      m := e_m + e_dm1;
    else
      nx_tau <= e_tau + e_t1hi;
      nx_tacc <= resize(tsum, RS_W);
      rsum := ('0' & e_rem) + ('0' & e_drem0);
      psum := ('0' & e_ph) + ('0' & e_dph0);
      m := e_m + e_dm0;
    end if;
    if rsum >= TWO_S_W then
      rsum := rsum - TWO_S_W;
      psum := psum + 1;
    end if;
    nx_rem <= rsum(REM_W - 1 downto 0);
    if psum >= NPH_W then
      psum := psum - NPH_W;
      m := m + 1;
    end if;
    nx_m <= m;
    nx_ph <= psum(PH_W - 1 downto 0);
  end process;

  -- u keeps its low 32 bits, as the SystemVerilog twin does: (m - q) mod 2**32 times n_phases is
  -- enough, and mul is fast (integer chunk products) only with a narrow first factor
  e_u_p : process (all)
    variable dm : signed(IDX_W - 1 downto 0);
    variable d : signed(14 + 32 - 1 downto 0);
  begin
    dm := e_m - signed(q_next);
    d := mul(to_signed(FIR_N_PHASES, 14), dm(31 downto 0));  -- the low bits, not resize's sign + low
    e_u <= d(31 downto 0) + signed(resize(e_ph, 32));
  end process;

  use_pc <= pc_valid = '1' and pc_n = n_next;
  e_a0 <= pc_a0 when use_pc else ca0;
  e_a1 <= pc_a1 when use_pc else ca1;
  e_b0 <= pc_b0 when use_pc else cb0;
  e_b1 <= pc_b1 when use_pc else cb1;
  -- A = a0 * 2**slope_shift at the start of an epoch (t = 0), then A += a1 (section 6)
  e_acc_a <= shift_left(resize(e_a0, COEFF_ACC_W), COEFF_SLOPE_SHIFT) when t_next = 0 else acc_a;
  e_acc_b <= shift_left(resize(e_b0, COEFF_ACC_W), COEFF_SLOPE_SHIFT) when t_next = 0 else acc_b;
  -- the slopes added after this sample (the catalogue's COEFF_SLOPE_LATE: none at an epoch start)
  step_a <= (others => '0') when injected(INJECT, INJ_COEFF_SLOPE_LATE) and t_next = 0 else e_a1;
  step_b <= (others => '0') when injected(INJECT, INJ_COEFF_SLOPE_LATE) and t_next = 0 else e_b1;

  delay_slot_busy <= pd_valid;
  coeff_slot_busy <= pc_valid;
  late <= '1' when (pd_valid = '1' and pd_n < n_next) or (pc_valid = '1' and pc_n < n_next) else '0';

  process (clk)
  begin
    if rising_edge(clk) then
      if rst = '1' then
        s0_valid <= '0';
        w_valid <= '0';
        s1_valid <= '0';
        s2_valid <= '0';
      else
        s0_valid <= fire;
        w_valid <= s0_valid;
        s1_valid <= w_valid;
        s2_valid <= s1_valid;
      end if;
    end if;
  end process;

  process (clk)
  begin
    if rising_edge(clk) then
      if rst = '1' then
        pd_valid <= '0';
        pc_valid <= '0';
      else
        if init_load = '1' then  -- the reset state: zero registers, position of n0 from the processor
          cur_m <= ld_m;
          cur_ph <= ld_phase;
          cur_rem <= ld_rem;
          cur_tacc <= (others => '0');
          cur_t1lo <= ld_tau1_lo;
          cur_tau <= ld_tau0;  -- zero: the reset state's delay registers
          cur_t1hi <= ld_tau1_hi;
          cur_dm0 <= ld_dm0;
          cur_dm1 <= ld_dm1;
          cur_dph0 <= ld_dph0;
          cur_dph1 <= ld_dph1;
          cur_drem0 <= ld_drem0;
          cur_drem1 <= ld_drem1;
          ca0 <= (others => '0');
          ca1 <= (others => '0');
          cb0 <= (others => '0');
          cb1 <= (others => '0');
          acc_a <= (others => '0');
          acc_b <= (others => '0');
        end if;
        if fire = '1' then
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
          ca0 <= e_a0;
          ca1 <= e_a1;
          cb0 <= e_b0;
          cb1 <= e_b1;
          acc_a <= e_acc_a + resize(step_a, COEFF_ACC_W);
          acc_b <= e_acc_b + resize(step_b, COEFF_ACC_W);
          if use_pd then
            pd_valid <= '0';
          end if;
          if use_pc then
            pc_valid <= '0';
          end if;
        end if;
        -- a processed load fills the free slot (never in the cycle that frees it: see ifproc_top)
        if wr_delay = '1' then
          pd_valid <= '1';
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
        end if;
        if wr_coeff = '1' then
          pc_valid <= '1';
          pc_n <= ld_n_eff;
          pc_a0 <= ld_a0;
          pc_a1 <= ld_a1;
          pc_b0 <= ld_b0;
          pc_b1 <= ld_b1;
        end if;
      end if;
    end if;
  end process;

  -- -- stage 1: FIR sums (section 5) -----------------------------------------------------------
  process (all)
    variable si, sq : fir_acc_t;
    variable h : signed(FIR_TAP_BITS - 1 downto 0);
  begin
    si := (others => '0');
    sq := (others => '0');
    for k in 0 to 7 loop
      h := TAPS(to_integer(w_ph) * 8 + k);
      si := si + resize(mul(signed(window(k * 2 * ADC_BITS + 2 * ADC_BITS - 1 downto k * 2 * ADC_BITS + ADC_BITS)), h),
                        FIR_ACC_W);
      sq := sq + resize(mul(signed(window(k * 2 * ADC_BITS + ADC_BITS - 1 downto k * 2 * ADC_BITS)), h), FIR_ACC_W);
    end loop;
    sum_i <= si;
    sum_q <= sq;
  end process;

  process (clk)
  begin
    if rising_edge(clk) then
      if s0_valid = '1' then  -- while the top reads the window
        w_ph <= s0_ph;
        w_u <= s0_u;
        w_tau <= s0_tau;
        w_a <= s0_a;
        w_b <= s0_b;
      end if;
      if w_valid = '1' then
        s1_i <= sum_i;
        s1_q <= sum_q;
        s1_a <= w_a;
        s1_b <= w_b;
        s1_u <= w_u;
        s1_tau <= w_tau;
      end if;
    end if;
  end process;

  -- -- stage 2: FIR and coefficient requantization (sections 5, 6) ------------------------------
  u_fir_i : entity work.ifproc_requant
    generic map (IN_W => FIR_ACC_W, SHIFT => FIR_FRAC_IN - FIR_FRAC, OUT_W => FIR_BITS, QUANT => FIR_QUANT,
                 OVF => FIR_OVF, INJECT => INJECT)
    port map (v => s1_i, y => y_i, sat => y_sat(1));
  u_fir_q : entity work.ifproc_requant
    generic map (IN_W => FIR_ACC_W, SHIFT => FIR_FRAC_IN - FIR_FRAC, OUT_W => FIR_BITS, QUANT => FIR_QUANT,
                 OVF => FIR_OVF, INJECT => INJECT)
    port map (v => s1_q, y => y_q, sat => y_sat(0));
  u_coeff_a : entity work.ifproc_requant
    generic map (IN_W => COEFF_ACC_W, SHIFT => COEFF_FRAC_IN - COEFF_FRAC, OUT_W => COEFF_BITS, QUANT => COEFF_Q,
                 OVF => COEFF_OVF, INJECT => INJECT)
    port map (v => s1_a, y => c_a, sat => c_sat(1));
  u_coeff_b : entity work.ifproc_requant
    generic map (IN_W => COEFF_ACC_W, SHIFT => COEFF_FRAC_IN - COEFF_FRAC, OUT_W => COEFF_BITS, QUANT => COEFF_Q,
                 OVF => COEFF_OVF, INJECT => INJECT)
    port map (v => s1_b, y => c_b, sat => c_sat(0));
  process (clk)
  begin
    if rising_edge(clk) then
      if s1_valid = '1' then
        fir_i_r <= y_i;
        fir_q_r <= y_q;
        coeff_a_r <= c_a;
        coeff_b_r <= c_b;
        fir_sat <= y_sat;
        coeff_sat <= c_sat;
        res_u <= s1_u;
        res_tau <= s1_tau;
      end if;
    end if;
  end process;
  fir_i <= fir_i_r;
  fir_q <= fir_q_r;
  coeff_a <= coeff_a_r;
  coeff_b <= coeff_b_r;

  -- -- stage 3: complex multiply (section 7) ---------------------------------------------------
  p_re <= resize(mul(fir_i_r, coeff_a_r), PRODUCT_ACC_W) - resize(mul(fir_q_r, coeff_b_r), PRODUCT_ACC_W);
  p_im <= resize(mul(fir_i_r, coeff_b_r), PRODUCT_ACC_W) + resize(mul(fir_q_r, coeff_a_r), PRODUCT_ACC_W);
  u_prod_i : entity work.ifproc_requant
    generic map (IN_W => PRODUCT_ACC_W, SHIFT => PRODUCT_FRAC_IN - PRODUCT_FRAC, OUT_W => PRODUCT_BITS,
                 QUANT => PRODUCT_QUANT, OVF => PRODUCT_OVF, INJECT => INJECT)
    port map (v => p_re, y => pr, sat => p_sat(1));
  u_prod_q : entity work.ifproc_requant
    generic map (IN_W => PRODUCT_ACC_W, SHIFT => PRODUCT_FRAC_IN - PRODUCT_FRAC, OUT_W => PRODUCT_BITS,
                 QUANT => PRODUCT_QUANT, OVF => PRODUCT_OVF, INJECT => INJECT)
    port map (v => p_im, y => pi, sat => p_sat(0));
  process (clk)
  begin
    if rising_edge(clk) then
      if s2_valid = '1' then
        prod_i <= pr;
        prod_q <= pi;
        prod_sat <= p_sat;
      end if;
    end if;
  end process;
end architecture rtl;
