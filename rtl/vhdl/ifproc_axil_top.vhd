-- ifproc_axil_top: the VHDL reference RTL with a register map on an AXI4-Lite slave in place of the
-- register-load stream; the twin of ../ifproc_axil_top.sv, whose header gives the register map
-- (docs/rtl.md, "The register map").  A commit's write response comes when the datapath has taken
-- the load; an address outside the map answers SLVERR.
library ieee;
use ieee.std_logic_1164.all;
use ieee.numeric_std.all;
use work.ifproc_cfg_pkg.all;
use work.ifproc_rtl_pkg.all;

entity ifproc_axil_top is
  generic (
    AXIL_AW : integer := 16
  );
  port (
    clk             : in  std_logic;
    rst             : in  std_logic;
    start_sample    : in  std_logic_vector(IDX_W - 1 downto 0);
    ready           : out std_logic;
    s_adc_tvalid    : in  std_logic;
    s_adc_tready    : out std_logic;
    s_adc_tdata     : in  std_logic_vector(N_STREAMS * 2 * ADC_BITS - 1 downto 0);
    -- AXI4-Lite slave
    s_axil_awaddr   : in  std_logic_vector(AXIL_AW - 1 downto 0);
    s_axil_awprot   : in  std_logic_vector(2 downto 0);
    s_axil_awvalid  : in  std_logic;
    s_axil_awready  : out std_logic;
    s_axil_wdata    : in  std_logic_vector(31 downto 0);
    s_axil_wstrb    : in  std_logic_vector(3 downto 0);
    s_axil_wvalid   : in  std_logic;
    s_axil_wready   : out std_logic;
    s_axil_bresp    : out std_logic_vector(1 downto 0);
    s_axil_bvalid   : out std_logic;
    s_axil_bready   : in  std_logic;
    s_axil_araddr   : in  std_logic_vector(AXIL_AW - 1 downto 0);
    s_axil_arprot   : in  std_logic_vector(2 downto 0);
    s_axil_arvalid  : in  std_logic;
    s_axil_arready  : out std_logic;
    s_axil_rdata    : out std_logic_vector(31 downto 0);
    s_axil_rresp    : out std_logic_vector(1 downto 0);
    s_axil_rvalid   : out std_logic;
    s_axil_rready   : in  std_logic;
    m_out_tvalid    : out std_logic;
    m_out_n         : out std_logic_vector(IDX_W - 1 downto 0);
    m_beam_tdata    : out std_logic_vector(N_BEAMS * 2 * BEAM_BITS - 1 downto 0);
    m_fir_tdata     : out std_logic_vector(N_PATHS * 2 * FIR_BITS - 1 downto 0);
    m_coeff_tdata   : out std_logic_vector(N_PATHS * 2 * COEFF_BITS - 1 downto 0);
    m_product_tdata : out std_logic_vector(N_PATHS * 2 * PRODUCT_BITS - 1 downto 0);
    m_resampler_tdata : out std_logic_vector(N_PATHS * 64 - 1 downto 0);
    sat_fir         : out std_logic_vector(N_PATHS * SAT_W - 1 downto 0);
    sat_coeff       : out std_logic_vector(N_PATHS * SAT_W - 1 downto 0);
    sat_product     : out std_logic_vector(N_PATHS * SAT_W - 1 downto 0);
    sat_beam        : out std_logic_vector(N_BEAMS * SAT_W - 1 downto 0);
    err_late_load   : out std_logic
  );
end entity ifproc_axil_top;

architecture rtl of ifproc_axil_top is
  constant REGMAP_ID : std_logic_vector(31 downto 0) := x"1f0c0001";  -- the map's identity and version 1
  constant PATH_BASE : integer := 16#100#;
  constant PATH_STRIDE : integer := 16#40#;
  constant R_ID : integer := 16#0#;
  constant R_STATUS : integer := 16#4#;
  constant R_N_PATHS : integer := 16#8#;
  constant F_DNEFF_LO : integer := 0;
  constant F_DNEFF_HI : integer := 1;
  constant F_TAU0 : integer := 2;
  constant F_TAU1 : integer := 3;
  constant F_CNEFF_LO : integer := 4;
  constant F_CNEFF_HI : integer := 5;
  constant F_A0 : integer := 6;
  constant F_A1 : integer := 7;
  constant F_B0 : integer := 8;
  constant F_B1 : integer := 9;
  constant F_COMMIT_DELAY : integer := 12;
  constant F_COMMIT_COEFF : integer := 13;
  constant N_FIELDS : integer := 10;  -- the shadow registers of a path (fields 0 .. 9)

  subtype word_t is std_logic_vector(31 downto 0);
  type fields_t is array (0 to N_FIELDS - 1) of word_t;
  type shadow_t is array (0 to N_PATHS - 1) of fields_t;
  signal sh : shadow_t := (others => (others => (others => '0')));

  signal commit_valid, commit_kind, reg_tready : std_logic := '0';
  signal commit_path : std_logic_vector(PATH_AW - 1 downto 0) := (others => '0');
  signal commit_word : std_logic_vector(REG_W - 1 downto 0) := (others => '0');
  signal wr, bvalid, rvalid, ready_i, late_i : std_logic := '0';
  signal bresp, rresp : std_logic_vector(1 downto 0) := "00";
  signal rdata : word_t := (others => '0');

  function in_paths(a : std_logic_vector) return boolean is
  begin
    return to_integer(unsigned(a)) >= PATH_BASE and to_integer(unsigned(a)) < PATH_BASE + N_PATHS * PATH_STRIDE;
  end function;
  function path_of(a : std_logic_vector) return natural is
  begin
    return (to_integer(unsigned(a)) - PATH_BASE) / PATH_STRIDE;
  end function;
  function field_of(a : std_logic_vector) return natural is
  begin
    return to_integer(unsigned(a(5 downto 2)));
  end function;
begin
  assert PATH_BASE + N_PATHS * PATH_STRIDE <= 2 ** AXIL_AW report "AXIL_AW too narrow for N_PATHS" severity failure;

  -- -- writes: AW and W together, one at a time ------------------------------------------------
  wr <= s_axil_awvalid and s_axil_wvalid and not bvalid and not commit_valid;
  s_axil_awready <= wr;
  s_axil_wready <= wr;
  s_axil_bvalid <= bvalid;
  s_axil_bresp <= bresp;

  process (clk)
    variable p, f : natural;
    variable fs : fields_t;
  begin
    if rising_edge(clk) then
      if rst = '1' then
        bvalid <= '0';
        commit_valid <= '0';
      else
        if bvalid = '1' and s_axil_bready = '1' then
          bvalid <= '0';
        end if;
        if commit_valid = '1' and reg_tready = '1' then  -- taken: now the host may go on
          commit_valid <= '0';
          bvalid <= '1';
        end if;
        if wr = '1' then
          bresp <= "00";
          f := field_of(s_axil_awaddr);
          if not in_paths(s_axil_awaddr) or f > F_COMMIT_COEFF or (f >= N_FIELDS and f < F_COMMIT_DELAY) then
            bresp <= "10";  -- SLVERR: read-only or unmapped
            bvalid <= '1';
          elsif f < N_FIELDS then
            sh(path_of(s_axil_awaddr))(f) <= s_axil_wdata;
            bvalid <= '1';
          else  -- a commit: the path's shadow as one load word in the exported layout
            p := path_of(s_axil_awaddr);
            fs := sh(p);
            commit_valid <= '1';
            commit_path <= std_logic_vector(to_unsigned(p, PATH_AW));
            commit_word <= (others => '0');
            if f = F_COMMIT_COEFF then
              commit_kind <= '1';
              commit_word(COEFF_N_EFF_LSB + NEFF_BITS - 1 downto COEFF_N_EFF_LSB) <= fs(F_CNEFF_HI) & fs(F_CNEFF_LO);
              commit_word(COEFF_A0_LSB + COEFF_REG_BITS - 1 downto COEFF_A0_LSB) <= fs(F_A0)(COEFF_REG_BITS - 1 downto 0);
              commit_word(COEFF_A1_LSB + COEFF_SLOPE_BITS - 1 downto COEFF_A1_LSB) <=
                fs(F_A1)(COEFF_SLOPE_BITS - 1 downto 0);
              commit_word(COEFF_B0_LSB + COEFF_REG_BITS - 1 downto COEFF_B0_LSB) <= fs(F_B0)(COEFF_REG_BITS - 1 downto 0);
              commit_word(COEFF_B1_LSB + COEFF_SLOPE_BITS - 1 downto COEFF_B1_LSB) <=
                fs(F_B1)(COEFF_SLOPE_BITS - 1 downto 0);
            else
              commit_kind <= '0';
              commit_word(DELAY_N_EFF_LSB + NEFF_BITS - 1 downto DELAY_N_EFF_LSB) <= fs(F_DNEFF_HI) & fs(F_DNEFF_LO);
              commit_word(DELAY_TAU0_LSB + TAU0_BITS - 1 downto DELAY_TAU0_LSB) <= fs(F_TAU0)(TAU0_BITS - 1 downto 0);
              commit_word(DELAY_TAU1_LSB + TAU1_BITS - 1 downto DELAY_TAU1_LSB) <= fs(F_TAU1)(TAU1_BITS - 1 downto 0);
            end if;
          end if;
        end if;
      end if;
    end if;
  end process;

  -- -- reads -------------------------------------------------------------------------------------
  s_axil_arready <= not rvalid;
  s_axil_rvalid <= rvalid;
  s_axil_rdata <= rdata;
  s_axil_rresp <= rresp;
  process (clk)
    variable a : natural;
  begin
    if rising_edge(clk) then
      if rst = '1' then
        rvalid <= '0';
      elsif rvalid = '1' then
        if s_axil_rready = '1' then
          rvalid <= '0';
        end if;
      elsif s_axil_arvalid = '1' then
        a := to_integer(unsigned(s_axil_araddr));
        rvalid <= '1';
        rresp <= "00";
        rdata <= (others => '0');
        if a = R_ID then
          rdata <= REGMAP_ID;
        elsif a = R_STATUS then
          rdata(2 downto 0) <= ready_i & late_i & commit_valid;
        elsif a = R_N_PATHS then
          rdata <= std_logic_vector(to_unsigned(N_PATHS, 32));
        elsif in_paths(s_axil_araddr) and field_of(s_axil_araddr) < N_FIELDS then
          rdata <= sh(path_of(s_axil_araddr))(field_of(s_axil_araddr));
        else
          rresp <= "10";
        end if;
      end if;
    end if;
  end process;

  ready <= ready_i;
  err_late_load <= late_i;
  u_top : entity work.ifproc_top
    port map (
      clk => clk, rst => rst, start_sample => start_sample, ready => ready_i,
      s_adc_tvalid => s_adc_tvalid, s_adc_tready => s_adc_tready, s_adc_tdata => s_adc_tdata,
      s_reg_tvalid => commit_valid, s_reg_tready => reg_tready, s_reg_kind => commit_kind,
      s_reg_path => commit_path, s_reg_tdata => commit_word,
      m_out_tvalid => m_out_tvalid, m_out_n => m_out_n, m_beam_tdata => m_beam_tdata, m_fir_tdata => m_fir_tdata,
      m_coeff_tdata => m_coeff_tdata, m_product_tdata => m_product_tdata,
      m_resampler_tdata => m_resampler_tdata,
      sat_fir => sat_fir, sat_coeff => sat_coeff, sat_product => sat_product, sat_beam => sat_beam,
      err_late_load => late_i
    );
end architecture rtl;
