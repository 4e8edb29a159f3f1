"""The testbench directory's one reader (ifproc.formats.tbdir): what it checks on opening, the words
it reads, and the description of a mismatch that verify and the kit share."""

from __future__ import annotations

import json
import re
import shutil

import pytest

from ifproc.datapath.config import STAGES
from ifproc.formats import tbdir
from ifproc.formats.reader import GoldenFile
from ifproc.formats.testbench import write_testbench
from ifproc.formats.verify import verify


@pytest.fixture(scope="module")
def exported(fixtures_dir, tmp_path_factory):
    """exported(name): fixtures/golden/NAME.mcap as a testbench directory (once per module)."""
    made: dict[str, str] = {}

    def get(name: str) -> str:
        if name not in made:
            made[name] = str(tmp_path_factory.mktemp("tb") / name)
            write_testbench(GoldenFile(str(fixtures_dir / "golden" / f"{name}.mcap")), made[name])
        return made[name]

    return get


def _edit_json(path, edit) -> None:
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))


def _samples(m: dict, stage: str) -> list[dict]:
    return [e for e in m["files"] if e["kind"] == "samples" and e["stage"] == stage]


def _coeff_hex(m: dict) -> list[dict]:
    return [e for e in m["files"] if e["kind"] == "coeff_loads" and e["format"] == "hex"]


def test_it_reads_what_the_export_wrote(exported):
    tb = tbdir.TestbenchDir(exported("corners"))
    assert tb.output_stages == list(STAGES) and tb.stages == ["adc", "resampler", *STAGES]
    assert (
        [e["channel"]["index"] for e in tb.channels("fir")] == list(range(16)) == [r["index"] for r in tb.rows("fir")]
    )
    assert tb.config.topology.n_beams == len(tb.rows("beam")) == len(tb.saturation()["beam"]) == 8
    loads = tb.register_loads()
    keys = [(ld.n_eff, ld.kind != "delay", ld.path) for ld in loads]
    assert keys == sorted(keys)  # the order the driver sends them: n_eff, delay first, path
    assert len(loads) == tb.manifest["counts"]["delay_loads"] + tb.manifest["counts"]["coeff_loads"]
    assert min(ld.n_eff for ld in loads) >= tb.manifest["start_sample"] == 677


def _drop_listed(tb):
    (tb / "regs" / "delay" / "delay_a0_X_t0_b0.csv").unlink()


def _cut_toml(tb):
    toml = tb / "config" / "config.toml"
    toml.write_text(toml.read_text().replace("n_antennas = 2", "n_antennas = 3"))


# (edit of a copy of ci's directory, the message the reader refuses it with)
REFUSED = {
    "not-a-testbench": (
        lambda tb: (tb / "manifest.json").unlink(),
        "ci: no readable manifest.json (No such file or directory): not a testbench directory",
    ),
    "manifest-not-json": (lambda tb: (tb / "manifest.json").write_text("{"), "manifest.json: not JSON (Expecting"),
    "another-version": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: m.update(version=2)),
        "manifest.json: format 'ifproc-testbench' version 2; ifproc reads ifproc-testbench version 1",
    ),
    "no-files-list": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: m.update(files="x")),
        "manifest.json: no 'files' list",
    ),
    "listed-file-missing": (_drop_listed, "delay_a0_X_t0_b0.csv: listed in the manifest but missing"),
    "config-json-not-toml": (
        lambda tb: _edit_json(tb / "config" / "config.json", lambda c: c["config"]["fir"].update(tap_frac=15)),
        "config.json: its 'config' is not the configuration of config/config.toml",
    ),
    "config-toml-other-topology": (_cut_toml, "config.json: its 'config' is not the configuration"),
    "config-json-ratio": (
        lambda tb: _edit_json(tb / "config" / "config.json", lambda c: c["ratio"].update(r_num=3)),
        "config.json: ratio = {'r_num': 3, 'r_den': 103}; config/config.toml gives 155/103",
    ),
    "config-json-start": (
        lambda tb: _edit_json(tb / "config" / "config.json", lambda c: c.update(start_sample=5)),
        "config.json: start_sample = 5; the manifest says 0",
    ),
    "counts-paths": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: m["counts"].update(paths=9)),
        "manifest.json: counts.paths = 9; config/config.toml has 8 paths",
    ),
    "no-sample-channel": (
        lambda tb: _edit_json(
            tb / "manifest.json", lambda m: m.update(files=[e for e in m["files"] if e["kind"] != "samples"])
        ),
        "its 'files' list holds no sample channel (kind 'samples')",
    ),
    "channel-twice": (
        lambda tb: _edit_json(
            tb / "manifest.json", lambda m: _samples(m, "beam")[1]["channel"].update(index=0, selector="X/0/0")
        ),
        "manifest.json: stage beam: channels [0, 0, 2, 3] listed; config/config.json has 4 beams, each listed once",
    ),
    "channel-unknown": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: _samples(m, "beam")[0]["channel"].update(index=4)),
        "(index 4) is not one of config/config.json's beams",
    ),
    "channel-bits-string": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: _samples(m, "fir")[0].update(bits="18")),
        "('samples/fir/fir_a0_X_t0_b0.hex'): a channel, bits, first_sample or words of the wrong type",
    ),
    "stage-of-two-widths": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: _samples(m, "coeff")[3].update(bits=17)),
        "manifest.json: stage coeff: channels of [17, 18] bits; one width a stage",
    ),
    "channel-short-of-the-run": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: _samples(m, "product")[2].update(words=8000)),
        "samples from 0, 8000 words; counts.first_output_sample = 0, counts.output_samples = 8237",
    ),
    "layout-not-the-configuration": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: m["word_layouts"]["coeff"]["fields"][1].update(lsb=0)),
        "manifest.json: word_layouts.coeff is not the layout of config/config.toml's register formats",
    ),
    "coeff-file-twice": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: _coeff_hex(m)[1].update(path_index=0)),
        "manifest.json: coeff load files of paths [0, 0, 2, 3, 4, 5]; config/config.json has 8 paths, one file each",
    ),
    "delay-load-count": (
        lambda tb: _edit_json(tb / "manifest.json", lambda m: m["counts"].update(delay_loads=17)),
        "manifest.json: delay load files hold 16 words; counts.delay_loads = 17",
    ),
    "saturation-per-path": (
        lambda tb: _edit_json(tb / "saturation.json", lambda s: s["totals"]["fir"].pop()),
        "saturation.json: totals.fir: 7 counters; config/config.json has 8 paths",
    ),
    "saturation-negative": (
        lambda tb: _edit_json(tb / "saturation.json", lambda s: s["totals"]["beam"][0].update(count=-1)),
        "saturation.json: totals.beam[0].count = -1 is not a non-negative integer",
    ),
}


@pytest.mark.parametrize("edit, message", REFUSED.values(), ids=REFUSED.keys())
def test_an_inconsistent_directory_is_refused_by_the_kit_and_by_verify(exported, tmp_path, edit, message):
    tb = tmp_path / "ci"
    shutil.copytree(exported("ci"), tb)
    tbdir.TestbenchDir(str(tb))  # the copy reads before the edit
    edit(tb)
    with pytest.raises(tbdir.TestbenchError, match=re.escape(message)):
        tbdir.TestbenchDir(str(tb))
    with pytest.raises(tbdir.TestbenchError, match=re.escape(message)):
        verify(str(tb), str(tb))


def test_words_are_read_strictly_and_counted(exported, tmp_path):
    tb = tmp_path / "ci"
    shutil.copytree(exported("ci"), tb)
    beam = tb / "samples" / "beam" / "beam_X_t0_b0.hex"
    text = beam.read_text()
    beam.write_text("".join(text.splitlines(keepends=True)[:-1]))
    reader = tbdir.TestbenchDir(str(tb))
    with pytest.raises(tbdir.TestbenchError, match=r"beam_X_t0_b0.hex: 8236 words; the manifest says 8237"):
        reader.words(reader.channels("beam")[0])
    lines = text.splitlines()
    beam.write_text("\n".join([*lines[:3], "0000x000", *lines[4:]]) + "\n")  # line 4: its second word
    with pytest.raises(tbdir.TestbenchError, match=r"beam_X_t0_b0.hex:4: '0000x000' has a non-hex character 'x'"):
        reader.words(reader.channels("beam")[0])
    delay = tb / "regs" / "delay" / "delay_a1_Y_t0_b1.hex"
    delay.write_text(delay.read_text() + "1" + "0" * 28 + "\n")  # a word of 113 bits, the layout has 109
    with pytest.raises(tbdir.TestbenchError, match=r"delay_a1_Y_t0_b1.hex:5: word '10+' is wider than 109 bits"):
        reader.register_loads()


def test_a_sample_word_packs_and_unpacks_at_its_extremes():
    for bits in (1, 8, 18, 32):
        lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
        for i, q in ((lo, hi), (hi, lo), (-1, 0), (0, -1)):
            word = tbdir.pack_word(i, q, bits)
            assert word < 1 << (2 * bits) and tbdir.unpack_word(word, bits) == (i, q)
            assert len(tbdir.hex_word(word, 2 * bits)) == tbdir.hex_digits(bits)
    assert tbdir.hex_word(-2, 18) == "3fffe" and tbdir.to_signed(0x3FFFE, 18) == -2


def test_one_description_of_a_mismatch_for_verify_and_the_kit():
    beam = tbdir.describe_channel("beam", None, "X", 0, 0)
    assert tbdir.Mismatch("beam", beam, 17, (18, -2), (19, -2), 16, "out.hex:19").describe() == (
        "stage beam, beam (pol X, tuning 0, beam 0), sample 17 (out.hex:19): "
        "expected I=0x0012 (18) Q=0xfffe (-2), got I=0x0013 (19) Q=0xfffe (-2)"
    )
    path = tbdir.describe_channel("coeff", 1, "X", 0, 0) + " [1/X/0/0]"
    assert tbdir.Mismatch("coeff", path, 769, (-36044, 29490), (-36044, 29491), 18).describe() == (
        "stage coeff, path (antenna 1, pol X, tuning 0, beam 0) [1/X/0/0], sample 769: "
        "expected a=0x37334 (-36044) b=0x07332 (29490), got a=0x37334 (-36044) b=0x07333 (29491)"
    )
