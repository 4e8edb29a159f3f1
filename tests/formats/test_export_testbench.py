"""The testbench directory (`ifproc export --format testbench`): every file, its layout, its content."""

from __future__ import annotations

import csv
import json
import os
import re

import pytest

from host.scenario import load_scenario
from host.vectors.golden import run_golden
from ifproc import Config, IfprocError
from ifproc.cli import main
from ifproc.formats import hdl, tbdir
from ifproc.formats import testbench as tbx
from ifproc.formats.reader import GoldenFile


@pytest.fixture(scope="module", params=["ci", "corners"])
def exported(request, fixtures_dir, tmp_path_factory) -> tuple[GoldenFile, str]:
    """(golden file, its testbench directory) for ci (start at 0) and corners (start 677, subsets)."""
    golden = GoldenFile(str(fixtures_dir / "golden" / f"{request.param}.mcap"))
    out = str(tmp_path_factory.mktemp("tb") / request.param)
    tbx.write_testbench(golden, out)
    return golden, out


def _files_under(root: str) -> set[str]:
    return {os.path.relpath(os.path.join(d, f), root).replace(os.sep, "/") for d, _, fs in os.walk(root) for f in fs}


def test_manifest_lists_every_file_and_the_golden_identity(exported):
    golden, out = exported
    tb = tbdir.TestbenchDir(out)
    m = tb.manifest
    assert _files_under(out) == {e["path"] for e in m["files"]} | {tbdir.MANIFEST}
    assert (m["format"], m["version"]) == ("ifproc-testbench", 1)
    assert m["complete"] and m["golden"]["complete"] and m["warnings"] == []
    assert m["golden"]["sha256"] == tbx._sha256(golden.path) and m["golden"]["bytes"] == os.path.getsize(golden.path)
    assert m["start_sample"] == golden.start_sample == tb.config_json["start_sample"]
    assert m["stages"] == list(golden.stages)
    assert m["golden"]["coverage"] == golden.coverage
    kinds = {e["kind"] for e in m["files"]}
    assert kinds == {"config", "fir_table", "samples", "delay_loads", "coeff_loads", "saturation"}


def test_every_stage_channel_is_the_golden_bit_for_bit(exported):
    golden, out = exported
    tb = tbdir.TestbenchDir(out)
    for stage in golden.stages:
        entries = tb.channels(stage)
        assert [e["channel"]["topic"] for e in entries] == [i.topic for i in golden.select(stage)]
        for entry, ident in zip(entries, golden.select(stage)):
            info = golden.channels[ident.topic]
            assert (entry["first_sample"], entry["words"], entry["bits"]) == (
                info.first_sample,
                info.samples,
                info.bits,
            )
            got = [(i, q) for _, i, q in tbdir.read_hex(tb.file(entry["path"]), info.bits)]
            assert got == [(i, q) for _, i, q in golden.samples(ident)], entry["path"]


def test_register_loads_in_hex_csv_and_json_are_the_golden_loads(exported):
    golden, out = exported
    tb = tbdir.TestbenchDir(out)
    layouts = tb.manifest["word_layouts"]
    assert {k: layouts[k] for k in tbdir.REG_KINDS} == tbdir.register_layouts(golden.config)
    for kind in tbdir.REG_KINDS:
        names = [f["name"] for f in layouts[kind]["fields"]][1:]
        want = sorted((ld["path"], ld["n"], *(ld[k] for k in names)) for ld in golden.register_loads(kind))
        from_hex = sorted(
            (ld.path, ld.n_eff, *(ld.fields[k] for k in names)) for ld in tb.register_loads() if ld.kind == kind
        )
        assert from_hex == want and want
        rows, docs = [], []
        for e in tb.manifest["files"]:
            if e["kind"] != f"{kind}_loads":
                continue
            if e["format"] == "csv":
                with open(tb.file(e["path"])) as f:
                    body = [ln for ln in f if not ln.startswith("#")]
                rows += [(e["path_index"], *map(int, r.values())) for r in csv.DictReader(body)]
            elif e["format"] == "json":
                with open(tb.file(e["path"])) as f:
                    doc = json.load(f)
                docs += [(doc["path"]["index"], ld["n_eff"], *(ld[k] for k in names)) for ld in doc["loads"]]
        assert sorted(rows) == sorted(docs) == want


def test_a_word_packs_and_unpacks_every_field_at_its_extremes():
    cfg = Config()
    lay = tbdir.register_layouts(cfg)["coeff"]
    lo, hi = cfg.coeff.c0_format.min_int, cfg.coeff.c1_format.max_int
    values = {"n_eff": (1 << 53) - 1, "a0": lo, "a1": hi, "b0": -1, "b1": cfg.coeff.c1_format.min_int}
    assert tbdir.unpack_fields(lay, tbdir.pack_fields(lay, values)) == values
    assert tbdir.pack_fields(lay, values) < 1 << lay["bits"] and lay["bits"] == 64 + 2 * 18 + 2 * 18


def test_saturation_and_configuration_are_the_golden_ones(exported):
    golden, out = exported
    tb = tbdir.TestbenchDir(out)
    end = json.loads(golden.metadata["ifproc-golden-end"]["saturation"])
    assert tb.saturation() == end
    cj = tb.config_json
    assert Config.from_dict(cj["config"]) == golden.config
    assert cj["fir"]["table"] == golden.fir_table
    assert [p["selector"] for p in cj["paths"]] == [i.selector for i in golden.select("fir")]
    assert [b["n_paths"] for b in cj["beams"]] == [
        len(golden.config.topology.subset(b["tuning"], b["beam"])) for b in cj["beams"]
    ]
    for stage, point in cj["requant_points"].items():
        rp = getattr(golden.config.requant_points, stage)
        assert (point["frac_in"], point["bits"], point["quantization"]) == (
            rp.frac_in,
            rp.requant.format.bits,
            rp.requant.quantization.name,
        )
    bits = golden.config.fir.tap_bits
    taps = tbdir.read_words(tb.file("config/fir_table.hex"), bits, golden.config.fir.n_phases * 8)
    assert [tbdir.to_signed(w, bits) for w in taps] == [h for row in golden.fir_table for h in row]
    assert cj == json.loads(json.dumps(hdl.config_json(golden.config, golden.start_sample)))
    for suffix, package in ((".sv", hdl.sv_package), (".vhd", hdl.vhdl_package)):
        with open(tb.file(f"config/{hdl.PACKAGE}{suffix}")) as f:
            assert f.read() == package(golden.config, golden.start_sample, os.path.basename(golden.path))


def test_cli_writes_the_directory_and_refuses_to_overwrite(ci_mcap, tmp_path, capsys):
    out = tmp_path / "tb"
    out.mkdir()  # an empty directory is fine
    assert main(["export", ci_mcap, "--format", "testbench", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "manifest.json" in said and "8 paths" in said and "16 delay and 64 coefficient loads" in said
    assert main(["export", ci_mcap, "--format", "testbench", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"ifproc export: error: --out {out}: exists and is not empty (give --force to replace it)"
    (out / "notes.txt").write_text("mine")  # a person's file: --force does not remove it
    assert main(["export", ci_mcap, "--format", "testbench", "--out", str(out), "--force"]) == 2
    assert "does not list, 1 entry: notes.txt;" in capsys.readouterr().err and (out / "notes.txt").exists()
    (out / "notes.txt").unlink()
    assert main(["export", ci_mcap, "--format", "testbench", "--out", str(out), "--force"]) == 0
    assert (out / "manifest.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tb"]  # no temporary directory left


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--stage", "beam"], "--stage: --format testbench exports every stage and channel; drop it"),
        (["--format", "hex", "--stage", "beam", "--force"], "--force: only for --format testbench"),
    ],
)
def test_flags_that_do_not_apply_are_refused(ci_mcap, tmp_path, capsys, extra, message):
    argv = ["export", ci_mcap, "--out", str(tmp_path / "x")]
    argv += extra if "--format" in extra else ["--format", "testbench", *extra]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_failed_export_leaves_no_directory(ci_mcap, tmp_path, monkeypatch):
    def fail(*_args):
        raise OSError(28, "No space left on device", "saturation.json")

    monkeypatch.setattr(tbx, "_saturation_files", fail)
    with pytest.raises(IfprocError, match=re.escape("cannot write (No space left on device: saturation.json)")):
        tbx.write_testbench(GoldenFile(ci_mcap), str(tmp_path / "tb"))
    assert list(tmp_path.iterdir()) == []


def test_an_incomplete_golden_file_is_said_on_the_terminal_and_in_the_manifest(tmp_path, capsys):
    polls = []

    def stop_after_two_blocks():
        polls.append(1)
        return "SIGINT" if len(polls) > 2 else None

    path = str(tmp_path / "cut.mcap")
    run_golden(path, load_scenario("ci"), taps=("fir",), should_stop=stop_after_two_blocks)
    out = tmp_path / "tb"
    assert main(["export", path, "--format", "testbench", "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "golden file INCOMPLETE" in cap.out
    assert f"ifproc export: warning: {path} is INCOMPLETE (stop reason: SIGINT)" in cap.err
    m = tbdir.TestbenchDir(str(out)).manifest
    assert not m["complete"] and m["golden"]["stop_reason"] == "SIGINT" and "INCOMPLETE" in m["warnings"][0]
    assert m["golden"]["blocks"] == 2 and m["counts"]["output_samples"] < 8237
    assert {e["header_lines"] for e in m["files"] if e["kind"] == "samples"} == {3}  # the INCOMPLETE line
