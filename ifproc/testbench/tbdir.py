"""Reads a testbench directory (``ifproc export --format testbench``) with the standard library only.

Everything the cocotb kit knows about a run comes from here: the manifest, the configuration
JSON, the input and expected stage words ($readmemh hex), the register-load words (decoded with
the manifest's field layout) and the saturation totals.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

from ..errors import IfprocError

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "ifproc-testbench"
MANIFEST_VERSION = 1
OUTPUT_STAGES = ("fir", "coeff", "product", "beam")  # what the DUT's m_*_tdata ports carry
REG_KIND_CODES = {"delay": 0, "coeff": 1}  # s_reg_kind


class TestbenchError(IfprocError):
    """A testbench directory that is missing, unreadable or inconsistent (the message names the file)."""

    __test__ = False  # not a pytest test class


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


def read_words(path: str, expected: int | None = None) -> list[int]:
    """The words of a $readmemh hex file: ``//`` comments and blank lines skipped.

    Parameters
    ----------
    path : str
        The file.
    expected : int, optional
        The word count the manifest gives; another count is an error.

    Returns
    -------
    list of int
        The words, unsigned, in file order.

    Raises
    ------
    TestbenchError
        If the file cannot be read, a word is not hex, or the count differs from `expected`.
    """
    try:
        f = open(path)
    except OSError as e:
        raise TestbenchError(f"{path}: cannot read ({e.strerror})") from None
    words = []
    with f:
        for ln, line in enumerate(f, 1):
            text = line.split("//", 1)[0].strip()
            if not text:
                continue
            try:
                words.append(int(text.replace("_", ""), 16))
            except ValueError:
                raise TestbenchError(f"{path}:{ln}: {text!r} is not one hex word") from None
    if expected is not None and len(words) != expected:
        raise TestbenchError(f"{path}: {len(words)} words; the manifest says {expected}")
    return words


def unpack(layout: dict, word: int) -> dict[str, int]:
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
        out[f["name"]] = v - (1 << f["bits"]) if f["signed"] and v >> (f["bits"] - 1) else v
    return out


class TestbenchDir:
    """An exported testbench directory, checked and open for reading.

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
    config : dict
        ``config/config.json``: ``ratio``, ``start_sample``, ``paths``, ``beams``, ... .

    Raises
    ------
    TestbenchError
        If the manifest is missing or unreadable, of another format or version, or lists a file
        that is not there.
    """

    __test__ = False  # not a pytest test class

    def __init__(self, path: str):
        self.path = path
        self.manifest = self._json(MANIFEST)
        if self.manifest.get("format") != MANIFEST_FORMAT or self.manifest.get("version") != MANIFEST_VERSION:
            raise TestbenchError(
                f"{os.path.join(path, MANIFEST)}: format {self.manifest.get('format')!r} version "
                f"{self.manifest.get('version')!r}; this kit reads {MANIFEST_FORMAT} version {MANIFEST_VERSION}"
            )
        for entry in self.manifest["files"]:
            if not os.path.isfile(self.file(entry["path"])):
                raise TestbenchError(f"{self.file(entry['path'])}: listed in the manifest but missing")
        self.config = self._json("config/config.json")

    def file(self, rel: str) -> str:
        """The full path of a file the manifest names (``rel`` uses ``/``)."""
        return os.path.join(self.path, *rel.split("/"))

    def _json(self, rel: str) -> dict:
        full = self.file(rel)
        try:
            with open(full) as f:
                return json.load(f)
        except OSError as e:
            raise TestbenchError(
                f"{full}: cannot read ({e.strerror}); is this an exported testbench directory?"
            ) from None
        except ValueError as e:
            raise TestbenchError(f"{full}: not valid JSON ({e})") from None

    @property
    def complete(self) -> bool:
        """Whether the golden file the directory came from was complete (not stopped early)."""
        return bool(self.manifest["complete"])

    @property
    def stages(self) -> list[str]:
        """The sample stages exported, in datapath order (``adc`` first)."""
        return list(self.manifest["stages"])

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
        """The words of one sample file (:func:`read_words`, count checked)."""
        return read_words(self.file(entry["path"]), entry["words"])

    def register_loads(self) -> list[RegisterLoad]:
        """Every register load, in the order the driver sends them: by n_eff, delay first, then path.

        Returns
        -------
        list of RegisterLoad
            Decoded from the per-path hex files with the manifest's word layouts.
        """
        loads = []
        for entry in self.manifest["files"]:
            kind = entry["kind"].removesuffix("_loads")
            if kind not in REG_KIND_CODES or entry["format"] != "hex":
                continue
            layout = self.manifest["word_layouts"][kind]
            for w in read_words(self.file(entry["path"]), entry["words"]):
                fields = unpack(layout, w)
                loads.append(RegisterLoad(kind, entry["path_index"], fields.pop("n_eff"), w, fields))
        return sorted(loads, key=lambda ld: (ld.n_eff, REG_KIND_CODES[ld.kind], ld.path))

    def saturation(self) -> dict[str, list[int]]:
        """The golden saturation totals per point: counts per path (fir, coeff, product) or beam.

        Returns
        -------
        dict of str to list of int
            Stage to counts in row order; stages the golden file did not count are absent.
        """
        doc = self._json("saturation.json")
        return {
            stage: [e["count"] for e in sorted(rows, key=lambda e: e["index"])] for stage, rows in doc["totals"].items()
        }
