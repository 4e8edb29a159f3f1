"""The testbench directory's format and its one reader, with the standard library only.

``ifproc export --format testbench`` writes the directory (:mod:`ifproc.formats.testbench`);
``ifproc verify`` (a testbench directory as the golden side) and the cocotb kit
(:mod:`ifproc.testbench`) read it with :class:`TestbenchDir`.  This module is the one home of
what they share: the manifest's name, format and version; the hex words (write, read strictly,
sign-extend); the register-load word layout; the one-line description of a mismatch;
``saturation.json``.  It imports only the standard library, ``ifproc.errors`` and the warp-free
``ifproc.datapath.config`` and ``.fixed``, so that the kit, which reads no MCAP, loads neither
mcap, warp nor numpy through it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass

from ..datapath.config import STAGES, Config
from ..errors import IfprocError, as_int

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "ifproc-testbench"
MANIFEST_VERSION = 1
CONFIG_JSON = "config/config.json"
CONFIG_TOML = "config/config.toml"
SATURATION_FILE = "saturation.json"
NEFF_BITS = 64  # the n_eff field of a register-load word: absolute output sample indices < 2**53
REG_KIND_CODES = {"delay": 0, "coeff": 1}  # the DUT's s_reg_kind
REG_KINDS = tuple(REG_KIND_CODES)
# the config/config.json table that lists a stage's channels, in row order
CHANNEL_TABLES = {"adc": "streams", "resampler": "paths", **{s: "beams" if s == "beam" else "paths" for s in STAGES}}


class TestbenchError(IfprocError):
    """A testbench directory, or a file in its format (hex words, ``saturation.json``), that is
    missing, unreadable or inconsistent (the message names the file)."""

    __test__ = False  # not a pytest test class


# -- hex words -------------------------------------------------------------------------------------
def to_signed(v: int, bits: int) -> int:
    """Read an unsigned B-bit field as two's complement.

    Parameters
    ----------
    v : int
        The field, in [0, 2**bits).
    bits : int
        Its width B.

    Returns
    -------
    int
        The signed value, in [-2**(B-1), 2**(B-1)).
    """
    return v - (1 << bits) if v >> (bits - 1) else v


def word_digits(bits: int) -> int:
    """The hex digits of a `bits`-wide word: ceil(bits / 4)."""
    return -(-bits // 4)


def hex_digits(bits: int) -> int:
    """The number of hex digits of one packed sample word.

    Parameters
    ----------
    bits : int
        Width B of each of I and Q.

    Returns
    -------
    int
        The digits of a 2B-bit ``{I, Q}`` word: ceil(2B / 4).
    """
    return word_digits(2 * bits)


def hex_word(word: int, bits: int) -> str:
    """A `bits`-wide word as the files write it: its low `bits` bits, :func:`word_digits` lower-case
    hex digits (a negative code comes out in two's complement)."""
    return f"{word & ((1 << bits) - 1):0{word_digits(bits)}x}"


def component_names(stage: str) -> tuple[str, str]:
    """The names of a sample's two components: (a, b) for stage coeff, (u, tau) for stage resampler
    (docs/mcap.md), else (I, Q)."""
    return {"coeff": ("a", "b"), "resampler": ("u", "tau")}.get(stage, ("I", "Q"))


def pack_word(i: int, q: int, bits: int) -> int:
    """Pack one complex sample into a 2B-bit word ``{I[B-1:0], Q[B-1:0]}``.

    Parameters
    ----------
    i, q : int
        The components, signed integer codes (for stage ``'coeff'``: a, b).
    bits : int
        Width B of each component; its two's complement low B bits are kept.

    Returns
    -------
    int
        The unsigned word, I in the high half and Q in the low half.
    """
    mask = (1 << bits) - 1
    return ((i & mask) << bits) | (q & mask)


def unpack_word(word: int, bits: int) -> tuple[int, int]:
    """The signed ``(I, Q)`` of a 2B-bit word ``{I[B-1:0], Q[B-1:0]}`` (:func:`pack_word`'s inverse)."""
    return to_signed(word >> bits, bits), to_signed(word & ((1 << bits) - 1), bits)


def _hex_words(path: str, bits: int | None, layout: str = "") -> Iterator[tuple[int, int]]:
    """(line number, word) of each word of a $readmemh file, strictly (:func:`read_hex`)."""
    digits = None if bits is None else word_digits(bits)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise TestbenchError(f"{path}: cannot read ({e.strerror})") from None
    with f:
        for ln, raw in enumerate(f, 1):
            text = _utf8(raw, path, ln).split("//", 1)[0].strip()
            if not text:
                continue
            for word in text.split():
                w = word.replace("_", "")
                if w.startswith("@"):
                    raise TestbenchError(
                        f"{path}:{ln}: address record {word!r}: expected one word per line, "
                        "consecutive samples, no addresses"
                    )
                if not w:
                    raise TestbenchError(f"{path}:{ln}: {word!r} has no hex digit")
                bad = next((c for c in w if c not in "0123456789abcdefABCDEF"), None)
                if bad is not None:
                    hint = " (an X or Z from the simulation?)" if bad in "xXzZ?" else ""
                    raise TestbenchError(f"{path}:{ln}: {word!r} has a non-hex character {bad!r}{hint}")
                v = int(w, 16)
                if digits is not None and (len(w) > digits or v >> bits):  # more digits, even zeros: another width
                    raise TestbenchError(
                        f"{path}:{ln}: word {word!r} is wider than {bits} bits ({digits} hex digits{layout})"
                    )
                if len(text.split()) > 1:
                    raise TestbenchError(f"{path}:{ln}: {len(text.split())} words on one line; expected one per line")
                yield ln, v


def _utf8(data: bytes, path: str, first_line: int = 1) -> str:
    """`data` (from line `first_line` of `path`) as text; a byte that is not UTF-8 is a
    TestbenchError naming the file, the line and the byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        ln = first_line + data.count(b"\n", 0, e.start)
        raise TestbenchError(f"{path}:{ln}: not UTF-8 text (byte 0x{data[e.start]:02x})") from None


def _count(path: str, n: int, expected: int | None) -> None:
    if expected is not None and n != expected:
        raise TestbenchError(f"{path}: {n} words; the manifest says {expected}")


def read_words(path: str, bits: int | None = None, expected: int | None = None) -> list[int]:
    """The words of a $readmemh hex file, read as strictly as :func:`read_hex`.

    Parameters
    ----------
    path : str
        The file.
    bits : int, optional
        The word width: a word with more than :func:`word_digits` digits or bits is an error.
    expected : int, optional
        The word count the manifest gives; another count is an error.

    Returns
    -------
    list of int
        The words, unsigned, in file order.

    Raises
    ------
    TestbenchError
        If the file cannot be read, a line is not one hex word, or the count differs from `expected`.
    """
    words = [w for _, w in _hex_words(path, bits)]
    _count(path, len(words), expected)
    return words


def read_hex(path: str, bits: int, expected: int | None = None) -> Iterator[tuple[int, int, int]]:
    """Read a $readmemh hex file of ``{I, Q}`` words strictly: the inverse of the hex export.

    ``//`` comments, blank lines and ``_`` digit separators are accepted, upper or lower case;
    anything else is an error that names the file, the line and the text.  The file is read
    lazily, so errors are raised while iterating.

    Parameters
    ----------
    path : str
        The hex file (e.g. an RTL simulation's ``$writememh`` output).
    bits : int
        Width B of each of I and Q: a word has at most ``hex_digits(bits)`` digits (leading
        zeros count: a longer word comes from a writer of another width) and 2B bits.
    expected : int, optional
        The word count the manifest gives; another count is an error (after the last word).

    Yields
    ------
    tuple of (int, int, int)
        ``(line number, I, Q)`` of each word, line numbers from 1, I and Q signed.

    Raises
    ------
    TestbenchError
        If the file cannot be read, or a line holds an address record (``@...``), a non-hex
        character (an X or Z from the simulation, say), a word wider than 2B bits, or more than
        one word; or the count differs from `expected`.
    """
    n = 0
    for ln, v in _hex_words(path, 2 * bits, f": {{I[{bits - 1}:0], Q[{bits - 1}:0]}} of s{bits}"):
        n += 1
        yield ln, *unpack_word(v, bits)
    _count(path, n, expected)


# -- register-load words ---------------------------------------------------------------------------
def register_layouts(cfg: Config) -> dict[str, dict]:
    """The word layout of a delay and of a coefficient load.

    A load is one word, its fields concatenated most significant first, each in two's complement
    (signed) or plain binary of its register format: delay ``{n_eff, tau0, tau1}``, coefficient
    ``{n_eff, a0, a1, b0, b1}``, ``n_eff`` :data:`NEFF_BITS` wide.

    Parameters
    ----------
    cfg : Config
        The configuration (its register formats give the field widths).

    Returns
    -------
    dict of str to dict
        Per kind (``'delay'``, ``'coeff'``): ``bits`` (word width), ``hex_digits`` and
        ``fields``, a list, most significant first, of ``{name, lsb, bits, signed, format}``.
    """
    d, c = cfg.delay, cfg.coeff
    specs = {
        "delay": [
            ("n_eff", NEFF_BITS, False, f"u{NEFF_BITS}.0"),
            ("tau0", d.tau0_format.bits, False, d.tau0_format.describe()),
            ("tau1", d.tau1_format.bits, True, d.tau1_format.describe()),
        ],
        "coeff": [
            ("n_eff", NEFF_BITS, False, f"u{NEFF_BITS}.0"),
            ("a0", c.c0_format.bits, True, c.c0_format.describe()),
            ("a1", c.c1_format.bits, True, c.c1_format.describe()),
            ("b0", c.c0_format.bits, True, c.c0_format.describe()),
            ("b1", c.c1_format.bits, True, c.c1_format.describe()),
        ],
    }
    out = {}
    for kind, fields in specs.items():
        total = sum(f[1] for f in fields)
        lsb, listed = total, []
        for name, bits, signed, fmt in fields:
            lsb -= bits
            listed.append({"name": name, "lsb": lsb, "bits": bits, "signed": signed, "format": fmt})
        out[kind] = {"bits": total, "hex_digits": word_digits(total), "fields": listed}
    return out


def pack_fields(layout: dict, values: dict[str, int]) -> int:
    """Pack one register load into its word (:func:`unpack_fields` is the inverse).

    Parameters
    ----------
    layout : dict
        One kind of :func:`register_layouts`.
    values : dict of str to int
        Every field's integer code (``n`` may stand for ``n_eff``, as the golden file spells it).

    Returns
    -------
    int
        The unsigned word.
    """
    word = 0
    for f in layout["fields"]:
        v = values["n" if f["name"] == "n_eff" and "n_eff" not in values else f["name"]]
        word |= (v & ((1 << f["bits"]) - 1)) << f["lsb"]
    return word


def unpack_fields(layout: dict, word: int) -> dict[str, int]:
    """The fields of a register-load word, per the manifest's layout (signed fields sign-extended).

    Parameters
    ----------
    layout : dict
        ``manifest['word_layouts']['delay']`` or ``['coeff']``: ``fields`` with ``name``,
        ``lsb``, ``bits``, ``signed``.
    word : int
        The word.

    Returns
    -------
    dict of str to int
        Field name to integer code.
    """
    out = {}
    for f in layout["fields"]:
        v = (word >> f["lsb"]) & ((1 << f["bits"]) - 1)
        out[f["name"]] = to_signed(v, f["bits"]) if f["signed"] else v
    return out


# -- what differs ----------------------------------------------------------------------------------
def describe_channel(stage: str, antenna: int | None, pol: str, tuning: int, beam: int | None) -> str:
    """A channel in words: ``stream (antenna 0, pol X, tuning 0)`` for adc, ``beam (pol X, tuning 0,
    beam 1)`` for beam, else ``path (antenna 0, pol X, tuning 0, beam 1)``."""
    if stage == "adc":
        return f"stream (antenna {antenna}, pol {pol}, tuning {tuning})"
    if stage == "beam":
        return f"beam (pol {pol}, tuning {tuning}, beam {beam})"
    return f"path (antenna {antenna}, pol {pol}, tuning {tuning}, beam {beam})"


@dataclass(frozen=True)
class Mismatch:
    """One sample where a result (RTL output) differs from the golden one.

    Attributes
    ----------
    stage : str
        The stage.
    channel : str
        The channel in words (:func:`describe_channel`, the kit adds ``[selector]``).
    sample : int
        The golden sample index.
    expected, got : tuple of (int, int)
        The golden and the result's ``(I, Q)`` (``(a, b)`` for stage ``'coeff'``), signed
        integer codes.
    bits : int
        Width of each component, for the hex rendering.
    where : str
        Where the result's sample is (``'FILE:LINE'``, an MCAP topic), or empty.
    note : str
        What the golden side knows about the sample and a guess of the bug's class
        (:meth:`ifproc.formats.diagnose.Diagnosis.explain`), or empty.
    """

    stage: str
    channel: str
    sample: int
    expected: tuple[int, int]
    got: tuple[int, int]
    bits: int
    where: str = ""
    note: str = ""

    def describe(self) -> str:
        """One line for a person: stage, channel, sample, place, and both values in hex and decimal.

        Returns
        -------
        str
            E.g. ``stage beam, beam (pol X, tuning 0, beam 0), sample 17 (out.hex:19):
            expected I=0x0012 (18) Q=0xfffe (-2), got I=0x0013 (19) Q=0xfffe (-2)``.
        """
        names = component_names(self.stage)

        def fmt(pair: tuple[int, int]) -> str:
            return " ".join(f"{nm}=0x{hex_word(v, self.bits)} ({v})" for nm, v in zip(names, pair))

        where = f" ({self.where})" if self.where else ""
        note = f"; {self.note}" if self.note else ""
        return (
            f"stage {self.stage}, {self.channel}, sample {self.sample}{where}: "
            f"expected {fmt(self.expected)}, got {fmt(self.got)}{note}"
        )


# -- JSON files --------------------------------------------------------------------------------------
def _read_json(path: str):
    try:
        with open(path, "rb") as f:
            return _json(f.read(), path)
    except OSError as e:
        raise TestbenchError(f"{path}: cannot read ({e.strerror})") from None


def _json(data: bytes, path: str):
    """The JSON document `data` (the content of `path`); not UTF-8 or not JSON: a TestbenchError."""
    try:
        return json.loads(_utf8(data, path))
    except ValueError as e:
        raise TestbenchError(f"{path}: not JSON ({e})") from None


def _is_count(v) -> bool:
    v = as_int(v)
    return v is not None and v >= 0


def read_saturation_json(path: str) -> dict[str, list[int]]:
    """The counters of a ``saturation.json`` in the testbench export's form.

    Parameters
    ----------
    path : str
        The file: ``{"totals": {stage: [{"index": i, "count": n}, ...]}}``.

    Returns
    -------
    dict of str to list of int
        Per stage, the counters in index order.

    Raises
    ------
    TestbenchError
        If the file does not read, is not JSON, or a field is missing or not a non-negative integer
        (the message names the file and the field).
    """
    doc = _read_json(path)
    totals = doc.get("totals") if isinstance(doc, dict) else None
    if not isinstance(totals, dict):
        raise TestbenchError(f"{path}: no 'totals' table (the export's saturation.json form)")
    out = {}
    for stage, rows in totals.items():
        if not isinstance(rows, list):
            raise TestbenchError(f"{path}: totals.{stage} is not a list")
        counts = {}
        for k, row in enumerate(rows):
            idx, n = (row.get("index"), row.get("count")) if isinstance(row, dict) else (None, None)
            for name, v in (("index", idx), ("count", n)):
                if not _is_count(v):
                    raise TestbenchError(f"{path}: totals.{stage}[{k}].{name} = {v!r} is not a non-negative integer")
            counts[idx] = n
        if sorted(counts) != list(range(len(counts))):
            raise TestbenchError(f"{path}: totals.{stage}: indices {sorted(counts)[:6]} are not 0 .. {len(counts) - 1}")
        out[stage] = [counts[i] for i in range(len(counts))]
    return out


def export_listing(path: str) -> set[str] | None:
    """What the testbench export in directory `path` consists of, as its manifest says.

    Parameters
    ----------
    path : str
        The directory.

    Returns
    -------
    set of str or None
        The manifest, every file it lists and their directories (relative, ``/``-separated);
        None if `path` holds no readable manifest of format ``ifproc-testbench`` (any version)
        with a list of files.
    """
    try:
        with open(os.path.join(path, MANIFEST), "rb") as f:
            m = json.load(f)
    except (OSError, ValueError):
        return None
    files = m.get("files") if isinstance(m, dict) and m.get("format") == MANIFEST_FORMAT else None
    if not isinstance(files, list) or not all(isinstance(e, dict) and isinstance(e.get("path"), str) for e in files):
        return None
    listed = {MANIFEST}
    for e in files:
        parts = e["path"].split("/")
        listed.update("/".join(parts[:k]) for k in range(1, len(parts) + 1))
    return listed


# -- the reader ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RegisterLoad:
    """One register load as the DUT's register port takes it.

    Attributes
    ----------
    kind : str
        ``'delay'`` or ``'coeff'``.
    path : int
        The path index (docs/fixed-point.md section 2).
    n_eff : int
        The output sample at which it takes effect.
    word : int
        The load's word in the manifest's layout (``s_reg_tdata``).
    fields : dict of str to int
        The decoded fields (``tau0``, ``tau1`` or ``a0``, ``a1``, ``b0``, ``b1``).
    """

    kind: str
    path: int
    n_eff: int
    word: int
    fields: dict


class TestbenchDir:
    """An exported testbench directory, checked and open for reading.

    Opening it checks the whole directory: the manifest (format and version, every listed file
    present, counts), that ``config/config.json`` holds the configuration of
    ``config/config.toml`` and its stream, path and beam tables, that every recorded stage lists
    each of its channels once, of one width, over the run's sample range, that the register word
    layouts are those of the configuration and each path has one load file of each kind, and the
    saturation totals (one counter per path, or per beam).  The words of a file are checked
    (strictly, count included) as they are read.

    Parameters
    ----------
    path : str
        The directory (it holds ``manifest.json``).

    Attributes
    ----------
    path : str
        The directory.
    manifest : dict
        ``manifest.json``.
    config : Config
        ``config/config.toml``.
    config_json : dict
        ``config/config.json``: ``ratio``, ``start_sample``, ``streams``, ``paths``, ``beams``, ... .

    Raises
    ------
    TestbenchError
        If a file is missing or unreadable, the manifest is of another format or version, or the
        files disagree (the message names the file and the field).
    ifproc.errors.ConfigError
        If ``config/config.toml`` is not a valid configuration.
    """

    __test__ = False  # not a pytest test class

    def __init__(self, path: str):
        self.path = path
        mpath = self.file(MANIFEST)
        try:
            with open(mpath, "rb") as f:
                data = f.read()
        except OSError as e:
            raise TestbenchError(f"{path}: no readable {MANIFEST} ({e.strerror}): not a testbench directory") from None
        m = self.manifest = _json(data, mpath)
        fmt, version = (m.get("format"), m.get("version")) if isinstance(m, dict) else (None, None)
        if (fmt, version) != (MANIFEST_FORMAT, MANIFEST_VERSION):
            raise TestbenchError(
                f"{mpath}: format {fmt!r} version {version!r}; ifproc reads {MANIFEST_FORMAT} "
                f"version {MANIFEST_VERSION}"
            )
        files = m.get("files")
        if not isinstance(files, list):
            raise TestbenchError(f"{mpath}: no 'files' list (written by ifproc export --format testbench?)")
        for k, entry in enumerate(files):
            if not (
                isinstance(entry, dict) and isinstance(entry.get("path"), str) and isinstance(entry.get("kind"), str)
            ):
                raise TestbenchError(f"{mpath}: files[{k}]: not an entry with a 'path' and a 'kind'")
            if not os.path.isfile(self.file(entry["path"])):
                raise TestbenchError(f"{self.file(entry['path'])}: listed in the manifest but missing")
        self.config = Config.from_toml(self.file(CONFIG_TOML))
        self.config_json = _read_json(self.file(CONFIG_JSON))
        self._check_config()
        self._check_samples()
        self._check_registers()
        self._saturation = self._read_saturation()

    def file(self, rel: str) -> str:
        """The full path of a file the manifest names (``rel`` uses ``/``)."""
        return os.path.join(self.path, *rel.split("/"))

    def _fail(self, rel: str, what: str) -> TestbenchError:
        return TestbenchError(f"{self.file(rel)}: {what}")

    def _check_config(self) -> None:
        cj, cfg, m = self.config_json, self.config, self.manifest
        if not isinstance(cj, dict) or not isinstance(cj.get("config"), dict):
            raise self._fail(CONFIG_JSON, "no 'config' table (written by ifproc export --format testbench?)")
        if Config.from_dict(cj["config"], source=f"{self.file(CONFIG_JSON)}: config") != cfg:
            raise self._fail(CONFIG_JSON, f"its 'config' is not the configuration of {CONFIG_TOML}")
        r_num, r_den = cfg.rates.ratio
        if cj.get("ratio") != {"r_num": r_num, "r_den": r_den}:
            raise self._fail(CONFIG_JSON, f"ratio = {cj.get('ratio')!r}; {CONFIG_TOML} gives {r_num}/{r_den}")
        start, counts = m.get("start_sample"), m.get("counts")
        if not (_is_count(start) and cj.get("start_sample") == start):
            raise self._fail(CONFIG_JSON, f"start_sample = {cj.get('start_sample')!r}; the manifest says {start!r}")
        if not (isinstance(counts, dict) and counts.get("first_output_sample") == start):
            raise self._fail(MANIFEST, f"counts.first_output_sample is not start_sample {start}")
        topo = cfg.topology
        for name, n in (("streams", topo.n_streams), ("paths", len(topo.paths)), ("beams", topo.n_beams)):
            rows = cj.get(name)
            if not (isinstance(rows, list) and len(rows) == n and all(isinstance(r, dict) for r in rows)):
                raise self._fail(CONFIG_JSON, f"{name}: not a table of the {n} {name} of {CONFIG_TOML}")
            if counts.get(name) != n:
                raise self._fail(MANIFEST, f"counts.{name} = {counts.get(name)!r}; {CONFIG_TOML} has {n} {name}")

    def _check_samples(self) -> None:
        m, counts = self.manifest, self.manifest["counts"]
        stages = m.get("stages")
        if not isinstance(stages, list) or not all(isinstance(s, str) and s in CHANNEL_TABLES for s in stages):
            raise self._fail(MANIFEST, f"stages = {stages!r}: not a list of {', '.join(CHANNEL_TABLES)}")
        if not any(e["kind"] == "samples" for e in m["files"]):
            raise self._fail(MANIFEST, "its 'files' list holds no sample channel (kind 'samples')")
        span = {"adc": ("first_input_sample", "input_samples_per_stream")}
        seen: dict[str, list[int]] = {s: [] for s in stages}
        widths: dict[str, set[int]] = {s: set() for s in stages}
        for k, entry in enumerate(m["files"]):
            if entry["kind"] != "samples":
                continue
            stage, ch = entry.get("stage"), entry.get("channel")
            where = f"files[{k}] ({entry['path']!r})"
            ints = [entry.get(f) for f in ("bits", "first_sample", "words")]
            if not (isinstance(ch, dict) and all(_is_count(v) for v in ints) and entry["bits"] > 0):
                raise self._fail(MANIFEST, f"{where}: a channel, bits, first_sample or words of the wrong type")
            if not isinstance(stage, str) or stage not in seen:
                raise self._fail(MANIFEST, f"{where}: stage {stage!r} is not one of the manifest's stages {stages}")
            rows, index = self.config_json[CHANNEL_TABLES[stage]], ch.get("index")
            if not (_is_count(index) and index < len(rows) and ch.get("selector") == rows[index].get("selector")):
                raise self._fail(
                    MANIFEST,
                    f"{where}: channel {ch.get('selector')!r} (index {index!r}) is not one of {CONFIG_JSON}'s "
                    f"{CHANNEL_TABLES[stage]}",
                )
            first, n = span.get(stage, ("first_output_sample", "output_samples"))
            if (entry["first_sample"], entry["words"]) != (counts.get(first), counts.get(n)):
                raise self._fail(
                    MANIFEST,
                    f"{where}: samples from {entry['first_sample']}, {entry['words']} words; counts.{first} "
                    f"= {counts.get(first)!r}, counts.{n} = {counts.get(n)!r}",
                )
            seen[stage].append(index)
            widths[stage].add(entry["bits"])
        for stage, indices in seen.items():
            n = len(self.config_json[CHANNEL_TABLES[stage]])
            if sorted(indices) != list(range(n)):
                raise self._fail(
                    MANIFEST,
                    f"stage {stage}: channels {sorted(indices)[:6]} listed; {CONFIG_JSON} has {n} "
                    f"{CHANNEL_TABLES[stage]}, each listed once",
                )
            if len(widths[stage]) > 1:  # the DUT's ports carry a stage's channels side by side
                raise self._fail(
                    MANIFEST, f"stage {stage}: channels of {sorted(widths[stage])} bits; one width a stage"
                )

    def _check_registers(self) -> None:
        m, layouts = self.manifest, register_layouts(self.config)
        given = m.get("word_layouts") if isinstance(m.get("word_layouts"), dict) else {}
        n_paths = len(self.config_json["paths"])
        for kind in REG_KINDS:
            if given.get(kind) != layouts[kind]:
                raise self._fail(MANIFEST, f"word_layouts.{kind} is not the layout of {CONFIG_TOML}'s register formats")
            entries = self._register_entries(kind)
            for k, e in entries:
                if not (_is_count(e.get("path_index")) and _is_count(e.get("words"))):
                    raise self._fail(MANIFEST, f"files[{k}] ({e['path']!r}): path_index or words not a whole number")
            indices = sorted(e["path_index"] for _, e in entries)
            if indices != list(range(n_paths)):
                raise self._fail(
                    MANIFEST,
                    f"{kind} load files of paths {indices[:6]}; {CONFIG_JSON} has {n_paths} paths, one file each",
                )
            total, want = sum(e["words"] for _, e in entries), m["counts"].get(f"{kind}_loads")
            if total != want:
                raise self._fail(MANIFEST, f"{kind} load files hold {total} words; counts.{kind}_loads = {want!r}")

    def _register_entries(self, kind: str) -> list[tuple[int, dict]]:
        return [
            (k, e)
            for k, e in enumerate(self.manifest["files"])
            if e["kind"] == f"{kind}_loads" and e.get("format") == "hex"
        ]

    def _read_saturation(self) -> dict[str, list[int]]:
        sat = read_saturation_json(self.file(SATURATION_FILE))
        for stage, counts in sat.items():
            if stage not in STAGES:
                raise self._fail(SATURATION_FILE, f"totals.{stage}: not a requantization point ({', '.join(STAGES)})")
            if len(counts) != len(self.rows(stage)):
                raise self._fail(
                    SATURATION_FILE,
                    f"totals.{stage}: {len(counts)} counters; {CONFIG_JSON} has {len(self.rows(stage))} "
                    f"{CHANNEL_TABLES[stage]}",
                )
        return sat

    @property
    def complete(self) -> bool:
        """Whether the golden file the directory came from was complete (not stopped early)."""
        return bool(self.manifest["complete"])

    @property
    def stages(self) -> list[str]:
        """The sample stages exported, in datapath order (``adc`` first)."""
        return list(self.manifest["stages"])

    @property
    def output_stages(self) -> list[str]:
        """The exported stages the DUT's ``m_*_tdata`` ports carry, in datapath order."""
        return [s for s in STAGES if s in self.manifest["stages"]]

    def rows(self, stage: str) -> list[dict]:
        """The ``config/config.json`` table of a stage's channels (streams, paths or beams), in row order."""
        return self.config_json[CHANNEL_TABLES[stage]]

    def channels(self, stage: str) -> list[dict]:
        """The manifest entries of one stage's sample files, in channel (row) order.

        Parameters
        ----------
        stage : str
            ``'adc'``, ``'fir'``, ``'coeff'``, ``'product'`` or ``'beam'``.

        Returns
        -------
        list of dict
            Each with ``path``, ``channel`` (identity, ``index``), ``bits``, ``first_sample``,
            ``words``; empty if the stage was not recorded.
        """
        entries = [e for e in self.manifest["files"] if e["kind"] == "samples" and e["stage"] == stage]
        return sorted(entries, key=lambda e: e["channel"]["index"])

    def words(self, entry: dict) -> list[int]:
        """The unsigned ``{I, Q}`` words of one sample file (:func:`read_words`, width and count checked)."""
        return read_words(self.file(entry["path"]), 2 * entry["bits"], entry["words"])

    def register_loads(self) -> list[RegisterLoad]:
        """Every register load, in the order the driver sends them: by n_eff, delay first, then path.

        Returns
        -------
        list of RegisterLoad
            Decoded from the per-path hex files with the manifest's word layouts.
        """
        loads = []
        for kind in REG_KINDS:
            layout = self.manifest["word_layouts"][kind]
            for _, entry in self._register_entries(kind):
                for w in read_words(self.file(entry["path"]), layout["bits"], entry["words"]):
                    fields = unpack_fields(layout, w)
                    loads.append(RegisterLoad(kind, entry["path_index"], fields.pop("n_eff"), w, fields))
        return sorted(loads, key=lambda ld: (ld.n_eff, REG_KIND_CODES[ld.kind], ld.path))

    def saturation(self) -> dict[str, list[int]]:
        """The golden saturation totals per point: counts per path (fir, coeff, product) or beam.

        Returns
        -------
        dict of str to list of int
            Stage to counts in row order; stages the golden file did not count are absent.
        """
        return {s: list(c) for s, c in self._saturation.items()}
