-- ifproc_top: the VHDL-2008 reference RTL of the ifproc datapath (docs/fixed-point.md), every width
-- and mode from the exported package ifproc_cfg_pkg (config/ifproc_cfg_pkg.vhd); the twin of
-- ../ifproc_top.sv, with the same ports (docs/rtl.md documents the interface) and the same
-- cycle behaviour.
--
-- One clock at the input rate.  The ADC stream takes one sample of every stream per beat
-- (valid/ready); each accepted input sample m completes at most one output n (the one with
-- q(n) + 5 = m, section 10), which leaves the pipeline six cycles later on the m_out_* ports with
-- its index n.  Register loads arrive on their own valid/ready port; a delay load is turned into
-- stepping state by ifproc_loadproc (the ADC port is not ready meanwhile), then waits for its
-- path's pending slot.  Reset (rst high, synchronous) samples start_sample = n0; `ready` rises
-- when the reset state is computed.
--
-- The generics IFPROC_INJECT_<NAME> (the kit's `--define` under GHDL sets them) build injected bugs
-- of the mutation catalogue (tests/rtl/mutants.py, docs/rtl.md): COEFF_RND (the coefficient rounded
-- RND where the configuration says RND_CONV) and those of ifproc_inject_pkg, one bit each of the
-- INJECT mask handed down.
library ieee;
use ieee.std_logic_1164.all;
use ieee.numeric_std.all;
use work.ifproc_cfg_pkg.all;
use work.ifproc_rtl_pkg.all;
use work.ifproc_inject_pkg.all;

entity ifproc_top is
  generic (
    IFPROC_INJECT_COEFF_RND : integer := 0;
    IFPROC_INJECT_OVF_CODES_DOCS : integer := 0;
    IFPROC_INJECT_SAT_SYM_LOW : integer := 0;
    IFPROC_INJECT_RND_CONV_TIES_ODD : integer := 0;
    IFPROC_INJECT_COEFF_SLOPE_LATE : integer := 0;
    IFPROC_INJECT_POSITION_TIES_DOWN : integer := 0
  );
  port (
    clk             : in  std_logic;
    rst             : in  std_logic;
    start_sample    : in  std_logic_vector(IDX_W - 1 downto 0);
    ready           : out std_logic;
    -- ADC input: stream s at [s * 2 * ADC_BITS +: 2 * ADC_BITS] = {I, Q}
    s_adc_tvalid    : in  std_logic;
    s_adc_tready    : out std_logic;
    s_adc_tdata     : in  std_logic_vector(N_STREAMS * 2 * ADC_BITS - 1 downto 0);
    -- register loads: kind 0 delay, 1 coefficient; data = the kind's word (docs/rtl.md)
    s_reg_tvalid    : in  std_logic;
    s_reg_tready    : out std_logic;
    s_reg_kind      : in  std_logic;
    s_reg_path      : in  std_logic_vector(PATH_AW - 1 downto 0);
    s_reg_tdata     : in  std_logic_vector(REG_W - 1 downto 0);
    -- outputs of sample n, every beam and every path's taps, {I, Q} ({a, b}) per element
    m_out_tvalid    : out std_logic;
    m_out_n         : out std_logic_vector(IDX_W - 1 downto 0);
    m_beam_tdata    : out std_logic_vector(N_BEAMS * 2 * BEAM_BITS - 1 downto 0);
    m_fir_tdata     : out std_logic_vector(N_PATHS * 2 * FIR_BITS - 1 downto 0);
    m_coeff_tdata   : out std_logic_vector(N_PATHS * 2 * COEFF_BITS - 1 downto 0);
    m_product_tdata : out std_logic_vector(N_PATHS * 2 * PRODUCT_BITS - 1 downto 0);
    -- the resampler tap (docs/mcap.md), {u[31:0], tau[31:0]} per path: the position
    -- u = (m - q(n)) * n_phases + phase and the delay register tau(n) of the FIR's sample n
    m_resampler_tdata : out std_logic_vector(N_PATHS * 64 - 1 downto 0);
    -- saturation counters (section 8): events so far, each saturated component one event
    sat_fir         : out std_logic_vector(N_PATHS * SAT_W - 1 downto 0);
    sat_coeff       : out std_logic_vector(N_PATHS * SAT_W - 1 downto 0);
    sat_product     : out std_logic_vector(N_PATHS * SAT_W - 1 downto 0);
    sat_beam        : out std_logic_vector(N_BEAMS * SAT_W - 1 downto 0);
    -- sticky: a register load was still pending after its n_eff had passed (the driver was late)
    err_late_load   : out std_logic
  );
end entity ifproc_top;

architecture rtl of ifproc_top is
  constant R_INT : unsigned(IDX_W - 1 downto 0) := to_unsigned(R_NUM / R_DEN, IDX_W);  -- q(n+1) - q(n): R_INT or + 1
  constant R_FRAC : unsigned(IDX_W - 1 downto 0) := to_unsigned(R_NUM mod R_DEN, IDX_W);
  constant RDEN_W : unsigned(IDX_W - 1 downto 0) := to_unsigned(R_DEN, IDX_W);
  function coeff_quantization return integer is
  begin
    if IFPROC_INJECT_COEFF_RND /= 0 and COEFF_QUANT = Q_RND_CONV then
      return Q_RND;
    end if;
    return COEFF_QUANT;
  end function;
  constant COEFF_Q : integer := coeff_quantization;
  function bit_if(flag : integer; bug : natural) return natural is
  begin
    if flag /= 0 then
      return bug;
    end if;
    return 0;
  end function;
  constant INJECT : natural := bit_if(IFPROC_INJECT_OVF_CODES_DOCS, INJ_OVF_CODES_DOCS)
    + bit_if(IFPROC_INJECT_SAT_SYM_LOW, INJ_SAT_SYM_LOW) + bit_if(IFPROC_INJECT_RND_CONV_TIES_ODD, INJ_RND_CONV_TIES_ODD)
    + bit_if(IFPROC_INJECT_COEFF_SLOPE_LATE, INJ_COEFF_SLOPE_LATE)
    + bit_if(IFPROC_INJECT_POSITION_TIES_DOWN, INJ_POSITION_TIES_DOWN);

  subtype idx_u is unsigned(IDX_W - 1 downto 0);
  subtype idx_s is signed(IDX_W - 1 downto 0);

  -- -- reset, init and the register-load sequencer ---------------------------------------------
  type seq_t is (RESET, INIT, INIT_WAIT, IDLE, DELAY, SLOT);
  signal seq : seq_t := RESET;
  signal n0 : idx_u := (others => '0');
  signal lp_start, lp_init, lp_done : std_logic;
  signal lp_n : idx_u;
  signal lp_tau0 : unsigned(TAU0_BITS - 1 downto 0);
  signal lp_tau1 : signed(TAU1_BITS - 1 downto 0);
  signal ld_m, ld_dm0, ld_dm1 : idx_s;
  signal ld_phase, ld_dph0, ld_dph1 : unsigned(PH_W - 1 downto 0);
  signal ld_rem, ld_drem0, ld_drem1 : unsigned(REM_W - 1 downto 0);
  signal ld_tau1_lo : unsigned(RS_W - 1 downto 0);
  signal ld_tau0, ld_tau1_hi : signed(31 downto 0);
  signal q_init, r_init : idx_u;
  signal t_init : unsigned(CT_W - 1 downto 0);

  signal ld_kind : std_logic := '0';
  signal ld_path : natural range 0 to 2 ** PATH_AW - 1 := 0;
  signal ld_n_eff : idx_u := (others => '0');
  signal ld_a0, ld_b0 : signed(COEFF_REG_BITS - 1 downto 0) := (others => '0');
  signal ld_a1, ld_b1 : signed(COEFF_SLOPE_BITS - 1 downto 0) := (others => '0');
  signal init_load : std_logic;
  signal delay_busy, coeff_busy, late, wr_delay, wr_coeff : std_logic_vector(N_PATHS - 1 downto 0);
  signal slot_busy : std_logic;

  -- -- sample counters: next input m_in, next output n_next, q(n_next), its remainder, t ------
  signal m_in, m0, n_next, q_next, r_next : idx_u := (others => '0');
  signal t_next : unsigned(CT_W - 1 downto 0) := (others => '0');
  signal accept, fire : std_logic;
  signal adc_ready, late_sticky : std_logic := '0';

  -- -- valid and sample index along the pipeline: position, window, FIR sums, fir and coeff,
  -- product, beam (the output)
  signal v : std_logic_vector(5 downto 0) := (others => '0');
  type idx_pipe_t is array (0 to 5) of idx_u;
  signal n_pipe : idx_pipe_t := (others => (others => '0'));

  -- -- input history: HIST_DEPTH samples per stream, x[m] at address m mod HIST_DEPTH ---------
  subtype word_t is std_logic_vector(2 * ADC_BITS - 1 downto 0);
  type hist_t is array (0 to HIST_DEPTH - 1) of word_t;
  type hist_all_t is array (0 to N_STREAMS - 1) of hist_t;
  signal hist : hist_all_t := (others => (others => (others => '0')));

  -- -- paths -------------------------------------------------------------------------------------
  type fir_arr_t is array (0 to N_PATHS - 1) of signed(FIR_BITS - 1 downto 0);
  type coeff_arr_t is array (0 to N_PATHS - 1) of signed(COEFF_BITS - 1 downto 0);
  type prod_arr_t is array (0 to N_PATHS - 1) of signed(PRODUCT_BITS - 1 downto 0);
  type flag_arr_t is array (0 to N_PATHS - 1) of std_logic_vector(1 downto 0);
  signal fir_i, fir_q, fir_i_d0, fir_q_d0, fir_i_d1, fir_q_d1 : fir_arr_t := (others => (others => '0'));
  signal coeff_a, coeff_b, coeff_a_d0, coeff_b_d0, coeff_a_d1, coeff_b_d1 : coeff_arr_t :=
    (others => (others => '0'));
  signal prod_i, prod_q, prod_i_d, prod_q_d : prod_arr_t := (others => (others => '0'));
  signal fir_sat, coeff_sat, prod_sat : flag_arr_t;
  type res_arr_t is array (0 to N_PATHS - 1) of signed(31 downto 0);
  signal res_u, res_tau, res_u_d0, res_tau_d0, res_u_d1, res_tau_d1 : res_arr_t := (others => (others => '0'));

  -- -- beams and counters ------------------------------------------------------------------------
  type beam_arr_t is array (0 to N_BEAMS - 1) of signed(BEAM_BITS - 1 downto 0);
  type beam_flag_t is array (0 to N_BEAMS - 1) of std_logic_vector(1 downto 0);
  signal z_i, z_q : beam_arr_t := (others => (others => '0'));
  signal z_sat : beam_flag_t := (others => "00");
  type cnt_arr_t is array (natural range <>) of unsigned(SAT_W - 1 downto 0);
  signal cnt_fir, cnt_coeff, cnt_prod : cnt_arr_t(0 to N_PATHS - 1) := (others => (others => '0'));
  signal cnt_beam : cnt_arr_t(0 to N_BEAMS - 1) := (others => (others => '0'));

  function events(f : std_logic_vector(1 downto 0)) return unsigned is  -- I and Q each count one
    variable c : unsigned(SAT_W - 1 downto 0) := (others => '0');
  begin
    if f(1) = '1' then
      c := c + 1;
    end if;
    if f(0) = '1' then
      c := c + 1;
    end if;
    return c;
  end function;
begin
  u_lp : entity work.ifproc_loadproc
    generic map (INJECT => INJECT)
    port map (
      clk => clk, rst => rst, start => lp_start, init => lp_init, n_eff => lp_n, tau0 => lp_tau0, tau1 => lp_tau1,
      done => lp_done, m => ld_m, phase => ld_phase, rem_o => ld_rem, tau1_lo => ld_tau1_lo,
      tau_0 => ld_tau0, tau1_whole => ld_tau1_hi,
      dm0 => ld_dm0, dm1 => ld_dm1, dph0 => ld_dph0, dph1 => ld_dph1, drem0 => ld_drem0, drem1 => ld_drem1,
      q0 => q_init, r0 => r_init, t0 => t_init
    );

  -- a path index past N_PATHS (a bad load) finds no slot busy and writes none
  slot_busy <= '0' when ld_path >= N_PATHS else coeff_busy(ld_path) when ld_kind = '1' else delay_busy(ld_path);

  lp_start <= '1' when seq = INIT or (seq = IDLE and s_reg_tvalid = '1' and s_reg_kind = '0') else '0';
  lp_init <= '1' when seq = INIT else '0';
  lp_n <= n0 when seq = INIT else unsigned(s_reg_tdata(DELAY_N_EFF_LSB + NEFF_BITS - 1 downto DELAY_N_EFF_LSB));
  lp_tau0 <= (others => '0') when seq = INIT else
             unsigned(s_reg_tdata(DELAY_TAU0_LSB + TAU0_BITS - 1 downto DELAY_TAU0_LSB));
  lp_tau1 <= (others => '0') when seq = INIT else
             signed(s_reg_tdata(DELAY_TAU1_LSB + TAU1_BITS - 1 downto DELAY_TAU1_LSB));
  ready <= '1' when seq = IDLE or seq = DELAY or seq = SLOT else '0';
  s_reg_tready <= '1' when seq = IDLE else '0';
  -- Not while a delay load is processed, nor in the cycle a load fills its slot: an output that
  -- needs the load can then not fire before the slot holds it.  While the slot is still busy
  -- (its load not yet active), inputs flow, so that the outputs that free it are produced.
  adc_ready <= '1' when seq = IDLE or (seq = SLOT and slot_busy = '1') else '0';
  s_adc_tready <= adc_ready;
  init_load <= '1' when seq = INIT_WAIT and lp_done = '1' else '0';
  process (all)
  begin
    wr_delay <= (others => '0');
    wr_coeff <= (others => '0');
    if seq = SLOT and slot_busy = '0' and ld_path < N_PATHS then
      if ld_kind = '1' then
        wr_coeff(ld_path) <= '1';
      else
        wr_delay(ld_path) <= '1';
      end if;
    end if;
  end process;

  accept <= s_adc_tvalid and adc_ready;
  fire <= '1' when accept = '1' and m_in = q_next + 5 else '0';

  process (clk)
  begin
    if rising_edge(clk) then
      if rst = '1' then
        seq <= RESET;
        n0 <= unsigned(start_sample);
        late_sticky <= '0';
      else
        if unsigned(late) /= 0 then
          late_sticky <= '1';
        end if;
        case seq is
          when RESET =>
            seq <= INIT;
          when INIT =>
            seq <= INIT_WAIT;
          when INIT_WAIT =>
            if lp_done = '1' then
              n_next <= n0;
              q_next <= q_init;
              r_next <= r_init;
              t_next <= t_init;
              m_in <= q_init;  -- m0 = q(n0): the first input sample supplied
              m0 <= q_init;
              seq <= IDLE;
            end if;
          when IDLE =>
            if s_reg_tvalid = '1' then
              ld_kind <= s_reg_kind;
              ld_path <= to_integer(unsigned(s_reg_path));
              ld_a0 <= signed(s_reg_tdata(COEFF_A0_LSB + COEFF_REG_BITS - 1 downto COEFF_A0_LSB));
              ld_a1 <= signed(s_reg_tdata(COEFF_A1_LSB + COEFF_SLOPE_BITS - 1 downto COEFF_A1_LSB));
              ld_b0 <= signed(s_reg_tdata(COEFF_B0_LSB + COEFF_REG_BITS - 1 downto COEFF_B0_LSB));
              ld_b1 <= signed(s_reg_tdata(COEFF_B1_LSB + COEFF_SLOPE_BITS - 1 downto COEFF_B1_LSB));
              if s_reg_kind = '1' then
                ld_n_eff <= unsigned(s_reg_tdata(COEFF_N_EFF_LSB + NEFF_BITS - 1 downto COEFF_N_EFF_LSB));
                seq <= SLOT;
              else
                ld_n_eff <= unsigned(s_reg_tdata(DELAY_N_EFF_LSB + NEFF_BITS - 1 downto DELAY_N_EFF_LSB));
                seq <= DELAY;
              end if;
            end if;
          when DELAY =>
            if lp_done = '1' then
              seq <= SLOT;
            end if;
          when SLOT =>
            if slot_busy = '0' then
              seq <= IDLE;
            end if;
        end case;
        if accept = '1' then
          m_in <= m_in + 1;
        end if;
        if fire = '1' then
          n_next <= n_next + 1;
          if t_next = COEFF_PERIOD - 1 then
            t_next <= (others => '0');
          else
            t_next <= t_next + 1;
          end if;
          if r_next + R_FRAC >= RDEN_W then
            r_next <= r_next + R_FRAC - RDEN_W;
            q_next <= q_next + R_INT + 1;
          else
            r_next <= r_next + R_FRAC;
            q_next <= q_next + R_INT;
          end if;
        end if;
      end if;
    end if;
  end process;
  err_late_load <= late_sticky;

  process (clk)
  begin
    if rising_edge(clk) then
      if rst = '1' then
        v <= (others => '0');
      else
        v <= v(4 downto 0) & fire;
      end if;
      if fire = '1' then
        n_pipe(0) <= n_next;
      end if;
      for i in 1 to 5 loop
        if v(i - 1) = '1' then
          n_pipe(i) <= n_pipe(i - 1);
        end if;
      end loop;
    end if;
  end process;

  process (clk)
  begin
    if rising_edge(clk) then
      if accept = '1' then
        for s in 0 to N_STREAMS - 1 loop
          hist(s)(to_integer(m_in(HIST_AW - 1 downto 0))) <=
            s_adc_tdata(s * 2 * ADC_BITS + 2 * ADC_BITS - 1 downto s * 2 * ADC_BITS);
        end loop;
      end if;
    end if;
  end process;

  g_path : for gp in 0 to N_PATHS - 1 generate
    constant STREAM : integer := PATH_STREAM(gp);
    signal win_m : idx_s;
    signal window : std_logic_vector(8 * 2 * ADC_BITS - 1 downto 0) := (others => '0');
  begin
    -- a registered read, as of a block RAM; samples before the first one supplied are the reset
    -- zeros (section 2)
    process (clk)
      variable first : idx_s;  -- the input index of tap 0
      variable before : integer range 0 to 8;  -- taps before m0
      variable addr : natural range 0 to HIST_DEPTH - 1;
    begin
      if rising_edge(clk) then
        if v(0) = '1' then
          first := win_m - FIR_TAP_OFFSET;
          if first >= signed(m0) then
            before := 0;
          elsif first + 8 <= signed(m0) then
            before := 8;
          else
            before := to_integer(signed(m0) - first);
          end if;
          addr := to_integer(unsigned(first(HIST_AW - 1 downto 0)));
          for k in 0 to 7 loop
            if k < before then
              window(k * 2 * ADC_BITS + 2 * ADC_BITS - 1 downto k * 2 * ADC_BITS) <= (others => '0');
            else
              window(k * 2 * ADC_BITS + 2 * ADC_BITS - 1 downto k * 2 * ADC_BITS) <= hist(STREAM)(addr);
            end if;
            addr := (addr + 1) mod HIST_DEPTH;
          end loop;
        end if;
      end if;
    end process;
    u_path : entity work.ifproc_path
      generic map (COEFF_Q => COEFF_Q, INJECT => INJECT)
      port map (
        clk => clk, rst => rst, fire => fire, n_next => n_next, t_next => t_next, q_next => q_next,
        init_load => init_load, wr_delay => wr_delay(gp), wr_coeff => wr_coeff(gp),
        ld_n_eff => ld_n_eff, ld_m => ld_m, ld_phase => ld_phase, ld_rem => ld_rem,
        ld_tau1_lo => ld_tau1_lo, ld_tau0 => ld_tau0, ld_tau1_hi => ld_tau1_hi, ld_dm0 => ld_dm0, ld_dm1 => ld_dm1, ld_dph0 => ld_dph0, ld_dph1 => ld_dph1,
        ld_drem0 => ld_drem0, ld_drem1 => ld_drem1, ld_a0 => ld_a0, ld_b0 => ld_b0, ld_a1 => ld_a1, ld_b1 => ld_b1,
        delay_slot_busy => delay_busy(gp), coeff_slot_busy => coeff_busy(gp), late => late(gp),
        win_m => win_m, window => window,
        fir_i => fir_i(gp), fir_q => fir_q(gp), coeff_a => coeff_a(gp), coeff_b => coeff_b(gp),
        fir_sat => fir_sat(gp), coeff_sat => coeff_sat(gp),
        res_u => res_u(gp), res_tau => res_tau(gp),
        prod_i => prod_i(gp), prod_q => prod_q(gp), prod_sat => prod_sat(gp)
      );
  end generate;

  -- -- stage 4: beam sums (section 8) over each beam's paths [BEAM_FIRST_PATH(j), ...(j + 1)) --
  g_beam : for gb in 0 to N_BEAMS - 1 generate
    constant FIRST : integer := BEAM_FIRST_PATH(gb);
    constant LAST : integer := BEAM_FIRST_PATH(gb + 1);
    signal sum_i, sum_q : signed(BEAM_ACC_W - 1 downto 0);
    signal bi, bq : signed(BEAM_BITS - 1 downto 0);
    signal bsat : std_logic_vector(1 downto 0);
  begin
    process (all)
      variable si, sq : signed(BEAM_ACC_W - 1 downto 0);
    begin
      si := (others => '0');
      sq := (others => '0');
      for p in FIRST to LAST - 1 loop
        si := si + resize(prod_i(p), BEAM_ACC_W);
        sq := sq + resize(prod_q(p), BEAM_ACC_W);
      end loop;
      sum_i <= si;
      sum_q <= sq;
    end process;
    u_bi : entity work.ifproc_requant
      generic map (IN_W => BEAM_ACC_W, SHIFT => BEAM_FRAC_IN - BEAM_FRAC, OUT_W => BEAM_BITS, QUANT => BEAM_QUANT,
                   OVF => BEAM_OVF, INJECT => INJECT)
      port map (v => sum_i, y => bi, sat => bsat(1));
    u_bq : entity work.ifproc_requant
      generic map (IN_W => BEAM_ACC_W, SHIFT => BEAM_FRAC_IN - BEAM_FRAC, OUT_W => BEAM_BITS, QUANT => BEAM_QUANT,
                   OVF => BEAM_OVF, INJECT => INJECT)
      port map (v => sum_q, y => bq, sat => bsat(0));
    process (clk)
    begin
      if rising_edge(clk) then
        if v(4) = '1' then
          z_i(gb) <= bi;
          z_q(gb) <= bq;
          z_sat(gb) <= bsat;
        end if;
      end if;
    end process;
    m_beam_tdata((gb + 1) * 2 * BEAM_BITS - 1 downto gb * 2 * BEAM_BITS) <=
      std_logic_vector(z_i(gb)) & std_logic_vector(z_q(gb));
  end generate;

  -- -- outputs: taps delayed to line up with the beams; saturation counters ------------------
  -- v(3): fir and coeff registers valid, v(4): product, v(5): beam
  process (clk)
  begin
    if rising_edge(clk) then
      if v(3) = '1' then
        fir_i_d0 <= fir_i;
        fir_q_d0 <= fir_q;
        coeff_a_d0 <= coeff_a;
        coeff_b_d0 <= coeff_b;
        res_u_d0 <= res_u;
        res_tau_d0 <= res_tau;
      end if;
      if v(4) = '1' then
        fir_i_d1 <= fir_i_d0;
        fir_q_d1 <= fir_q_d0;
        coeff_a_d1 <= coeff_a_d0;
        coeff_b_d1 <= coeff_b_d0;
        res_u_d1 <= res_u_d0;
        res_tau_d1 <= res_tau_d0;
        prod_i_d <= prod_i;
        prod_q_d <= prod_q;
      end if;
      if rst = '1' then
        cnt_fir <= (others => (others => '0'));
        cnt_coeff <= (others => (others => '0'));
        cnt_prod <= (others => (others => '0'));
        cnt_beam <= (others => (others => '0'));
      else
        for p in 0 to N_PATHS - 1 loop
          if v(3) = '1' then
            cnt_fir(p) <= cnt_fir(p) + events(fir_sat(p));
            cnt_coeff(p) <= cnt_coeff(p) + events(coeff_sat(p));
          end if;
          if v(4) = '1' then
            cnt_prod(p) <= cnt_prod(p) + events(prod_sat(p));
          end if;
        end loop;
        if v(5) = '1' then
          for j in 0 to N_BEAMS - 1 loop
            cnt_beam(j) <= cnt_beam(j) + events(z_sat(j));
          end loop;
        end if;
      end if;
    end if;
  end process;

  g_out : for gp in 0 to N_PATHS - 1 generate
    m_fir_tdata((gp + 1) * 2 * FIR_BITS - 1 downto gp * 2 * FIR_BITS) <=
      std_logic_vector(fir_i_d1(gp)) & std_logic_vector(fir_q_d1(gp));
    m_coeff_tdata((gp + 1) * 2 * COEFF_BITS - 1 downto gp * 2 * COEFF_BITS) <=
      std_logic_vector(coeff_a_d1(gp)) & std_logic_vector(coeff_b_d1(gp));
    m_product_tdata((gp + 1) * 2 * PRODUCT_BITS - 1 downto gp * 2 * PRODUCT_BITS) <=
      std_logic_vector(prod_i_d(gp)) & std_logic_vector(prod_q_d(gp));
    m_resampler_tdata((gp + 1) * 64 - 1 downto gp * 64) <=
      std_logic_vector(res_u_d1(gp)) & std_logic_vector(res_tau_d1(gp));
    sat_fir((gp + 1) * SAT_W - 1 downto gp * SAT_W) <= std_logic_vector(cnt_fir(gp));
    sat_coeff((gp + 1) * SAT_W - 1 downto gp * SAT_W) <= std_logic_vector(cnt_coeff(gp));
    sat_product((gp + 1) * SAT_W - 1 downto gp * SAT_W) <= std_logic_vector(cnt_prod(gp));
  end generate;
  g_sat_beam : for gb in 0 to N_BEAMS - 1 generate
    sat_beam((gb + 1) * SAT_W - 1 downto gb * SAT_W) <= std_logic_vector(cnt_beam(gb));
  end generate;
  m_out_tvalid <= v(5);
  m_out_n <= std_logic_vector(n_pipe(5));
end architecture rtl;
