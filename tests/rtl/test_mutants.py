"""Mutation testing of the reference RTL (tests/rtl/mutants.py, docs/rtl.md): the unmodified RTL is
bit-exact on every file of the golden suite, and one injected bug of each class is caught by the
suite file the catalogue names, with a first line that names stage, path, sample and corner."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

from ifproc.testbench.runner import run

# mutants.py is `make mutants`' command and this file's catalogue; test folders are not on sys.path.
_spec = importlib.util.spec_from_file_location("mutants", Path(__file__).with_name("mutants.py"))
mutants = sys.modules["mutants"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mutants)
CATALOGUE, RTL_DIR, SUITE_ORDER = mutants.CATALOGUE, mutants.RTL_DIR, mutants.SUITE_ORDER
TABLE_BEGIN, TABLE_END = mutants.TABLE_BEGIN, mutants.TABLE_END

pytestmark = pytest.mark.slow
BY_NAME = {m.name: m for m in CATALOGUE}
DOCS = RTL_DIR.parent / "docs" / "rtl.md"


@pytest.fixture(scope="session")
def suite_tb(tmp_path_factory):
    """suite_tb(name): the suite file exported as a testbench directory (once per session)."""
    root = str(tmp_path_factory.mktemp("suite_tb"))
    return lambda name: mutants.testbench_dir(name, root)


@pytest.mark.parametrize("name", [f for f in SUITE_ORDER if f != "corners"])  # corners: test_reference_rtl.py
def test_the_reference_rtl_is_bit_exact_on_every_suite_file(name, suite_tb, iverilog, tmp_path):
    report = run(suite_tb(name), str(tmp_path), str(RTL_DIR))
    assert report.ok, report.summary()
    assert all(v["mismatches"] == 0 and v["compared"] == report.outputs_expected for v in report.stages.values())


@pytest.mark.parametrize(
    "name, sim", [(m.name, "icarus") for m in CATALOGUE] + [(n, "ghdl") for n in mutants.VHDL_MUTANTS]
)
def test_an_injected_bug_is_caught_and_named(name, sim, suite_tb, simulator, tmp_path):
    """Under Icarus every mutant of the SystemVerilog RTL, under GHDL the VHDL twin's."""
    simulator(sim)  # skipped, saying why, without it
    m = BY_NAME[name]
    caught, line = mutants.run_mutant(m, suite_tb(m.caught_by), str(tmp_path), sim=sim)
    assert caught, f"{m.define} passes {m.caught_by}"
    if line.startswith("SATURATION"):  # a counter bug: the outputs are bit-exact
        assert re.match(r"SATURATION \w+: \d+ of \d+ counters differ, first \S+: expected \d+, got \d+; ", line), line
        assert "the golden's first event at sample" in line and "guess:" in line, line
    else:
        assert re.match(r"MISMATCH stage \w+, (path|beam) \(.*\), sample \d+ ", line), line
        assert "; corner: " in line, line  # what the golden knows about the sample
    assert m.named in line, line  # the corner or the guess that names the bug's class


def test_the_catalogue_is_the_rtl_s_and_the_docs_table_lists_every_mutant_caught():
    in_rtl = {n for p in RTL_DIR.glob("*.sv") for n in re.findall(r"IFPROC_INJECT_(\w+)", p.read_text())}
    assert in_rtl == set(BY_NAME) and len(CATALOGUE) >= 30
    vhdl = (RTL_DIR / "vhdl" / "ifproc_top.vhd").read_text()
    assert set(re.findall(r"^    IFPROC_INJECT_(\w+) : integer", vhdl, re.M)) == set(mutants.VHDL_MUTANTS)
    assert all(m.caught_by in SUITE_ORDER for m in CATALOGUE)
    doc = DOCS.read_text()
    table = doc.split(TABLE_BEGIN, 1)[1].split(TABLE_END, 1)[0]
    rows = {r.group(1): r.group(2) for r in re.finditer(r"^\| `(\w+)` \|[^|]*\|[^|]*\| ([^|]*) \|", table, re.M)}
    assert set(rows) == set(BY_NAME), "run `make mutants` to rewrite the table of docs/rtl.md"
    for name, caught in rows.items():
        assert f"**{BY_NAME[name].caught_by}**" in caught, (
            f"{name}: {caught} (the catalogue: {BY_NAME[name].caught_by})"
        )
