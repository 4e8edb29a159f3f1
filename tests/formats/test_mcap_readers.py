"""The files as other tools read them: every channel decoded by its encoding's standard decoder (what
Lichtblick and Foxglove do: protobuf from the embedded FileDescriptorSet, JSON checked against
its jsonschema), in Python and with the npm reader those apps build on, log_time in file order,
loads beyond the run, the format-1 fixture, SigMF."""

from __future__ import annotations

import hashlib
import json
import math
import re
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import sigmf
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from host.scenario import load_scenario
from host.vectors.golden import rerun
from ifproc.cli import main
from ifproc.formats.export import export
from ifproc.formats.reader import GoldenFile
from ifproc.formats.schema import BLOCK_FIELDS, BLOCK_SCHEMA_NAME
from ifproc.formats.verify import verify

LEGACY = "legacy/ci_modes_v1.mcap"  # format version 1 (ifproc-block), as written before issue 26
JS_DIR = Path(__file__).resolve().parent / "js"  # read_mcap.mjs, its package.json and lockfile
NPM_DIR = JS_DIR.parents[2] / ".venv" / "npm"  # where read_mcap.mjs loads its packages from; `make clean` removes it
# No install scripts (protobufjs's only checks its CLI); one retry: offline, npm's default two take
# over a minute to give up.
NPM_CI = ("npm", "ci", "--ignore-scripts", "--no-audit", "--no-fund", "--fetch-retries=1")
NPM_TIMEOUT_S = 300  # a first install takes seconds; an unreachable registry, npm's retries
NO_NODE = "{} is not installed: the npm MCAP reader test needs Node.js and npm (Debian: apt-get install nodejs npm)"


@pytest.fixture(scope="module")
def run_mcap(tiny_leo, tmp_path_factory) -> str:
    """`ifproc run` (`make run`'s command) on the small LEO scenario: its run.mcap."""
    out = tmp_path_factory.mktemp("run")
    assert main(["run", "--scenario", tiny_leo, "--out", str(out)]) == 0
    return str(out / "run.mcap")


def _decoders(path: str):
    """Every message of `path` decoded as a Lichtblick-style reader does: {topic: [decoded]}."""
    classes, validators, out = {}, {}, {}
    with open(path, "rb") as f:
        for schema, channel, msg in make_reader(f).iter_messages(log_time_order=False):
            enc = channel.message_encoding
            if enc == "protobuf":
                assert schema.encoding == "protobuf"
                if schema.id not in classes:
                    pool = descriptor_pool.DescriptorPool()
                    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                        pool.Add(fd)
                    classes[schema.id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
                m = classes[schema.id].FromString(msg.data)
                assert m.SerializeToString() == msg.data  # the canonical encoding, byte for byte
            else:
                assert (enc, schema.encoding) == ("json", "jsonschema"), channel.topic
                if schema.id not in validators:
                    validators[schema.id] = jsonschema.Draft7Validator(json.loads(schema.data))
                m = json.loads(msg.data)
                validators[schema.id].validate(m)
            out.setdefault(channel.topic, []).append(m)
    return out


def test_every_channel_of_a_run_decodes_with_its_standard_decoder(run_mcap):
    g = GoldenFile(run_mcap)
    decoded = _decoders(run_mcap)
    assert set(decoded) == set(g.channels)  # every channel, none refused
    bits = g.config.beam.format.bits
    for ident in g.select("beam"):
        blocks = decoded[ident.topic]
        iq = np.concatenate([np.array(m.iq).reshape(-1, 2) for m in blocks])
        want = np.array([(i, q) for _, i, q in g.samples(ident)])
        np.testing.assert_array_equal(iq, want)  # bit-exact through google.protobuf
        # The beam power summary plots (one number per block) and is the power of those samples.
        power = [m["power_dbfs"] for m in decoded["/summary" + ident.topic]]
        assert len(power) == len(blocks) and all(math.isfinite(p) for p in power)
        for m, p in zip(blocks, power):
            x = np.array(m.iq, np.float64).reshape(-1, 2)
            assert p == pytest.approx(10 * np.log10(np.mean(np.sum(x * x, axis=1)) / 4.0 ** (bits - 1)), abs=1e-9)
    path = decoded["/summary/path/a0/X/t0/b0"]
    assert len(path) == len(blocks) and path[0]["coeff_magnitude"] > 0


def test_the_sample_schema_is_the_documented_one():
    from ifproc.formats.schema import BLOCK_DESCRIPTOR, BLOCK_PROTO

    fd = descriptor_pb2.FileDescriptorSet.FromString(BLOCK_DESCRIPTOR).file[0]
    (msg,) = fd.message_type
    assert f"{fd.package}.{msg.name}" == BLOCK_SCHEMA_NAME and fd.syntax == "proto3"
    assert [(f.name, f.number) for f in msg.field] == [(f.name, f.number) for f in BLOCK_FIELDS]
    assert msg.field[-1].type == descriptor_pb2.FieldDescriptorProto.TYPE_SFIXED32
    assert "repeated sfixed32 iq = 12;" in BLOCK_PROTO


def _log_times(path: str) -> list[int]:
    with open(path, "rb") as f:
        return [r.log_time for r in StreamReader(f).records if isinstance(r, Message)]


def test_log_time_never_goes_back_in_file_order(run_mcap, tiny_leo, golden_files, tmp_path):
    """What `mcap doctor --strict-message-order` checks, on every kind of file the project writes."""
    leo = str(tmp_path / "leo.mcap")
    assert main(["golden", "--scenario", tiny_leo, "--ms", "0.2", "--taps", "all", "--out", leo]) == 0
    for path in [run_mcap, leo, *map(str, golden_files)]:
        t = _log_times(path)
        assert t and t == sorted(t), path
    # A LEO scenario stamps in UTC from its utc_start; a tone scenario from 0.
    origin = load_scenario("default").utc_start_ns
    assert GoldenFile(run_mcap).time_origin_ns == origin == _log_times(run_mcap)[0]
    assert GoldenFile(str(golden_files[0])).time_origin_ns == 0


def _npm_error(stderr: str) -> str:
    """npm's own words for a failure: its first error line that is not a code or a stack frame."""
    prefix = re.compile(r"npm (error|ERR!)")  # current npm; npm 9 (Debian 12's) writes "npm ERR!"
    said = [prefix.sub("", ln, count=1).strip() for ln in stderr.splitlines() if prefix.match(ln)]
    return next((s for s in said if s.split(" ")[0] not in ("", "code", "syscall", "errno", "at")), stderr.strip())


@pytest.fixture(scope="module")
def read_mcap_js():
    """read(path): js/read_mcap.mjs's JSON for an MCAP file (@mcap/core's indexed and streaming readers).

    Its npm packages are installed into .venv/npm from the lockfile with ``npm ci`` once, and again
    when the lockfile changes.  The test is skipped, saying why, where node or npm is missing or
    the install fails (no registry); a read or decode error of the script fails it.
    """
    for tool in ("node", "npm"):
        if shutil.which(tool) is None:
            pytest.skip(NO_NODE.format(tool))
    lock = (JS_DIR / "package-lock.json").read_bytes()
    stamp = NPM_DIR / ".installed"  # the lockfile's hash, written once `npm ci` succeeded
    digest = hashlib.sha256(lock).hexdigest()
    if not stamp.exists() or stamp.read_text() != digest:
        NPM_DIR.mkdir(parents=True, exist_ok=True)
        for name in ("package.json", "package-lock.json"):
            shutil.copyfile(JS_DIR / name, NPM_DIR / name)
        try:
            done = subprocess.run(
                [*NPM_CI, "--prefix", str(NPM_DIR)], capture_output=True, text=True, timeout=NPM_TIMEOUT_S
            )
        except subprocess.TimeoutExpired:
            pytest.skip(f"`npm ci` into {NPM_DIR} took over {NPM_TIMEOUT_S} s (no npm registry reachable?)")
        if done.returncode != 0:
            pytest.skip(f"`npm ci` into {NPM_DIR} failed: {_npm_error(done.stderr)}")
        stamp.write_text(digest)

    def read(path: str) -> dict:
        done = subprocess.run(
            ["node", str(JS_DIR / "read_mcap.mjs"), path], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0, done.stderr.strip()
        return json.loads(done.stdout)

    return read


@pytest.fixture(scope="module")
def lz4_mcap(tiny_leo, tmp_path_factory) -> str:
    """`ifproc golden` of the small LEO scenario in lz4 chunks (zstd is the default; Foxglove reads both)."""
    path = str(tmp_path_factory.mktemp("lz4") / "leo_lz4.mcap")
    assert main(["golden", "--scenario", tiny_leo, "--ms", "0.2", "--compression", "lz4", "--out", path]) == 0
    return path


@pytest.mark.parametrize("name, compression", [("run", "zstd"), ("lz4", "lz4"), ("ci", "zstd"), ("corners", "zstd")])
def test_the_npm_mcap_reader_decodes_every_message_to_the_same_codes(
    name, compression, request, fixtures_dir, read_mcap_js
):
    """@mcap/core (indexed and streaming), protobufjs from the schema record, JSON.parse: every
    message of every channel decodes, the counts are the Python reader's and each sample channel's
    first block carries GoldenFile's integers."""
    if name in ("run", "lz4"):
        path = request.getfixturevalue(f"{name}_mcap")
    else:
        path = str(fixtures_dir / "golden" / f"{name}.mcap")
    got = read_mcap_js(path)
    with open(path, "rb") as f:
        counts = Counter(channel.topic for _, channel, _ in make_reader(f).iter_messages(log_time_order=False))
    g = GoldenFile(path)
    first = {}
    for topic, info in g.channels.items():
        if info.ident is not None:
            b = next(g.blocks(info.ident))
            first[topic] = {
                "stage": b.ident.stage,
                "index": b.ident.index,
                "antenna": -1 if b.ident.antenna is None else b.ident.antenna,
                "pol": b.ident.pol,
                "tuning": b.ident.tuning,
                "beam": -1 if b.ident.beam is None else b.ident.beam,
                "signed": b.signed,
                "bits": b.bits,
                "frac": b.frac,
                "first_sample": str(b.first_sample),  # uint64: a decimal string from the script
                "n_samples": b.n_samples,
                "iq": list(b.values),
            }
    assert first and set(counts) == set(g.channels)
    for reader in ("indexed", "stream"):
        assert got[reader]["topics"] == counts, reader
        assert got[reader]["compression"] == [compression], reader
        assert got[reader]["first"] == first, reader
    assert got["stream"]["log_time_non_decreasing"] is True


def test_loads_beyond_the_run_are_marked(run_mcap):
    g = GoldenFile(run_mcap)
    end = g.metadata["ifproc-golden-end"]
    last = int(end["next_output_sample"])
    loads = [ld for kind in ("delay", "coeff") for ld in g.register_loads(kind)]
    beyond = [ld for ld in loads if ld["n"] >= last]
    assert beyond and all(ld.get("beyond_run") is True for ld in beyond)
    assert not any("beyond_run" in ld for ld in loads if ld["n"] < last)
    assert int(end["register_loads_beyond_run"]) == len(beyond)


def test_summaries_sum_to_the_totals(golden_files):
    for path in golden_files:
        g = GoldenFile(str(path))
        totals = json.loads(g.metadata["ifproc-golden-end"]["saturation"])
        for ident in g.select("beam"):
            assert sum(m["saturation"] for m in g.summaries("/summary" + ident.topic)) == totals["beam"][ident.index]
        for ident in g.select("fir"):
            summ = list(g.summaries(f"/summary/path/a{ident.antenna}/{ident.pol}/t{ident.tuning}/b{ident.beam}"))
            for p in ("fir", "coeff", "product"):
                assert sum(m["saturation"][p] for m in summ) == totals[p][ident.index], (path, p)


def test_the_coefficient_summary_is_the_coefficient_tap_at_the_block_start(ci_mcap):
    g = GoldenFile(ci_mcap)
    lsb = 2.0**-g.config.coeff.out.format.frac
    checked = 0
    for ident in g.select("coeff"):
        taps = {s: (a, b) for s, a, b in g.samples(ident)}
        for m in g.summaries(f"/summary/path/a{ident.antenna}/{ident.pol}/t{ident.tuning}/b{ident.beam}"):
            a, b = taps[m["n"]]  # the requantized coefficient: within an LSB of the registers' value
            assert m["coeff_magnitude"] == pytest.approx(math.hypot(a, b) * lsb, abs=lsb)
            if math.hypot(a, b) > 1000:
                assert m["coeff_phase_deg"] == pytest.approx(math.degrees(math.atan2(b, a)), abs=0.1)
            checked += 1
    assert checked == 4 * len(g.select("coeff"))


def test_a_format_1_file_stays_readable_by_reader_verify_and_export(fixtures_dir, tmp_path):
    old_path = str(fixtures_dir / LEGACY)
    old = GoldenFile(old_path)
    assert old.metadata["ifproc-golden"]["format_version"] == "1"
    assert {c.metadata.get("stage") for c in old.channels.values() if c.ident} == set(old.stages)
    new_path = str(tmp_path / "new.mcap")
    rerun(old, new_path)
    assert GoldenFile(new_path).metadata["ifproc-golden"]["format_version"] == "2"
    for stage in old.stages:
        for a, b in ((old_path, new_path), (new_path, old_path)):  # as golden and as result
            rep = verify(a, b, stage)
            assert rep.ok and rep.compared > 0, stage
    for src, out in ((old, tmp_path / "old"), (GoldenFile(new_path), tmp_path / "new")):
        export(src, "hex", str(out), "beam")
    for f in (tmp_path / "old").iterdir():  # the same words; the headers name their source file
        assert f.read_text().splitlines()[2:] == (tmp_path / "new" / f.name).read_text().splitlines()[2:]


@pytest.mark.parametrize("archive", [False, True], ids=["pair", "archive"])
def test_sigmf_validates_and_reads_back_the_codes_with_the_documented_scale(ci_mcap, tmp_path, archive):
    g = GoldenFile(ci_mcap)
    for stage, sel in (("adc", "1/Y/0"), ("beam", "X/0/1"), ("product", "1/X/0/0")):
        ((path, n),) = export(g, "sigmf", str(tmp_path), stage, sel, archive=archive)
        assert path.endswith(".sigmf" if archive else ".sigmf-data")
        rec = sigmf.fromfile(path if archive else path.replace("-data", "-meta"), autoscale=False)
        rec.validate()
        assert rec.get_global_field("core:version") == sigmf.__specification__
        x = rec.read_samples()
        codes = np.array([(i, q) for _, i, q in g.samples(g.select(stage, sel)[0])])
        assert len(x) == n == len(codes)
        np.testing.assert_array_equal(np.stack([x.real, x.imag], axis=1), codes)
        info = g.channels[g.select(stage, sel)[0].topic]
        assert rec.get_global_field("ifproc:frac_bits") == info.frac
        assert rec.get_global_field("ifproc:scale") == 2.0**-info.frac  # value = code * scale
        assert rec.get_global_field("ifproc:bits") == info.bits


def test_sigmf_of_a_leo_run_carries_its_utc(run_mcap, tmp_path):
    g = GoldenFile(run_mcap)
    ((path, _),) = export(g, "sigmf", str(tmp_path), "beam", "X/0/0")
    meta = json.loads(open(path.replace("-data", "-meta")).read())
    assert meta["captures"][0]["core:datetime"] == g.time_origin_utc == "2026-12-22T12:00:00.000000Z"
