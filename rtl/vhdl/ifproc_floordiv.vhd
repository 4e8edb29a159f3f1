-- ifproc_floordiv: sequential floor division of a signed W-bit dividend by a positive divisor; the
-- VHDL twin of ../ifproc_floordiv.sv.
--
-- quotient = floor(dividend / divisor), remainder = dividend - quotient * divisor in
-- [0, divisor): the `floor` and `mod` of docs/fixed-point.md.  One quotient bit per cycle
-- (restoring division of the magnitude, its leading zeros skipped): `done` pulses as many cycles
-- after `start` as the magnitude has significant bits (at least one), and the results hold until
-- the next start.  A negative dividend x is divided as not x = -x - 1 >= 0, which gives the floor
-- without overflow: x = (not q) * d + (d - 1 - r) when not x = q * d + r.
library ieee;
use ieee.std_logic_1164.all;
use ieee.numeric_std.all;

entity ifproc_floordiv is
  generic (
    W  : integer := 64;
    DW : integer := 32
  );
  port (
    clk       : in  std_logic;
    rst       : in  std_logic;
    start     : in  std_logic;
    dividend  : in  signed(W - 1 downto 0);
    divisor   : in  unsigned(DW - 1 downto 0);
    done      : out std_logic := '0';
    quotient  : out signed(W - 1 downto 0);
    remainder : out unsigned(DW - 1 downto 0)
  );
end entity ifproc_floordiv;

architecture rtl of ifproc_floordiv is
  signal a, qu, mag : unsigned(W - 1 downto 0) := (others => '0');
  signal d, r : unsigned(DW - 1 downto 0) := (others => '0');
  signal neg, running : std_logic := '0';
  signal left, sig : natural range 0 to W := 0;  -- bits still to do; significant bits of mag
  signal shifted : unsigned(DW downto 0);
begin
  mag <= unsigned(not dividend) when dividend(W - 1) = '1' else unsigned(dividend);
  process (mag)
    variable s : natural range 1 to W;
  begin
    s := 1;
    for i in 1 to W - 1 loop
      if mag(i) = '1' then
        s := i + 1;
      end if;
    end loop;
    sig <= s;
  end process;
  shifted <= r & a(W - 1);
  quotient <= signed(not qu) when neg = '1' else signed(qu);
  remainder <= d - 1 - r when neg = '1' else r;

  process (clk)
  begin
    if rising_edge(clk) then
      done <= '0';
      if rst = '1' then
        running <= '0';
      elsif start = '1' then
        neg <= dividend(W - 1);
        a <= shift_left(mag, W - sig);
        d <= divisor;
        r <= (others => '0');
        qu <= (others => '0');
        left <= sig;
        running <= '1';
      elsif running = '1' then
        if shifted >= ('0' & d) then
          r <= resize(shifted - ('0' & d), DW);
          qu <= qu(W - 2 downto 0) & '1';
        else
          r <= shifted(DW - 1 downto 0);
          qu <= qu(W - 2 downto 0) & '0';
        end if;
        a <= shift_left(a, 1);
        left <= left - 1;
        if left = 1 then
          running <= '0';
          done <= '1';
        end if;
      end if;
    end if;
  end process;
end architecture rtl;
