"""Every subcommand refuses bad input with one line naming the flag, file or field and the value.

Each case runs in-process through ifproc.cli.main: a non-zero exit, no traceback, the offending
name in the message, and nothing left under the output name.  (The flags of export, verify and
sweep have their own tables beside their tests.)
"""

from __future__ import annotations

import os

import pytest

from ifproc.cli import EXIT_BAD_INPUT, main

NAN_INF = ("nan", "inf", "-inf")


def _cases(tmp, fixtures):
    d = tmp / "a_dir"
    d.mkdir()
    f = tmp / "a_file"
    f.write_text("x")
    latin = tmp / "latin.toml"
    latin.write_bytes(b"[scenario]\nkind = 'tone'\nname = '\xe9'\n")
    no_kind = tmp / "no_kind.toml"
    no_kind.write_text("[scenario]\nseed = 3\n")
    bad_cfg = tmp / "bad_cfg.toml"
    bad_cfg.write_text("[fir]\ntap_bits = 4\ntap_frac = 15\n")
    out = str(tmp / "g.mcap")
    ci = str(fixtures / "golden" / "ci.mcap")
    cases = []
    for ms in (*NAN_INF, "0", "-1", "1e9"):
        cases += [
            (["run", "--scenario", "ci", f"--ms={ms}"], "--ms"),
            (["run", f"--ms={ms}"], "--ms"),
            (["golden", "--out", out, f"--ms={ms}"], "--ms"),
        ]
    cases += [
        (["run", "--ms=900"], "would hold 26.0 GiB of samples in memory"),
        (["run", "--seed", "-1"], "seed: -1"),
        (["run", "--seed", str(2**40)], f"seed: {2**40}"),
        (["golden", "--out", out, "--seed", "-5"], "seed: -5"),
        (["run", "--scenario", "nope"], "nope: neither a built-in scenario"),
        (["run", "--scenario", str(d)], "neither a built-in scenario"),
        (["run", "--scenario", str(latin)], "latin.toml: not UTF-8 text"),
        (["golden", "--out", out, "--scenario", str(no_kind)], "scenario.kind is missing"),
        (["run", "ci", "--scenario", "rtl"], "given twice"),
        (["run", "--config", str(tmp / "missing.toml")], "missing.toml: cannot read"),
        (["run", "--config", str(d)], "cannot read"),
        (["run", "--config", str(bad_cfg)], "fir.tap_frac must be in [0, 11], got 15"),
        (["run", "--json", str(d)], f"--json {d}: is a directory"),
        (["run", "--json", str(tmp / "no" / "x.json")], "does not exist"),
        (["run", "--out", str(f)], f"--out {f}: exists and is not a directory"),
        (["run", "--scenario", "ci", "--device", "tpu:7"], "device: 'tpu:7'"),
        (["golden", "--out", str(d)], f"golden file {d}: is a directory"),
        (["golden", "--out", str(tmp / "no" / "x.mcap")], "does not exist"),
        (["golden", "--out", out, "--taps", "bogus"], "taps: 'bogus'"),
        (["golden", "--out", out, "--config", str(latin)], "not UTF-8 text"),
        (["config", "--config", str(bad_cfg)], "fir.tap_frac"),
        (["config", "--config", str(latin)], "latin.toml: not UTF-8 text"),
        (["fir", "--csv", str(d)], f"--csv {d}: is a directory"),
        (["fir", "--config", str(f)], "a_file: not valid TOML"),
        (["paper", "--out", str(f), "--quick"], "a_file"),
        (["export", ci, "--format", "hex", "--stage", "beam", "--path", "", "--out", str(d)], "--path '': empty"),
        (["export", ci, "--format", "hex", "--stage", "fir", "--beam", " ", "--out", str(d)], "--beam ' ': empty"),
        (["verify", ci, ci, "--stage", "beam", "--max-report", "-1"], "--max-report: -1"),
        (["info", str(d)], "cannot read"),
        (["info", str(f)], "not an MCAP file"),
        (["info", str(tmp / "missing.mcap")], "missing.mcap: cannot read"),
        (["sweep", "--scenario", "rtl", "--param", "coeff.reg_bits=10"], "needs a 'leo' scenario"),
        (["sweep", "--param", "coeff.nope=3"], "coeff.nope"),
    ]
    return cases


def test_bad_input_table(tmp_path, capsys, monkeypatch, fixtures_dir):
    import host.scenario

    monkeypatch.setattr(host.scenario, "_memory_bytes", lambda: 24.0 * 2**30)  # the project's machine
    failures = []
    cases = _cases(tmp_path, fixtures_dir)
    assert len(cases) >= 45
    for argv, fragment in cases:
        before = set(os.listdir(tmp_path))
        rc = main(argv)
        err = capsys.readouterr().err
        left = set(os.listdir(tmp_path)) - before
        if rc != EXIT_BAD_INPUT or "Traceback" in err or fragment not in err or err.count("\n") != 1 or left:
            failures.append(f"{argv}: exit {rc}, left {sorted(left)}, stderr {err!r}")
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("argv", [["run", "--ms", "x"], ["golden"], ["export"], ["nope"]])
def test_argparse_errors_exit_2_with_usage(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and "usage:" in capsys.readouterr().err
